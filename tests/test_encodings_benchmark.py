"""benchmarks/encodings.py on one tiny scene: two configurations, both tables, the ratio against bigm."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import pytest

from modcore.bench import compare
from modcore.bench.matrix import load_matrix, with_overrides
from modcore.scenegen import scene_to_toml
from modcore.testing.references import one_obstacle

pytest.importorskip("pyscipopt")

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "encodings.py"


def _script() -> ModuleType:
    """The benchmark as a module (its file name would shadow the stdlib's ``encodings`` as an import)."""
    spec = importlib.util.spec_from_file_location("encodings_benchmark", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_configuration_of_the_matrix_is_a_valid_solve_config() -> None:
    bench = _script()
    matrix = load_matrix(bench.MATRIX)  # each configuration is checked as a solve config when it is read
    exact, baselines = bench.configurations(matrix)
    assert list(baselines) == ["uniform-m2", "uniform-m3", "uniform-m4", "uniform-m5"]
    assert bench.REFERENCE in exact and len(exact) == 19
    assert {(c.config_name, c.solve_config().threads) for c in matrix.cells()} == {(n, 1) for n in [*exact, *baselines]}
    lazy = next(c for c in matrix.cells() if c.config_name == "warmstart+lazy")
    assert (lazy.encoding, lazy.encoding_options, lazy.slicing, lazy.slices) == ("lazy", {"base": "bigm-tight"},
                                                                                "warmstart", 2)


def test_incumbent_trace_shifts_the_exact_phase_after_the_warm_start() -> None:
    run = {"warm_start": {"seconds": 2.0, "objective": 10.0}, "incumbents": [[0.1, 10.0], [1.0, 8.0]],
           "objective": 8.0, "wall": 5.0}
    assert compare.incumbent_trace(run) == [(2.0, 10.0), (3.0, 8.0)]
    assert compare.incumbent_at(compare.incumbent_trace(run), 2.5) == 10.0
    assert compare.incumbent_at(compare.incumbent_trace({"objective": 3.0, "wall": 4.0}), 1.0) is None


@pytest.mark.solver
def test_two_configurations_on_a_tiny_scene(tmp_path: Path) -> None:
    bench = _script()
    problem = one_obstacle()
    scene = tmp_path / "tiny.toml"
    scene.write_text(scene_to_toml(problem.scene), encoding="utf-8")
    matrix = with_overrides(load_matrix(bench.MATRIX), scenes=(str(scene),), time_limit=10.0)
    data = bench.run_benchmark(matrix.select_configs(["bigm", "bigm-tight", "uniform-m2"]))
    rows = {row["config"]: row for row in compare.scene_rows(data["results"][0])}
    assert set(rows) == {"bigm", "bigm-tight"}
    assert all(row["optimal"] for row in rows.values())
    assert rows["bigm"]["objective"] == pytest.approx(problem.objective, rel=1e-4)
    assert rows["bigm-tight"]["objective"] == pytest.approx(rows["bigm"]["objective"], rel=1e-4)
    assert rows["bigm-tight"]["speedup_value"] is not None and rows["bigm-tight"]["speedup"].endswith("x")
    assert rows["bigm-tight"]["mismatch"] is None and bench.mismatches(data) == []
    text = bench.markdown(data)
    assert "| bigm |" in text and "| bigm-tight |" in text and "Anytime (tiny)" in text
    assert rows["bigm-tight"]["speedup"] in text and "(m2)" in text
    assert "All proven objectives agree" in text
    (tmp_path / "runs.json").write_text(json.dumps(data), encoding="utf-8")
    assert bench.main(["--table-from", str(tmp_path / "runs.json"), "--csv", str(tmp_path / "runs.csv")]) == 0
    assert len((tmp_path / "runs.csv").read_text().splitlines()) == 4  # header, two configs, one baseline
    run = data["results"][0]["runs"]["bigm"][0]  # the typed anytime fields, through the bench's store
    assert run["verified"] is True and run["root_bound"] <= run["objective"] + 1e-6 and run["incumbents"]
    assert run["first_incumbent_objective"] == run["incumbents"][0][1] and run["binaries"] > 0
