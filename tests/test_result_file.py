"""A result file that explains itself (issue 17.4): its schema, columns, versions, config, seed and the gap's meaning.

Solved files (``solver`` tests) must fit the package's JSON Schema and carry
the new keys; files without them (older) still load and verify; a file whose
new keys are false is refused by the verifier; ``modcore schema`` prints the
schemas, every property described, and docs/result-file.md holds their tables.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import importlib.metadata
import io
import json
import tomllib
from pathlib import Path
from typing import Any, Iterator

import pytest
from jsonschema import Draft202012Validator

import modcore
from conftest import SOLVER_TIME_LIMIT, double_integrator_scene, go_around_scene, straight_line_result
from modcore.cli import main
from modcore.config import SolveConfig
from modcore.errors import ResultError
from modcore.planner import Planner
from modcore.result import Result
from modcore.result_provenance import BOUND_SOURCES
from modcore.result_schema import result_schema, scene_schema, schema_markdown
from modcore.scene_io import _OBSTACLE_KEYS, _ROBOT_KEYS, _TOP_KEYS, _WEIGHT_KEYS
from modcore.status import Status
from modcore.verify_file import verify_data

REPO = Path(__file__).resolve().parent.parent
NEW_KEYS = ("columns", "versions", "config", "seed", "bound_source", "gap_meaning")


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def described(schema: dict[str, Any], node: Any, path: str = "") -> Iterator[tuple[str, bool]]:
    """Each property of ``schema`` (dotted path) and whether it has a non-empty description."""
    if not isinstance(node, dict):
        return
    for key, child in (node.get("properties") or {}).items():
        here = f"{path}.{key}" if path else key
        yield here, bool(isinstance(child, dict) and child.get("description"))
        yield from described(schema, child, here)
    for key in ("items", "additionalProperties"):
        yield from described(schema, node.get(key), f"{path}[]")


@pytest.fixture(scope="module")
def solved_file(solved_tiny) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """The session's tiny SCIP solve, as ``modcore solve --json`` writes it."""
    return json.loads(solved_tiny[1].to_json())


# ---- a solved file --------------------------------------------------------------------------------
@pytest.mark.solver
def test_a_solved_file_fits_the_schema_and_says_what_it_holds(solved_file: dict[str, Any]) -> None:
    Draft202012Validator(result_schema()).validate(solved_file)
    assert solved_file["columns"] == {"robot": ["x", "y", "theta"], "controls": ["ux", "uy", "utheta"],
                                      "obstacles": ["x", "y", "theta"], "displacements": ["x", "y", "theta"],
                                      "incumbents": ["seconds", "objective"]}
    versions = solved_file["versions"]
    assert versions["modcore"] == modcore.__version__ == importlib.metadata.version("modcore")
    plugins = versions["plugins"]
    assert {"backend:scip", "encoding:bigm", "slicing:uniform", "dynamics:single_integrator",
            "dynamics:obstacle"} <= set(plugins)
    scip = plugins["backend:scip"]
    assert scip["distribution"] == "modcore" and scip["version"] == modcore.__version__
    assert scip["requires"]["pyscipopt"] == importlib.metadata.version("pyscipopt")
    config = solved_file["config"]
    assert (config["backend"], config["encoding"], config["slicing"], config["slices"]) == ("scip", "bigm", "uniform", 1)
    assert config["time_limit"] == SOLVER_TIME_LIMIT and config["mip_gap"] is None and config["threads"] is None
    assert config["encoding_options"] == {"big_m": None}  # the plugin's options with their defaults filled in
    assert "seed" in solved_file and solved_file["seed"] is None  # the solver's default
    assert solved_file["bound_source"] == "solver" and solved_file["gap_meaning"] == BOUND_SOURCES["solver"]
    assert solved_file["mip_gap"] <= 1e-4 and solved_file["best_bound"] <= solved_file["objective"]
    scene = go_around_scene()
    assert verify_data(scene, solved_file).ok
    assert Result.from_dict(solved_file).to_dict() == solved_file  # the new keys survive a round trip


