"""The SCIP profile for MOD, measured: one SCIP setting at a time against SCIP's defaults, every run warm-started.

The configurations are the named ``configs`` of ``benchmarks/scip_profile.toml``
(a ``modcore bench`` matrix): ``default`` (SCIP's own settings, the
reference) and one candidate setting each (NLP heuristics off, root
separation rounds, presolve emphasis, branching rule, restarts), plus the
profile itself (``profile = "mod"``) once chosen.  Every run is the
``capped`` strategy with ``cap = false``: its uniform pass hands a verified
plan to the exact solve of the full ``bigm`` model as a MIP start, so each
configuration starts with an incumbent and losing SCIP's own heuristics
costs nothing there.  The runs are cells of ``modcore.bench.runner`` (a
child process each, one at a time), interleaved repeat by repeat so that the
machine's load falls on every configuration alike.

Per scene and configuration, medians over the repeats: status, time to
prove (or the gap at the limit), the first incumbent's time and cost, the
objective; and against ``default`` the time ratio ``default / config``
where both proved, else the share of default's gap closed.  A configuration
*loses* on a scene when it proves fewer repeats than default, or ends a
repeat without an incumbent, or its median objective is worse than
default's by more than 1e-4 (relative).

    python benchmarks/scip_profile.py --repeats 3 --time-limit 25 --json benchmarks/scip_profile_runs/factors.json
    python benchmarks/scip_profile.py --configs default,mod --repeats 3 --json benchmarks/scip_profile_runs/mod.json
    python benchmarks/scip_profile.py --table-from benchmarks/scip_profile_runs/factors.json
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path
from typing import Any, Mapping

from modcore.bench.compare import comparison_data, first_incumbent, markdown
from modcore.bench.matrix import load_matrix, with_overrides
from modcore.bench.runner import run_cells

ROOT = Path(__file__).resolve().parent.parent
MATRIX = ROOT / "benchmarks" / "scip_profile.toml"
RUNS = ROOT / "benchmarks" / "scip_profile_runs"
REFERENCE = "default"
AGREE = 1e-4
"""Relative tolerance on objectives (a worse median objective beyond it is a lost incumbent)."""


def write_scenes() -> None:
    """The two scenes that are not files of the repository: the T = 20 Fig. 2 scene and reference corridor_small."""
    from modcore.scenegen import scene_to_toml
    from modcore.testing.references import reference_problem

    RUNS.mkdir(exist_ok=True)
    fig2 = (ROOT / "examples" / "scenes" / "fig2.toml").read_text(encoding="utf-8")
    (RUNS / "fig2_t20.toml").write_text(fig2.replace("\nhorizon = 30\n", "\nhorizon = 20\n"), encoding="utf-8")
    problem = reference_problem("corridor_small")
    (RUNS / "corridor_small.toml").write_text(
        scene_to_toml(problem.scene, f"reference corridor_small: J* = {problem.objective}"), encoding="utf-8")


def _median(values: list[Any]) -> float | None:
    present = [float(v) for v in values if v is not None]
    return statistics.median(present) if present else None


def summary(runs: list[Mapping[str, Any]]) -> dict[str, Any]:
    """Medians of one scene and configuration: proofs, wall, gap, objective, first incumbent."""
    firsts = [first_incumbent(r) for r in runs]
    return {
        "runs": len(runs),
        "proved": sum(r.get("status") == "optimal" for r in runs),
        "no_incumbent": sum(r.get("objective") is None for r in runs),
        "unverified": sum(r.get("objective") is not None and not r.get("verified") for r in runs),
        "wall": _median([r.get("wall") for r in runs]),
        "gap": _median([0.0 if r.get("status") == "optimal" else r.get("mip_gap") for r in runs]),
        "objective": _median([r.get("objective") for r in runs]),
        "first_seconds": _median([f[0] if f else None for f in firsts]),
        "first_objective": _median([f[1] if f else None for f in firsts]),
        "nodes": _median([r.get("nodes") for r in runs]),
    }


def versus(s: Mapping[str, Any], ref: Mapping[str, Any]) -> dict[str, Any]:
    """Against default: the time ratio (both proved all repeats), the gap closed, and what was lost."""
    out: dict[str, Any] = {"ratio": None, "gap_closed": None, "lost": []}
    if s["proved"] < ref["proved"]:
        out["lost"].append(f"proved {s['proved']}/{s['runs']} vs {ref['proved']}/{ref['runs']}")
    if s["no_incumbent"]:
        out["lost"].append(f"{s['no_incumbent']} run(s) without an incumbent")
    if s["unverified"]:
        out["lost"].append(f"{s['unverified']} answer(s) not verified")
    j, j_ref = s["objective"], ref["objective"]
    if j is not None and j_ref is not None and j > j_ref + AGREE * max(1.0, abs(j_ref)):
        out["lost"].append(f"median J {j:.6g} > {j_ref:.6g}")
    both = s["proved"] == s["runs"] and ref["proved"] == ref["runs"]
    if both and s["wall"] and ref["wall"]:
        out["ratio"] = ref["wall"] / s["wall"]
    elif s["gap"] is not None and ref["gap"] is not None and math.isfinite(ref["gap"]) and ref["gap"] > 0:
        out["gap_closed"] = 1.0 - s["gap"] / ref["gap"]
    return out


def factor_table(data: Mapping[str, Any]) -> str:
    """One row per scene and configuration; the verdict per configuration at the end."""
    lines = ["| scene | config | proved | wall s | gap | J | 1st inc s / J | nodes | time ratio | gap closed | lost |",
             "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|---|"]
    ratios: dict[str, list[float]] = {}
    closed: dict[str, list[float]] = {}
    losses: dict[str, list[str]] = {}
    for record in data["results"]:
        sums = {name: summary(runs) for name, runs in record["runs"].items()}
        ref = sums.get(REFERENCE)
        for name, s in sums.items():
            v = versus(s, ref) if ref is not None and name != REFERENCE else {"ratio": None, "gap_closed": None,
                                                                                "lost": []}
            if v["ratio"] is not None:
                ratios.setdefault(name, []).append(v["ratio"])
            if v["gap_closed"] is not None:
                closed.setdefault(name, []).append(v["gap_closed"])
            losses.setdefault(name, []).extend(f"{record['name']}: {why}" for why in v["lost"])
            first = "" if s["first_seconds"] is None else f"{s['first_seconds']:.1f} / {s['first_objective']:.6g}"
            lines.append(
                f"| {record['name']} | {name} | {s['proved']}/{s['runs']} | {_f(s['wall'], 1)} | "
                f"{_pct(s['gap'], '.2g')} | {_f(s['objective'], 7, 'g')} | {first} | {_f(s['nodes'], 0)} | "
                f"{_f(v['ratio'], 2)}{'x' if v['ratio'] is not None else ''} | {_pct(v['gap_closed'], '.0f')} | "
                f"{'; '.join(v['lost'])} |")
    lines += ["", "| config | median time ratio (scenes both proved) | median gap closed (the others) | lost |",
              "|---|--:|--:|---|"]
    for name in losses:
        if name == REFERENCE:
            continue
        r, c = _median(ratios.get(name, [])), _median(closed.get(name, []))
        lines.append(f"| {name} | {'' if r is None else f'{r:.2f}x'} | {'' if c is None else f'{100 * c:.0f}%'} | "
                     f"{'; '.join(losses[name]) or 'nothing'} |")
    return "\n".join(lines)


def _f(value: float | None, digits: int, kind: str = "f") -> str:
    return "" if value is None else f"{value:.{digits}{kind}}"


def _pct(value: float | None, spec: str) -> str:
    return "" if value is None else ("inf" if not math.isfinite(value) else f"{100 * value:{spec}}%")


def main(argv: list[str] | None = None) -> int:
    """Run (or re-read) the measurement and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--matrix", default=str(MATRIX))
    parser.add_argument("--configs", help="comma-separated configurations (default: all of the matrix)")
    parser.add_argument("--scenes", help="comma-separated scene stems (default: the matrix's)")
    parser.add_argument("--time-limit", type=float, help="seconds per run (default: the matrix's)")
    parser.add_argument("--repeats", type=int, help="runs per scene and configuration (default: the matrix's)")
    parser.add_argument("--json", help="write every run here")
    parser.add_argument("--markdown", help="write the tables here (they are printed too)")
    parser.add_argument("--store", help="keep the runs in this SQLite store (finished runs are not run again)")
    parser.add_argument("--table-from", metavar="JSON", help="render an earlier --json file, run nothing")
    args = parser.parse_args(argv)
    if args.table_from:
        data = json.loads(Path(args.table_from).read_text(encoding="utf-8"))
    else:
        write_scenes()
        matrix = load_matrix(args.matrix)
        scenes = None
        if args.scenes:
            stems = {Path(s).stem: s for s in matrix.scenes}
            scenes = tuple(stems[s.strip()] for s in args.scenes.split(","))
        matrix = with_overrides(matrix, scenes=scenes, time_limit=args.time_limit, repeats=args.repeats)
        if args.configs:
            matrix = matrix.select_configs([c.strip() for c in args.configs.split(",")])
        order = {c["name"]: i for i, c in enumerate(matrix.configs)}
        scene_order = {s: i for i, s in enumerate(matrix.scenes)}
        cells = sorted(matrix.cells(), key=lambda c: (c.repeat, scene_order.get(c.scene_file, 0),
                                                      order.get(c.config_name, 0)))
        rows = run_cells(cells, args.store)
        data = comparison_data(rows, REFERENCE, (), title="SCIP profile for MOD", setting="SCIP, threads 1, capped")
        data["configs"] = {c["name"]: {k: v for k, v in c.items() if k != "name"} for c in matrix.configs}
        if args.json:
            Path(args.json).write_text(json.dumps(data, indent=1), encoding="utf-8")
    text = factor_table(data) + "\n\n" + markdown(data)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
