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
model size and the warm start are read from the stored result.  Runs are
sequential, one SCIP at a time.  Reproduce (from the repository root):

    python benchmarks/make_encoding_scenes.py      # benchmarks/scenes/*.toml
    python benchmarks/encodings.py --time-limit 120 --json encodings.json \\
        --markdown encodings.md --csv encodings.csv
    python benchmarks/encodings.py --scenes grid9,fig2 --configs bigm,bigm-tight --time-limit 30
    python benchmarks/encodings.py --table-from encodings.json   # re-render, run nothing
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping

from modcore.bench.matrix import Matrix, load_matrix, with_overrides
from modcore.bench.runner import run_cells
from modcore.bench.store import decode_result, stored_incumbents
from modcore.errors import ModcoreError

ROOT = Path(__file__).resolve().parent.parent
MATRIX = ROOT / "benchmarks" / "encodings.toml"
"""The scenes, the common settings (SCIP, threads 1) and the named configurations."""

REFERENCE = "bigm"
STRICTER = frozenset({"segment"})
"""Configurations that solve a stricter problem: their optimum may only be >= bigm's."""
AGREE = 1e-4
"""Relative tolerance on proven objectives."""
ANYTIME_POINTS = (10.0, 30.0, 60.0, 120.0)


# ---- running ------------------------------------------------------------------------------


def is_baseline(config: Mapping[str, Any]) -> bool:
    """Uniform slicing with m > 1: not exact, for the anytime table only."""
    return config.get("slicing") == "uniform" and config.get("slices", 1) > 1


def configurations(matrix: Matrix) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """The matrix's exact configurations and its baselines, by name, as full settings (for the JSON file)."""
    common = {"backend": matrix.backends[0], "encoding": matrix.encodings[0], "slicing": matrix.slicings[0],
              "slices": matrix.slices[0], "threads": matrix.threads}
    settings = {c["name"]: {**common, **{k: v for k, v in c.items() if k != "name"}} for c in matrix.configs}
    exact = {name: s for name, s in settings.items() if not is_baseline(s)}
    return exact, {name: s for name, s in settings.items() if is_baseline(s)}


def _get(data: Mapping[str, Any], dotted: str) -> Any:
    """``data["a"]["b"]`` for ``"a.b"``; None where a key is missing."""
    value: Any = data
    for key in dotted.split("."):
        if not isinstance(value, Mapping) or key not in value:
            return None
        value = value[key]
    return value


RESULT_FIELDS = {"binaries": "model.binaries", "rows": "model.rows", "warm_start": "slicing.warm_start"}
"""What a run takes from its stored result: the answer's model (not the largest window's), the warm start."""


def run_of(row: Mapping[str, Any]) -> dict[str, Any]:
    """A stored run as this benchmark's record (the keys of its ``--json`` file's runs)."""
    run = {name: _get(decode_result(dict(row)) or {}, key) for name, key in RESULT_FIELDS.items()}
    for name in ("status", "objective", "best_bound", "mip_gap", "build_seconds", "nodes", "root_bound",
                 "first_incumbent_seconds", "first_incumbent_objective"):
        run[name] = row[name]
    run.update(wall=row["solve_seconds"], incumbents=[list(p) for p in stored_incumbents(dict(row))],
               verified=None if row["verified"] is None else bool(row["verified"]),
               message=str(row["message"] or "")[:300], process_seconds=row["elapsed_seconds"])
    return run


def run_benchmark(matrix: Matrix, store: str | None = None) -> dict[str, Any]:
    """Every cell of the matrix (its scenes, its configurations); all runs, by scene, as the ``--json`` data."""
    exact, baselines = configurations(matrix)
    rows = run_cells(matrix.cells(), store)
    results = []
    for scene in matrix.scenes:
        record: dict[str, Any] = {"scene": scene, "name": Path(scene).stem, "runs": {}, "baselines": {}}
        for row in (r for r in rows if r["scene_file"] == scene):
            kind = "runs" if row["config_name"] in exact else "baselines"
            record[kind].setdefault(row["config_name"], []).append(run_of(row))
        results.append(record)
    return {"time_limit": matrix.time_limit, "repeats": matrix.repeats, "configs": {**exact, **baselines},
            "results": results}


# ---- summarising --------------------------------------------------------------------------


