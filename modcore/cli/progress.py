"""The progress ``modcore solve`` shows while it solves: one line updated in place, or plain lines.

On a terminal (stderr) one status line is rewritten as the solve moves:
elapsed seconds, the window or round the strategy is in, the incumbent,
the bound, the gap and what happened last.  Elsewhere (a pipe, a CI log)
plain lines are written: at most one a second for incumbents and bounds
(the latest is kept and told with the next line), one per strategy stage
and one as each window ends.  ``--quiet`` or ``--progress off``: nothing.
Both are fed by :class:`modcore.progress.Progress` events, the Planner's
``on_progress``.
"""

from __future__ import annotations

import shutil
import sys
import threading
import time
from typing import TextIO

from modcore.progress import Progress

__all__ = ["MODES", "PLAIN_PREFIX", "ProgressDisplay", "choose_mode"]

MODES = ("auto", "line", "plain", "off")
"""``--progress`` values: auto (line on a terminal, plain lines elsewhere), line, plain, off."""

PLAIN_PREFIX = "modcore progress:"
"""How every plain progress line starts (so a log reader can tell them from errors)."""

TICK_SECONDS = 0.5
"""The status line's clock is redrawn this often while the solver lets Python run."""


def choose_mode(requested: str, stream: TextIO, quiet: bool, verbose: bool) -> str:
    """``line``, ``plain`` or ``off`` for ``--progress requested`` on ``stream`` (auto: line on a terminal).

    ``--quiet`` turns it off; ``--verbose`` (the solver's log on stdout) makes auto plain, so the log is not overwritten.
    """
    if quiet or requested == "off":
        return "off"
    if requested != "auto":
        return requested
    is_terminal = hasattr(stream, "isatty") and stream.isatty()
    return "line" if is_terminal and not verbose else "plain"


class ProgressDisplay:
    """A progress callback drawing the status line (``mode="line"``) or writing plain lines (``"plain"``)."""

    def __init__(self, stream: TextIO | None = None, mode: str = "line", interval: float = 1.0) -> None:
        self.stream = stream or sys.stderr
        self.mode = mode
        self.interval = interval
        self.latest: Progress | None = None
        self._lock = threading.Lock()
        self._drawn = False
        self._last_line = -float("inf")
        self._pending: Progress | None = None
        self._stage: tuple[object, ...] | None = None
        self._clock: tuple[float, float] | None = None  # (perf_counter at the latest event, its elapsed)
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        if mode == "line":
            self._ticker = threading.Thread(target=self._tick, daemon=True)
            self._ticker.start()

    # ---- the callback ------------------------------------------------------------------
    def __call__(self, event: Progress) -> None:
        with self._lock:
            self.latest = event
            self._clock = (time.perf_counter(), event.elapsed)
            if self.mode == "line":
                self._draw(event)
            elif self.mode == "plain":
                self._plain(event)

    def close(self) -> None:
        """Stop the clock and clear the status line (the summary follows), or flush a pending plain line."""
        with self._lock:
            self._stop.set()
            if self.mode == "line" and self._drawn:
                self.stream.write("\r\x1b[K")
                self.stream.flush()
                self._drawn = False
            elif self.mode == "plain" and self._pending is not None:
                self._write_plain(self._pending)

    # ---- the status line ------------------------------------------------------------------
    def status_text(self, event: Progress, elapsed: float | None = None) -> str:
        """The status line's text for ``event`` (``elapsed`` overrides its clock)."""
        shown = event if elapsed is None else _with_elapsed(event, elapsed)
        return "modcore " + shown.describe().lstrip()

    def _draw(self, event: Progress, elapsed: float | None = None) -> None:
        width = shutil.get_terminal_size((100, 24)).columns - 1
        text = self.status_text(event, elapsed)
        if len(text) > width:
            text = text[: max(0, width - 1)] + "…"
        self.stream.write("\r" + text + "\x1b[K")
        self.stream.flush()
        self._drawn = True

    def _tick(self) -> None:
        while not self._stop.wait(TICK_SECONDS):
            with self._lock:
                if self._stop.is_set():  # closed while this tick waited for the lock: the line stays cleared
                    return
                if self.latest is not None and self._clock is not None and self.latest.kind != "solve_end":
                    since, elapsed = self._clock
                    self._draw(self.latest, elapsed + time.perf_counter() - since)

    # ---- plain lines ------------------------------------------------------------------
    def _plain(self, event: Progress) -> None:
        stage = (event.window, event.n_windows, event.round, event.message.split(":")[0] if ":" in event.message else None)
        if event.kind == "window_start":
            if stage != self._stage and any(part is not None for part in stage):
                self._stage = stage
                self._write_plain(event)
            return
        if event.kind == "window_end":
            self._pending = None
            self._write_plain(event)
            return
        if event.kind not in ("incumbent", "bound"):
            return
        if time.perf_counter() - self._last_line >= self.interval:
            self._pending = None
            self._write_plain(event)
        else:
            self._pending = event

    def _write_plain(self, event: Progress) -> None:
        self.stream.write(f"{PLAIN_PREFIX} {event.kind} " + event.describe().lstrip() + "\n")
        self.stream.flush()
        self._last_line = time.perf_counter()


def _with_elapsed(event: Progress, elapsed: float) -> Progress:
    import dataclasses

    return dataclasses.replace(event, elapsed=elapsed)
