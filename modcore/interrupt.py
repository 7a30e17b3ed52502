"""SIGINT and SIGTERM as a request to stop: a flag the strategies read, and a stop asked of the running backend.

``with handle_signals():`` (``modcore solve``, ``modcore bench``) replaces
Python's handlers of SIGINT and SIGTERM.  A signal then sets the flag
(:func:`requested`) and calls every stop registered with :func:`stoppable`
(CP-SAT's ``StopSearch``; SCIP's event handler reads :func:`requested` and
calls ``interruptSolve`` itself, in the solving thread).  The Planner starts
no new window once the flag is set, so any strategy returns at once with the
best verified result it has; the command writes it and exits with
:func:`exit_code` (128 + the signal: 130 for SIGINT, 143 for SIGTERM).

A backend blocked in native code while holding the GIL runs no Python
handler; the C-level handler still writes the signal to a wakeup pipe, and a
watcher thread calls the stops as soon as the GIL is free (CP-SAT's solve
releases it).  With ``raise_interrupt=True`` (the bench's sweep loop) the
handler also raises :class:`Interrupted` in the main thread, so a loop that
waits on children unwinds and kills them.  A second signal more than
:data:`FORCE_AFTER_SECONDS` after the first raises :class:`Interrupted` too:
a stop that did not take is not waited on forever.
"""

from __future__ import annotations

import contextlib
import mmap
import os
import select
import signal
import struct
import threading
import time
from typing import Callable, Iterator

__all__ = ["FORCE_AFTER_SECONDS", "Interrupted", "exit_code", "handle_signals", "handling", "native_sigint",
           "overran", "request", "requested", "reset", "signal_name", "stoppable"]

HANDLED = (signal.SIGINT, signal.SIGTERM)
"""The signals that ask a solve to stop."""

FORCE_AFTER_SECONDS = 5.0
"""A second signal this long after the first raises :class:`Interrupted` (the stop did not take)."""


