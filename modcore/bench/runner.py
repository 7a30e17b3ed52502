"""Running a bench matrix: every run in a child process, locally or on a Dask cluster.

:func:`run_isolated` runs one cell as ``python -m modcore.bench.child`` and
waits for it with a timeout (``Cell.kill_timeout``: time limit x 1.5 + 30 s
unless the matrix says): a hung child is killed and recorded ``killed``, a
child that dies (a native solver crash) ``crashed``, with its exit signal and
the tail of its stderr; the sweep goes on either way.  CPU time is the child's
own (``time.process_time`` around the solve), or its rusage when it died.

:func:`run_matrix` runs the cells not yet finished in the store, on a local
pool of ``workers`` child processes (default 1: the solvers are
single-threaded) or, with ``dask_address``, on an existing Dask cluster
(``pip install modcore[dask]``), where each Dask task again runs its cell in
a child process.  Progress (runs done / total, the running cells, their
elapsed time and the last window's incumbent) goes to ``progress``.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence, TextIO

from modcore.bench.matrix import Cell
from modcore.bench.store import FINISHED, Store, _now
from modcore.errors import ConfigError

STDERR_TAIL = 2000
"""Characters of a failed child's stderr kept in its record's message."""

POLL_SECONDS = 0.2

DASK_CONNECT_SECONDS = 20.0
"""How long ``--dask ADDRESS`` waits for the scheduler before giving up."""

_LIVE: set[subprocess.Popen] = set()  # type: ignore[type-arg]
"""Child processes running now (killed on Ctrl-C)."""
_LIVE_LOCK = threading.Lock()
_STOPPING = threading.Event()
"""Set when a sweep is being stopped (a signal): a child started in that moment is killed at once."""

CHILD_COMMAND: tuple[str, ...] = (sys.executable, "-m", "modcore.bench.child")
"""The command that runs one cell (a cell as JSON on its stdin)."""


def run_isolated(cell_data: dict[str, Any], on_message: Callable[[dict[str, Any]], None] | None = None,
                 command: Sequence[str] | None = None) -> dict[str, Any]:
    """Run one cell (``Cell.to_dict()``) in a child process; return its record, whatever happens.

    ``on_message`` receives the child's heartbeat, window and progress messages as they
    come; the progress rows are also the record's ``"progress"`` (kept for a killed or crashed run too).  Safe to call from threads and from Dask workers (it uses
    ``subprocess``, not ``multiprocessing``, so a daemonic worker may call it).
    ``command`` replaces :data:`CHILD_COMMAND`.
    """
    cell = Cell.from_dict(cell_data)
    timeout = cell.kill_timeout()
    started = time.perf_counter()
    with tempfile.TemporaryFile(mode="w+b") as errors:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen(
            list(command or CHILD_COMMAND),
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=errors, env=env, start_new_session=True,
        )
        with _LIVE_LOCK:
            _LIVE.add(proc)
            if _STOPPING.is_set():  # the sweep is stopping: no orphan from a child started just now
                _kill_group(proc)
        record: dict[str, Any] | None = None
        progress: list[dict[str, Any]] = []

        def read() -> None:
            nonlocal record
            assert proc.stdout is not None
            for line in proc.stdout:
                try:
                    message = json.loads(line)
                except ValueError:
                    continue
                if message.get("event") == "record":
                    record = message["record"]
                    continue
                if message.get("event") == "progress":
                    progress.append({k: v for k, v in message.items() if k != "event"})
                if on_message is not None:
                    on_message(message)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        assert proc.stdin is not None
        try:
            proc.stdin.write(json.dumps(cell_data).encode())
            proc.stdin.close()
        except BrokenPipeError:
            pass
        killed = False
        rusage = None
        while True:
            pid, wait_status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                proc.returncode = os.waitstatus_to_exitcode(wait_status)
                rusage = usage
                break
            if timeout is not None and time.perf_counter() - started > timeout:
                _kill_group(proc)
                killed = True
                _, wait_status, rusage = os.wait4(proc.pid, 0)
                proc.returncode = os.waitstatus_to_exitcode(wait_status)
                break
            time.sleep(POLL_SECONDS)
        with _LIVE_LOCK:
            _LIVE.discard(proc)
        reader.join(timeout=5.0)
        elapsed = time.perf_counter() - started
        cpu = None if rusage is None else rusage.ru_utime + rusage.ru_stime
        if record is not None and not killed:
            record.setdefault("elapsed_seconds", elapsed)
            record.setdefault("progress", progress)
            return record
        errors.seek(0)
        tail = errors.read().decode("utf-8", "replace")[-STDERR_TAIL:].strip()
    if killed:
        status, message = "killed", f"killed after {elapsed:.0f} s (timeout {timeout:.0f} s)"
    else:
        code = proc.returncode
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        status, message = "crashed", f"the run's process died ({how}) without a result"
    if tail:
        message += "; stderr: " + tail.replace("\n", " | ")[-STDERR_TAIL:]
    return {"status": status, "message": message, "wall_seconds": elapsed, "cpu_seconds": cpu,
            "elapsed_seconds": elapsed, "progress": progress}


def _kill_group(proc: subprocess.Popen) -> None:  # type: ignore[type-arg]
    """Kill the child and anything it started (it leads its own session, so its group id is its pid)."""
    try:
        os.killpg(proc.pid, 9)
    except (ProcessLookupError, PermissionError):
        proc.kill()


# ---- progress -----------------------------------------------------------------------------


@dataclass
class _Running:
    cell: Cell
    started: float
    phase: str = "running"
    incumbent: str = ""


@dataclass
class Progress:
    """Runs done of total, the running cells and their state; prints to ``stream``."""

    total: int
    stream: TextIO | None = None
    interval: float = 10.0
    done: int = 0
    failed: int = 0
    running: dict[str, _Running] = field(default_factory=dict)
    _last: float = 0.0

    def start(self, cell: Cell, verb: str = "start") -> None:
        self.running[cell.key] = _Running(cell, time.perf_counter())
        self._line(f"{verb} {cell.label()}")

    def message(self, cell: Cell, message: dict[str, Any]) -> None:
        run = self.running.get(cell.key)
        if run is None:
            return
        if message.get("event") in ("heartbeat", "phase"):
            run.phase = message.get("phase", run.phase)
        elif message.get("event") == "progress" and message.get("kind") in ("incumbent", "bound"):
            where = (f"window {message['window']}/{message.get('n_windows')} " if message.get("window") else "") \
                + (f"round {message['round']} " if message.get("round") else "")
            inc, bound, gap = message.get("incumbent"), message.get("bound"), message.get("gap")
            run.incumbent = (where + (f"J {inc:.5g}" if inc is not None else "no incumbent")
                             + (f", bound {bound:.5g}" if bound is not None else "")
                             + (f", gap {100 * gap:.2f} %" if gap is not None else "") + f" at {message['seconds']:.1f} s")
        elif message.get("event") == "window":
            obj = message.get("objective")
            bound = message.get("best_bound")
            count = f"/{message['of']}" if message["index"] <= message["of"] else ""
            run.incumbent = (f"window {message['index']}{count} {message['status']}"
                             + (f", J {obj:.5g}" if obj is not None else "")
                             + (f", bound {bound:.5g}" if bound is not None else ""))
        self.message_tick()

    def message_tick(self) -> None:
        """Print the running cells' state if ``interval`` seconds passed since the last line."""
        if time.perf_counter() - self._last >= self.interval:
            self._status_line()

    def finish(self, cell: Cell, record: dict[str, Any]) -> None:
        self.running.pop(cell.key, None)
        self.done += 1
        status = record.get("status")
        if status not in FINISHED:
            self.failed += 1
        obj = record.get("objective")
        gap = record.get("mip_gap")
        seconds = record.get("cpu_seconds") or record.get("wall_seconds") or 0.0
        detail = (f"J {obj:.6g}" if obj is not None else "no solution") + (f", gap {gap:.3g}" if gap is not None else "")
        text = f"done  {cell.label()}: {status}, {detail}, {seconds:.1f} s CPU"
        if status not in FINISHED:
            text += f" ({(record.get('message') or '')[:160]})"
        self._line(text)

    def skip(self, cells: Sequence[Cell]) -> None:
        if cells:
            self._line(f"skipping {len(cells)} finished run(s) already in the store", counter=False)

    def _line(self, text: str, counter: bool = True) -> None:
        if self.stream is None:
            return
        prefix = f"[{self.done}/{self.total}] " if counter else ""
        print(prefix + text, file=self.stream, flush=True)
        self._last = time.perf_counter()

    def _status_line(self) -> None:
        now = time.perf_counter()
        parts = []
        for run in self.running.values():
            part = f"{run.cell.label()}: {now - run.started:.0f} s, {run.phase}"
            if run.incumbent:
                part += f" (last {run.incumbent})"
            parts.append(part)
        if parts:
            self._line("running " + "; ".join(parts))


