"""``modcore bench``: the matrix, the child-process runner, the SQLite store, Table 1 and the figures."""

from __future__ import annotations

import json
import sqlite3
import stat
from pathlib import Path

import pytest

from conftest import CORRIDOR_SCENE_TOML, run_cli
from modcore.bench import runner
from modcore.bench.matrix import Cell, Matrix, apply_axes, load_matrix, matrix_from_dict, parse_list
from modcore.bench.report import format_table, with_epsilon
from modcore.bench.runner import run_isolated, run_matrix
from modcore.bench.store import Store, stored_incumbents
from modcore.errors import ConfigError
from modcore.scene_io import load_scene

TINY_SCENE = CORRIDOR_SCENE_TOML
"""Two obstacles in a corridor too narrow to pass them: both must move; SCIP proves it in well under a second."""

TIME_LIMIT = 20.0
"""Generous (idle, the solves end in under a second): loaded, the m = 1 solve got 1.3 s of CPU in 5 s of wall."""


@pytest.fixture
def tiny_file(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_SCENE)
    return path


def fake_child(tmp_path: Path, body: str) -> tuple[str, ...]:
    """A stand-in for the child process: a shell script doing ``body``."""
    script = tmp_path / "child.sh"
    script.write_text("#!/bin/sh\n" + body + "\n")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return (str(script),)


# ---- matrix ------------------------------------------------------------------------------


def test_matrix_file_expands_to_cells_m1_first(tmp_path: Path, tiny_file: Path) -> None:
    (tmp_path / "m.toml").write_text(
        'scenes = ["tiny.toml"]\nslices = [3, 1, 2]\nrobot_models = ["single_integrator", "double_integrator"]\n'
        'time_limit = 7\nrepeats = 2\n[robot_overrides.double_integrator]\nv_max = 1.5\n')
    matrix = load_matrix(tmp_path / "m.toml")
    cells = matrix.cells()
    assert len(cells) == 3 * 2 * 2
    assert [c.slices for c in cells[:6]] == [1, 1, 2, 2, 3, 3]
    assert cells[0].scene_file == str(tiny_file.resolve()) and cells[0].time_limit == 7
    assert len({c.key for c in cells}) == len(cells)
    assert [c.key for c in matrix.cells()] == [c.key for c in cells]  # stable
    di = next(c for c in cells if c.robot_model == "double_integrator")
    assert di.robot_overrides == {"v_max": 1.5}
    assert Cell.from_dict(di.to_dict()) == di


def test_matrix_refuses_unknown_keys_and_bad_values(tmp_path: Path, tiny_file: Path) -> None:
    with pytest.raises(ConfigError, match="sliices: unknown key"):
        matrix_from_dict({"scenes": [str(tiny_file)], "sliices": [1]})
    with pytest.raises(ConfigError, match="each m must be an integer >= 1"):
        Matrix(scenes=(str(tiny_file),), slices=(0,))
    with pytest.raises(ConfigError, match="no scenes"):
        Matrix(scenes=())
    with pytest.raises(ConfigError, match="robot_overrides.double_integrator: unknown key"):
        Matrix(scenes=(str(tiny_file),), robot_overrides={"double_integrator": {"speed": 1}})


def test_cell_key_changes_with_the_scene_content(tmp_path: Path, tiny_file: Path) -> None:
    before = Matrix(scenes=(str(tiny_file),)).cells()[0].key
    tiny_file.write_text(TINY_SCENE.replace("horizon = 6", "horizon = 7"))
    assert Matrix(scenes=(str(tiny_file),)).cells()[0].key != before


def test_parse_list_takes_ranges() -> None:
    assert parse_list("1-3,5", int) == (1, 2, 3, 5)
    assert parse_list("10,1000", float) == (10.0, 1000.0)


def test_apply_axes_swaps_the_robot_model_and_alpha_o(tiny_file: Path) -> None:
    scene = load_scene(tiny_file)
    di = apply_axes(scene, "double_integrator", 1000.0)
    assert di.robot.model == "double_integrator" and di.robot.v_max == scene.robot.u_max
    assert di.weights.alpha_o == 1000.0 and di.weights.alpha_r == scene.weights.alpha_r
    assert apply_axes(scene, "double_integrator", None, {"u_max": 0.5, "v_max": 2.0}).robot.v_max == 2.0
    assert apply_axes(scene, None, None) is scene


