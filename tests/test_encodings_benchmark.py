"""benchmarks/encodings.py on one tiny scene: two configurations, both tables, the ratio against bigm."""

from __future__ import annotations

import importlib.util
import json
import tomllib
from pathlib import Path
from types import ModuleType

import pytest

from modcore.config import config_from_dict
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


def test_every_configuration_is_a_valid_config_file() -> None:
    bench = _script()
    for name in [*bench.CONFIGS, *bench.BASELINES]:
        config_from_dict(tomllib.loads(bench.config_toml(bench.settings_of(name))), name)


def test_incumbent_trace_shifts_the_exact_phase_after_the_warm_start() -> None:
    bench = _script()
    run = {"warm_start": {"seconds": 2.0, "objective": 10.0}, "incumbents": [[0.1, 10.0], [1.0, 8.0]],
           "objective": 8.0, "wall": 5.0}
    assert bench.incumbent_trace(run) == [(2.0, 10.0), (3.0, 8.0)]
    assert bench.incumbent_at(bench.incumbent_trace(run), 2.5) == 10.0
    assert bench.incumbent_at(bench.incumbent_trace({"objective": 3.0, "wall": 4.0}), 1.0) is None


@pytest.mark.solver
def test_two_configurations_on_a_tiny_scene(tmp_path: Path) -> None:
    bench = _script()
    problem = one_obstacle()
    scene = tmp_path / "tiny.toml"
    scene.write_text(scene_to_toml(problem.scene), encoding="utf-8")
    data = bench.run_benchmark([scene], ["bigm", "bigm-tight"], ["uniform-m2"], 10.0, log=lambda line: None)
    rows = {row["config"]: row for row in bench.scene_rows(data["results"][0])}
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