# ---- sweeps -------------------------------------------------------------------------------


@dataclass
class SweepOutcome:
    """What a sweep did: cells run, skipped, and their store row ids."""

    ran: list[Cell] = field(default_factory=list)
    skipped: list[Cell] = field(default_factory=list)
    row_ids: list[int] = field(default_factory=list)
    failed: int = 0


def pending_cells(cells: Sequence[Cell], store: Store, rerun: bool = False) -> tuple[list[Cell], list[Cell]]:
    """Cells still to run and cells already finished in ``store`` (``rerun``: run all again)."""
    if rerun:
        return list(cells), []
    finished = store.finished_keys()
    return [c for c in cells if c.key not in finished], [c for c in cells if c.key in finished]


def run_matrix(
    cells: Sequence[Cell],
    store: Store,
    workers: int = 1,
    dask_address: str | None = None,
    progress: TextIO | None = None,
    rerun: bool = False,
    sweep: str = "",
    dask_client: Any = None,
) -> SweepOutcome:
    """Run the cells not yet finished in ``store`` and append every run to it."""
    todo, skipped = pending_cells(cells, store, rerun)
    outcome = SweepOutcome(skipped=skipped)
    tracker = Progress(total=len(todo), stream=progress)
    tracker.skip(skipped)
    if not todo:
        return outcome
    sweep = sweep or _now()
    _STOPPING.clear()
    if dask_address is not None or dask_client is not None:
        _run_dask(todo, store, tracker, outcome, sweep, dask_address, dask_client)
    else:
        _run_local(todo, store, tracker, outcome, sweep, workers)
    outcome.failed = tracker.failed
    return outcome


