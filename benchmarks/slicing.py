"""Slicing strategies side by side on the bundled scenes: wall time and epsilon in one run.

For every scene: the exact solve (uniform m = 1) first, then uniform m = 2..5,
receding (m = 3: commit ceil((T-1)/3), window twice that) and warmstart
(uniform m = 2, then the exact solve from it), each with the same time limit
in all.  epsilon is against the m = 1 objective, which is J* only when that
solve was proven optimal (column "J* proven").  Every run is a cell of a
``modcore bench`` matrix (one child process each, see ``modcore.bench.runner``);
wall is the child's time around ``Planner.solve``, the median over the repeats.

    python benchmarks/slicing.py [--time-limit 60] [--repeats 1] [--store runs.sqlite] [SCENE.toml ...]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path
from typing import Any, Sequence

from modcore.bench.matrix import Matrix
from modcore.bench.runner import run_cells
from modcore.errors import ModcoreError

ROOT = Path(__file__).resolve().parent.parent
RUNS = [("uniform", 1)] + [("uniform", m) for m in range(2, 6)] + [("receding", 3), ("warmstart", 2)]


def slicing_matrix(scenes: Sequence[str], time_limit: float, repeats: int) -> Matrix:
    """One named configuration per strategy and m of ``RUNS``, on every scene."""
    configs = tuple({"name": f"{strategy} m={m}", "slicing": strategy, "slices": m} for strategy, m in RUNS)
    return Matrix(scenes=tuple(str(Path(s).resolve()) for s in scenes), configs=configs, time_limit=time_limit,
                  repeats=repeats, name="slicing")


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The markdown table: one line per scene and strategy, epsilon against the scene's m = 1 run."""
    lines = ["| scene | strategy | m | status | wall [s] | J | J_r | J_o | epsilon | J* proven |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for scene in dict.fromkeys(r["scene"] for r in rows):
        runs = [r for r in rows if r["scene"] == scene]
        exact = [r for r in runs if r["config_name"] == "uniform m=1"]
        j_star = exact[-1]["objective"] if exact else None
        proven = bool(exact) and exact[-1]["status"] == "optimal" and j_star is not None
        for strategy, m in RUNS:
            repeats = [r for r in runs if r["config_name"] == f"{strategy} m={m}"]
            if not repeats:
                continue
            last = repeats[-1]
            walls = [r["wall_seconds"] for r in repeats if r.get("wall_seconds") is not None]
            wall = f"{statistics.median(walls):.1f}" if walls else ""
            solved = last.get("objective") is not None
            eps = f"{(last['objective'] - j_star) / j_star:+.3f}" if solved and j_star else ""
            costs = f"{last['objective']:.4g} | {last['J_r']:.4g} | {last['J_o']:.4g}" if solved else " | | "
            lines.append(f"| {scene} | {strategy} | {m} | {last['status']} | {wall} | {costs} | {eps} | "
                         f"{'yes' if proven else 'no'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the strategies on the scenes and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=sorted(str(p) for p in (ROOT / "examples/scenes").glob("*.toml")))
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--store", help="keep the runs in this SQLite store (finished runs are not run again)")
    args = parser.parse_args(argv)
    try:
        cells = slicing_matrix(args.scenes, args.time_limit, args.repeats).cells()
    except ModcoreError as exc:
        parser.error(str(exc))
    rows = run_cells(cells, args.store)
    print(table(rows), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