@pytest.mark.solver
def test_columns_follow_the_dynamics_and_the_config_holds_seed_and_gap() -> None:
    scene = double_integrator_scene()
    result = Planner(SolveConfig(time_limit=SOLVER_TIME_LIMIT, seed=7, mip_gap=0.01, threads=1)).solve(scene)
    assert result.has_solution, result.message  # SCIP may stop at the gap limit: feasible
    data = json.loads(result.to_json())
    Draft202012Validator(result_schema()).validate(data)
    assert data["columns"]["robot"] == ["x", "y", "vx", "vy"] and data["columns"]["controls"] == ["ax", "ay"]
    assert len(data["robot"][0]) == len(data["columns"]["robot"]) and len(data["controls"][0]) == 2
    assert data["seed"] == 7 == data["config"]["seed"]
    assert (data["config"]["mip_gap"], data["config"]["threads"]) == (0.01, 1)
    assert verify_data(scene, data).ok
    # the requested gap is read from the file's config: 'optimal' at a gap of 0.005 passes, at 0.05 it does not
    assert verify_data(scene, {**data, "status": "optimal", "mip_gap": 0.005}).ok
    report = verify_data(scene, {**data, "status": "optimal", "mip_gap": 0.05})
    assert not report.ok and "above the requested gap 0.01" in report.failures[0]


@pytest.mark.solver
def test_a_sliced_solve_says_it_has_no_bound_and_why() -> None:
    scene = go_around_scene()
    result = Planner(SolveConfig(time_limit=SOLVER_TIME_LIMIT, slices=2)).solve(scene)
    assert result.status is Status.FEASIBLE, result.message
    data = json.loads(result.to_json())
    assert data["mip_gap"] is None and data["bound_source"] == "none"
    assert "sliced solve bounds each window" in data["gap_meaning"]
    assert data["config"]["slices"] == data["slicing"]["m"] == 2
    assert verify_data(scene, data).ok


@pytest.mark.solver
def test_cpsat_states_its_gap_against_the_continuous_relaxation(solved_tiny) -> None:  # type: ignore[no-untyped-def]
    scene, exact = solved_tiny
    result = Planner(SolveConfig(backend="cpsat", time_limit=10.0)).solve(scene)
    assert result.status is Status.FEASIBLE, result.message
    data = json.loads(result.to_json())
    assert data["bound_source"] == "continuous_relaxation"
    assert "continuous relaxation" in data["gap_meaning"] and "not proven" in data["gap_meaning"]
    assert data["best_bound"] == data["extra"]["backend"]["relaxation_bound"] <= exact.objective + 1e-6  # valid
    true_gap = (data["objective"] - exact.objective) / data["objective"]
    assert data["mip_gap"] >= true_gap - 1e-6  # an upper bound of the true gap, never below it
    assert set(data["versions"]["plugins"]["backend:cpsat"]["requires"]) == {"ortools", "qpsolvers"}
    assert verify_data(scene, data).ok
    from modcore.cli.solve import summary

    text = summary(scene, result, argparse.Namespace(), written=[])
    assert "against the continuous relaxation, a weak bound: optimality not proven" in text


# ---- older files, false new keys ----------------------------------------------------------------
def old_format_data() -> dict[str, Any]:
    """A correct file as written before issue 17 (no columns, versions, config, seed, bound_source, gap_meaning)."""
    result = straight_line_result(go_around_scene(), through=False)
    result.mip_gap, result.best_bound = 0.0, result.objective
    data = json.loads(result.to_json())
    assert not set(NEW_KEYS) & set(data)
    return data


