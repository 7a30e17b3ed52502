"""SIGINT and SIGTERM stop ``modcore solve`` (m = 1, capped) and ``modcore bench`` (issue 16.3).

A real SCIP solve of SQUARE-36 (it runs past 60 s) is signalled 2 s after
SCIP's first progress line; it must exit within 2 s with 130/143 and a result
file that the verifier passes (or that says no plan was found), and the bench
must leave no child process behind.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from modcore.scene_io import load_scene
from modcore.verify_file import verify_file

ROOT = Path(__file__).resolve().parents[1]
SQUARE = ROOT / "examples" / "scenes" / "square.toml"
STOP_SECONDS = 2.0
"""The issue's bound on the time from the signal to the process's exit."""


def _signal_when_solving(command: list[str], signum: int, delay: float = 2.0) -> tuple[int, float, str]:
    """Run ``command``; ``delay`` s after its first progress line send ``signum``; (exit code, stop seconds, stderr)."""
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    lines: list[str] = []
    first = threading.Event()

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line)
            if "progress" in line or "start" in line:
                first.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert first.wait(60), "no progress line within 60 s: " + "".join(lines)
        time.sleep(delay)
        assert proc.poll() is None, "the solve ended before the signal: " + "".join(lines)
        sent = time.perf_counter()
        proc.send_signal(signum)
        code = proc.wait(30)
        stopped = time.perf_counter() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(5)
    return code, stopped, "".join(lines)


@pytest.mark.solver
@pytest.mark.parametrize("signum, strategy", [(signal.SIGINT, []), (signal.SIGTERM, []),
                                               (signal.SIGTERM, ["--slicing", "capped"])],
                         ids=["sigint-m1", "sigterm-m1", "sigterm-capped"])
def test_signal_stops_solve_with_a_verified_result(tmp_path: Path, signum: int, strategy: list[str]) -> None:
    out = tmp_path / "result.json"
    command = [sys.executable, "-m", "modcore.cli", "solve", str(SQUARE), "--time-limit", "60", "--json", str(out),
               "--progress", "plain", *strategy]
    code, stopped, stderr = _signal_when_solving(command, signum)
    assert code == 128 + signum, stderr
    assert stopped < STOP_SECONDS, f"stopped {stopped:.2f} s after the signal"
    assert "CTRL-C" not in stderr
    data = json.loads(out.read_text())
    assert data["extra"]["interrupted"] == signal.Signals(signum).name
    assert data["message"].startswith(f"stopped by {signal.Signals(signum).name}")
    if data["status"] in ("feasible", "optimal"):
        assert verify_file(load_scene(SQUARE), out).ok
    else:
        assert data["status"] == "no_solution" and "no plan had been found" in data["message"]


def _descendants(pid: int) -> list[int]:
    """Every live descendant of ``pid`` (read from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(entry))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _is_child_solve(pid: int) -> bool:
    try:
        return b"modcore.bench.child" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.solver
def test_sigterm_on_bench_leaves_no_orphan(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "modcore.cli", "bench", "--scene", str(SQUARE), "--backends", "scip",
               "--time-limit", "60", "--store", str(tmp_path / "runs.sqlite")]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.time() + 60
        children: list[int] = []
        while time.time() < deadline and not any(_is_child_solve(pid) for pid in children):
            time.sleep(0.2)
            children = _descendants(proc.pid)
        assert any(_is_child_solve(pid) for pid in children), "the bench started no child solve"
        time.sleep(2.0)
        sent = time.perf_counter()
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(30)
        stopped = time.perf_counter() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 143, proc.stderr.read() if proc.stderr else ""
    assert stopped < STOP_SECONDS
    time.sleep(0.2)
    assert not [pid for pid in children if _alive(pid)], "a child solve outlived the bench"


def test_relay_stops_a_native_solver_past_its_deadline_not_as_a_user_stop() -> None:
    from modcore import interrupt

    with interrupt.handle_signals():
        stopped: list[bool] = []
        with interrupt.stoppable(lambda: stopped.append(True)):
            with interrupt.native_sigint(silence_stdout=False, seconds=0.05):  # the relay's SIGINT comes at ~1.05 s
                began = time.monotonic()
                while not interrupt.overran() and time.monotonic() - began < 10:
                    time.sleep(0.01)
                time.sleep(0.2)  # the relayed SIGINT reaches the Python handler, which must not take it as a stop
        assert interrupt.overran() and not interrupt.requested() and not stopped
        with interrupt.stoppable(lambda: stopped.append(True)):
            interrupt.request(signal.SIGTERM)
        assert stopped == [True] and interrupt.requested() and interrupt.exit_code() == 143
    interrupt.reset()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
