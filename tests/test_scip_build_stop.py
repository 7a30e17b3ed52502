"""SCIP's model build stops at the time limit and on SIGINT/SIGTERM (issue 16: GRID-25, T = 1000: 24.9 s for 2 s)."""

from __future__ import annotations

from typing import Any

import pytest

from conftest import grid_scene
from modcore import interrupt
from modcore.backend import SolveOptions, Status
from modcore.formulation import build_model
from modcore.model import MIQPModel
from modcore.plugin import default_registry

pytest.importorskip("pyscipopt")

from modcore_plugins.backends.scip import ScipBackend  # noqa: E402
from modcore_plugins.backends.scip.build_clock import UNLIMITED, BuildClock, BuildStopped  # noqa: E402


@pytest.fixture()
def no_stop_request():  # type: ignore[no-untyped-def]
    """The stop flag is clear before and after the test."""
    interrupt.reset()
    yield
    interrupt.reset()


def _grid_model(horizon: int = 30) -> MIQPModel:
    """The bigm model of the 3 x 3 grid scene: thousands of variables and rows, written in well over 256 steps."""
    registry = default_registry()
    scene = grid_scene(horizon)
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                       registry.get("encoding", "bigm")()).model


def test_clock_stops_on_the_deadline_and_on_a_stop_request(no_stop_request: None) -> None:
    with pytest.raises(BuildStopped) as stopped:
        list(BuildClock(deadline=0.0).counted(range(10), "the rows"))
    assert (stopped.value.reason, stopped.value.where) == ("time_limit", "the rows")
    assert list(BuildClock(deadline=None).counted(range(600), "the rows")) == list(range(600))
    interrupt.request()
    with pytest.raises(BuildStopped) as stopped:
        list(BuildClock(deadline=None).counted(range(600), "the variables"))
    assert stopped.value.reason == "interrupted"
    assert list(UNLIMITED.counted(range(3), "x")) == [0, 1, 2]  # outside a solve nothing stops


@pytest.mark.solver
def test_time_limit_passed_during_the_build_gives_no_solution_without_starting_scip(no_stop_request: None) -> None:
    model = _grid_model()
    backend = ScipBackend()
    outcome = backend.solve(model, SolveOptions(time_limit=1e-6))
    assert outcome.status is Status.NO_SOLUTION and outcome.x is None and outcome.objective is None
    assert outcome.details["build_stopped"] == "time_limit"
    assert "time limit reached while writing SCIP's model" in outcome.message and "SCIP not started" in outcome.message
    assert outcome.wall_seconds < 5.0
    assert backend._build_clock is UNLIMITED


class _StopAfterVariables(ScipBackend):
    """A SIGINT arrives once the variables are written: the rows' loop must see it."""

    def _add_variables(self, scip: Any, model: MIQPModel) -> list[Any]:
        variables = super()._add_variables(scip, model)
        interrupt.request()
        return variables


@pytest.mark.solver
def test_stop_request_during_the_rows_stops_the_build(no_stop_request: None) -> None:
    model = _grid_model()
    outcome = _StopAfterVariables().solve(model, SolveOptions(time_limit=60.0))
    assert outcome.status is Status.NO_SOLUTION and outcome.x is None
    assert outcome.details["build_stopped"] == "interrupted"
    assert outcome.details["build_stopped_in"] == "the rows"
    assert "stopped by SIGINT" in outcome.message


@pytest.mark.solver
def test_a_build_within_its_limit_solves_as_before(no_stop_request: None) -> None:
    from conftest import push_scene

    registry = default_registry()
    scene = push_scene()
    model = build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                        registry.get("encoding", "bigm")()).model
    outcome = ScipBackend().solve(model, SolveOptions(time_limit=20.0))
    assert outcome.status is Status.OPTIMAL and "build_stopped" not in outcome.details


@pytest.mark.solver
def test_a_build_stopped_with_a_feasible_warm_start_returns_the_start(no_stop_request: None) -> None:
    from conftest import push_scene

    registry = default_registry()
    scene = push_scene()
    model = build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                        registry.get("encoding", "bigm")()).model
    solved = ScipBackend().solve(model, SolveOptions(time_limit=20.0))
    assert solved.status is Status.OPTIMAL and solved.x is not None
    kept = ScipBackend().solve(model, SolveOptions(time_limit=1e-6, warm_start=solved.x))
    assert kept.status is Status.FEASIBLE and kept.best_bound is None and kept.details["from_warm_start"]
    assert kept.objective == pytest.approx(solved.objective, rel=1e-9) and "warm start is returned" in kept.message
    assert model.max_violation(kept.x) <= 1e-6
    broken = solved.x.copy()
    broken[~model.binary] += 5.0  # off the dynamics: not a solution, so nothing is returned
    refused = ScipBackend().solve(model, SolveOptions(time_limit=1e-6, warm_start=broken))
    assert refused.status is Status.NO_SOLUTION and refused.x is None
