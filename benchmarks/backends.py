"""Time the backends side by side on scene files: median wall time, objective and status.

    python benchmarks/backends.py                       # the bundled Fig. 2 and corridor scenes
    python benchmarks/backends.py examples/scenes/fig2.toml --backends scip,cpsat --repeats 5 --time-limit 60
    python benchmarks/backends.py --json backends.json  # also keep every run

Every run is ``modcore solve SCENE --backend NAME --time-limit T --json ...``
in a child process of its own, exactly what a user runs, so a native crash
(SCIP's Ipopt heuristic has been seen to corrupt the heap) costs one run,
not the sweep, and every objective is one the verifier accepted.  The wall
time is the planner's solve time (the backend, its polish and, for CP-SAT,
its discretisation; not the import of Python or of the solver), the median
over the repeats; the objective is the median too, with its spread over the
repeats when they differ, and the status lists every status seen.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENES = ("fig2.toml", "corridor.toml", "corridor_oneway.toml")
DEFAULT_BACKENDS = ("scip", "cvxpy", "cpsat")


def run_once(scene: Path, backend: str, time_limit: float, extra: list[str]) -> dict[str, Any]:
    """One ``modcore solve`` in a child process; its result file as a dict, or what went wrong."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "result.json"
        command = [sys.executable, "-m", "modcore.cli", "solve", str(scene), "--backend", backend,
                   "--time-limit", str(time_limit), "--json", str(out), "--quiet", *extra]
        start = time.perf_counter()
        try:
            proc = subprocess.run(command, capture_output=True, text=True, timeout=3 * time_limit + 60)
        except subprocess.TimeoutExpired:
            return {"status": "killed", "solve_seconds": None, "objective": None,
                    "process_seconds": time.perf_counter() - start}
        elapsed = time.perf_counter() - start
        if not out.exists():
            reason = "crashed" if proc.returncode < 0 else "error"
            return {"status": reason, "solve_seconds": None, "objective": None, "process_seconds": elapsed,
                    "message": (proc.stderr or proc.stdout).strip()[-300:]}
        data = json.loads(out.read_text())
        return {
            "status": data.get("status"),
            "objective": data.get("objective"),
            "solve_seconds": data.get("solve_seconds"),
            "process_seconds": elapsed,
            "verified": (data.get("verification") or {}).get("ok"),
            "mip_gap": data.get("mip_gap"),
            "message": data.get("message", "")[:300],
            "backend_details": {k: v for k, v in (data.get("extra", {}).get("backend") or {}).items()
                                if k in ("discretised_objective", "polished_objective", "cpsat_status", "solver_status",
                                         "scip_status")},
        }


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Median solve time, median objective (and their spread), the statuses seen."""
    timed = [r for r in runs if r.get("solve_seconds") is not None]
    statuses = sorted({str(r["status"]) for r in runs})
    if not timed:
        return {"median_seconds": None, "objective": None, "status": "/".join(statuses), "spread": ""}
    objectives = [r["objective"] for r in timed if r.get("objective") is not None]
    spread = ""
    if objectives and max(objectives) - min(objectives) > 1e-6 * max(1.0, abs(min(objectives))):
        spread = f"{min(objectives):.6g}..{max(objectives):.6g}"
    return {
        "median_seconds": statistics.median(r["solve_seconds"] for r in timed),
        "objective": statistics.median(objectives) if objectives else None,
        "status": "/".join(statuses),
        "spread": spread,
        "verified": all(r.get("verified") for r in timed if r.get("objective") is not None),
    }


def table(rows: list[tuple[str, str, dict[str, Any]]], repeats: int, time_limit: float) -> str:
    """A Markdown table: scene, backend, median wall time, objective, status."""
    lines = [
        f"| scene | backend | median wall s ({repeats} runs, limit {time_limit:g} s) | objective | status | "
        "objective spread |",
        "|---|---|---:|---:|---|---|",
    ]
    for scene, backend, s in rows:
        seconds = "n/a" if s["median_seconds"] is None else f"{s['median_seconds']:.2f}"
        objective = "n/a" if s["objective"] is None else f"{s['objective']:.6g}"
        status = s["status"] + ("" if s.get("verified", True) else " (NOT verified)")
        lines.append(f"| {scene} | {backend} | {seconds} | {objective} | {status} | {s['spread']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", help="scene TOML files (default: the bundled fig2 and corridor scenes)")
    parser.add_argument("--backends", default=",".join(DEFAULT_BACKENDS), help="comma-separated backend names")
    parser.add_argument("--repeats", type=int, default=3, help="runs per scene and backend (default 3)")
    parser.add_argument("--time-limit", type=float, default=30.0, help="seconds per run (default 30)")
    parser.add_argument("--json", help="write every run and the summary here")
    parser.add_argument("--table-from", metavar="JSON", help="print the table of an earlier --json file, run nothing")
    parser.add_argument("--solve-arg", action="append", default=[], metavar="ARG",
                        help="extra argument for 'modcore solve' (repeatable), e.g. --solve-arg=--polish")
    args = parser.parse_args(argv)
    if args.table_from:
        data = json.loads(Path(args.table_from).read_text())
        rows = [(Path(r["scene"]).stem, r["backend"], summarise(r["runs"])) for r in data["results"]]
        print(table(rows, data["repeats"], data["time_limit"]))
        return 0
    scenes = [Path(s) for s in args.scenes] or [ROOT / "examples" / "scenes" / name for name in DEFAULT_SCENES]
    missing = [str(s) for s in scenes if not s.exists()]
    if missing:
        parser.error(f"no such scene file: {', '.join(missing)}")
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    rows, record = [], []
    for scene in scenes:
        for backend in backends:
            runs = []
            for repeat in range(args.repeats):
                run = run_once(scene, backend, args.time_limit, args.solve_arg)
                runs.append(run)
                seconds = run["solve_seconds"]
                print(f"{scene.stem:18s} {backend:8s} run {repeat + 1}/{args.repeats}: {run['status']:11s} "
                      f"J = {run['objective']!s:22.22s} {'n/a' if seconds is None else f'{seconds:.2f} s'}",
                      file=sys.stderr, flush=True)
            summary = summarise(runs)
            rows.append((scene.stem, backend, summary))
            record.append({"scene": str(scene), "backend": backend, "runs": runs, "summary": summary})
    print(table(rows, args.repeats, args.time_limit))
    if args.json:
        Path(args.json).write_text(json.dumps({"time_limit": args.time_limit, "repeats": args.repeats,
                                               "results": record}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