def test_cell_keys_of_a_plain_matrix_are_those_of_older_stores() -> None:
    """Fields added later (configs, encoding and solve options) leave the key of a cell without them unchanged."""
    base = dict(scene_file="/x/tiny.toml", scene_name="tiny", scene_hash="0123456789ab", backend="scip",
                encoding="bigm", slicing="uniform", robot_model=None, alpha_o=None, time_limit=10.0)
    assert Cell(**base, slices=1).key == "e03146cb7f939b42"  # as computed before the fields existed
    assert Cell(**base, slices=2, slicing_options={"cap": False}).key == "aedbeb19afcd2e13"
    assert Cell(**base, slices=1, config_name="bigm").key != Cell(**base, slices=1).key


def test_named_configs_expand_with_their_own_axes_and_options(tmp_path: Path, tiny_file: Path) -> None:
    (tmp_path / "m.toml").write_text(
        'scenes = ["tiny.toml"]\nbackends = ["scip", "cpsat"]\nthreads = 1\n[encoding_options.lazy]\nbase = "bigm"\n'
        '[[configs]]\nname = "lazy"\nencoding = "lazy"\nbackend = "scip"\npolish = true\n'
        '[[configs]]\nname = "capped"\nslicing = "capped"\nslices = 2\nslicing_options = { cap = false }\n'
        'encoding_options = { unused = 1 }\n')
    cells = load_matrix(tmp_path / "m.toml").cells()
    assert [(c.config_name, c.backend, c.slicing, c.slices) for c in cells] == [
        ("lazy", "scip", "uniform", 1), ("capped", "scip", "capped", 2), ("capped", "cpsat", "capped", 2)]
    lazy = cells[0]
    assert lazy.encoding_options == {"base": "bigm"} and lazy.solve_options == {"polish": True}
    config = lazy.solve_config()
    assert config.polish is True and config.threads == 1 and config.encoding == "lazy"
    assert cells[1].slicing_options == {"cap": False} and cells[1].encoding_options == {"unused": 1}
    assert Cell.from_dict(lazy.to_dict()) == lazy and len({c.key for c in cells}) == 3
    assert "lazy" in lazy.label()
    matrix = load_matrix(tmp_path / "m.toml")
    assert [c["name"] for c in matrix.select_configs(["capped"]).configs] == ["capped"]
    with pytest.raises(ConfigError, match="unknown configuration.*nope; known: lazy, capped"):
        matrix.select_configs(["nope"])


@pytest.mark.parametrize("configs, message", [
    ([{"encoding": "bigm"}], r"configs\[0\]: name: every configuration needs a name"),
    ([{"name": "a"}, {"name": "a"}], r"configs\[1\]: name: 'a' is used twice"),
    ([{"name": "a", "time_limit": 5}], "configs.a: time_limit: set by the matrix"),
    ([{"name": "a", "slices": 0}], "configs.a: slices: must be >= 1"),
    ([{"name": "a", "encodings": "bigm"}], "configs.a: encodings: unknown key"),
])
def test_bad_named_configs_are_refused_naming_the_key(tiny_file: Path, configs: list, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Matrix(scenes=(str(tiny_file),), configs=tuple(configs))


# ---- store and report (no solver) --------------------------------------------------------


def test_a_store_of_an_older_schema_stays_readable_and_gains_the_new_columns(tmp_path: Path) -> None:
    path = tmp_path / "old.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, cell_key TEXT, scene TEXT, m INTEGER, "
               "status TEXT, objective REAL, config TEXT, scene_toml TEXT)")
    db.execute("INSERT INTO runs (cell_key, scene, m, status, objective, config) VALUES ('k', 'tiny', 1, 'optimal', "
               "2.5, '{}')")
    db.commit()
    db.close()
    with Store(path) as store:
        (row,) = store.rows()
        finished = store.finished_keys()
    assert row["objective"] == 2.5 and row["root_bound"] is None and row["incumbents"] is None
    assert stored_incumbents(row) == [] and finished == {"k"}


