"""Collision encodings and exact strategies side by side with SCIP: time to prove, bounds, gaps, anytime.

For every scene, every configuration of ``benchmarks/encodings.toml`` (an
encoding, or the warm-started exact strategy) solves the exact problem with SCIP (threads 1)
under the same time limit; the uniform-slicing baselines ``uniform-m2`` ..
``uniform-m5`` (paper big-M) run too, for the anytime comparison only.  The
markdown has two tables per scene:

* one row per configuration: status, median wall time, objective, root and
  final bound, gap, model size, nodes, build time, the first incumbent
  (seconds since the solve began / objective; for warmstart the sliced answer), and
  against ``bigm`` of the same run the speed-up ``bigm_wall / wall`` (both
  proved; ``>=`` / ``<=`` when only one did, as the other stopped at the limit)
  or, when neither proved, the share of bigm's gap closed ``1 - gap / gap_bigm``.
  Proven objectives must agree with bigm's within 1e-4 (relative; ``segment``
  is a stricter problem, so only ``J >= J_bigm`` is checked): a disagreement
  is marked ``MISMATCH`` and listed at the end.
* "anytime": at 10, 30, 60, 120 s (up to the limit) the best incumbent of each
  exact configuration by then (from SCIP's incumbent trace,
  ``BackendResult.incumbents``; without one only the first and the final
  incumbent are known), next to the best uniform-m objective whose whole solve
  took no longer.

The configurations are the named ``configs`` of ``benchmarks/encodings.toml``
(a ``modcore bench`` matrix; those with uniform slicing and m > 1 are the
baselines), and every run is one of its cells, run by ``modcore.bench.runner``
in a child process of its own: a crash or a hang (killed after 1.5 T + 30 s)
is recorded, not fatal.  The anytime fields are the store's typed columns
(``BackendResult.root_bound``, ``incumbents``, first incumbent); the answer's
model size and the warm start are read from the stored result; the tables
are :mod:`modcore.bench.compare`'s (``modcore bench --compare`` prints them too).  Runs are
sequential, one SCIP at a time.  Reproduce (from the repository root):

    python benchmarks/make_encoding_scenes.py      # benchmarks/scenes/*.toml
    python benchmarks/encodings.py --time-limit 120 --json encodings.json \\
        --markdown encodings.md --csv encodings.csv
    python benchmarks/encodings.py --scenes grid9,fig2 --configs bigm,bigm-tight --time-limit 30
    python benchmarks/encodings.py --table-from encodings.json   # re-render, run nothing
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from modcore.bench.compare import (
    ANYTIME_POINTS, REFERENCE, STRICTER, comparison_data, is_baseline, markdown, mismatches, write_csv,
)
from modcore.bench.matrix import Matrix, load_matrix, with_overrides
from modcore.bench.runner import run_cells
from modcore.errors import ModcoreError

ROOT = Path(__file__).resolve().parent.parent
MATRIX = ROOT / "benchmarks" / "encodings.toml"
"""The scenes, the common settings (SCIP, threads 1) and the named configurations."""


def configurations(matrix: Matrix) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """The matrix's exact configurations and its baselines, by name, as full settings (for the JSON file)."""
    common = {"backend": matrix.backends[0], "encoding": matrix.encodings[0], "slicing": matrix.slicings[0],
              "slices": matrix.slices[0], "threads": matrix.threads}
    settings = {c["name"]: {**common, **{k: v for k, v in c.items() if k != "name"}} for c in matrix.configs}
    exact = {name: s for name, s in settings.items() if not is_baseline(s)}
    return exact, {name: s for name, s in settings.items() if is_baseline(s)}


def run_benchmark(matrix: Matrix, store: str | None = None) -> dict[str, Any]:
    """Every cell of the matrix (its scenes, its configurations); all runs, by scene, as the ``--json`` data."""
    data = comparison_data(run_cells(matrix.cells(), store), REFERENCE, STRICTER)
    exact, baselines = configurations(matrix)
    return {**data, "time_limit": matrix.time_limit, "repeats": matrix.repeats, "configs": {**exact, **baselines}}


# ---- command line -------------------------------------------------------------------------


def select(matrix: Matrix, args: argparse.Namespace) -> Matrix:
    """The matrix with the flags' scenes (stems or paths), configurations, time limit and repeats."""
    exact, baselines = configurations(matrix)
    names = [n.strip() for part in (args.configs or ",".join(exact), args.baselines or "")
             for n in part.split(",") if n.strip() and n.strip() != "none"]
    if args.baselines is None:
        names += list(baselines)
    scenes = None
    if args.scenes:
        stems = {Path(s).stem: s for s in matrix.scenes}
        scenes = []
        for item in (s.strip() for s in args.scenes.split(",") if s.strip()):
            path = stems.get(item) or str(Path(item).resolve())
            if not Path(path).exists():
                raise ModcoreError(f"--scenes: no scene {item!r}: give a stem of {', '.join(stems)} or a TOML path")
            scenes.append(path)
    matrix = with_overrides(matrix, scenes=tuple(scenes) if scenes else None, time_limit=args.time_limit,
                            repeats=args.repeats)
    return matrix.select_configs(list(dict.fromkeys(names)))


def main(argv: list[str] | None = None) -> int:
    """Parse the flags, run (or re-read) the benchmark, write the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--matrix", default=str(MATRIX), help="matrix TOML of scenes and configs (default: "
                        "benchmarks/encodings.toml)")
    parser.add_argument("--scenes", help="comma-separated scene stems (or TOML paths); default: the matrix's")
    parser.add_argument("--configs", help="exact configurations (default: all of the matrix)")
    parser.add_argument("--baselines", help="uniform-m baselines for the anytime table, or 'none' "
                        "(default: all of the matrix)")
    parser.add_argument("--time-limit", type=float, help="seconds per run (default: the matrix's, 120)")
    parser.add_argument("--repeats", type=int, help="runs per scene and configuration (default 1)")
    parser.add_argument("--anytime", default=",".join(f"{p:g}" for p in ANYTIME_POINTS), help="time points, s")
    parser.add_argument("--json", help="write every run here")
    parser.add_argument("--markdown", help="write the tables here (they are printed too)")
    parser.add_argument("--csv", help="write one line per run here")
    parser.add_argument("--store", help="keep the runs in this SQLite store (finished runs are not run again)")
    parser.add_argument("--table-from", metavar="JSON", help="render an earlier --json file, run nothing")
    args = parser.parse_args(argv)
    points = [float(p) for p in args.anytime.split(",") if p.strip()]
    if args.table_from:
        data = json.loads(Path(args.table_from).read_text(encoding="utf-8"))
    else:
        try:
            matrix = select(load_matrix(args.matrix), args)
        except ModcoreError as exc:
            parser.error(str(exc))
        data = run_benchmark(matrix, args.store)
        if args.json:
            Path(args.json).write_text(json.dumps(data, indent=1), encoding="utf-8")
    text = markdown(data, points)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text, encoding="utf-8")
    if args.csv:
        write_csv(data, Path(args.csv))
    for line in mismatches(data):
        print(f"OBJECTIVE MISMATCH: {line}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
