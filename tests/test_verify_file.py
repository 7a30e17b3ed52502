"""The whole result file against its scene: every kind of corruption refused (exit 1 false, 2 unreadable).

No solver: the results are hand-made, right in every respect (``conftest.straight_line_result``),
written as the solve writes them (``Result.to_dict``), then corrupted.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from conftest import go_around_scene, make_robot, make_scene, straight_line_result
from modcore.cli import main
from modcore.dynamics import RobotDynamics
from modcore.errors import ModcoreError, ResultError
from modcore.json_limits import MAX_JSON_DEPTH, json_depth, loads_limited, read_json_file
from modcore.result import Result
from modcore.result_schema import result_schema, schema_failures
from modcore.scenegen import scene_to_toml
from modcore.spec_dynamics import SpecSingleIntegrator
from modcore.status import Status
from modcore.verify import verify
from modcore.verify_file import check_result_form, verify_data, verify_file


def good_data(scene=None) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """A correct result file's object for ``scene`` (default: go_around), as ``modcore solve --json`` writes it."""
    scene = scene or go_around_scene()
    result = straight_line_result(scene, through=False)
    result.mip_gap, result.best_bound = 0.0, result.objective
    return json.loads(result.to_json())


def infeasible_data() -> dict[str, Any]:
    scene = go_around_scene()
    result = Result(scene.name, Status.INFEASIBLE, "hand", "none", {"strategy": "uniform", "m": 1}, scene.tau, 0.1)
    return json.loads(result.to_json())


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture()
def files(tmp_path: Path) -> Callable[..., tuple[Path, Path]]:
    """Write the scene TOML and a result object (or raw text) to files; their paths."""
    scene_path = tmp_path / "scene.toml"
    scene_path.write_text(scene_to_toml(go_around_scene(), "test scene"))

    def write(content: Any) -> tuple[Path, Path]:
        path = tmp_path / "result.json"
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content if isinstance(content, str) else json.dumps(content))
        return scene_path, path

    return write


def test_a_correct_file_passes_and_its_schema_holds() -> None:
    data = good_data()
    assert schema_failures(data) == []
    report = verify_data(go_around_scene(), data)
    assert report.ok, report.failures
    assert report.objective == pytest.approx(data["objective"])
    assert verify_data(go_around_scene(), infeasible_data()).ok  # a file without a solution: nothing false in it
    assert result_schema()["required"][:3] == ["scene", "status", "objective"]


def _with(key: str, value: Any) -> Callable[[dict[str, Any]], Any]:
    return lambda d: d.update({key: value})


def _drop(key: str) -> Callable[[dict[str, Any]], Any]:
    return lambda d: d.pop(key)


MALFORMED = [  # refused as no result file: ResultError, exit 2, the key named
    ("status-infeasible-with-arrays", _with("status", "infeasible"), "robot: present, but status 'infeasible'"),
    ("status-no_solution-with-arrays", _with("status", "no_solution"), "status 'no_solution' has no solution"),
    ("status-error-with-arrays", _with("status", "error"), "status 'error' has no solution"),
    ("status-unknown", _with("status", "done"), "status: must be one of"),
    ("displacements-removed", _drop("displacements"), "displacements: missing required key"),
    ("tau-nan", _with("tau", float("nan")), "tau: not a finite number"),
    ("tau-inf", _with("tau", float("inf")), "tau: not a finite number"),
    ("tau-zero", _with("tau", 0.0), "tau: must be > 0"),
    ("tau-string", _with("tau", "0.5"), "tau: must be a number, got a string"),
    *[(f"missing-{k}", _drop(k), f"{k}: missing required key") for k in
      ("objective", "J_r", "J_o", "mip_gap", "backend", "encoding", "slicing", "solve_seconds", "scene", "tau")],
    ("robot-string", _with("robot", "[[0, 0, 0]]"), "robot: must be an array, got a string"),
    ("controls-string", _with("controls", "x"), "controls: must be an array, got a string"),
    ("bool-in-robot", lambda d: d["robot"][2].__setitem__(0, True), "robot[2][0]: must be a number, got a bool"),
    ("bool-in-obstacle", lambda d: d["obstacles"]["A"][1].__setitem__(2, False), "obstacles.A[1][2]: must be a number"),
    ("null-in-controls", lambda d: d["controls"][0].__setitem__(1, None), "controls[0][1]: must be a number, got null"),
    ("mip_gap-negative", _with("mip_gap", -0.1), "mip_gap: must be >= 0"),
    ("solve_seconds-negative", _with("solve_seconds", -2.0), "solve_seconds: must be >= 0"),
    ("objective-null", _with("objective", None), "objective: must be a number, got null"),
    ("slicing-m-zero", lambda d: d["slicing"].update(m=0), "slicing.m: must be >= 1"),
    ("nan-deep-in-extra", _with("extra", {"a": [1.0, float("nan")]}), "extra.a[1]: not a finite number"),
    ("displacement-two-numbers", lambda d: d["displacements"].update(A=[0.0, 0.0]), "displacements.A: must have at least 3"),
]

