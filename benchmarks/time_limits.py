"""Issue 16 time-limit and signal tables, measured from outside as a user's script would.

Time limits: ``modcore solve SCENE --backend B --slicing S --slices M
--time-limit L`` on the paper domains (SQUARE-36, ROBOT-74, RANDOM-100),
whole-process wall time against the limit (the issue's bound: <= 1.1 L + 2 s).
Signals: SIGINT or SIGTERM sent 2 s after the first progress line of a solve
(each strategy) or of ``modcore bench``; the time to exit, the exit code,
whether a result file was written and verified, and the processes left behind.

Run from the repository root (one solve at a time; the machine is shared):

    python benchmarks/time_limits.py --out benchmarks/time_limits_runs
    python benchmarks/time_limits.py --limits 5 --signals-only      # a part

Writes ``limits.json``, ``signals.json`` and ``tables.md`` (both tables) in ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = {"SQUARE-36": "examples/scenes/square.toml", "ROBOT-74": "examples/scenes/robot.toml",
          "RANDOM-100": "examples/scenes/random.toml"}
BACKENDS = ("scip", "cvxpy", "cpsat")
STRATEGIES = {"uniform m=1": ["--slicing", "uniform", "--slices", "1"],
              "uniform m=3": ["--slicing", "uniform", "--slices", "3"],
              "receding m=3": ["--slicing", "receding", "--slices", "3"],
              "capped": ["--slicing", "capped"]}
SIGNAL_RUNS = {"solve m=1": ["solve", *STRATEGIES["uniform m=1"]],
               "uniform m=3": ["solve", *STRATEGIES["uniform m=3"]],
               "receding m=3": ["solve", *STRATEGIES["receding m=3"]],
               "capped": ["solve", *STRATEGIES["capped"]],
               "bench": ["bench"]}


def modcore(*args: str) -> list[str]:
    """The command line of ``modcore ARGS`` with this interpreter."""
    return [sys.executable, "-m", "modcore.cli", *args]


def time_limit_cell(scene: str, backend: str, strategy: str, limit: float, folder: Path) -> dict:
    """One whole-process run: wall seconds, ratio to the limit, exit code, status."""
    out = folder / f"{scene}-{backend}-{strategy.replace(' ', '_')}-{limit:g}.json"
    command = modcore("solve", str(ROOT / SCENES[scene]), "--backend", backend, *STRATEGIES[strategy],
                      "--time-limit", f"{limit:g}", "--json", str(out), "--progress", "off", "--quiet")
    began = time.perf_counter()
    try:
        proc = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=10 * limit + 120)
    except subprocess.TimeoutExpired:  # killed by this script: far past the limit
        wall = time.perf_counter() - began
        return {"scene": scene, "backend": backend, "strategy": strategy, "limit": limit, "wall": round(wall, 2),
                "ratio": round(wall / limit, 3), "within": False, "exit": "killed", "status": "killed (timeout)"}
    wall = time.perf_counter() - began
    status = "-"
    if out.exists():
        status = json.loads(out.read_text()).get("status", "-")
    elif proc.returncode == 2:
        status = "refused: " + proc.stderr.strip().splitlines()[-1][:90] if proc.stderr.strip() else "refused"
    return {"scene": scene, "backend": backend, "strategy": strategy, "limit": limit, "wall": round(wall, 2),
            "ratio": round(wall / limit, 3), "within": wall <= 1.1 * limit + 2.0, "exit": proc.returncode,
            "status": status}


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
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


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def signal_cell(run: str, signum: int, folder: Path, delay: float = 2.0) -> dict:
    """Signal ``run`` ``delay`` s after its first progress line; stop seconds, exit code, result, orphans."""
    scene = str(ROOT / SCENES["SQUARE-36"])
    out = folder / f"signal-{run.replace(' ', '_').replace('=', '')}-{signal.Signals(signum).name}.json"
    args = SIGNAL_RUNS[run]
    if args[0] == "bench":
        command = modcore("bench", "--scene", scene, "--backends", "scip", "--time-limit", "60",
                          "--store", str(folder / f"bench-{signum}.sqlite"))
    else:
        command = modcore("solve", scene, *args[1:], "--time-limit", "60", "--json", str(out), "--progress", "plain")
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    first = threading.Event()
    lines: list[str] = []

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line)
            if "progress" in line or "start" in line:
                first.set()

    threading.Thread(target=read, daemon=True).start()
    first.wait(90)
    time.sleep(delay)
    seen = _descendants(proc.pid)
    if proc.poll() is not None:
        return {"run": run, "signal": signal.Signals(signum).name, "stop": None, "exit": proc.returncode,
                "result": "finished before the signal", "orphans": 0}
    sent = time.perf_counter()
    proc.send_signal(signum)
    try:
        code = proc.wait(60)
    except subprocess.TimeoutExpired:
        proc.kill()
        code = proc.wait()
    stop = time.perf_counter() - sent
    time.sleep(0.3)
    orphans = [pid for pid in seen if _alive(pid)]
    for pid in orphans:  # do not leave them running
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    result = "-"
    if args[0] != "bench":
        if out.exists():
            data = json.loads(out.read_text())
            result = data["status"]
            if data["status"] in ("optimal", "feasible"):
                from modcore.scene_io import load_scene
                from modcore.verify_file import verify_file

                result += ", verified" if verify_file(load_scene(scene), out).ok else ", NOT verified"
        else:
            result = "none written"
    else:
        result = "store kept" if (folder / f"bench-{signum}.sqlite").exists() else "no store"
    banner = any("CTRL-C" in line for line in lines)
    return {"run": run, "signal": signal.Signals(signum).name, "stop": round(stop, 2), "exit": code,
            "result": result, "orphans": len(orphans), "banner": banner}


def tables(limits: list[dict], signals: list[dict], note: str) -> str:
    """Both tables as Markdown."""
    lines = [note, ""]
    if limits:
        lines += ["| scene | backend | strategy | limit s | wall s | wall / limit | <= 1.1 L + 2 s | exit | status |",
                  "|---|---|---|---:|---:|---:|---|---:|---|"]
        for r in limits:
            lines.append(f"| {r['scene']} | {r['backend']} | {r['strategy']} | {r['limit']:g} | {r['wall']:.1f} | "
                         f"{r['ratio']:.2f} | {'yes' if r['within'] else '**no**'} | {r['exit']} | {r['status']} |")
        lines.append("")
    if signals:
        lines += ["| run | signal | stop s | exit | result file | orphans | SCIP banner |",
                  "|---|---|---:|---:|---|---:|---|"]
        for r in signals:
            stop = "-" if r["stop"] is None else f"{r['stop']:.2f}"
            lines.append(f"| {r['run']} | {r['signal']} | {stop} | {r['exit']} | {r['result']} | {r['orphans']} | "
                         f"{'yes' if r.get('banner') else 'no'} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/time_limits_runs", help="folder for the JSON and Markdown")
    parser.add_argument("--limits", default="5,20", help="comma-separated time limits, seconds")
    parser.add_argument("--scenes", default=",".join(SCENES), help="comma-separated scene labels")
    parser.add_argument("--backends", default=",".join(BACKENDS))
    parser.add_argument("--strategies", default=",".join(STRATEGIES))
    parser.add_argument("--long-cells", default="uniform m=1,capped",
                        help="strategies run at limits above 5 s (the rest sampled at 5 s only, to keep the run short)")
    parser.add_argument("--signals-only", action="store_true")
    parser.add_argument("--limits-only", action="store_true")
    args = parser.parse_args()
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()
    busy = "the machine was loaded" if load[0] >= 1.0 else "the machine was otherwise idle"
    note = (f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {os.cpu_count()} cores "
            f"(load average {load[0]:.1f} at the start): {busy}.")
    limits: list[dict] = []
    signals: list[dict] = []
    with tempfile.TemporaryDirectory() as scratch:
        if not args.signals_only:
            long_cells = set(args.long_cells.split(","))
            for limit in [float(x) for x in args.limits.split(",")]:
                for scene in args.scenes.split(","):
                    for backend in args.backends.split(","):
                        for strategy in args.strategies.split(","):
                            if limit > 5 and strategy not in long_cells:
                                continue
                            cell = time_limit_cell(scene, backend, strategy, limit, Path(scratch))
                            print(json.dumps(cell), flush=True)
                            limits.append(cell)
            (folder / "limits.json").write_text(json.dumps(limits, indent=1) + "\n")
        if not args.limits_only:
            for run in SIGNAL_RUNS:
                for signum in (signal.SIGINT, signal.SIGTERM):
                    cell = signal_cell(run, signum, Path(scratch))
                    print(json.dumps(cell), flush=True)
                    signals.append(cell)
            (folder / "signals.json").write_text(json.dumps(signals, indent=1) + "\n")
    (folder / "tables.md").write_text(tables(limits, signals, note))
    print(tables(limits, signals, note))
    return 0


if __name__ == "__main__":
    sys.exit(main())