def test_an_old_format_file_still_loads_and_verifies(tmp_path: Path) -> None:
    data = old_format_data()
    assert Result.from_dict(data).columns is None
    assert verify_data(go_around_scene(), data).ok
    scene_path, path = tmp_path / "scene.toml", tmp_path / "old.json"
    from modcore.scenegen import scene_to_toml

    scene_path.write_text(scene_to_toml(go_around_scene(), "test scene"))
    path.write_text(json.dumps(data))
    code, out, err = run(["verify", str(scene_path), str(path)])
    assert code == 0 and "verification passed" in out, (out, err)


def described_file() -> dict[str, Any]:
    """The old file with correct new keys, as a Planner of that config would have written them."""
    data = old_format_data()
    data.update(columns={"robot": ["x", "y", "theta"], "controls": ["ux", "uy", "utheta"],
                         "obstacles": ["x", "y", "theta"], "displacements": ["x", "y", "theta"],
                         "incumbents": ["seconds", "objective"]},
                versions={"modcore": modcore.__version__, "python": "3.11.0", "plugins": {
                    "slicing:uniform": {"kind": "slicing", "name": "uniform", "distribution": "modcore",
                                        "version": modcore.__version__}}},
                config={"backend": "hand", "encoding": "none", "slicing": "uniform", "slices": 1, "seed": 3,
                        "mip_gap": 0.0},
                seed=3, bound_source="solver", gap_meaning=BOUND_SOURCES["solver"])
    data["backend"], data["encoding"] = "hand", "none"
    return data


def test_correct_new_keys_verify() -> None:
    data = described_file()
    Draft202012Validator(result_schema()).validate(data)
    assert verify_data(go_around_scene(), data).ok
    # a backend other than the configured one is consistent when the file lists it as used (capped's cpsat pass)
    data["config"]["backend"] = "scip"
    data["versions"]["plugins"]["backend:hand"] = {"kind": "backend", "name": "hand", "distribution": "unknown",
                                                   "version": "unknown"}
    assert verify_data(go_around_scene(), data).ok