FALSE = [  # well-formed but false for the scene: a failed Verification, exit 1
    ("displacement-99m", lambda d: d["displacements"].update(A=[99.0, 0.0, 0.0]), "displacements.A: [99.0, 0.0, 0.0] is not"),
    ("displacement-missing-entry", lambda d: d["displacements"].pop("A"), "displacements: names do not match"),
    ("tau-doubled", lambda d: d.update(tau=2 * d["tau"]), "tau: 1.0 is not the scene's 0.5"),
    ("robot_model", _with("robot_model", "double_integrator"), "robot_model: 'double_integrator' is not the scene's"),
    ("optimal-above-gap", _with("mip_gap", 0.2), "mip_gap: 0.2 is above the requested gap 0"),
    ("objective-off", lambda d: d.update(objective=d["objective"] * 1.01), "reported objective"),
    ("J_o-off", lambda d: d.update(J_o=1.0), "reported J_o 1 differs"),
    ("best-bound-above", lambda d: d.update(best_bound=d["objective"] + 1.0), "best_bound:"),
    ("robot-row-dropped", lambda d: d.update(robot=d["robot"][:-1]), "robot: must have 6 rows (T = 6), got 5"),
    ("robot-column-dropped", lambda d: d.update(robot=[r[:2] for r in d["robot"]]), "every row must have 3 numbers"),
    ("ragged-controls", lambda d: d["controls"][1].pop(), "controls: every row must have 3 numbers"),
    ("obstacle-renamed", lambda d: d["obstacles"].update(Z=d["obstacles"].pop("A")), "obstacles: names do not match"),
    ("lengths-wrong", lambda d: d["slicing"].update(m=2, lengths=[2, 2]), "slicing.lengths: 2 slices of 4 transitions"),
    ("dynamics", lambda d: d["controls"][2].__setitem__(0, d["controls"][2][0] + 0.1), "robot dynamics residual"),
]


