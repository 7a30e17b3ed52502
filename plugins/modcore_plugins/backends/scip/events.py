"""SCIP's event handlers of the backend: the root node's dual bound and the incumbent trace.

:class:`RootBound` keeps the best dual bound seen at a solved root node
(``BackendResult.root_bound``); :class:`IncumbentTrace` records each new
incumbent with its time (``BackendResult.incumbents``, the anytime curve)
and fires it as a progress event; :class:`BoundProgress` fires the dual
bound as it rises (throttled by the :class:`~modcore.progress.ProgressReporter`).
pyscipopt is imported only when a handler is installed.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

__all__ = ["MAX_TRACE", "BoundProgress", "IncumbentTrace", "InterruptCheck", "RootBound"]


def _finite_bound(value: float) -> float | None:
    return float(value) if math.isfinite(value) and abs(value) < 1e19 else None


class RootBound:
    """Records SCIP's dual bound each time a root node is solved (``BackendResult.root_bound``).

    ``getDualboundRoot`` alone is lost after a restart (it reads 1e20 then),
    so an event handler on NODESOLVED keeps the best bound seen at depth 0;
    without any (solved in presolve) it falls back to ``getDualboundRoot``.
    """

    def __init__(self) -> None:
        self.best: float | None = None

    @classmethod
    def install(cls, scip: Any) -> "RootBound":
        from pyscipopt import SCIP_EVENTTYPE, Eventhdlr

        recorder = cls()

        class Handler(Eventhdlr):  # type: ignore[misc]
            def eventinit(self) -> None:
                self.model.catchEvent(SCIP_EVENTTYPE.NODESOLVED, self)

            def eventexit(self) -> None:
                self.model.dropEvent(SCIP_EVENTTYPE.NODESOLVED, self)

            def eventexec(self, event: Any) -> None:
                if event.getNode().getDepth() == 0:
                    bound = _finite_bound(self.model.getDualbound())
                    if bound is not None and (recorder.best is None or bound > recorder.best):
                        recorder.best = bound

        scip.includeEventhdlr(Handler(), "modcore_root_bound", "records the dual bound at the root node")
        return recorder

    def value(self, scip: Any) -> float | None:
        """The root bound: the best seen at a solved root node, else SCIP's own (None when unknown)."""
        if self.best is not None:
            return self.best
        try:
            return _finite_bound(scip.getDualboundRoot())
        except Exception:  # noqa: BLE001 -- not available at this stage of the solve
            return None


_PRE_SOLVING_STAGES = frozenset({"PROBLEM", "TRANSFORMED", "INITPRESOLVE", "PRESOLVING", "EXITPRESOLVE",
                                  "PRESOLVED", "INITSOLVE"})
"""SCIP stages before branch and bound: a complete MIP start is added (``PROBLEM``) or a partial one is
completed here (heuristic ``completesol``)."""

MAX_TRACE = 200
"""At most this many incumbents are kept in ``BackendResult.incumbents`` (first, last and a thinned middle)."""


class IncumbentTrace:
    """Records each new incumbent during the solve (``BackendResult.incumbents``, the anytime curve).

    An event handler on BESTSOLFOUND notes ``(seconds since the backend's
    start, objective)``; the objective is ``getSolObjVal`` of the best
    solution, in the original space with the objective offset (the model's
    constant), the same value as ``BackendResult.objective``.  An incumbent
    that does not improve on the last one (e.g. re-added after a restart) is
    not recorded twice.  Any failure in the handler is swallowed: the trace
    must never break a solve.
    """

    def __init__(self, start: float, progress: Any = None) -> None:
        self.start = start
        self.points: list[tuple[float, float]] = []
        self.first_stage: str | None = None
        self.progress = progress
        """A :class:`~modcore.progress.ProgressReporter` told of each new incumbent (None: none)."""

    @classmethod
    def install(cls, scip: Any, start: float, progress: Any = None) -> "IncumbentTrace":
        from pyscipopt import SCIP_EVENTTYPE, Eventhdlr

        recorder = cls(start, progress)

        class Handler(Eventhdlr):  # type: ignore[misc]
            def eventinit(self) -> None:
                self.model.catchEvent(SCIP_EVENTTYPE.BESTSOLFOUND, self)

            def eventexit(self) -> None:
                self.model.dropEvent(SCIP_EVENTTYPE.BESTSOLFOUND, self)

            def eventexec(self, event: Any) -> None:
                try:
                    recorder.record(self.model)
                except Exception:  # noqa: BLE001 -- the trace must never break the solve
                    pass

        scip.includeEventhdlr(Handler(), "modcore_incumbents", "records the time and objective of each incumbent")
        return recorder

    def record_start(self, objective: float) -> None:
        """Note the complete warm start handed to SCIP before the solve (no event reports it)."""
        if math.isfinite(objective) and not self.points:
            self.first_stage = "PROBLEM"
            self.points.append((time.perf_counter() - self.start, float(objective)))
            if self.progress is not None:
                self.progress.incumbent(float(objective), message="warm start")

    def record(self, scip: Any) -> None:
        """Note the current best solution (called from the event handler)."""
        seconds = time.perf_counter() - self.start
        sol = scip.getBestSol()
        if sol is None:
            return
        objective = float(scip.getSolObjVal(sol))
        if not math.isfinite(objective) or (self.points and objective >= self.points[-1][1]):
            return
        if not self.points:
            self.first_stage = str(scip.getStageName())
        self.points.append((seconds, objective))
        if self.progress is not None:
            self.progress.incumbent(objective, _dual_bound(scip))

    def finish(self, scip: Any, objective: float | None, optimize_offset: float,
               warm_start: bool) -> tuple[list[tuple[float, float]], bool]:
        """The trace for ``BackendResult.incumbents``, and whether its first point is the warm start.

        The flag goes to ``details["first_incumbent_from_start"]`` (SCIP's
        stage of the first incumbent tells it; other backends do not know).

        When SCIP reports a final incumbent the handler did not see (or one
        better than its last), it is appended at the time SCIP found it, so
        the trace ends at ``objective``.
        """
        points = list(self.points)
        if objective is not None and (not points or not _same(points[-1][1], objective)):
            try:
                seconds = optimize_offset + float(scip.getSolTime(scip.getBestSol()))
            except Exception:  # noqa: BLE001 -- the time is a nicety; the objective is what matters
                seconds = time.perf_counter() - self.start
            if points and seconds < points[-1][0]:
                seconds = points[-1][0]
            if points and objective > points[-1][1]:  # cannot happen for a minimisation; keep the curve monotone
                points = [p for p in points if p[1] >= objective]
            points.append((seconds, float(objective)))
        if objective is None:
            points = []
        from_start = bool(warm_start and points and self.points and points[0] == self.points[0]
                          and self.first_stage in _PRE_SOLVING_STAGES)
        incumbents = [(round(t, 6), _significant(v)) for t, v in _thin(points, MAX_TRACE)]
        if incumbents and objective is not None:
            incumbents[-1] = (incumbents[-1][0], float(objective))  # exactly the reported value
        return incumbents, from_start


