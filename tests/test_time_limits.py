"""Limits honoured (issue 16.2): a window that finds nothing is re-sliced while time is left; cvxpy's SCIP proves."""

from __future__ import annotations

import time

import pytest

from modcore.backend import Status
from modcore.config import SolveConfig
from modcore.planner import Planner
from modcore.result import Result
from modcore.scenegen import random_scene
from modcore.slicing import solve_in_windows, split_transitions


class _LongWindowsFail:
    """The planner as a window solver, except that a window of more than ``longest`` transitions finds nothing."""

    def __init__(self, planner: Planner, longest: int) -> None:
        self.planner, self.longest, self.asked = planner, longest, []

    @property
    def time_limit(self) -> float | None:
        return self.planner.time_limit

    def solve_window(self, scene, time_limit=None, **kwargs) -> Result:  # type: ignore[no-untyped-def]
        self.asked.append((scene.horizon - 1, time_limit))
        if scene.horizon - 1 > self.longest:
            return Result(scene=scene.name, status=Status.NO_SOLUTION, backend="scip", encoding="bigm", slicing={},
                          tau=scene.tau, solve_seconds=0.01, message="none in its time", robot_model=scene.robot.model)
        return self.planner.solve_window(scene, time_limit=time_limit, **kwargs)

    def robot_dynamics(self, scene):  # type: ignore[no-untyped-def]
        return self.planner.robot_dynamics(scene)


@pytest.mark.solver
def test_a_window_without_a_solution_is_resliced_not_given_up() -> None:
    scene = random_scene(1, 0, width=8, height=8, horizon=9)
    planner = Planner(SolveConfig(backend="scip", time_limit=30))
    solver = _LongWindowsFail(planner, longest=2)
    lengths = split_transitions(scene.horizon - 1, 2)  # 4 + 4: each fails, each is re-sliced into 2 + 2
    result = solve_in_windows(scene, [(k, k, 15.0) for k in lengths], solver, "test")
    assert result.status is Status.FEASIBLE, result.message
    assert result.slicing["lengths"] == [2, 2, 2, 2]
    assert [r["into"] for r in result.extra["resliced"]] == [[2, 2], [2, 2]]
    assert len(result.extra["slices"]) == 4 and all(r["status"] == "optimal" for r in result.extra["slices"])
    planner._verify_into(scene, result, planner.robot_dynamics(scene))
    assert result.verification["ok"], result.verification
    # the time of a window that ended at once goes to the ones after it (never less than its own share)
    assert all(limit >= 15.0 - 1e-9 for _, limit in solver.asked[:1])


@pytest.mark.solver
def test_no_reslice_once_the_budget_is_spent() -> None:
    scene = random_scene(1, 0, width=8, height=8, horizon=9)
    solver = _LongWindowsFail(Planner(SolveConfig(backend="scip")), longest=2)
    result = solve_in_windows(scene, [(4, 4, 0.01), (4, 4, 0.01)], solver, "test")
    assert result.status is Status.NO_SOLUTION and "window 1 of 2" in result.message
    assert "resliced" not in result.extra


@pytest.mark.solver
def test_cvxpy_scip_route_proves_a_one_obstacle_scene() -> None:
    # cvxpy's cone form left SCIP at gap 4e-8 until every limit (seed 1: 15 s of 15 s); native SCIP proves it in < 1 s
    scene = random_scene(1, 1, width=8, height=8, horizon=8)
    began = time.perf_counter()
    result = Planner(SolveConfig(backend="cvxpy", time_limit=30)).solve(scene)
    assert time.perf_counter() - began < 20
    assert result.status is Status.OPTIMAL, result.message
    assert result.verification["ok"]
    assert 0.0 <= result.mip_gap <= 1e-6
    exact = Planner(SolveConfig(backend="scip", time_limit=30)).solve(scene)
    assert result.objective == pytest.approx(exact.objective, rel=1e-5)