def _median(values: Iterable[Any]) -> float | None:
    present = [v for v in values if v is not None]
    return statistics.median(present) if present else None


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the repeats, the statuses seen, and the run of median wall time (for its trace)."""
    numeric = ("objective", "best_bound", "mip_gap", "wall", "binaries", "rows", "build_seconds", "nodes",
               "root_bound", "first_incumbent_seconds", "first_incumbent_objective")
    summary: dict[str, Any] = {key: _median(r.get(key) for r in runs) for key in numeric}
    summary["status"] = "/".join(sorted({str(r.get("status")) for r in runs}))
    summary["optimal"] = all(r.get("status") == "optimal" for r in runs)
    summary["verified"] = all(r.get("verified") for r in runs if r.get("objective") is not None)
    timed = sorted((r for r in runs if r.get("wall") is not None), key=lambda r: r["wall"])
    summary["typical"] = timed[(len(timed) - 1) // 2] if timed else (runs[0] if runs else {})
    return summary


def _relative(a: float, b: float) -> float:
    return abs(a - b) / max(1.0, abs(a), abs(b))


def mismatch(name: str, s: Mapping[str, Any], ref: Mapping[str, Any]) -> str | None:
    """Why ``s`` and the reference disagree on the optimum, or None (only proven optima are checked)."""
    j, j_ref = s.get("objective"), ref.get("objective")
    if j is None or j_ref is None:
        return None
    if name in STRICTER:
        if ref["optimal"] and j < j_ref - AGREE * max(1.0, abs(j_ref)):
            return f"J = {j:.8g} below bigm's optimum {j_ref:.8g} on a stricter problem"
        return None
    if s["optimal"] and ref["optimal"] and _relative(j, j_ref) > AGREE:
        return f"optimum {j:.8g} vs bigm's {j_ref:.8g}"
    if s["optimal"] and j_ref < j - AGREE * max(1.0, abs(j)):
        return f"optimum {j:.8g} above bigm's incumbent {j_ref:.8g}"
    if ref["optimal"] and j < j_ref - AGREE * max(1.0, abs(j_ref)):
        return f"incumbent {j:.8g} below bigm's optimum {j_ref:.8g}"
    return None


def compare(name: str, s: Mapping[str, Any], ref: Mapping[str, Any] | None) -> dict[str, Any]:
    """Against bigm: ``speedup`` (text, and value when both proved), ``gap_closed``, ``mismatch``."""
    out: dict[str, Any] = {"speedup": "", "speedup_value": None, "gap_closed": None, "mismatch": None}
    if ref is None or name == REFERENCE:
        return out
    out["mismatch"] = mismatch(name, s, ref)
    wall, wall_ref = s.get("wall"), ref.get("wall")
    if wall and wall_ref:
        ratio = wall_ref / wall
        if s["optimal"] and ref["optimal"]:
            out["speedup"], out["speedup_value"] = f"{ratio:.2f}x", ratio
        elif s["optimal"]:
            out["speedup"] = f">={ratio:.2f}x"
        elif ref["optimal"]:
            out["speedup"] = f"<={ratio:.2f}x"
    if not (s["optimal"] and ref["optimal"]):
        gap, gap_ref = s.get("mip_gap"), ref.get("mip_gap")
        if s["optimal"]:
            gap = 0.0
        if gap is not None and gap_ref is not None and math.isfinite(gap_ref) and gap_ref > 0:
            out["gap_closed"] = 1.0 - gap / gap_ref
    return out


def incumbent_trace(run: Mapping[str, Any]) -> list[tuple[float, float]]:
    """``(seconds since the solve began, objective)`` of the run's incumbents, improving, final one last.

    From SCIP's trace when there is one; else the first incumbent (when
    reported) and the final answer.  For the warm-started strategy the
    sliced answer comes first and the exact solve's times are shifted by
    the time it took.
    """
    points: list[tuple[float, float]] = []
    offset = 0.0
    warm = run.get("warm_start")
    if isinstance(warm, Mapping) and warm.get("objective") is not None and warm.get("seconds") is not None:
        offset = float(warm["seconds"])
        points.append((offset, float(warm["objective"])))
    trace = run.get("incumbents") or []
    if trace:
        points += [(offset + float(t), float(j)) for t, j in trace]
    elif run.get("first_incumbent_seconds") is not None and run.get("first_incumbent_objective") is not None:
        points.append((offset + float(run["first_incumbent_seconds"]), float(run["first_incumbent_objective"])))
    if run.get("objective") is not None and run.get("wall") is not None:
        points.append((float(run["wall"]), float(run["objective"])))
    points.sort()
    best: list[tuple[float, float]] = []
    for t, j in points:
        if not best or j < best[-1][1]:
            best.append((t, j))
    return best


def first_incumbent(run: Mapping[str, Any]) -> tuple[float, float] | None:
    """When the run had its first incumbent and its cost (the sliced answer for warmstart); None if unknown."""
    known = run.get("incumbents") or run.get("first_incumbent_seconds") is not None or run.get("warm_start")
    trace = incumbent_trace(run) if known else []
    return trace[0] if trace else None


def incumbent_at(trace: list[tuple[float, float]], seconds: float) -> float | None:
    """The best objective found by ``seconds``, or None."""
    found = [j for t, j in trace if t <= seconds]
    return min(found) if found else None


def best_baseline_at(baselines: Mapping[str, Mapping[str, Any]], seconds: float) -> tuple[float, str] | None:
    """The best uniform-m objective whose whole solve took at most ``seconds``, and its name."""
    done = [(s["objective"], name) for name, s in baselines.items()
            if s.get("objective") is not None and s.get("wall") is not None and s["wall"] <= seconds]
    return min(done) if done else None


# ---- tables -------------------------------------------------------------------------------


def _num(value: float | None, digits: int = 5) -> str:
    return "" if value is None else f"{value:.{digits}g}"


def _secs(value: float | None) -> str:
    return "" if value is None else f"{value:.1f}"


def _gap(value: float | None) -> str:
    return "" if value is None else ("inf" if not math.isfinite(value) else f"{100 * value:.2g}%")


def scene_rows(record: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One summary per configuration of a scene, with its comparison against bigm."""
    summaries = {name: summarise(runs) for name, runs in record["runs"].items()}
    ref = summaries.get(REFERENCE)
    return [{"config": name, **s, **compare(name, s, ref)} for name, s in summaries.items()]


