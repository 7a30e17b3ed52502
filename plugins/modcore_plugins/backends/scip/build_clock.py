"""A stop for the SCIP backend's model build: its time limit and SIGINT/SIGTERM checked every few hundred items.

Writing a large model into SCIP through pyscipopt is slow Python (GRID-25 at
horizon 1000: 259,000 variables and 206,000 rows took about 15 s, under
load), and SCIP's own time limit only starts with ``optimize``.  The build
loops iterate through :meth:`BuildClock.counted`, which every
:data:`CHECK_EVERY` items raises :class:`BuildStopped` once the solve's
deadline has passed or a stop was requested (:func:`modcore.interrupt.requested`);
the backend then returns ``no_solution`` without starting SCIP.
"""

from __future__ import annotations

import time
from typing import Iterable, Iterator, TypeVar

from modcore import interrupt

__all__ = ["CHECK_EVERY", "BuildClock", "BuildStopped"]

CHECK_EVERY = 256
"""Items (variables, rows, squares) written between two checks: well under 10 ms of pyscipopt calls."""

T = TypeVar("T")


class BuildStopped(Exception):
    """The build was stopped: ``reason`` is ``"time_limit"`` or ``"interrupted"``; ``where`` names the loop."""

    def __init__(self, reason: str, where: str, seconds: float) -> None:
        super().__init__(f"{reason} in {where} after {seconds:.2f} s")
        self.reason = reason
        self.where = where
        self.seconds = seconds


class BuildClock:
    """Checks the deadline (``time.perf_counter()`` seconds; None: none) and the stop flag while a model is written."""

    def __init__(self, deadline: float | None, start: float | None = None, signals: bool = True) -> None:
        self.deadline = deadline
        self.start = time.perf_counter() if start is None else start
        self.signals = signals
        self.items = 0

    def check(self, where: str) -> None:
        """Raise :class:`BuildStopped` if a stop was requested or the deadline has passed."""
        if self.signals and interrupt.requested():
            raise BuildStopped("interrupted", where, time.perf_counter() - self.start)
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise BuildStopped("time_limit", where, time.perf_counter() - self.start)

    def counted(self, items: Iterable[T], where: str) -> Iterator[T]:
        """Yield ``items``, checking (:meth:`check`) before the first and every :data:`CHECK_EVERY` after."""
        for count, item in enumerate(items):
            if count % CHECK_EVERY == 0:
                self.check(where)
            self.items += 1
            yield item


UNLIMITED = BuildClock(None, signals=False)
"""A clock that never stops (a build method called outside ``ScipBackend.solve``, which catches the stop)."""
