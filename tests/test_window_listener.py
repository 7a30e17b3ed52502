"""The Planner's window events: ``add_window_listener`` is called once per window, after it is verified."""

from __future__ import annotations

import pytest

from modcore import SolveConfig
from modcore.backend import BackendResult
from modcore.planner import Planner
from modcore.result import Result
from modcore.scene import Scene
from modcore.testing import reference_problem

pytest.importorskip("pyscipopt")


@pytest.mark.solver
def test_listener_is_called_once_per_window_after_verification() -> None:
    scene = reference_problem("one_obstacle").scene
    planner = Planner(SolveConfig(slices=2, time_limit=20.0))
    events: list[tuple[str, Scene, Result | None, BackendResult | None]] = []
    planner.add_window_listener(lambda s, r, o: events.append(("end", s, r, o)),
                                before=lambda s: events.append(("start", s, None, None)))
    result = planner.solve(scene)
    assert result.has_solution, result.message
    assert [e[0] for e in events] == ["start", "end", "start", "end"]
    ends = [e for e in events if e[0] == "end"]
    assert sum(e[1].horizon - 1 for e in ends) == scene.horizon - 1  # the two windows cover the horizon
    for _, window, window_result, outcome in ends:
        assert isinstance(outcome, BackendResult) and outcome.status.has_solution
        assert window_result.verification.get("ok") is True  # called after the verifier
        assert window_result.extra["anytime"]["incumbents"] == [list(p) for p in outcome.incumbents]
    assert ends[0][1] is not ends[1][1]


def test_a_listener_is_required() -> None:
    with pytest.raises(TypeError, match="needs a listener"):
        Planner(SolveConfig()).add_window_listener()