def test_the_store_keeps_the_anytime_fields_verified_and_the_config_name(tmp_path: Path, tiny_file: Path) -> None:
    cell = Matrix(scenes=(str(tiny_file),), configs=({"name": "tight", "encoding": "bigm-tight"},)).cells()[0]
    record = {"status": "optimal", "objective": 2.0, "root_bound": 1.5, "first_incumbent_seconds": 0.1,
              "first_incumbent_objective": 9.0, "incumbents": [[0.1, 9.0], [0.4, 2.0]], "verified": True,
              "build_seconds": 0.01, "elapsed_seconds": 3.0}
    with Store(tmp_path / "s.sqlite") as store:
        store.add(cell, record)
        (row,) = store.rows()
        store.export_csv(tmp_path / "runs.csv")
    assert (row["config_name"], row["root_bound"], row["verified"], row["elapsed_seconds"]) == ("tight", 1.5, 1, 3.0)
    assert stored_incumbents(row) == [(0.1, 9.0), (0.4, 2.0)]
    header = (tmp_path / "runs.csv").read_text().splitlines()[0].split(",")
    assert {"config_name", "root_bound", "first_incumbent_seconds", "incumbents", "verified"} <= set(header)


def _cell(tiny_file: Path, m: int, model: str = "single_integrator") -> Cell:
    matrix = Matrix(scenes=(str(tiny_file),), slices=(m,), robot_models=(model,), time_limit=10.0)
    return matrix.cells()[0]


