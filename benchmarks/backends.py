"""Time the backends side by side on scene files: median wall time, objective and status.

    python benchmarks/backends.py                       # the bundled Fig. 2 and corridor scenes
    python benchmarks/backends.py examples/scenes/fig2.toml --backends scip,cpsat --repeats 5 --time-limit 60
    python benchmarks/backends.py --json backends.json  # also keep every run

Every run is a cell of a ``modcore bench`` matrix, one named configuration
per backend, in a child process of its own (``modcore.bench.runner``, killed
after 1.5 T + 30 s), so a native crash (SCIP's Ipopt heuristic has been seen
to corrupt the heap) costs one run, not the sweep, and every objective is one
the verifier accepted.  The wall
time is the planner's solve time (the backend, its polish and, for CP-SAT,
its discretisation; not the import of Python or of the solver), the median
over the repeats; the objective is the median too, with its spread over the
repeats when they differ, and the status lists every status seen.
``--set KEY=VALUE`` sets a solve config key (``modcore/config.py``) for every
run, e.g. ``--set polish=true``; ``--store FILE`` keeps the runs (finished
ones are not run again).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tomllib
from pathlib import Path
from typing import Any

from modcore.bench.matrix import Matrix
from modcore.bench.runner import run_cells
from modcore.bench.store import decode_result
from modcore.errors import ModcoreError

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENES = ("fig2.toml", "corridor.toml", "corridor_oneway.toml")
DEFAULT_BACKENDS = ("scip", "cvxpy", "cpsat")
BACKEND_DETAILS = ("discretised_objective", "polished_objective", "cpsat_status", "solver_status", "scip_status")
"""The backends' own extras (``Result.extra["backend"]``) a run keeps."""


def run_of(row: dict[str, Any]) -> dict[str, Any]:
    """A stored run as this benchmark's record (the keys of its ``--json`` file)."""
    result = decode_result(row) or {}
    details = (result.get("extra") or {}).get("backend") or {}
    return {
        "status": row["status"], "objective": row["objective"], "solve_seconds": row["solve_seconds"],
        "process_seconds": row["elapsed_seconds"],
        "verified": None if row["verified"] is None else bool(row["verified"]),
        "mip_gap": row["mip_gap"], "message": (row["message"] or "")[:300],
        "backend_details": {k: v for k, v in details.items() if k in BACKEND_DETAILS},
    }


def setting(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with VALUE a TOML value (a bare word is a string)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key.strip(), tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key.strip(), value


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
    parser.add_argument("--set", type=setting, action="append", default=[], metavar="KEY=VALUE",
                        help="a solve config key for every run (repeatable), e.g. --set polish=true")
    parser.add_argument("--store", help="keep the runs in this SQLite store (finished runs are not run again)")
    args = parser.parse_args(argv)
    if args.table_from:
        data = json.loads(Path(args.table_from).read_text())
        rows = [(Path(r["scene"]).stem, r["backend"], summarise(r["runs"])) for r in data["results"]]
        print(table(rows, data["repeats"], data["time_limit"]))
        return 0
    scenes = [Path(s) for s in args.scenes] or [ROOT / "examples" / "scenes" / name for name in DEFAULT_SCENES]
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    try:
        matrix = Matrix(scenes=tuple(str(s.resolve()) for s in scenes), time_limit=args.time_limit,
                        repeats=args.repeats, name="backends",
                        configs=tuple({"name": b, "backend": b, **dict(args.set)} for b in backends))
        cells = matrix.cells()
    except ModcoreError as exc:
        parser.error(str(exc))
    stored = run_cells(cells, args.store)
    rows, record = [], []
    for scene in scenes:
        for backend in backends:
            runs = [run_of(r) for r in stored if r["scene_file"] == str(scene.resolve()) and r["config_name"] == backend]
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