def run_cells(cells: Sequence[Cell], store_path: str | os.PathLike[str] | None = None, workers: int = 1,
              progress: TextIO | None = sys.stderr, rerun: bool = False, sweep: str = "") -> list[dict[str, Any]]:
    """Run the cells (those not finished in the store) and return each cell's latest stored row, in order.

    The front-end of the scripts under ``benchmarks/``: one runner, one
    child protocol, one store (``store_path``; a temporary one when None, so
    nothing is kept but what the caller writes).
    """
    with tempfile.TemporaryDirectory() as folder:
        with Store(store_path if store_path is not None else os.path.join(folder, "runs.sqlite")) as store:
            run_matrix(cells, store, workers=workers, progress=progress, rerun=rerun, sweep=sweep)
            return latest_rows(store.rows(), cells)


def latest_rows(rows: Sequence[dict[str, Any]], cells: Sequence[Cell]) -> list[dict[str, Any]]:
    """The last row of each cell (rows in insertion order), in the cells' order; cells without a row are left out."""
    last = {row["cell_key"]: row for row in rows}
    return [last[c.key] for c in cells if c.key in last]


def _record(store: Store, cell: Cell, record: dict[str, Any], tracker: Progress, outcome: SweepOutcome,
            sweep: str, started_at: str) -> None:
    outcome.row_ids.append(store.add(cell, record, sweep=sweep, started_at=started_at))
    outcome.ran.append(cell)
    tracker.finish(cell, record)


def _run_local(todo: Sequence[Cell], store: Store, tracker: Progress, outcome: SweepOutcome, sweep: str,
               workers: int) -> None:
    """A pool of ``workers`` threads, each waiting on one child process at a time."""
    events: queue.Queue[tuple[str, Cell, Any]] = queue.Queue()
    started_at: dict[str, str] = {}

    def job(cell: Cell) -> None:
        events.put(("start", cell, None))
        try:
            record = run_isolated(cell.to_dict(), lambda message: events.put(("message", cell, message)))
        except Exception as exc:  # noqa: BLE001 - a failure to even start the child is recorded too
            record = {"status": "error", "message": f"could not run the child process: {type(exc).__name__}: {exc}"}
        events.put(("done", cell, record))

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="modcore-bench")
    for cell in todo:
        pool.submit(job, cell)
    remaining = len(todo)
    try:
        while remaining:
            try:
                kind, cell, payload = events.get(timeout=1.0)
            except queue.Empty:
                tracker.message_tick()
                continue
            if kind == "start":
                started_at[cell.key] = _now()
                tracker.start(cell)
            elif kind == "message":
                tracker.message(cell, payload)
            else:
                remaining -= 1
                _record(store, cell, payload, tracker, outcome, sweep, started_at.get(cell.key, _now()))
    except BaseException:  # Ctrl-C, SIGTERM: stop what runs, start nothing more; finished runs are stored
        pool.shutdown(wait=False, cancel_futures=True)
        with _LIVE_LOCK:
            _STOPPING.set()
            for proc in list(_LIVE):
                _kill_group(proc)
        raise
    pool.shutdown(wait=True)


def _run_dask(todo: Sequence[Cell], store: Store, tracker: Progress, outcome: SweepOutcome, sweep: str,
              address: str | None, client: Any) -> None:
    """Submit every cell to a Dask cluster; record runs as they complete."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ConfigError("bench --dask needs dask.distributed; install it with: pip install 'modcore[dask]'") from None
    own = client is None
    if own:
        try:
            client = Client(address, timeout=DASK_CONNECT_SECONDS)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"bench --dask {address}: cannot reach the scheduler: {exc}") from None
    try:
        futures = {}
        for cell in todo:
            future = client.submit(run_isolated, cell.to_dict(), pure=False, key=f"modcore-bench-{cell.key}-{time.time_ns()}")
            futures[future] = (cell, _now())
            tracker.start(cell, verb="submit")
        for future in as_completed(list(futures)):
            cell, started = futures[future]
            try:
                record = future.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker is a failed run, not a failed sweep
                record = {"status": "error", "message": f"dask task failed: {type(exc).__name__}: {exc}"}
            _record(store, cell, record, tracker, outcome, sweep, started)
    finally:
        if own:
            client.close()
