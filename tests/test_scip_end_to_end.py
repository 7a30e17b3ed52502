"""End to end with SCIP: solve tiny scenes through ``modcore.solve`` and check what comes back."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

import modcore
from conftest import SOLVER_TIME_LIMIT, double_integrator_scene, grid_scene, infeasible_scene
from modcore.costs import compute_costs
from modcore.result import Result

pytestmark = pytest.mark.solver

SPEC_KEYS = {
    "scene",
    "status",
    "objective",
    "J_r",
    "J_o",
    "mip_gap",
    "backend",
    "encoding",
    "slicing",
    "solve_seconds",
    "tau",
    "robot",
    "controls",
    "obstacles",
    "displacements",
}


def test_tiny_scene_is_solved_to_optimality_and_verified(solved_tiny) -> None:  # type: ignore[no-untyped-def]
    scene, result = solved_tiny
    assert result.status is modcore.Status.OPTIMAL, result.message
    assert result.backend == "scip" and result.encoding == "bigm"
    assert result.slicing == {"strategy": "uniform", "m": 1}
    assert result.mip_gap is not None and result.mip_gap <= 1e-4
    assert result.verification["ok"] is True
    check = modcore.verify(scene, result)
    assert check.ok, check.failures
    # the robot starts at its start and ends near the goal, in the right shapes
    T = scene.horizon
    assert result.robot.shape == (T, 3) and result.controls.shape == (T - 1, 3)
    assert set(result.obstacles) == {"A"} and result.obstacles["A"].shape == (T, 3)
    np.testing.assert_allclose(result.robot[0], [0.0, 0.0, 0.0], atol=1e-9)
    assert np.linalg.norm(result.robot[-1, :2] - np.array(scene.robot.goal)) < 0.1
    assert result.model["binaries"] == 4 * T
    assert result.model["encoding"]["M"] > 0


def test_costs_are_recomputed_from_the_arrays(solved_tiny) -> None:  # type: ignore[no-untyped-def]
    scene, result = solved_tiny
    costs = compute_costs(scene, result.robot, result.obstacle_array(scene), (0, 1, 2))
    assert result.J_r == pytest.approx(costs.J_r, rel=1e-12)
    assert result.J_o == pytest.approx(costs.J_o, rel=1e-12)
    assert result.objective == pytest.approx(costs.objective, rel=1e-12)
    assert result.objective == pytest.approx(scene.weights.alpha_r * result.J_r + scene.weights.alpha_o * result.J_o)
    # the solver's own objective agrees within its tolerance
    assert result.extra["backend_objective"] == pytest.approx(result.objective, rel=1e-4)
    # the path term by hand: sum of squared steps of (x, y, theta) plus alpha_re |p_T - goal|^2
    steps = np.diff(result.robot, axis=0)
    by_hand = np.sum(steps**2) + scene.weights.alpha_re * np.sum((result.robot[-1, :2] - scene.robot.goal) ** 2)
    assert result.J_r == pytest.approx(by_hand, rel=1e-12)


def test_json_round_trip_keeps_the_spec_keys(solved_tiny, tmp_path) -> None:  # type: ignore[no-untyped-def]
    scene, result = solved_tiny
    data = json.loads(result.to_json())
    assert SPEC_KEYS <= set(data), SPEC_KEYS - set(data)
    assert data["status"] == "optimal" and data["scene"] == scene.name and data["tau"] == scene.tau
    assert data["slicing"] == {"strategy": "uniform", "m": 1}
    assert len(data["robot"]) == scene.horizon and len(data["controls"]) == scene.horizon - 1
    assert len(data["obstacles"]["A"]) == scene.horizon and len(data["obstacles"]["A"][0]) == 3
    np.testing.assert_allclose(data["displacements"]["A"], result.obstacles["A"][-1] - result.obstacles["A"][0])
    for key in ("objective", "J_r", "J_o", "mip_gap", "solve_seconds"):
        assert isinstance(data[key], float), key

    again = Result.from_dict(data)
    assert again.status is result.status
    for key in ("scene", "objective", "J_r", "J_o", "mip_gap", "backend", "encoding", "slicing", "tau"):
        assert getattr(again, key) == getattr(result, key), key
    np.testing.assert_array_equal(again.robot, result.robot)
    np.testing.assert_array_equal(again.controls, result.controls)
    np.testing.assert_array_equal(again.obstacles["A"], result.obstacles["A"])
    assert again.to_dict() == data  # nothing lost or changed on a second pass
    assert modcore.verify(scene, again).ok

    path = tmp_path / "result.json"
    result.write_json(path)
    assert Result.read_json(path).to_dict() == data


def test_infeasible_scene_reports_infeasible() -> None:
    scene = infeasible_scene()
    result = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT)
    assert result.status is modcore.Status.INFEASIBLE, result.message
    assert not result.has_solution
    assert result.objective is None and result.robot is None
    data = result.to_dict()
    assert data["status"] == "infeasible"
    assert not {"robot", "controls", "obstacles", "displacements"} & set(data)
    assert Result.from_dict(json.loads(result.to_json())).status is modcore.Status.INFEASIBLE


def test_a_robot_that_cannot_brake_inside_its_bounds_is_infeasible() -> None:
    """No obstacle at all: at 2 m/s with |a| <= 0.1 the robot passes x = 0.99 at step 2, beyond x <= 0.2."""
    scene = modcore.Scene(
        name="overshoot",
        horizon=4,
        tau=0.5,
        robot=modcore.RobotSpec(
            model="double_integrator",
            radius=0.1,
            start=(0.0, 0.0),
            goal=(0.0, 0.0),
            u_max=0.1,
            v_max=3.0,
            start_state=(0.0, 0.0, 2.0, 0.0),
            bounds={"x": (-1.0, 0.2), "y": (-1.0, 1.0)},
        ),
    )
    result = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT)
    assert result.status is modcore.Status.INFEASIBLE, result.message


def test_time_limit_is_honoured() -> None:
    scene = grid_scene()
    limit = 1.0
    start = time.perf_counter()
    result = modcore.solve(scene, time_limit=limit)
    wall = time.perf_counter() - start
    print(f"\n9-obstacle grid, T = {scene.horizon}, limit {limit} s: {result.status.value} in {wall:.2f} s wall")
    assert result.status in (modcore.Status.FEASIBLE, modcore.Status.NO_SOLUTION), result.message
    assert result.solve_seconds <= limit + 0.5
    assert wall <= limit + 5.0  # model building and translation to SCIP come on top of the limit
    if result.has_solution:
        assert result.verification["ok"]
        assert result.mip_gap is not None and result.mip_gap > 0


def test_double_integrator_is_solved_and_verified() -> None:
    scene = double_integrator_scene()
    result = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT)
    assert result.status is modcore.Status.OPTIMAL, result.message
    T = scene.horizon
    assert result.robot.shape == (T, 4) and result.controls.shape == (T - 1, 2)
    assert result.robot_model == "double_integrator"
    check = modcore.verify(scene, result)
    assert check.ok, check.failures
    assert np.max(np.abs(result.robot[:, 2:])) <= 1.0 + 1e-6  # v_max
    assert np.max(np.abs(result.controls)) <= 1.0 + 1e-6  # u_max
    costs = compute_costs(scene, result.robot, result.obstacle_array(scene), (0, 1))
    assert result.objective == pytest.approx(costs.objective, rel=1e-12)
    # hand step: position += tau v + tau^2/2 a
    tau = scene.tau
    np.testing.assert_allclose(
        result.robot[1:, :2],
        result.robot[:-1, :2] + tau * result.robot[:-1, 2:] + tau**2 / 2 * result.controls,
        atol=1e-6,
    )


def test_two_slices_give_a_feasible_verified_answer_no_better_than_the_optimum(solved_tiny) -> None:  # type: ignore[no-untyped-def]
    scene, exact = solved_tiny
    sliced = modcore.solve(scene, slices=2, time_limit=SOLVER_TIME_LIMIT)
    assert sliced.status is modcore.Status.FEASIBLE, sliced.message
    assert sliced.slicing["m"] == 2 and sliced.slicing["lengths"] == [3, 2]
    assert sliced.verification["ok"]
    assert sliced.robot.shape == exact.robot.shape
    assert sliced.objective >= exact.objective * (1 - 1e-4)