def _set(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    data = copy.deepcopy(data)
    *parents, last = path.split(".")
    holder = data
    for part in parents:
        holder = holder[part]
    holder[last] = value
    return data


@pytest.mark.parametrize(("path", "value", "message"), [
    pytest.param("versions.modcore", 1, "versions.modcore: must be a string, got a number", id="version-number"),
    pytest.param("versions.plugins.slicing:uniform.version", None, "version: must be a string, got null",
                 id="plugin-version"),
    pytest.param("versions", "0.1.0", "versions: must be an object, got a string", id="versions-string"),
    pytest.param("columns.robot", ["x", 2], "columns.robot[1]: must be a string", id="column-number"),
    pytest.param("bound_source", "grid", "bound_source: must be one of solver, continuous_relaxation, backend, free_path, none",
                 id="source"),
    pytest.param("seed", "7", "seed: must be an integer or null, got a string", id="seed-string"),
])
def test_malformed_new_keys_are_refused_naming_the_key(path: str, value: Any, message: str) -> None:
    data = described_file()
    if path == "versions.plugins.slicing:uniform.version":
        data["versions"]["plugins"]["slicing:uniform"]["version"] = value
    else:
        data = _set(data, path, value)
    with pytest.raises(ResultError) as caught:
        verify_data(go_around_scene(), data)
    assert message in str(caught.value), str(caught.value)


@pytest.mark.parametrize(("path", "value", "message"), [
    pytest.param("columns.robot", ["x", "y", "vx", "vy"], "columns.robot: ['x', 'y', 'vx', 'vy'] are not the columns "
                 "['x', 'y', 'theta'] (model 'single_integrator')", id="robot-columns"),
    pytest.param("columns.controls", ["ux", "uy"], "columns.controls:", id="control-columns"),
    pytest.param("columns.obstacles", ["y", "x", "theta"], "columns.obstacles:", id="obstacle-columns"),
    pytest.param("config.slicing", "receding", "config.slicing: 'receding' is not slicing.strategy 'uniform'", id="slicing"),
    pytest.param("config.slices", 2, "config.slices: 2 is not slicing.m 1", id="slices"),
    pytest.param("config.backend", "scip", "config.backend: 'scip', but the file's backend is 'hand'", id="backend"),
    pytest.param("config.encoding", "bigm", "config.encoding: 'bigm', but the file's encoding is 'none'", id="encoding"),
    pytest.param("seed", 4, "seed: 4 is not config.seed 3", id="seed"),
    pytest.param("bound_source", "none", "bound_source: 'none' with mip_gap 0.0", id="none-with-gap"),
])
def test_false_new_keys_fail_verification_with_the_reason(path: str, value: Any, message: str) -> None:
    report = verify_data(go_around_scene(), _set(described_file(), path, value))
    assert not report.ok and any(message in failure for failure in report.failures), report.failures


def test_the_verify_command_refuses_broken_versions_and_wrong_columns(tmp_path: Path) -> None:
    from modcore.scenegen import scene_to_toml

    scene_path = tmp_path / "scene.toml"
    scene_path.write_text(scene_to_toml(go_around_scene(), "test scene"))
    for data, code, fragment in ((_set(described_file(), "versions.modcore", 0.1), 2, "versions.modcore"),
                                 (_set(described_file(), "columns.robot", ["x", "y"]), 1, "columns.robot")):
        path = tmp_path / "result.json"
        path.write_text(json.dumps(data))
        got, out, err = run(["verify", str(scene_path), str(path)])
        assert got == code and fragment in out + err, (out, err)
        assert "Traceback" not in err and len(err.strip().splitlines()) <= 1


# ---- the schemas ----------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["result", "scene"])
def test_modcore_schema_prints_a_valid_schema_every_property_described(which: str) -> None:
    code, out, err = run(["schema", which])
    assert code == 0 and not err
    schema = json.loads(out)
    Draft202012Validator.check_schema(schema)
    assert schema == (result_schema() if which == "result" else scene_schema())
    paths = dict(described(schema, schema))
    assert len(paths) > 20 and [path for path, ok in paths.items() if not ok] == []


def test_the_scene_schema_holds_every_example_and_the_readers_keys() -> None:
    schema = scene_schema()
    validator = Draft202012Validator(schema)
    examples = sorted((REPO / "examples" / "scenes").glob("*.toml"))
    assert examples
    for path in examples:
        errors = [e.message for e in validator.iter_errors(tomllib.loads(path.read_text()))]
        assert not errors, (path.name, errors[:2])
    props = schema["properties"]
    assert set(props) == _TOP_KEYS and set(props["weights"]["properties"]) == _WEIGHT_KEYS
    assert set(props["robot"]["properties"]) == _ROBOT_KEYS
    assert set(props["obstacles"]["items"]["properties"]) == _OBSTACLE_KEYS
    assert list(validator.iter_errors({"name": "x", "horizon": 2, "tau": 1.0, "robot": {}, "colour": "red"}))


def test_the_docs_hold_the_tables_the_schemas_give() -> None:
    text = (REPO / "docs" / "result-file.md").read_text(encoding="utf-8")
    assert schema_markdown(result_schema()) in text, "regenerate: modcore schema result --markdown"
    assert schema_markdown(scene_schema()) in text, "regenerate: modcore schema scene --markdown"
    code, out, _ = run(["schema", "result", "--markdown"])
    assert code == 0 and out.strip() == schema_markdown(result_schema())


def test_the_gap_statement_never_claims_a_proof_the_backend_did_not_give() -> None:
    from modcore.result_provenance import gap_statement

    assert gap_statement(1e-6, None) == ("solver", BOUND_SOURCES["solver"])  # an exact backend's own bound
    assert gap_statement(0.2, None, exact=False) == ("backend", BOUND_SOURCES["backend"])
    assert gap_statement(0.9, "continuous_relaxation", exact=False)[0] == "continuous_relaxation"
    source, meaning = gap_statement(None, "continuous_relaxation", "a sliced solve bounds each window")
    assert source == "none" and meaning.endswith(": a sliced solve bounds each window")
