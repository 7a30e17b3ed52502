"""SCIP's anytime fields: ``BackendResult.incumbents``, ``root_bound`` and the first incumbent (anytime curves)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from modcore import SolveConfig
from modcore.backend import BackendResult, SolveOptions, Status
from modcore.planner import Planner, warm_start_vector
from modcore.plugin import default_registry
from modcore.testing.references import fig2_small, one_obstacle, stand_still_result

pytest.importorskip("pyscipopt")

LIMIT = 5.0
"""Seconds per solve: one_obstacle is proved in about a second; fig2_small may stop at the limit."""
KEYS = {"incumbents", "root_bound", "first_incumbent_seconds", "first_incumbent_objective"}
"""The keys of ``Result.extra["anytime"]``."""
UNDECLARED = {"incumbents", "root_bound", "first_incumbent_seconds", "first_incumbent_objective"}
"""Keys that are typed fields now, not ``details``."""


def _solve(scene, encoding: str = "bigm", warm: bool = False, **backend_options):  # type: ignore[no-untyped-def]
    built = Planner(SolveConfig(encoding=encoding)).build(scene)
    start = warm_start_vector(built, stand_still_result(scene)) if warm else None
    backend = default_registry().get("backend", "scip")(**backend_options)
    return backend.solve(built.model, SolveOptions(time_limit=LIMIT, warm_start=start))


def _check_trace(result: BackendResult) -> list[tuple[float, float]]:
    assert result.status.has_solution, result.message
    assert not UNDECLARED & set(result.details), sorted(result.details)
    assert "first_incumbent_from_start" in result.details
    trace = result.incumbents
    assert trace, "no incumbent recorded"
    times = [t for t, _ in trace]
    values = [v for _, v in trace]
    assert all(b >= a for a, b in zip(times, times[1:])), times
    assert all(b <= a for a, b in zip(values, values[1:])), values
    assert values[-1] == pytest.approx(result.objective, rel=1e-6)
    assert result.first_incumbent_seconds is not None
    assert 0.0 <= result.first_incumbent_seconds <= result.wall_seconds
    assert result.first_incumbent_seconds == times[0]
    assert result.first_incumbent_objective == values[0]
    assert result.root_bound is not None and result.root_bound <= result.objective + 1e-6 * max(1.0, abs(result.objective))
    assert len(trace) <= 200
    json.dumps(result.anytime())  # the trace goes into the result's JSON
    json.dumps(result.details)
    return trace


@pytest.mark.solver
@pytest.mark.parametrize("factory", [one_obstacle, fig2_small], ids=["one_obstacle", "fig2_small"])
def test_trace_is_monotone_and_ends_at_the_reported_objective(factory) -> None:  # type: ignore[no-untyped-def]
    result = _solve(factory().scene)
    _check_trace(result)
    assert result.details["first_incumbent_from_start"] is False  # no MIP start given


@pytest.mark.solver
def test_warm_start_is_the_first_incumbent() -> None:
    result = _solve(one_obstacle().scene, warm=True)
    trace = _check_trace(result)
    assert result.details["first_incumbent_from_start"] is True
    assert trace[0][0] <= result.wall_seconds


@pytest.mark.solver
def test_lazy_rows_keep_the_trace() -> None:
    result = _solve(one_obstacle().scene, encoding="lazy")
    _check_trace(result)
    assert "lazy" in result.details


@pytest.mark.solver
def test_a_failing_handler_does_not_break_the_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    from modcore_plugins.backends.scip import events

    def broken(self, model):  # type: ignore[no-untyped-def]
        raise RuntimeError("boom")

    monkeypatch.setattr(events.IncumbentTrace, "record", broken)
    result = _solve(one_obstacle().scene)
    assert result.status is Status.OPTIMAL, result.message
    # nothing was recorded on the way; the final incumbent is still reported
    trace = _check_trace(result)
    assert len(trace) == 1 and result.details["first_incumbent_from_start"] is False


@pytest.mark.solver
def test_planner_puts_the_trace_into_extra() -> None:
    scene = one_obstacle().scene
    result = Planner(SolveConfig()).solve_window(scene, time_limit=LIMIT)
    anytime = result.extra["anytime"]
    assert set(anytime) == KEYS and anytime["incumbents"]
    assert not UNDECLARED & set(result.extra["backend"])
    assert anytime["incumbents"][-1][1] == pytest.approx(result.extra["backend_objective"], rel=1e-6)
    assert anytime["first_incumbent_seconds"] == anytime["incumbents"][0][0]
    data = json.loads(result.to_json())
    assert data["extra"]["anytime"] == anytime


def test_no_solution_gives_an_empty_trace() -> None:
    from modcore_plugins.backends.scip.events import IncumbentTrace

    incumbents, from_start = IncumbentTrace(0.0).finish(None, None, 0.0, warm_start=True)
    assert incumbents == [] and from_start is False
    empty = BackendResult(Status.NO_SOLUTION)
    assert empty.first_incumbent_seconds is None and empty.first_incumbent_objective is None
    assert empty.anytime() == {"incumbents": [], "root_bound": None, "first_incumbent_seconds": None,
                               "first_incumbent_objective": None}


def test_long_traces_are_thinned_keeping_first_and_last() -> None:
    from modcore_plugins.backends.scip.events import MAX_TRACE, _thin

    points = [(0.01 * i, 1000.0 - i) for i in range(1000)]
    thinned = _thin(points, MAX_TRACE)
    assert len(thinned) <= MAX_TRACE and thinned[0] == points[0] and thinned[-1] == points[-1]
    assert thinned == sorted(thinned)
    assert _thin(points[:5], MAX_TRACE) == points[:5]
    assert np.all(np.diff([t for t, _ in thinned]) > 0)