class Interrupted(KeyboardInterrupt):
    """Raised where a signal must unwind the main thread (the bench, a forced second signal)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_lock = threading.RLock()
_signum: int | None = None
_first_at: float | None = None
_stops: list[Callable[[], None]] = []
_handling = 0


def handling() -> bool:
    """True inside :func:`handle_signals`: the signals are ours (a backend turns its own Ctrl-C handler off)."""
    return _handling > 0


def requested() -> bool:
    """True once SIGINT or SIGTERM arrived (or :func:`request` was called) since the last :func:`reset`."""
    return _signum is not None


def signal_name() -> str | None:
    """``"SIGINT"`` or ``"SIGTERM"``: the signal that asked to stop (None: none)."""
    return None if _signum is None else signal.Signals(_signum).name


def exit_code() -> int | None:
    """The documented exit code of a stopped command: 128 + the signal (130 SIGINT, 143 SIGTERM); None: not stopped."""
    return None if _signum is None else 128 + _signum


def request(signum: int = signal.SIGINT) -> None:
    """Ask the running solve to stop, as the signal ``signum`` does: set the flag, call every registered stop."""
    global _signum, _first_at
    with _lock:
        if _signum is None:
            _signum, _first_at = int(signum), time.monotonic()
        elif signum == signal.SIGTERM:  # a SIGTERM relayed as SIGINT to a native solver is still a SIGTERM
            _signum = int(signum)
        stops = list(_stops)
    for stop in stops:
        try:
            stop()
        except Exception:  # noqa: BLE001 -- a stop that fails must not hide the request
            pass


def reset() -> None:
    """Clear the flag (a new command, or a test)."""
    global _signum, _first_at
    with _lock:
        _signum, _first_at = None, None


@contextlib.contextmanager
def stoppable(stop: Callable[[], None]) -> Iterator[None]:
    """Call ``stop()`` (from any thread) when a stop is requested while the block runs; at once if it already was."""
    with _lock:
        _stops.append(stop)
        already = _signum is not None
    try:
        if already:
            stop()
        yield
    finally:
        with _lock:
            if stop in _stops:
                _stops.remove(stop)


_native = mmap.mmap(-1, 16)
"""Shared with the relay: byte 0 is 1 while a native solver with its own SIGINT handler runs
(:func:`native_sigint`), byte 1 is 1 once the relay stopped it at its deadline, bytes 8-16 the
deadline (``time.monotonic()``, the same clock in both processes; 0: none)."""

OVERRUN_GRACE_SECONDS = 1.0
"""A native solver still running this long past its deadline is stopped by the relay (its own limit did not)."""


@contextlib.contextmanager
def native_sigint(silence_stdout: bool = True, seconds: float | None = None) -> Iterator[None]:
    """Mark a solver that stops on SIGINT by its own handler (SCIP's ``misc/catchctrlc``) as running.

    The main thread may be held in native code then (pyscipopt keeps the GIL),
    where no Python handler runs; the relay process turns a SIGTERM into a
    SIGINT for the solver's handler, which stops it, sub-SCIPs included.
    ``silence_stdout``: file descriptor 1 goes to /dev/null meanwhile (SCIP's
    handler prints "pressed CTRL-C" there; C stdio is flushed before it is
    restored).  ``seconds``: the solver's time limit; still running
    :data:`OVERRUN_GRACE_SECONDS` after it, the relay stops it as a signal
    would (:func:`overran` then says so: a time limit, not a user's stop).
    Outside :func:`handle_signals` nothing is done.
    """
    if not handling():
        yield
        return
    saved = None
    if silence_stdout:
        import sys

        with contextlib.suppress(Exception):
            sys.stdout.flush()
        saved = os.dup(1)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
    _native[1] = 0
    deadline = 0.0 if seconds is None else time.monotonic() + seconds + OVERRUN_GRACE_SECONDS
    _native[8:16] = struct.pack("d", deadline)
    _native[0] = 1
    try:
        yield
    finally:
        _native[0] = 0
        _native[2] = 0
        _native[8:16] = struct.pack("d", 0.0)
        if saved is not None:
            import ctypes

            with contextlib.suppress(Exception):
                ctypes.CDLL(None).fflush(None)
            os.dup2(saved, 1)
            os.close(saved)


def overran() -> bool:
    """True when the relay stopped the last :func:`native_sigint` solver at its deadline (not a signal)."""
    return bool(_native[1])


def _start_relay(wake_read: int, wake_write: int, out_fd: int) -> int:
    """Fork the relay: it passes each signal byte on to ``out_fd``, and SIGTERM as SIGINT to a native solver."""
    parent = os.getpid()
    pid = os.fork()
    if pid:
        return pid
    try:  # the relay: no Python objects shared but the pipes and the byte; it ends when the parent closes
        for sig in HANDLED:
            signal.signal(sig, signal.SIG_IGN)
        os.close(wake_write)
        skip_sigint = False  # the SIGINT the relay sent itself comes back here: not passed on to the watcher
        while True:
            ready, _, _ = select.select([wake_read], [], [], 0.1)
            if not ready:
                deadline = struct.unpack("d", _native[8:16])[0]
                if _native[0] and deadline and not _native[1] and time.monotonic() > deadline:
                    _native[1] = _native[2] = 1  # byte 2: the next SIGINT is the relay's, not a user's
                    skip_sigint = True
                    os.kill(parent, signal.SIGINT)
                continue
            data = os.read(wake_read, 64)
            if not data:
                break
            if skip_sigint and signal.SIGINT in data:
                skip_sigint = False
                data = data.replace(bytes([signal.SIGINT]), b"", 1)
            for byte in data:
                if byte == signal.SIGTERM and _native[0]:
                    os.kill(parent, signal.SIGINT)
            with contextlib.suppress(OSError):
                os.write(out_fd, data)
    finally:
        os._exit(0)


@contextlib.contextmanager
def handle_signals(raise_interrupt: bool = False) -> Iterator[None]:
    """SIGINT and SIGTERM request a stop while the block runs (main thread only; elsewhere a no-op).

    ``raise_interrupt``: the handler also raises :class:`Interrupted` in the
    main thread (for a loop that must unwind to clean up, like the bench's).
    The previous handlers and wakeup fd are restored on exit; the flag stays
    set for the caller to read (:func:`exit_code`).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    reset()

    def handler(signum: int, frame: object) -> None:
        if signum == signal.SIGINT and _native[2]:  # the relay's overrun stop reached Python: not a user's stop
            _native[2] = 0
            return
        forced = _signum is not None and _first_at is not None and time.monotonic() - _first_at > FORCE_AFTER_SECONDS
        request(signum)
        if raise_interrupt or forced:
            raise Interrupted(signum)

    previous = {sig: signal.signal(sig, handler) for sig in HANDLED}
    wake_read, wake_write = os.pipe()  # the C-level handler writes each signal here
    read_fd, write_fd = os.pipe()  # the relay process passes it on here, to the watcher thread
    os.set_blocking(wake_write, False)
    relay = _start_relay(wake_read, wake_write, write_fd)
    os.close(wake_read)
    old_wakeup = signal.set_wakeup_fd(wake_write, warn_on_full_buffer=False)
    closing = threading.Event()

    def watch() -> None:  # the C-level handler writes each signal here, even while the main thread is in C
        while True:
            try:
                data = os.read(read_fd, 64)
            except OSError:
                return
            if closing.is_set() or not data:
                return
            for byte in data:
                if byte in HANDLED:
                    request(byte)

    watcher = threading.Thread(target=watch, name="modcore-signal-watch", daemon=True)
    watcher.start()
    global _handling
    _handling += 1
    try:
        yield
    finally:
        _handling -= 1
        closing.set()
        signal.set_wakeup_fd(old_wakeup)
        for sig, old in previous.items():
            signal.signal(sig, old)
        os.close(wake_write)  # the relay reads the end and exits
        os.close(write_fd)  # the watcher's read returns b"" and it ends
        watcher.join(timeout=1.0)
        os.close(read_fd)
        with contextlib.suppress(ChildProcessError, OSError):
            os.waitpid(relay, 0)