class BoundProgress:
    """Fires SCIP's global dual bound into a progress reporter as nodes are solved (it throttles them)."""

    @staticmethod
    def install(scip: Any, progress: Any) -> None:
        from pyscipopt import SCIP_EVENTTYPE, Eventhdlr

        class Handler(Eventhdlr):  # type: ignore[misc]
            # LPSOLVED too: the root's cut rounds raise the bound long before its node is solved
            def eventinit(self) -> None:
                self.model.catchEvent(SCIP_EVENTTYPE.NODESOLVED | SCIP_EVENTTYPE.LPSOLVED, self)

            def eventexit(self) -> None:
                self.model.dropEvent(SCIP_EVENTTYPE.NODESOLVED | SCIP_EVENTTYPE.LPSOLVED, self)

            def eventexec(self, event: Any) -> None:
                try:
                    progress.bound(_dual_bound(self.model))
                except Exception:  # noqa: BLE001 -- progress must never break the solve
                    pass

        scip.includeEventhdlr(Handler(), "modcore_bound_progress", "fires the dual bound as progress")


def _dual_bound(scip: Any) -> float | None:
    """SCIP's global dual bound in the original space (the objective's constant included); None when unknown."""
    try:
        return _finite_bound(scip.getDualbound())
    except Exception:  # noqa: BLE001 -- not available at this stage
        return None


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def _significant(value: float, digits: int = 12) -> float:
    """``value`` rounded to ``digits`` significant digits."""
    return float(f"{value:.{digits}g}")


def _thin(points: list[tuple[float, float]], limit: int) -> list[tuple[float, float]]:
    """At most ``limit`` points: the first, the last and evenly spaced ones in between."""
    if len(points) <= limit:
        return points
    keep = np.unique(np.round(np.linspace(0, len(points) - 1, limit)).astype(int))
    return [points[i] for i in keep]


class InterruptCheck:
    """Stops the solve (``interruptSolve``) at the next node, LP or presolve round once a stop was requested.

    SCIP's own Ctrl-C handler is off (``misc/catchctrlc``: it printed its
    banner and stopped only this solve, not the strategy); SIGINT and SIGTERM
    go to :mod:`modcore.interrupt`, whose Python handler runs at the next
    callback into Python, and this handler reads the flag there.
    """

    @classmethod
    def install(cls, scip: Any) -> "InterruptCheck":
        from pyscipopt import SCIP_EVENTTYPE, Eventhdlr

        from modcore import interrupt

        events = (SCIP_EVENTTYPE.NODESOLVED | SCIP_EVENTTYPE.LPSOLVED | SCIP_EVENTTYPE.PRESOLVEROUND
                  | SCIP_EVENTTYPE.BESTSOLFOUND)
        checker = cls()

        class Handler(Eventhdlr):  # type: ignore[misc]
            def eventinit(self) -> None:
                self.model.catchEvent(events, self)

            def eventexit(self) -> None:
                self.model.dropEvent(events, self)

            def eventexec(self, event: Any) -> None:
                if interrupt.requested():
                    try:
                        self.model.interruptSolve()
                    except Exception:  # noqa: BLE001 -- not at this stage; the next event tries again
                        pass

        scip.includeEventhdlr(Handler(), "modcore_interrupt", "stops the solve on SIGINT or SIGTERM")
        return checker
