"""Progress of a solve as it runs: one typed event, what backends fire and what the Planner relays.

A backend that declares ``Capabilities.progress`` calls
``SolveOptions.on_progress`` with a :class:`Progress` at least as it starts
(``start``) and as it ends (``end``), and, when its solver tells it, on each
new incumbent (``incumbent``) and on an improved bound (``bound``,
throttled). :class:`ProgressReporter` is what a backend uses for that: it
keeps the clock, reports only improving incumbents and bounds, throttles the
bounds and never lets a failing callback break the solver's own callback.

The Planner (:meth:`modcore.planner.Planner.solve`'s ``on_progress``) relays
the backends' events with the window and round the strategy is in
(:func:`report_stage`, called by strategies through the solver they are
handed) and the seconds since the whole solve began, and adds its own
``solve_start``, ``window_start``, ``window_end`` and ``solve_end``.  All
values are the model's own objective (the constant included): a backend that
solves a rescaled or discretised problem maps its incumbents back first.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from typing import Any, Callable

__all__ = [
    "BACKEND_KINDS",
    "KINDS",
    "Progress",
    "ProgressCallback",
    "ProgressRelay",
    "ProgressReporter",
    "fires_start_and_end",
    "progress_gap",
    "report_stage",
]

BACKEND_KINDS = ("start", "incumbent", "bound", "end")
"""Kinds a backend fires: ``start`` first, ``end`` last, ``incumbent`` and ``bound`` in between."""

KINDS = ("solve_start", "window_start") + BACKEND_KINDS + ("window_end", "solve_end")
"""Every kind of :class:`Progress`, the Planner's around the backend's."""


@dataclass(frozen=True)
class Progress:
    """One progress event of a solve.

    Attributes
    ----------
    kind
        One of :data:`KINDS`.
    elapsed
        Seconds since the solve began: the backend's solve as the backend
        fires it, the whole solve once relayed by the Planner; never decreasing.
    incumbent
        Objective of the best solution so far (the model's objective, constant
        included); None before the first.
    bound
        Best proven lower bound of the objective so far; None when unknown.
    gap
        ``(incumbent - bound) / |incumbent|`` when both are known (:func:`progress_gap`).
    window, n_windows
        The window being solved (1-based) and how many the strategy plans; None outside windows.
    round
        The strategy's round (e.g. ``capped``'s capped exact solves, 1-based); None when it has none.
    message
        What is going on, in words (``"new incumbent"``, ``"round 2 capped at J = 31.2"``).
    source
        Who fired it: a backend's name, or ``planner``.
    """

    kind: str
    elapsed: float
    incumbent: float | None = None
    bound: float | None = None
    gap: float | None = None
    window: int | None = None
    n_windows: int | None = None
    round: int | None = None
    message: str = ""
    source: str = ""

    def describe(self) -> str:
        """The event in one short line: ``12.3 s  window 2/4  J 31.25  bound 30.1  gap 3.7 %  new incumbent``."""
        parts = [f"{self.elapsed:7.1f} s"]
        if self.window is not None:
            parts.append(f"window {self.window}" + (f"/{self.n_windows}" if self.n_windows else ""))
        if self.round is not None:
            parts.append(f"round {self.round}")
        parts.append("J " + ("-" if self.incumbent is None else f"{self.incumbent:.6g}"))
        parts.append("bound " + ("-" if self.bound is None else f"{self.bound:.6g}"))
        if self.gap is not None:
            parts.append(f"gap {100 * self.gap:.2f} %")
        text = "  ".join(parts)
        what = ", ".join(p for p in (self.source, self.message) if p)
        return f"{text}  ({what})" if what else text


ProgressCallback = Callable[[Progress], None]
"""What receives progress: ``SolveOptions.on_progress``, ``Planner(on_progress=...)``."""


def progress_gap(incumbent: float | None, bound: float | None) -> float | None:
    """``max(0, incumbent - bound) / max(|incumbent|, 1e-9)``; None unless both are finite."""
    if incumbent is None or bound is None or not math.isfinite(incumbent) or not math.isfinite(bound):
        return None
    return max(0.0, incumbent - bound) / max(abs(incumbent), 1e-9)


BOUND_INTERVAL = 0.5
"""Seconds between two ``bound`` events of a :class:`ProgressReporter` (bounds move at every node)."""


class ProgressReporter:
    """Fires a backend's progress events into ``SolveOptions.on_progress`` (nothing when it is None).

    ``incumbent`` reports a value only when it improves on the last one,
    ``bound`` only when it rises and at most every ``bound_interval``
    seconds; ``start`` and ``end`` always.  A callback that raises is not
    called again and its exception is kept in :attr:`error`: the solve goes
    on (a solver's C callback must not see it).  Thread-safe enough for one
    solver thread calling back.
    """

    def __init__(self, callback: ProgressCallback | None, source: str, start: float | None = None,
                 bound_interval: float = BOUND_INTERVAL) -> None:
        self.callback = callback
        self.source = source
        self.start_time = time.perf_counter() if start is None else start
        self.bound_interval = bound_interval
        self.best: float | None = None
        self.best_bound: float | None = None
        self.error: BaseException | None = None
        self._last_bound_time = -math.inf
        self._last_elapsed = 0.0

    @property
    def active(self) -> bool:
        """True while a callback is set and has not failed (a backend may skip work for progress otherwise)."""
        return self.callback is not None and self.error is None

    def _fire(self, kind: str, incumbent: float | None, bound: float | None, message: str) -> None:
        if not self.active:
            return
        elapsed = max(self._last_elapsed, time.perf_counter() - self.start_time)
        self._last_elapsed = elapsed
        event = Progress(kind, elapsed, incumbent, bound, progress_gap(incumbent, bound), message=message,
                         source=self.source)
        try:
            self.callback(event)  # type: ignore[misc]
        except Exception as exc:  # noqa: BLE001 -- kept, and the solve goes on; see the class docstring
            self.error = exc

    def start(self, message: str = "started") -> None:
        """The solver starts (fired once, before any other event)."""
        self._fire("start", None, None, message)

    def incumbent(self, value: float | None, bound: float | None = None, message: str = "new incumbent") -> None:
        """A new solution of objective ``value`` (ignored unless finite and better than the last)."""
        if value is None or not math.isfinite(value) or (self.best is not None and value >= self.best):
            return
        self.best = float(value)
        self._note_bound(bound)
        self._fire("incumbent", self.best, self.best_bound, message)

    def bound(self, value: float | None, message: str = "bound improved") -> None:
        """A proven lower bound ``value`` (fired when it rises, at most every ``bound_interval`` seconds)."""
        if not self._note_bound(value):
            return
        now = time.perf_counter()
        if now - self._last_bound_time < self.bound_interval:
            return
        self._last_bound_time = now
        self._fire("bound", self.best, self.best_bound, message)

    def _note_bound(self, value: float | None) -> bool:
        """Keep ``value`` if it is a finite bound above the best one; True if it was kept."""
        if value is None or not math.isfinite(value) or abs(value) >= 1e19:
            return False
        if self.best_bound is not None and value <= self.best_bound:
            return False
        self.best_bound = float(value)
        return True

    def end(self, outcome: Any) -> Any:
        """The solver ended with ``outcome`` (a BackendResult): its objective and bound; returns ``outcome``."""
        objective = getattr(outcome, "objective", None)
        bound = getattr(outcome, "best_bound", None)
        status = getattr(getattr(outcome, "status", None), "value", "")
        self._fire("end", objective, bound if bound is not None and math.isfinite(bound) else None,
                   f"ended {status}" if status else "ended")
        return outcome


def fires_start_and_end(solve: Callable[..., Any]) -> Callable[..., Any]:
    """Decorate a backend's ``solve(self, model, options)`` to fire ``start`` before it and ``end`` with its result.

    For a backend whose solver reports nothing while it runs (a QP solver, a
    modelling layer): with it the backend may declare ``Capabilities.progress``.
    """

    @functools.wraps(solve)
    def solve_reporting(self: Any, model: Any, options: Any) -> Any:
        progress = ProgressReporter(getattr(options, "on_progress", None), getattr(self, "name", ""))
        progress.start()
        return progress.end(solve(self, model, options))

    return solve_reporting


def report_stage(solver: Any, **stage: Any) -> None:
    """Tell ``solver`` (the Planner a strategy is handed) what the strategy is doing, for its progress events.

    Keywords: ``window``, ``n_windows``, ``round`` (ints, None to clear) and
    ``phase`` (words).  Only the keywords given change.  A solver without
    ``report_stage`` (a test double) is left alone, so a strategy may always call this.
    """
    method = getattr(solver, "report_stage", None)
    if callable(method):
        method(**stage)


STAGE_KEYS = ("window", "n_windows", "round", "phase")


class ProgressRelay:
    """The Planner's side: hands the backends' events on with the stage and the whole solve's clock.

    Calls every callback in order; the first exception one raises stops
    the relay and is raised again by :meth:`raise_pending` (the Planner calls
    it when the backend returns), so a broken display never fails inside a
    solver's callback and is never hidden either.
    """

    def __init__(self, callbacks: list[ProgressCallback]) -> None:
        self.callbacks = callbacks
        self.start_time = time.perf_counter()
        self.stage: dict[str, Any] = dict.fromkeys(STAGE_KEYS)
        self.error: BaseException | None = None
        self._last_elapsed = 0.0

    @property
    def active(self) -> bool:
        """True while there is a callback and none has failed."""
        return bool(self.callbacks) and self.error is None

    def restart(self) -> None:
        """The clock starts again and the stage is cleared (a new solve)."""
        self.start_time = time.perf_counter()
        self.stage = dict.fromkeys(STAGE_KEYS)
        self._last_elapsed = 0.0

    def set_stage(self, **stage: Any) -> None:
        """Change the given keys of the stage (see :func:`report_stage`)."""
        unknown = sorted(set(stage) - set(STAGE_KEYS))
        if unknown:
            raise TypeError(f"report_stage: unknown keyword(s) {', '.join(unknown)}; known: {', '.join(STAGE_KEYS)}")
        self.stage.update(stage)

    def emit(self, event: Progress) -> None:
        """Relay ``event`` (a backend's or the Planner's) with the stage and the solve's elapsed seconds."""
        if not self.active:
            return
        elapsed = max(self._last_elapsed, time.perf_counter() - self.start_time)
        self._last_elapsed = elapsed
        phase = self.stage["phase"]
        message = event.message if not phase else (f"{phase}: {event.message}" if event.message else phase)
        relayed = dataclasses.replace(event, elapsed=elapsed, window=self.stage["window"],
                                      n_windows=self.stage["n_windows"], round=self.stage["round"], message=message)
        for callback in self.callbacks:
            try:
                callback(relayed)
            except Exception as exc:  # noqa: BLE001 -- raised again by raise_pending, outside the solver
                self.error = exc
                return

    def planner_event(self, kind: str, incumbent: float | None = None, bound: float | None = None,
                      message: str = "") -> None:
        """Fire one of the Planner's own events (``solve_start``, ``window_start``, ``window_end``, ``solve_end``)."""
        self.emit(Progress(kind, 0.0, incumbent, bound, progress_gap(incumbent, bound), message=message,
                           source="planner"))

    def raise_pending(self) -> None:
        """Raise the exception a callback raised, if any (once)."""
        if self.error is not None:
            error, self.error = self.error, None
            raise error