def scene_table(record: Mapping[str, Any]) -> str:
    """The per-configuration table of one scene."""
    lines = ["| config | status | wall s | J | root bd | bound | gap | bin | rows | nodes | build s | "
             "1st inc s / J | vs bigm | gap closed |",
             "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]
    for row in scene_rows(record):
        status = row["status"] + ("" if row["verified"] else " NOT VERIFIED")
        first = first_incumbent(row["typical"])
        first_text = "" if first is None else f"{_secs(first[0])} / {_num(first[1])}"
        versus = row["speedup"] + (" **MISMATCH**" if row["mismatch"] else "")
        closed = "" if row["gap_closed"] is None else f"{100 * row['gap_closed']:.0f}%"
        nodes = "" if row["nodes"] is None else f"{row['nodes']:.0f}"
        size = [("" if row[k] is None else f"{row[k]:.0f}") for k in ("binaries", "rows")]
        lines.append(f"| {row['config']} | {status} | {_secs(row['wall'])} | {_num(row['objective'], 7)} | "
                     f"{_num(row['root_bound'])} | {_num(row['best_bound'], 7)} | {_gap(row['mip_gap'])} | "
                     f"{size[0]} | {size[1]} | {nodes} | {_num(row['build_seconds'], 2)} | {first_text} | "
                     f"{versus} | {closed} |")
    return "\n".join(lines)


def anytime_points(time_limit: float, points: Iterable[float] = ANYTIME_POINTS) -> list[float]:
    """The time points up to the limit, the limit itself last."""
    kept = sorted(p for p in points if p < time_limit)
    return kept + [time_limit]


def anytime_table(record: Mapping[str, Any], points: list[float]) -> str:
    """Incumbent of each exact configuration at each time point, and the best uniform-m done by then."""
    traces = {name: incumbent_trace(summarise(runs)["typical"]) for name, runs in record["runs"].items()}
    baselines = {name: summarise(runs) for name, runs in record["baselines"].items()}
    lines = ["| t s | " + " | ".join(traces) + " | best uniform (m) |", "|--:|" + "--:|" * (len(traces) + 1)]
    for t in points:
        cells = [_num(incumbent_at(trace, t)) or "-" for trace in traces.values()]
        best = best_baseline_at(baselines, t)
        cells.append("-" if best is None else f"{_num(best[0])} ({best[1].removeprefix('uniform-')})")
        lines.append(f"| {t:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def mismatches(data: Mapping[str, Any]) -> list[str]:
    """Every objective disagreement with bigm, as ``scene / config: why``."""
    return [f"{record['name']} / {row['config']}: {row['mismatch']}"
            for record in data["results"] for row in scene_rows(record) if row["mismatch"]]


def markdown(data: Mapping[str, Any], points: Iterable[float] = ANYTIME_POINTS) -> str:
    """Both tables of every scene, and the mismatches, as markdown."""
    at = anytime_points(data["time_limit"], points)
    parts = [f"# Encodings benchmark (SCIP, threads 1, limit {data['time_limit']:g} s, "
             f"{data['repeats']} run(s) each; medians)", ""]
    for record in data["results"]:
        parts += [f"## {record['name']}", "", scene_table(record), ""]
        if record["runs"]:
            parts += [f"Anytime ({record['name']}): best objective found by t", "", anytime_table(record, at), ""]
    wrong = mismatches(data)
    if wrong:
        parts += ["**OBJECTIVE MISMATCHES against bigm:**", ""] + [f"- {w}" for w in wrong]
    else:
        parts.append(f"All proven objectives agree with bigm (rel. {AGREE:g}).")
    return "\n".join(parts) + "\n"


CSV_FIELDS = ("scene", "config", "repeat", "status", "wall", "objective", "best_bound", "mip_gap", "root_bound",
              "binaries", "rows", "nodes", "build_seconds", "first_incumbent_seconds", "first_incumbent_objective",
              "verified", "process_seconds", "message")


def write_csv(data: Mapping[str, Any], path: Path) -> None:
    """One line per run (configurations and baselines)."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for record in data["results"]:
            for kind in ("runs", "baselines"):
                for name, runs in record[kind].items():
                    for i, run in enumerate(runs):
                        writer.writerow({**run, "scene": record["name"], "config": name, "repeat": i + 1})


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
