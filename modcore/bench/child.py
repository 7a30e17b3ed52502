"""One bench run in its own process: ``python -m modcore.bench.child`` (a cell as JSON on stdin).

A native crash of a solver (SCIP was seen to corrupt the heap inside Ipopt)
takes only this process down; the sweep records it and goes on.  Messages to
the parent are JSON lines on the process's original stdout; the solvers'
own output (C code writing to fd 1) is sent to stderr, so it cannot garble
them.  Messages: ``{"event": "heartbeat", "elapsed": s}``
every :data:`HEARTBEAT_SECONDS` while Python runs (a solver that holds the
GIL silences it: the parent keeps its own clock), ``{"event": "phase", ...}``
as each window starts, ``{"event": "window", ...}`` after each
window of a sliced solve (its status and objective: the incumbent so far),
``{"event": "progress", ...}`` for each of the Planner's progress events (a
row of the store's ``progress`` table, :func:`modcore.bench.store.progress_row`),
and finally ``{"event": "record", "record": {...}}``.
"""

from __future__ import annotations

import importlib
import io
import json
import os
import sys
import threading
import time
import traceback
import zlib
from typing import Any, Callable

from modcore.backend import BackendResult
from modcore.bench.machine import machine_info
from modcore.bench.matrix import Cell, load_cell_scene
from modcore.bench.store import progress_row
from modcore.planner import Planner
from modcore.result import Result
from modcore.scene import Scene
from modcore.scenegen import scene_to_toml

HEARTBEAT_SECONDS = 2.0


class _Messenger:
    """Writes JSON lines to a file descriptor, from any thread."""

    def __init__(self, fd: int) -> None:
        self.stream = io.open(fd, "w", encoding="utf-8", buffering=1)
        self.lock = threading.Lock()

    def send(self, message: dict[str, Any]) -> None:
        text = json.dumps(message, default=_json_default)
        with self.lock:
            self.stream.write(text + "\n")
            self.stream.flush()


def _json_default(value: Any) -> Any:
    if hasattr(value, "item"):
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


def run_cell(cell_data: dict[str, Any], send: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    """Solve one cell in this process; return its record (see :mod:`modcore.bench.store`)."""
    cell = Cell.from_dict(cell_data)
    state: dict[str, Any] = {"phase": "loading", "started": time.perf_counter()}
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(HEARTBEAT_SECONDS):
            send({"event": "heartbeat", "elapsed": time.perf_counter() - state["started"]})

    threading.Thread(target=beat, daemon=True).start()
    try:
        scene = load_cell_scene(cell)
        config = cell.solve_config()
        planner = Planner(config)
        reporter = _WindowReporter(config.slices, state, send)
        planner.add_window_listener(reporter.finished, before=reporter.started)
        planner.add_progress_listener(lambda event: send({"event": "progress", **progress_row(event)}))
        for module in type(planner.backend).requires_modules:  # import the solver before the clock starts
            importlib.import_module(module)
        state["phase"] = "solving"
        cpu0, wall0 = time.process_time(), time.perf_counter()
        result = planner.solve(scene)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    finally:
        stop.set()
    return {
        "status": result.status.value,
        "robot_model": scene.robot.model,
        "objective": result.objective,
        "J_r": result.J_r,
        "J_o": result.J_o,
        "mip_gap": result.mip_gap,
        "best_bound": result.best_bound,
        "solve_seconds": result.solve_seconds,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "variables": reporter.model_size.get("variables"),
        "binaries": reporter.model_size.get("binaries"),
        "rows": reporter.model_size.get("rows"),
        "moved": len(result.moved_obstacles(threshold=0.01)) if result.has_solution else None,
        "displacement": _total_displacement(result) if result.has_solution else None,
        "nodes": result.extra.get("nodes"),
        **anytime_fields(result),
        "verified": result.verification.get("ok") if result.verification else None,
        "build_seconds": result.model.get("build_seconds"),
        "message": result.message,
        "machine": machine_info(cell.backend),
        "scene_toml": scene_to_toml(scene),
        "result": zlib.compress(result.to_json(indent=None).encode()).hex(),
    }


ANYTIME_FIELDS = ("root_bound", "first_incumbent_seconds", "first_incumbent_objective", "incumbents")
"""The anytime fields of a record: :class:`~modcore.backend.BackendResult`'s, of the solve that gave the answer."""


def anytime_fields(result: Result) -> dict[str, Any]:
    """The answer's anytime fields (the planner's copy of the typed BackendResult fields; None when unknown)."""
    anytime = result.extra.get("anytime") or {}
    return {name: anytime.get(name) for name in ANYTIME_FIELDS}


def _total_displacement(result: Any) -> float:
    """Sum over obstacles of the distance each ends from where it started (x, y)."""
    return float(sum((d[0] ** 2 + d[1] ** 2) ** 0.5 for d in result.displacements.values()))


class _WindowReporter:
    """Reports each window's start and outcome to the parent and keeps the largest window's model size.

    Its :meth:`started` and :meth:`finished` are the Planner's window
    listeners (:meth:`~modcore.planner.Planner.add_window_listener`).
    """

    def __init__(self, slices: int, state: dict[str, Any], send: Callable[[dict[str, Any]], None]) -> None:
        self.slices, self.state, self.send, self.windows = slices, state, send, 0
        self.model_size: dict[str, Any] = {}

    def started(self, scene: Scene) -> None:
        """Count the window and send its phase (``solving window k/m`` or ``exact solve``)."""
        self.windows += 1
        k, m = self.windows, self.slices
        self.state["phase"] = (f"solving window {k}/{m}" if k <= m else f"solving window {k}") \
            if m > 1 or k > 1 else "exact solve"
        self.send({"event": "phase", "phase": self.state["phase"]})

    def finished(self, scene: Scene, result: Result, outcome: BackendResult) -> None:
        """Keep the model size of the window with most binaries; send the window's status and objective."""
        if (result.model.get("binaries") or -1) > (self.model_size.get("binaries") or -1):
            self.model_size = {k: result.model.get(k) for k in ("variables", "binaries", "rows")}
        self.send({"event": "window", "index": self.windows, "of": self.slices, "status": result.status.value,
                   "objective": result.objective, "best_bound": result.best_bound,
                   "seconds": result.solve_seconds})


def main() -> int:
    """Read a cell from stdin, run it, write the record to the original stdout."""
    out_fd = os.dup(1)
    os.dup2(2, 1)  # native solver output goes to stderr from now on
    sys.stdout = sys.stderr
    messenger = _Messenger(out_fd)
    try:
        cell = json.loads(sys.stdin.read())
        record = run_cell(cell, messenger.send)
    except BaseException as exc:  # noqa: BLE001 - every failure becomes an 'error' record
        messenger.send({"event": "record", "record": {
            "status": "error", "message": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=8)}})
        return 1
    messenger.send({"event": "record", "record": record})
    return 0


if __name__ == "__main__":
    sys.exit(main())