def test_store_appends_computes_epsilon_and_exports_csv(tmp_path: Path, tiny_file: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    exact = {"status": "feasible", "objective": 10.0, "J_r": 18.0, "J_o": 0.01, "mip_gap": 0.3, "best_bound": 7.0,
             "cpu_seconds": 9.5, "wall_seconds": 10.0}
    store.add(_cell(tiny_file, 1), exact)
    store.add(_cell(tiny_file, 2), {"status": "feasible", "objective": 12.0, "J_r": 22.0, "J_o": 0.02,
                                    "cpu_seconds": 1.0})
    store.add(_cell(tiny_file, 2), {"status": "killed", "message": "killed after 45 s"})
    rows = store.rows()
    assert [r["status"] for r in rows] == ["feasible", "feasible", "killed"]
    assert rows[1]["epsilon"] == pytest.approx(0.2) and rows[1]["J_star_status"] == "best known"
    assert store.finished_keys() == {_cell(tiny_file, 1).key, _cell(tiny_file, 2).key}
    recomputed = with_epsilon(rows)
    assert recomputed[1]["epsilon_max"] == pytest.approx((12.0 - 7.0) / 7.0)
    assert store.export_csv(tmp_path / "runs.csv") == 3
    header = (tmp_path / "runs.csv").read_text().splitlines()[0].split(",")
    for column in ("status", "objective", "J_r", "J_o", "mip_gap", "epsilon", "wall_seconds", "cpu_seconds",
                   "binaries", "rows", "machine", "config"):
        assert column in header
    store.close()
    again = Store(tmp_path / "s.sqlite")  # re-opened: rows kept, new ones appended
    again.add(_cell(tiny_file, 1), exact)
    assert len(again.rows()) == 4


def test_table1_layout(tmp_path: Path, tiny_file: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    for model in ("single_integrator", "double_integrator"):
        store.add(_cell(tiny_file, 1, model), {"status": "optimal", "objective": 10.0, "J_r": 18.0, "J_o": 0.01,
                                               "mip_gap": 0.0, "cpu_seconds": 3.0})
        store.add(_cell(tiny_file, 2, model), {"status": "feasible", "objective": 15.0, "J_r": 20.0, "J_o": 0.1,
                                               "cpu_seconds": 1.0})
    text = format_table(store.rows())
    for fragment in ("CPU [s]", "Gap/eps", "J_r [m^2]", "J_o [m^2]", "robot_model1", "robot_model2"):
        assert fragment in text
    line_m1 = next(line for line in text.splitlines() if line.startswith("tiny"))
    assert line_m1.split()[:6] == ["tiny", "1", "3.00", "0.00", "18.00", "0.01"]
    line_m2 = next(line for line in text.splitlines() if line.split()[:1] == ["2"])
    assert line_m2.split()[1:5] == ["1.00", "0.50", "20.00", "0.10"]  # epsilon = (15 - 10) / 10
    markdown = format_table(store.rows(), markdown=True)
    assert markdown.splitlines()[0].startswith("| domain | m |")


# ---- the child process -------------------------------------------------------------------


def test_a_crashing_child_is_recorded_as_crashed(tmp_path: Path, tiny_file: Path) -> None:
    command = fake_child(tmp_path, 'echo "native trouble" >&2; kill -SEGV $$')
    record = run_isolated(_cell(tiny_file, 1).to_dict(), command=command)
    assert record["status"] == "crashed"
    assert "signal 11" in record["message"] and "native trouble" in record["message"]


def test_a_hung_child_is_killed(tmp_path: Path, tiny_file: Path) -> None:
    cell = Cell.from_dict({**_cell(tiny_file, 1).to_dict(), "kill_after": 1.0})
    record = run_isolated(cell.to_dict(), command=fake_child(tmp_path, "sleep 30 & wait"))
    assert record["status"] == "killed" and record["wall_seconds"] < 4


def test_run_cells_returns_each_cells_latest_row_in_order(tmp_path: Path, tiny_file: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    record = json.dumps({"event": "record", "record": {"status": "optimal", "objective": 1.0}})
    monkeypatch.setattr(runner, "CHILD_COMMAND", fake_child(tmp_path, f"cat > /dev/null; echo '{record}'"))
    cells = Matrix(scenes=(str(tiny_file),), slices=(2, 1), time_limit=TIME_LIMIT).cells()
    rows = runner.run_cells(cells, tmp_path / "s.sqlite", progress=None)
    assert [r["m"] for r in rows] == [1, 2] and all(r["status"] == "optimal" for r in rows)
    again = runner.run_cells(cells, tmp_path / "s.sqlite", progress=None)  # finished: not run again
    assert [r["id"] for r in again] == [r["id"] for r in rows]
    assert len(runner.run_cells(cells, None, progress=None)) == 2  # a temporary store


def test_bench_cli_selects_named_configs_and_compares_them(tmp_path: Path, tiny_file: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    record = json.dumps({"event": "record", "record": {
        "status": "optimal", "objective": 2.0, "mip_gap": 0.0, "solve_seconds": 1.5, "root_bound": 1.25,
        "incumbents": [[0.5, 3.0], [1.0, 2.0]], "first_incumbent_seconds": 0.5, "first_incumbent_objective": 3.0,
        "verified": True}})
    monkeypatch.setattr(runner, "CHILD_COMMAND", fake_child(tmp_path, f"cat > /dev/null; echo '{record}'"))
    (tmp_path / "m.toml").write_text(
        'scenes = ["tiny.toml"]\ntime_limit = 5\n[[configs]]\nname = "plain"\n[[configs]]\nname = "tight"\n'
        'encoding = "bigm-tight"\n[[configs]]\nname = "sliced"\nslices = 2\n[[configs]]\nname = "unused"\n'
        'encoding = "hull"\n')
    argv = ["bench", str(tmp_path / "m.toml"), "--store", str(tmp_path / "s.sqlite"), "--configs", "plain,tight,sliced"]
    code, out, err = run_cli(argv + ["--compare", "plain"])
    assert code == 0, err
    assert "[3/3] done" in err and "unused" not in err
    assert "| config | status | wall s | J | root bd |" in out and "vs plain" in out
    assert "| tight | optimal | 1.5 | 2 | 1.25 |" in out and "1.00x" in out  # same wall: speed-up 1
    assert "best uniform (m) |" in out and "2 (sliced)" in out  # the sliced configuration is a baseline
    assert "All proven objectives agree with plain" in out
    code, out, err = run_cli(argv + ["--compare", "nope"])
    assert code == 2 and "--compare nope: not a configuration of the matrix; known: plain, tight, sliced" in err
    code, out, err = run_cli(argv[:-1] + ["plain,nope"])
    assert code == 2 and "unknown configuration(s) nope" in err


def test_the_sweep_goes_on_after_crashes_and_retries_them(tmp_path: Path, tiny_file: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runner, "CHILD_COMMAND", fake_child(tmp_path, "kill -KILL $$"))
    cells = Matrix(scenes=(str(tiny_file),), slices=(1, 2), time_limit=TIME_LIMIT).cells()
    store = Store(tmp_path / "s.sqlite")
    outcome = run_matrix(cells, store)
    assert [r["status"] for r in store.rows()] == ["crashed", "crashed"]
    assert outcome.failed == 2 and len(outcome.ran) == 2
    assert len(run_matrix(cells, store).ran) == 2  # not finished: tried again, appended
    assert len(store.rows()) == 4


@pytest.mark.solver
def test_bench_cli_runs_a_small_matrix(tmp_path: Path, tiny_file: Path) -> None:
    db, csv_file, figures = tmp_path / "bench.sqlite", tmp_path / "runs.csv", tmp_path / "figs"
    argv = ["bench", "--scene", str(tiny_file), "--slices", "1,2", "--robot-models",
            "single_integrator,double_integrator", "--time-limit", str(TIME_LIMIT), "--store", str(db)]
    code, out, err = run_cli(argv + ["--csv", str(csv_file), "--figures", str(figures)])
    assert code == 0, err
    assert "[4/4] done" in err and "start tiny" in err
    for fragment in ("CPU [s]", "Gap/eps", "J_r", "J_o", "robot_model1", "robot_model2"):
        assert fragment in out
    rows = sqlite3.connect(db).execute("SELECT status, m, robot_model, binaries, rows, cpu_seconds, "
                                       "wall_seconds, machine, epsilon FROM runs").fetchall()
    assert len(rows) == 4
    statuses = {(r[1], r[2]): r[0] for r in rows}
    assert statuses[(1, "single_integrator")] == "optimal"
    for status, m, model, binaries, n_rows, cpu, wall, machine, epsilon in rows:
        assert binaries > 0 and n_rows > 0 and cpu > 0 and wall > 0
        assert "cpu" in json.loads(machine)
        if m == 2 and status == "feasible" and statuses[(1, model)] == "optimal":
            assert epsilon is not None and epsilon >= -1e-6  # J^s >= J* against a proven optimum
    assert len(csv_file.read_text().splitlines()) == 5
    exact = sqlite3.connect(db).execute(
        "SELECT root_bound, first_incumbent_seconds, first_incumbent_objective, incumbents, verified, build_seconds, "
        "objective, elapsed_seconds FROM runs WHERE m = 1 AND robot_model = 'single_integrator'").fetchone()
    root, first_t, first_j, trace, verified, build, objective, elapsed = exact
    trace = json.loads(trace)  # SCIP's typed anytime fields, through the child's record
    assert root is not None and root <= objective + 1e-6 and verified == 1 and build > 0 and elapsed > 0
    assert trace and (first_t, first_j) == tuple(trace[0]) and trace[-1][1] == pytest.approx(objective)
    assert {p.name for p in figures.iterdir()} == {"grid_single_integrator.png", "grid_double_integrator.png",
                                                   "tradeoff.png"}
    code, out, err = run_cli(argv)  # re-run: every cell is finished, nothing runs, nothing is overwritten
    assert code == 0 and "0 to run" in err and "skipping 4 finished" in err
    assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 4


def test_bench_cli_refuses_bad_input_in_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # a refused run must not leave the default store behind in the working folder
    code, out, err = run_cli(["bench", "--scene", str(tmp_path / "missing.toml")])
    assert code == 2 and err.startswith("modcore: error: bench: cannot read scene")
    code, out, err = run_cli(["bench"])
    assert code == 2 and "give a matrix TOML file" in err
    code, out, err = run_cli(["bench", "--scene", str(tmp_path / "x.toml"), "--slices", "a,b"])
    assert code == 2 and "--slices" in err


@pytest.mark.parametrize("flag, value, domain", [
    ("--time-limit", "1e300", "> 0 and <= 1e+09"),
    ("--time-limit", "0", "> 0 and <= 1e+09"),
    ("--time-limit", "nan", "> 0 and <= 1e+09"),
    ("--seed", "99999999999", ">= 0 and <= 2147483647"),
    ("--seed", "-1", ">= 0 and <= 2147483647"),
    ("--mip-gap", "-0.5", ">= 0 and <= 1e+20"),
])
def test_bench_flags_take_the_domains_of_modcore_solve(tmp_path: Path, tiny_file: Path, flag: str, value: str,
                                                       domain: str) -> None:
    """``modcore bench`` and ``modcore solve`` refuse a value outside COMMON_SOLVE_OPTIONS with the same line."""
    store = tmp_path / "b.sqlite"
    lines = {}
    for command in (["bench", "--scene", str(tiny_file), "--store", str(store)], ["solve", str(tiny_file)]):
        code, out, err = run_cli([*command, f"{flag}={value}"])
        assert code == 2 and err.count("\n") == 1, err
        lines[command[0]] = err.replace("'modcore bench --help'", "'modcore solve --help'")
    assert f"argument {flag}: must be " in lines["bench"] and domain in lines["bench"]
    assert lines["bench"] == lines["solve"]
    assert not store.exists()  # refused before anything ran


@pytest.mark.parametrize("key, value", [("time_limit", 1e300), ("seed", -3), ("threads", 5000), ("mip_gap", -1.0),
                                        ("time_limit", True)])
def test_a_matrix_file_is_held_to_the_same_domains(tiny_file: Path, key: str, value: object) -> None:
    with pytest.raises(ConfigError, match=f"^bench: {key}: must be an? .*, got "):
        Matrix(scenes=(str(tiny_file),), **{key: value})  # type: ignore[arg-type]
