"""CPLEX's generic callback of the backend: the incumbent trace, the root bound and the stop at an objective.

One callback in CPLEX's *global progress* context (called whenever the
global state of the search changes: a new incumbent, a better bound, nodes
processed) records each improving incumbent with its time
(``BackendResult.incumbents``), the best bound proven while the search was
still at the root node (``BackendResult.root_bound``), fires both as
progress events (:class:`~modcore.progress.ProgressReporter`, when the solve
has a listener), and aborts the solve
once an incumbent reaches ``SolveOptions.stop_at_objective``.  Only this
context is used: it observes the search and changes nothing in it (a
candidate or relaxation callback would make CPLEX turn reductions off).
cplex is imported only when the callback is installed.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

__all__ = ["MAX_TRACE", "ProgressRecorder"]

MAX_TRACE = 200
"""At most this many incumbents are kept in ``BackendResult.incumbents`` (first, last and a thinned middle)."""

_NO_VALUE = 1e20
"""CPLEX reports a missing incumbent objective or bound as +-1e75; anything this large is taken as none."""


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) and abs(value) < _NO_VALUE else None


class ProgressRecorder:
    """Records CPLEX's progress during a solve; CPLEX calls :meth:`invoke` from its threads.

    Parameters
    ----------
    start
        ``time.perf_counter()`` at the start of the backend's solve: the trace's times count from it.
    stop_at
        Abort once an incumbent is at most this (``SolveOptions.stop_at_objective``); None: never.
    progress
        A :class:`~modcore.progress.ProgressReporter` told of each new incumbent and of the bound; None: none.
    """

    def __init__(self, start: float, stop_at: float | None = None, progress: Any = None) -> None:
        self.start = start
        self.stop_at = stop_at
        self.progress = progress
        self.points: list[tuple[float, float]] = []
        self.root_bound: float | None = None
        self.stopped_at_objective = False
        self._lock = threading.Lock()

    @classmethod
    def install(cls, problem: Any, start: float, stop_at: float | None = None, mip: bool = True,
                progress: Any = None) -> "ProgressRecorder":
        """A recorder registered on the ``cplex.Cplex`` problem for the global progress context.

        CPLEX calls it in a branch and bound only (a continuous QP refuses a
        generic callback, error 1811): for a model without binaries the
        recorder is returned unregistered and the trace is the final point.
        """
        recorder = cls(start, stop_at, progress)
        if mip:
            from cplex.callbacks import Context

            problem.set_callback(recorder, Context.id.global_progress)
        return recorder

    def invoke(self, context: Any) -> None:
        """CPLEX's entry point; any failure is swallowed: the trace must never break a solve."""
        try:
            self._record(context)
        except Exception:  # noqa: BLE001 -- the trace must never break the solve
            pass

    def _record(self, context: Any) -> None:
        from cplex.callbacks import Context

        seconds = time.perf_counter() - self.start
        with self._lock:
            bound = _finite(context.get_double_info(Context.info.best_bound))
            if context.get_long_info(Context.info.node_count) == 0:
                if bound is not None and (self.root_bound is None or bound > self.root_bound):
                    self.root_bound = bound
            if self.progress is not None:
                self.progress.bound(bound)
            if not context.get_int_info(Context.info.feasible):
                return
            objective = _finite(context.get_incumbent_objective())
            if objective is None or (self.points and objective >= self.points[-1][1]):
                return
            self.points.append((seconds, objective))
            if self.progress is not None:
                self.progress.incumbent(objective, bound)
            if self.stop_at is not None and objective <= self.stop_at:
                self.stopped_at_objective = True
                context.abort()

    def record_start(self, objective: float) -> None:
        """Note a complete warm start CPLEX took before the search (it may report it only later)."""
        with self._lock:
            if math.isfinite(objective) and not self.points:
                self.points.append((time.perf_counter() - self.start, float(objective)))

    def trace(self, objective: float | None, final_seconds: float) -> list[tuple[float, float]]:
        """The trace for ``BackendResult.incumbents``: improving, in time order, ending at ``objective``.

        ``objective`` is the returned incumbent's value by the model's own
        objective (it may differ from CPLEX's last by round-off); an incumbent
        CPLEX found after the last callback is appended at ``final_seconds``.
        """
        if objective is None:
            return []
        with self._lock:
            points = [p for p in self.points if p[1] >= objective - 1e-9 * max(1.0, abs(objective))]
        if not points or not _same(points[-1][1], objective):
            points.append((max(final_seconds, points[-1][0] if points else 0.0), float(objective)))
        else:
            points[-1] = (points[-1][0], float(objective))
        return [(round(t, 6), v) for t, v in _thin(points, MAX_TRACE)]


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-6 * max(1.0, abs(a), abs(b))


def _thin(points: list[tuple[float, float]], limit: int) -> list[tuple[float, float]]:
    """At most ``limit`` points: the first, the last and evenly spaced ones in between."""
    if len(points) <= limit:
        return points
    step = (len(points) - 1) / (limit - 1)
    keep = sorted({round(i * step) for i in range(limit)})
    return [points[i] for i in keep]
