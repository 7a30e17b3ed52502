"""Slicing strategies side by side on the bundled scenes: wall time and epsilon in one run.

For every scene: the exact solve (uniform m = 1) first, then uniform m = 2..5,
receding (m = 3: commit ceil((T-1)/3), window twice that) and warmstart
(uniform m = 2, then the exact solve from it), each with the same time limit
in all.  epsilon is against the m = 1 objective, which is J* only when that
solve was proven optimal (column "J* proven").

    python benchmarks/slicing.py [--time-limit 60] [SCENE.toml ...]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import modcore

RUNS = [("uniform", 1)] + [("uniform", m) for m in range(2, 6)] + [("receding", 3), ("warmstart", 2)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=sorted(str(p) for p in Path("examples/scenes").glob("*.toml")))
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    print("| scene | strategy | m | status | wall [s] | J | J_r | J_o | epsilon | J* proven |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for path in args.scenes:
        scene = modcore.load_scene(path)
        j_star, proven = None, False
        for strategy, m in RUNS:
            walls, result = [], None
            for _ in range(args.repeats):
                start = time.perf_counter()
                result = modcore.solve(scene, slicing=strategy, slices=m, time_limit=args.time_limit)
                walls.append(time.perf_counter() - start)
            assert result is not None
            if (strategy, m) == ("uniform", 1) and result.has_solution:
                j_star, proven = result.objective, result.status is modcore.Status.OPTIMAL
            eps = "" if j_star is None or not result.has_solution else f"{(result.objective - j_star) / j_star:+.3f}"
            costs = (f"{result.objective:.4g} | {result.J_r:.4g} | {result.J_o:.4g}" if result.has_solution
                     else " | | ")
            print(f"| {scene.name} | {strategy} | {m} | {result.status.value} | {statistics.median(walls):.1f} | "
                  f"{costs} | {eps} | {'yes' if proven else 'no'} |", flush=True)


if __name__ == "__main__":
    main()
