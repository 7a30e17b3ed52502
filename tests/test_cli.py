"""The ``modcore`` command line: exit codes 0 / 1 / 2, one-line errors, files written, subcommands."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
from pathlib import Path

import pytest

from conftest import INFEASIBLE_SCENE_TOML, MODCORE_SCRIPT, VALID_SCENE_TOML, write_scene
from modcore.cli import main

TIME_LIMIT = "20"

GOOD_SCENE_TOML = VALID_SCENE_TOML.replace('name = "valid"', 'name = "cli"')
"""The valid scene of conftest (two obstacles, T = 6) under its own name."""


def run(argv: list[str]) -> tuple[int, str, str]:
    """``modcore.cli.main(argv)`` with stdout and stderr captured; argparse's SystemExit becomes the code."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse refuses a flag by exiting
            code = exc.code if isinstance(exc.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def assert_one_line_error(err: str, *fragments: str) -> None:
    """stderr is exactly one line, ``modcore: error: ...``, with no traceback, holding every fragment."""
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1, f"stderr is not one line:\n{err}"
    assert "Traceback" not in err
    assert lines[0].startswith("modcore: error:"), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], f"{fragment!r} not in {lines[0]!r}"


@pytest.fixture(scope="module")
def solved_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The good scene solved once through the CLI, with its JSON and PNG (tests using it are ``solver``)."""
    folder = tmp_path_factory.mktemp("cli")
    scene = write_scene(folder, GOOD_SCENE_TOML)
    out_json, out_png = folder / "result.json", folder / "figure.png"
    code, stdout, stderr = run(["solve", str(scene), "--time-limit", TIME_LIMIT, "--json", str(out_json), "--plot", str(out_png)])
    return {"scene": scene, "json": out_json, "png": out_png, "code": code, "stdout": stdout, "stderr": stderr}  # type: ignore[dict-item]


# ---- solve -------------------------------------------------------------------------------


@pytest.mark.solver
def test_solve_exits_0_and_writes_json_and_plot(solved_files) -> None:  # type: ignore[no-untyped-def]
    assert solved_files["code"] == 0, solved_files["stderr"]
    # stderr (not a terminal here) holds only the plain progress lines (modcore.cli.progress)
    assert all(line.startswith("modcore progress:") for line in solved_files["stderr"].splitlines()), \
        solved_files["stderr"]
    stdout = solved_files["stdout"]
    assert "scene 'cli': optimal" in stdout
    assert "verification passed" in stdout
    assert f"result written to {solved_files['json']}" in stdout
    data = json.loads(Path(solved_files["json"]).read_text())
    assert data["status"] == "optimal" and data["scene"] == "cli"
    assert set(data["obstacles"]) == {"A", "B"}
    assert {"objective", "J_r", "J_o", "mip_gap", "displacements", "robot", "controls"} <= set(data)
    png = Path(solved_files["png"]).read_bytes()
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 1000


@pytest.mark.solver
def test_solve_without_a_solution_exits_1(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, INFEASIBLE_SCENE_TOML)
    out_json, out_png = tmp_path / "r.json", tmp_path / "r.png"
    code, stdout, stderr = run(["solve", str(scene), "--time-limit", TIME_LIMIT, "--json", str(out_json), "--plot", str(out_png)])
    assert code == 1, stderr
    assert "infeasible" in stdout
    assert json.loads(out_json.read_text())["status"] == "infeasible"
    assert not out_png.exists()  # nothing to draw


@pytest.mark.solver
def test_quiet_prints_nothing(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, INFEASIBLE_SCENE_TOML)
    code, stdout, stderr = run(["solve", str(scene), "--time-limit", TIME_LIMIT, "--quiet"])
    assert code == 1 and stdout == "" and stderr == ""


def test_bad_scene_exits_2_naming_file_and_key(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML.replace("radius = 0.2\nstart", "radius = -0.2\nstart"))
    code, stdout, stderr = run(["solve", str(scene)])
    assert code == 2 and stdout == ""
    assert_one_line_error(stderr, str(scene), "robot.radius", "must be >= 0")


def test_bad_toml_exits_2(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, "name = \n")
    code, _, stderr = run(["solve", str(scene)])
    assert code == 2
    assert_one_line_error(stderr, str(scene), "not valid TOML")


def test_missing_scene_file_exits_2(tmp_path: Path) -> None:
    code, _, stderr = run(["solve", str(tmp_path / "nope.toml")])
    assert code == 2
    assert_one_line_error(stderr, "nope.toml", "no such file")


def test_unknown_robot_model_exits_2_listing_the_installed_ones(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML.replace('"single_integrator"', '"unicycle"'))
    code, _, stderr = run(["solve", str(scene)])
    assert code == 2
    assert_one_line_error(stderr, "robot.model", "unicycle", "double_integrator, single_integrator")
    assert "obstacle" not in stderr.split("installed:")[1]  # the obstacle model is no robot model


def test_start_state_of_the_wrong_length_exits_2_naming_the_file(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML.replace("u_max = 1.0\n", "u_max = 1.0\nstart_state = [0.0, 0.0, 0.0, 1.0]\n"))
    code, _, stderr = run(["solve", str(scene)])
    assert code == 2
    assert_one_line_error(stderr, str(scene), "robot.start_state", "3 components")


def test_start_velocity_above_v_max_exits_2_naming_the_file(tmp_path: Path) -> None:
    text = INFEASIBLE_SCENE_TOML.replace("u_max = 0.1\n", "u_max = 0.1\nv_max = 1.0\n")
    scene = write_scene(tmp_path, text)
    code, _, stderr = run(["solve", str(scene)])
    assert code == 2
    assert_one_line_error(stderr, str(scene), "robot.start_state", "vx = 2 lies outside")


@pytest.mark.parametrize(
    ("flag", "kind", "installed"),
    [("--backend", "backend", "scip"), ("--encoding", "encoding", "bigm"), ("--slicing", "slicing", "uniform")],
)
def test_unknown_plugin_exits_2_listing_what_is_installed(tmp_path: Path, flag: str, kind: str, installed: str) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML)
    code, _, stderr = run(["solve", str(scene), flag, "nonesuch"])
    assert code == 2
    assert_one_line_error(stderr, f"{kind} 'nonesuch' not found", "installed:", installed)


@pytest.mark.parametrize(
    ("flags", "fragment"),
    [
        (["--time-limit", "-1"], "--time-limit"),
        (["--time-limit", "0"], "must be a finite number > 0"),
        (["--time-limit", "soon"], "must be a number"),
        (["--time-limit", "inf"], "--time-limit"),
        (["--time-limit", "nan"], "--time-limit"),
        (["--mip-gap", "-0.1"], "--mip-gap"),
        (["--slices", "0"], "--slices"),
        (["--slices", "two"], "must be an integer"),
        (["--threads", "0"], "--threads"),
        (["--seed", "-3"], "--seed"),
        (["--colour", "red"], "unrecognized arguments"),
    ],
)
def test_bad_flag_values_exit_2_in_one_line(tmp_path: Path, flags: list[str], fragment: str) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML)
    code, stdout, stderr = run(["solve", str(scene), *flags])
    assert code == 2 and stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert lines[0].startswith("modcore: error:") and fragment in lines[0], lines[0]


def test_slices_beyond_the_horizon_exit_2(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML)
    code, _, stderr = run(["solve", str(scene), "--slices", "6"])
    assert code == 2
    assert_one_line_error(stderr, "--slices 6 exceeds the 5 transitions")


@pytest.mark.parametrize(
    ("config", "fragment"),
    [
        ('colour = "red"\n', "colour: unknown key; known keys:"),
        ("time_limit = -5\n", "time_limit: must be > 0"),
        ('slices = "two"\n', "slices: must be an integer"),
        ('backend = "nonesuch"\n', "backend 'nonesuch' not found; installed: "),
        ("[backend_options]\nnonsense = 1\n", "unknown option 'nonsense'"),
        ('[encoding_options]\nbig_m = "large"\n', "big_m"),
        ("time_limit = = 3\n", "not valid TOML"),
    ],
    ids=["unknown-key", "negative-time-limit", "slices-type", "unknown-backend", "backend-option", "encoding-option", "syntax"],
)
def test_bad_config_file_exits_2(tmp_path: Path, config: str, fragment: str) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML)
    config_file = tmp_path / "config.toml"
    config_file.write_text(config)
    code, _, stderr = run(["solve", str(scene), "--config", str(config_file)])
    assert code == 2
    assert_one_line_error(stderr, fragment)
    if "known keys" in fragment or "must be" in fragment:
        assert str(config_file) in stderr


def test_missing_config_file_exits_2(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML)
    code, _, stderr = run(["solve", str(scene), "--config", str(tmp_path / "none.toml")])
    assert code == 2
    assert_one_line_error(stderr, "none.toml", "no such file")


def test_output_into_a_missing_folder_exits_2_before_solving(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML)
    code, _, stderr = run(["solve", str(scene), "--json", str(tmp_path / "no" / "r.json")])
    assert code == 2
    assert_one_line_error(stderr, "does not exist")


# ---- verify and plot ---------------------------------------------------------------------------


@pytest.mark.solver
def test_verify_exits_0_on_a_good_file(solved_files) -> None:  # type: ignore[no-untyped-def]
    code, stdout, stderr = run(["verify", str(solved_files["scene"]), str(solved_files["json"])])
    assert code == 0, stderr
    assert "verification passed" in stdout
    assert "recomputed" in stdout
    assert "between steps (information)" in stdout


@pytest.mark.solver
@pytest.mark.parametrize("tamper", ["objective", "robot-into-obstacle", "missing-obstacle"])
def test_verify_exits_1_on_a_tampered_file(solved_files, tmp_path: Path, tamper: str) -> None:  # type: ignore[no-untyped-def]
    data = json.loads(Path(solved_files["json"]).read_text())
    if tamper == "objective":
        data["objective"] *= 0.5
    elif tamper == "robot-into-obstacle":
        data["robot"][3][:2] = data["obstacles"]["A"][3][:2]
    else:
        del data["obstacles"]["B"]
    tampered = tmp_path / "tampered.json"
    tampered.write_text(json.dumps(data))
    code, stdout, stderr = run(["verify", str(solved_files["scene"]), str(tampered)])
    assert code == 1, stderr
    assert "Traceback" not in stderr
    assert "verification FAILED" in stdout


@pytest.mark.solver
def test_verify_of_a_file_that_is_not_json_exits_2(solved_files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    broken = tmp_path / "broken.json"
    broken.write_text("{ not json")
    code, _, stderr = run(["verify", str(solved_files["scene"]), str(broken)])
    assert code == 2
    assert_one_line_error(stderr, "broken.json", "not a readable JSON file")
    code, _, stderr = run(["verify", str(solved_files["scene"]), str(tmp_path / "none.json")])
    assert code == 2
    assert_one_line_error(stderr, "none.json", "no such file")


@pytest.mark.solver
def test_verify_of_a_file_with_a_non_numeric_objective_exits_2(solved_files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    data = json.loads(Path(solved_files["json"]).read_text())
    data["objective"] = "twelve"
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(data))
    code, _, stderr = run(["verify", str(solved_files["scene"]), str(broken)])
    assert code == 2  # a malformed file is bad input, refused when read (Result.from_dict)
    assert_one_line_error(stderr, "broken.json", "objective")


@pytest.mark.solver
def test_verify_against_another_scene_exits_2(solved_files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    other = write_scene(tmp_path, GOOD_SCENE_TOML.replace('name = "cli"', 'name = "other"'), "other.toml")
    code, _, stderr = run(["verify", str(other), str(solved_files["json"])])
    assert code == 2
    assert_one_line_error(stderr, "belongs to scene 'cli'")


@pytest.mark.solver
def test_verify_of_a_result_without_solution_exits_1(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, INFEASIBLE_SCENE_TOML)
    out_json = tmp_path / "r.json"
    run(["solve", str(scene), "--time-limit", TIME_LIMIT, "--json", str(out_json), "--quiet"])
    code, stdout, _ = run(["verify", str(scene), str(out_json)])
    assert code == 1
    assert "no solution to verify" in stdout


@pytest.mark.solver
def test_plot_subcommand_writes_a_png(solved_files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "again.png"
    code, stdout, _ = run(["plot", str(solved_files["scene"]), str(solved_files["json"]), str(out)])
    assert code == 0
    assert out.read_bytes().startswith(b"\x89PNG")
    assert f"figure written to {out}" in stdout


# ---- plugins -------------------------------------------------------------------------------------


def test_plugins_lists_the_built_ins() -> None:
    code, stdout, stderr = run(["plugins"])
    assert code == 0, stderr
    rows = {tuple(line.split()[:2]) for line in stdout.splitlines()[1:]}
    for kind, name in [
        ("backend", "scip"),
        ("encoding", "bigm"),
        ("slicing", "uniform"),
        ("dynamics", "single_integrator"),
        ("dynamics", "double_integrator"),
        ("dynamics", "obstacle"),
    ]:
        assert (kind, name) in rows, stdout
    assert "available" in stdout and "broken plugin" not in stdout


def test_no_command_exits_2() -> None:
    code, _, stderr = run([])
    assert code == 2
    assert "Traceback" not in stderr


# ---- the installed script, in a subprocess ----------------------------------------------------------


def _script(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    assert MODCORE_SCRIPT.exists(), f"the modcore script is not installed at {MODCORE_SCRIPT}"
    return subprocess.run([str(MODCORE_SCRIPT), *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.solver
def test_installed_script_solves_and_refuses_bad_input(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, GOOD_SCENE_TOML)
    out_json = tmp_path / "r.json"
    done = _script("solve", str(scene), "--time-limit", TIME_LIMIT, "--json", str(out_json))
    assert done.returncode == 0, done.stderr
    assert "optimal" in done.stdout
    assert json.loads(out_json.read_text())["status"] == "optimal"

    bad = write_scene(tmp_path, GOOD_SCENE_TOML.replace("horizon = 6", "horizon = 1"), "bad.toml")
    done = _script("solve", str(bad))
    assert done.returncode == 2
    assert_one_line_error(done.stderr, str(bad), "horizon", "must be >= 2")

    done = _script("solve", str(scene), "--time-limit", "-1")
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr

    done = _script("solve", str(scene), "--backend", "baron")
    assert done.returncode == 2
    assert_one_line_error(done.stderr, "backend 'baron' not found; installed: ", "scip")


def test_a_closed_pipe_is_not_a_traceback() -> None:
    """``modcore plugins | grep -q x``: the reader leaves early; exit 0, no traceback."""
    import subprocess
    import sys as _sys

    process = subprocess.Popen([_sys.executable, "-m", "modcore.cli", "plugins"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
    assert process.stdout is not None
    process.stdout.close()  # the reader goes away before the listing is written
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 0
    assert b"Traceback" not in stderr