@pytest.mark.parametrize(("name", "corrupt", "message"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_a_malformed_file_is_refused_naming_the_key(name: str, corrupt, message: str) -> None:  # type: ignore[no-untyped-def]
    data = good_data()
    corrupt(data)
    with pytest.raises(ResultError, match="^<result>: ") as caught:
        verify_data(go_around_scene(), data)
    assert message in str(caught.value) and "\n" not in str(caught.value)


@pytest.mark.parametrize(("name", "corrupt", "message"), FALSE, ids=[f[0] for f in FALSE])
def test_a_false_file_fails_with_the_reason(name: str, corrupt, message: str) -> None:  # type: ignore[no-untyped-def]
    data = good_data()
    corrupt(data)
    report = verify_data(go_around_scene(), data)
    assert not report.ok
    assert any(message in f for f in report.failures), report.failures


def test_the_requested_gap_comes_from_the_caller_or_the_files_config() -> None:
    data = good_data()
    data["mip_gap"] = 0.05
    assert not verify_data(go_around_scene(), data).ok
    assert verify_data(go_around_scene(), data, requested_gap=0.05).ok
    assert verify_data(go_around_scene(), {**data, "config": {"mip_gap": 0.1}}).ok
    data["mip_gap"] = 5e-5  # a solver's own optimality tolerance (SCIP reported 2.6e-5 on a proven optimum)
    assert verify_data(go_around_scene(), data).ok
    assert verify_data(go_around_scene(), {**good_data(), "status": "feasible", "mip_gap": None}).ok


@pytest.mark.parametrize(
    ("content", "code", "fragment"),
    [
        pytest.param("GOOD", 0, "verification passed", id="good"),
        pytest.param("INFEASIBLE", 1, "no solution to verify", id="infeasible"),
        pytest.param({"displacements": {"A": [99.0, 0.0, 0.0]}}, 1, "verification FAILED: displacements.A", id="false"),
        pytest.param({"status": "infeasible"}, 2, "robot: present, but status 'infeasible'", id="malformed"),
        pytest.param(b"[" * 100_000 + b"]" * 100_000, 2, "nested 100000 levels deep", id="deep"),
        pytest.param("{ not json", 2, "not a readable JSON file", id="not-json"),
        pytest.param(b"\xff\xfe garbage", 2, "not UTF-8", id="bytes"),
        pytest.param('{"tau": 1e400}', 2, "tau: not a finite number", id="1e400"),
        pytest.param("[1, 2]", 2, "must hold a JSON object, got an array", id="array"),
    ],
)
def test_the_command_exits_0_1_or_2_in_one_line(files, content, code: int, fragment: str) -> None:  # type: ignore[no-untyped-def]
    if content == "GOOD":
        content = good_data()
    elif content == "INFEASIBLE":
        content = infeasible_data()
    elif isinstance(content, dict):
        data = good_data()
        for key, value in content.items():
            data[key] = {**data[key], **value} if isinstance(value, dict) else value
        content = data
    scene_path, result_path = files(content)
    exit_code, stdout, stderr = run(["verify", str(scene_path), str(result_path)])
    assert exit_code == code, (stdout, stderr)
    assert "Traceback" not in stderr
    if code == 2:
        assert stdout == "" and len(stderr.strip().splitlines()) == 1 and fragment in stderr, stderr
        assert stderr.startswith(f"modcore: error: {result_path}: ")
    else:
        assert fragment in stdout.splitlines()[0], stdout


def test_unreadable_files_are_refused_before_reading(tmp_path: Path) -> None:
    big = tmp_path / "big.json"
    with open(big, "wb") as handle:
        handle.truncate(2000)
    with pytest.raises(ResultError, match="2000 bytes, more than the 1000 accepted"):
        read_json_file(big, max_bytes=1000)
    with pytest.raises(ResultError, match="is not a regular file"):
        read_json_file("/dev/zero")
    with pytest.raises(ResultError, match="is a folder"):
        read_json_file(tmp_path)
    with pytest.raises(ResultError, match="no such file"):
        read_json_file(tmp_path / "none.json")
    with pytest.raises(ResultError, match="not a readable JSON file"):
        loads_limited('{"a": ' + "9" * 20000 + "}", "x")  # beyond Python's int digit limit


def test_depth_is_measured_without_parsing_and_strings_do_not_count() -> None:
    assert json_depth(b"1") == 0 and json_depth(b"[1, [2]]") == 2 and json_depth(b'{"a": {"b": []}}') == 3
    assert json_depth(b'["[[[[", "\\"[[[["]') == 1
    assert loads_limited("[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH, "x") is not None
    with pytest.raises(ResultError, match=f"nested {MAX_JSON_DEPTH + 1} levels deep"):
        loads_limited("[" * (MAX_JSON_DEPTH + 1) + "]" * (MAX_JSON_DEPTH + 1), "x")


def test_result_read_json_uses_the_limits(tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text("[" * 5000 + "]" * 5000)
    with pytest.raises(ResultError, match="nested 5000 levels deep"):
        Result.read_json(path)


def test_write_json_writes_strict_json_atomically(tmp_path: Path) -> None:
    scene = go_around_scene()
    result = straight_line_result(scene, through=False)
    result.extra = {"epsilon": float("nan"), "series": np.array([1.0, np.inf])}
    path = tmp_path / "r.json"
    path.write_text("old content")
    result.write_json(path)
    data = json.loads(path.read_text(), parse_constant=lambda token: pytest.fail(f"non-standard {token}"))
    assert data["extra"] == {"epsilon": None, "series": [1.0, None]}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]  # no temporary file left


# ---- independence from the plugins ------------------------------------------------------------------


def test_verify_needs_no_plugin_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    import modcore.plugin

    def no_registry():  # type: ignore[no-untyped-def]
        raise AssertionError("the verifier looked up the plugin registry")

    monkeypatch.setattr(modcore.plugin, "default_registry", no_registry)
    scene = go_around_scene()
    assert verify(scene, straight_line_result(scene, through=False)).ok
    assert verify_data(scene, good_data()).ok


class WideModel(SpecSingleIntegrator):
    """A plugin's model outside the spec that declares no bounds at all: the scene's still hold."""

    name = "wide_integrator"
    spec_model = None

    def state_bounds(self, robot):  # type: ignore[no-untyped-def]
        return np.full(3, -np.inf), np.full(3, np.inf)

    def control_bounds(self, robot):  # type: ignore[no-untyped-def]
        return np.full(3, -np.inf), np.full(3, np.inf)


def test_a_model_outside_the_spec_needs_its_dynamics_and_keeps_the_scenes_bounds() -> None:
    scene = make_scene(robot=make_robot(model="wide_integrator"), name="wide")
    result = straight_line_result(go_around_scene(), through=False)
    result.scene, result.robot_model = "wide", "wide_integrator"
    with pytest.raises(ModcoreError, match="'wide_integrator' is not one of the spec's .* pass its dynamics"):
        verify(scene, result)
    assert verify(scene, result, WideModel()).ok
    fast = copy.deepcopy(result)
    fast.controls[0, 1] = 1.5  # u_max = 1; the states follow, so only the bound is broken
    fast.robot[1:, 1] += scene.tau * (1.5 - result.controls[0, 1])
    fast.objective = fast.J_r = fast.J_o = None
    report = verify(scene, fast, WideModel())
    assert not report.ok and any("robot control out of bounds by 0.5" in f for f in report.failures), report.failures


def test_a_spec_model_is_checked_with_the_spec_equations_whatever_is_passed() -> None:
    class Wrong(SpecSingleIntegrator):
        def matrices(self, tau: float):  # type: ignore[no-untyped-def]
            return np.eye(3), 2 * tau * np.eye(3)  # twice the spec's step

    scene = go_around_scene()
    assert verify(scene, straight_line_result(scene, through=False), Wrong()).ok  # the spec's own model is used


def test_status_and_tau_of_a_result_object_are_checked() -> None:
    scene = go_around_scene()
    result = straight_line_result(scene, through=False)
    result.status = Status.INFEASIBLE
    assert "carries a solution" in verify(scene, result).failures[0]
    result = straight_line_result(scene, through=False)
    result.tau = 0.25
    assert any("tau 0.25 is not the scene's 0.5" in f for f in verify(scene, result).failures)


def test_check_result_form_is_the_schema_stage_alone() -> None:
    check_result_form(good_data())
    with pytest.raises(ResultError, match="file.json: backend: must be a string, got a number"):
        check_result_form({**good_data(), "backend": 3}, "file.json")


def test_verify_file_reads_and_checks(files) -> None:  # type: ignore[no-untyped-def]
    _, path = files(good_data())
    assert verify_file(go_around_scene(), path).ok
    assert isinstance(SpecSingleIntegrator(), RobotDynamics)
