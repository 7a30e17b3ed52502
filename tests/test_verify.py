"""The independent verifier: it passes a correct result and names every kind of fault."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import modcore
from conftest import go_around_scene, make_obstacle, make_robot, make_scene, straight_line_result
from modcore.backend import Status
from modcore.plugin import default_registry
from modcore.result import Result
from modcore.verify import SEGMENT_SAMPLES, verify


def _fresh_costs(scene, result: Result) -> Result:  # type: ignore[no-untyped-def]
    """Recompute the reported costs after a change, so that only the change itself is at fault."""
    result.recompute_costs(scene, default_registry().get("dynamics", scene.robot.model)())
    return result


def test_a_correct_result_passes() -> None:
    scene = go_around_scene()
    report = verify(scene, straight_line_result(scene, through=False))
    assert report.ok, report.failures
    assert report.failures == []
    assert report.dynamics_residual <= 1e-12
    assert report.bound_violation <= 0.0
    assert report.separation_violation == 0.0
    # the detour at y = 0.45 clears A's square (half-size 0.4) by 0.05 at steps 2 to 5
    assert report.worst_separation["obstacle"] == "A"
    assert report.worst_separation["clearance"] == pytest.approx(0.05)
    assert "verification passed" in report.summary()
    assert report.to_dict()["ok"] is True


def test_costs_are_recomputed_by_the_verifier() -> None:
    scene = go_around_scene()
    result = straight_line_result(scene, through=False)
    report = verify(scene, result)
    # by hand: steps (0.4, 0.45), (0.4, 0), (0.4, 0), (0.4, 0), (0.4, -0.45); the goal is reached
    J_r = 2 * (0.4**2 + 0.45**2) + 3 * 0.4**2
    assert report.J_r == pytest.approx(J_r)
    assert report.J_o == 0.0
    assert report.objective == pytest.approx(0.5 * J_r)


def test_separation_violation_is_caught_and_measured() -> None:
    scene = go_around_scene()
    result = straight_line_result(scene, through=True)  # steps at x = 0.8 and 1.2 on y = 0: 0.2 from A's centre
    report = verify(scene, result)
    assert not report.ok
    assert report.separation_violation == pytest.approx(0.2)
    assert report.worst_separation == {"obstacle": "A", "step": 3, "clearance": pytest.approx(-0.2)}
    assert any("overlaps obstacle 'A' at step 3 by 0.2" in f for f in report.failures), report.failures
    assert len(report.failures) == 1  # dynamics, bounds and costs are right
    assert report.summary().startswith("verification FAILED")


def test_overlap_within_the_tolerance_passes() -> None:
    scene = make_scene(obstacles=(make_obstacle(position=(1.0, 0.45 + 0.4 - 1e-7)),))
    result = straight_line_result(scene, through=False)
    report = verify(scene, result)
    assert report.ok, report.failures
    assert 0 < report.separation_violation < 1e-6
    assert not verify(scene, result, tolerance=1e-8).ok


@pytest.mark.solver
def test_a_solved_result_moved_into_an_obstacle_fails(solved_tiny) -> None:  # type: ignore[no-untyped-def]
    scene, solved = solved_tiny
    assert verify(scene, solved).ok
    tampered = copy.deepcopy(solved)
    k = 3
    tampered.robot[k, :2] = tampered.obstacles["A"][k, :2]  # right on the obstacle's centre
    report = verify(scene, tampered)
    assert not report.ok
    assert report.separation_violation == pytest.approx(0.4, abs=1e-6)
    assert any(f"overlaps obstacle 'A' at step {k + 1}" in f for f in report.failures), report.failures
    # moving a state without its controls also breaks the dynamics; the verifier says so too
    assert report.dynamics_residual > 0.01
    assert any("dynamics residual" in f for f in report.failures)


def test_dynamics_residual_is_caught() -> None:
    scene = go_around_scene()
    result = straight_line_result(scene, through=False)
    result.controls[2, 0] += 0.1  # u_3 no longer takes x_3 to x_4
    report = verify(scene, result)
    assert not report.ok
    assert report.dynamics_residual == pytest.approx(scene.tau * 0.1)
    assert report.failures == ["robot dynamics residual 0.05 at step 3 -> 4"]


def test_double_integrator_dynamics_are_checked_with_its_own_matrices() -> None:
    scene = make_scene(robot=make_robot(model="double_integrator", goal=(1.0, 0.0)), obstacles=())
    tau, T = scene.tau, scene.horizon
    accel = np.tile([0.5, 0.0], (T - 1, 1))
    state = np.zeros((T, 4))
    for k in range(T - 1):
        state[k + 1, :2] = state[k, :2] + tau * state[k, 2:] + tau**2 / 2 * accel[k]
        state[k + 1, 2:] = state[k, 2:] + tau * accel[k]
    result = Result(scene.name, Status.OPTIMAL, "hand", "none", {}, tau, 0.0, robot=state, controls=accel, obstacles={})
    assert verify(scene, result).ok
    # the single integrator's reading of the same arrays (x += tau v) would be wrong; so is a missing tau^2/2 a
    state_wrong = state.copy()
    state_wrong[1:, :2] -= tau**2 / 2 * np.cumsum(accel, axis=0)
    broken = Result(scene.name, Status.OPTIMAL, "hand", "none", {}, tau, 0.0, robot=state_wrong, controls=accel, obstacles={})
    assert not verify(scene, broken).ok


def test_start_mismatch_is_caught() -> None:
    scene = go_around_scene()
    result = straight_line_result(scene, through=False)
    result.robot[0, 0] = 0.01
    result.controls[0, 0] = (result.robot[1, 0] - result.robot[0, 0]) / scene.tau
    report = verify(scene, _fresh_costs(scene, result))
    assert report.failures == ["robot does not start at its start state (off by 0.01)"]
    result = straight_line_result(scene, through=False)
    result.obstacles["A"][:, 1] += 0.02  # displaced from the start on
    report = verify(scene, _fresh_costs(scene, result))
    assert report.failures == ["obstacle 'A' does not start at its position (off by 0.02)"]


@pytest.mark.parametrize(
    ("scene_changes", "tamper", "message"),
    [
        pytest.param({}, "control", "robot control out of bounds by 0.1", id="robot-control"),
        pytest.param({"robot": make_robot(bounds={"x": (-0.5, 1.7), "y": (-1.0, 1.0)})}, None, "robot state out of bounds by 0.3 (step 6, component 0)", id="robot-position"),
        pytest.param({}, "obstacle-velocity", "obstacle 'A' velocity out of bounds by 0.2", id="obstacle-velocity"),
        pytest.param({"obstacles": (make_obstacle(bounds={"y": (-0.1, 0.1)}),)}, "obstacle-position", "obstacle 'A' position out of bounds by 0.1", id="obstacle-position"),
        pytest.param({"obstacles": (make_obstacle(s_bounds={"y": (0.0, 0.0)}),)}, "obstacle-position", "obstacle 'A' velocity out of bounds by 0.4", id="obstacle-s_bounds"),
    ],
)
def test_bound_violations_are_caught(scene_changes, tamper, message) -> None:  # type: ignore[no-untyped-def]
    scene = make_scene(**scene_changes)
    result = straight_line_result(scene, through=False)
    if tamper == "control":
        # step 2 -> 3 at 1.1 m/s in x (u_max = 1) and the rest slower, to arrive where it did
        x = np.array([0.0, 0.4, 0.95, 1.35, 1.7, 2.0])
        result.robot[:, 0] = x
        result.controls[:, 0] = np.diff(x) / scene.tau
    elif tamper == "obstacle-velocity":
        result.obstacles["A"][2:, 1] -= 0.6  # 0.6 m in one step of 0.5 s: 1.2 m/s > s_max = 1
    elif tamper == "obstacle-position":
        result.obstacles["A"][1:, 1] -= np.minimum(0.2 * np.arange(1, scene.horizon), 0.2)  # to y = -0.2
    report = verify(scene, _fresh_costs(scene, result))
    assert not report.ok
    assert any(message in f for f in report.failures), report.failures
    assert report.bound_violation > 0.05


def test_a_wrong_reported_objective_is_caught() -> None:
    scene = go_around_scene()
    result = straight_line_result(scene, through=False)
    right = result.objective
    result.objective = right * 1.01
    report = verify(scene, result)
    assert not report.ok
    assert report.failures == [f"reported objective {right * 1.01:.8g} differs from the recomputed {right:.8g}"]
    result.objective, result.J_o = right, 0.5
    assert any("reported J_o" in f for f in verify(scene, result).failures)
    result.J_o = float("nan")
    assert any("reported J_o" in f for f in verify(scene, result).failures)
    result.J_o = "0.0"  # a string, e.g. from a hand-edited file: a failure, not a crash
    assert any("reported J_o '0.0' is not a number" in f for f in verify(scene, result).failures)
    result.J_o = None  # not claimed: nothing to compare
    assert verify(scene, result).ok


@pytest.mark.parametrize(
    ("tamper", "message"),
    [
        pytest.param(lambda r: setattr(r, "robot", r.robot[:-1]), "robot must have shape (6, 3), got (5, 3)", id="robot-rows"),
        pytest.param(lambda r: setattr(r, "robot", r.robot[:, :2]), "robot must have shape (6, 3), got (6, 2)", id="robot-columns"),
        pytest.param(lambda r: setattr(r, "controls", r.controls[:3]), "controls must have shape (5, 3), got (3, 3)", id="controls"),
        pytest.param(lambda r: r.obstacles.pop("A"), "obstacles do not match the scene (missing ['A'], unknown [])", id="missing-obstacle"),
        pytest.param(lambda r: r.obstacles.update(Z=r.obstacles["A"]), "obstacles do not match the scene (missing [], unknown ['Z'])", id="unknown-obstacle"),
        pytest.param(lambda r: r.obstacles.update(A=r.obstacles["A"][:, :2]), "obstacle 'A' must have shape (6, 3), got (6, 2)", id="obstacle-shape"),
        pytest.param(lambda r: r.robot.__setitem__((2, 1), np.nan), "robot holds non-finite values", id="robot-nan"),
        pytest.param(lambda r: r.obstacles["A"].__setitem__((2, 0), np.inf), "obstacle 'A' holds non-finite values", id="obstacle-inf"),
    ],
)
def test_wrong_shapes_missing_obstacles_and_non_finite_values_are_caught(tamper, message) -> None:  # type: ignore[no-untyped-def]
    scene = go_around_scene()
    result = straight_line_result(scene, through=False)
    tamper(result)
    report = verify(scene, result)
    assert not report.ok
    assert any(message in f for f in report.failures), report.failures


def test_clearance_between_steps_is_reported_not_failed() -> None:
    """Steps (0.55, 0.2) -> (0.85, 0.5) -> (1.45, 0.5) past A at (1, 0), R = 0.4.

    Every step is clear (dx = 0.45, dy = 0.5, dx = 0.45), but the straight
    motion from step 1 to 2 cuts the square's corner: at fraction t,
    ``max(0.45 - 0.3 t, 0.2 + 0.3 t) - 0.4`` is least at t = 5/12, -0.075.
    """
    scene = make_scene(horizon=3, tau=1.0, robot=make_robot(start=(0.55, 0.2), goal=(1.45, 0.5)))
    robot = np.array([[0.55, 0.2, 0.0], [0.85, 0.5, 0.0], [1.45, 0.5, 0.0]])
    obstacles = {"A": np.tile([1.0, 0.0, 0.0], (3, 1))}
    result = Result(scene.name, Status.OPTIMAL, "hand", "none", {}, 1.0, 0.0, robot=robot, controls=np.diff(robot, axis=0), obstacles=obstacles)
    report = verify(scene, result)
    assert report.ok, report.failures
    assert report.separation_violation == 0.0
    samples = np.linspace(0, 1, SEGMENT_SAMPLES + 1)[1:-1]
    sampled_worst = np.min(np.maximum(0.45 - 0.3 * samples, 0.2 + 0.3 * samples) - 0.4)
    assert report.min_clearance_between_steps == pytest.approx(sampled_worst)
    assert -0.076 <= report.min_clearance_between_steps <= -0.06
    assert report.worst_between_steps["obstacle"] == "A"
    assert report.worst_between_steps["between_steps"] == [1, 2]
    assert "min clearance between steps -0.07" in report.summary()


def test_result_without_solution_verifies_trivially() -> None:
    scene = go_around_scene()
    result = Result(scene.name, Status.INFEASIBLE, "hand", "none", {}, scene.tau, 0.0)
    report = verify(scene, result)
    assert report.ok and report.failures == []


def test_verify_is_exported_and_takes_explicit_dynamics() -> None:
    scene = go_around_scene()
    dynamics = default_registry().get("dynamics", "single_integrator")()
    assert modcore.verify(scene, straight_line_result(scene, through=False), dynamics=dynamics).ok
