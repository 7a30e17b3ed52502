"""Configurations side by side against a reference: speed-up, gap closed, agreement, anytime (markdown, CSV).

The report of ``benchmarks/encodings.py`` and of ``modcore bench --compare
REFERENCE``.  Its data are plain JSON (the script's ``--json`` file)::

    {"time_limit": T, "repeats": r, "configs": {name: settings},
     "results": [{"scene": path, "name": stem, "runs": {config: [run, ...]},
                  "baselines": {config: [run, ...]}}],
     "reference": "bigm", "stricter": ["segment"], "title": ..., "setting": ...}

(the last four optional: files written before they existed get these
defaults), each run the keys of :func:`run_of`, made from a store row by
:func:`comparison_data`.  Per scene it gives one row per exact
configuration (status, median wall, objective, root and final bound, gap,
model size, nodes, build time, the first incumbent, and against the
reference the speed-up or the share of its gap closed, with proven
objectives checked to agree within ``AGREE``) and an anytime table (each
configuration's best incumbent by each time point, beside the best baseline
-- a sliced, not exact, configuration -- done by then).
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from modcore.bench.store import decode_result, stored_incumbents

REFERENCE = "bigm"
"""The default reference of the ratios."""
STRICTER = frozenset({"segment"})
"""Configurations that solve a stricter problem by default: their optimum may only be >= the reference's."""
AGREE = 1e-4
"""Relative tolerance on proven objectives."""
ANYTIME_POINTS = (10.0, 30.0, 60.0, 120.0)


# ---- runs from the store ------------------------------------------------------------------


def is_baseline(config: Mapping[str, Any]) -> bool:
    """Uniform slicing with m > 1: not exact, for the anytime table only."""
    return config.get("slicing") == "uniform" and config.get("slices", 1) > 1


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



def comparison_data(rows: Sequence[Mapping[str, Any]], reference: str = REFERENCE,
                    stricter: Iterable[str] = STRICTER, title: str = "Encodings benchmark",
                    setting: str | None = None) -> dict[str, Any]:
    """The report's data from store rows (one per run), by scene and configuration, in the rows' order.

    A row's configuration is its ``config_name`` (else ``encoding/slicing m=M``);
    a sliced one (uniform, m > 1) is a baseline, the rest are exact.
    """
    results: dict[str, dict[str, Any]] = {}
    configs: dict[str, dict[str, Any]] = {}
    limits, repeats, backends, threads = set(), 1, [], set()
    for row in rows:
        cell = json.loads(row.get("config") or "{}")
        name = row.get("config_name") or f"{row['encoding']}/{row['slicing']} m={row['m']}"
        configs.setdefault(name, {k: cell.get(k) for k in ("backend", "encoding", "slicing", "slices", "threads")})
        record = results.setdefault(row["scene_file"], {"scene": row["scene_file"], "name": Path(row["scene_file"]).stem,
                                                        "runs": {}, "baselines": {}})
        kind = "baselines" if is_baseline(configs[name]) else "runs"
        record[kind].setdefault(name, []).append(run_of(row))
        limits.add(row.get("time_limit"))
        repeats = max(repeats, int(row.get("repeat") or 0) + 1)
        backends += [row["backend"]] if row["backend"] not in backends else []
        threads.add(cell.get("threads"))
    if setting is None:
        setting = ", ".join(b.upper() if b == "scip" else b for b in backends)
        setting += f", threads {threads.pop()}" if len(threads) == 1 and None not in threads else ""
    limit = max((t for t in limits if t is not None), default=0.0)
    return {"time_limit": limit, "repeats": repeats, "configs": configs, "results": list(results.values()),
            "reference": reference, "stricter": sorted(stricter), "title": title, "setting": setting}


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


def mismatch(name: str, s: Mapping[str, Any], ref: Mapping[str, Any], reference: str = REFERENCE,
             stricter: Iterable[str] = STRICTER) -> str | None:
    """Why ``s`` and the reference disagree on the optimum, or None (only proven optima are checked)."""
    j, j_ref = s.get("objective"), ref.get("objective")
    if j is None or j_ref is None:
        return None
    if name in stricter:
        if ref["optimal"] and j < j_ref - AGREE * max(1.0, abs(j_ref)):
            return f"J = {j:.8g} below {reference}'s optimum {j_ref:.8g} on a stricter problem"
        return None
    if s["optimal"] and ref["optimal"] and _relative(j, j_ref) > AGREE:
        return f"optimum {j:.8g} vs {reference}'s {j_ref:.8g}"
    if s["optimal"] and j_ref < j - AGREE * max(1.0, abs(j)):
        return f"optimum {j:.8g} above {reference}'s incumbent {j_ref:.8g}"
    if ref["optimal"] and j < j_ref - AGREE * max(1.0, abs(j_ref)):
        return f"incumbent {j:.8g} below {reference}'s optimum {j_ref:.8g}"
    return None


def compare(name: str, s: Mapping[str, Any], ref: Mapping[str, Any] | None, reference: str = REFERENCE,
            stricter: Iterable[str] = STRICTER) -> dict[str, Any]:
    """Against the reference: ``speedup`` (text, and value when both proved), ``gap_closed``, ``mismatch``."""
    out: dict[str, Any] = {"speedup": "", "speedup_value": None, "gap_closed": None, "mismatch": None}
    if ref is None or name == reference:
        return out
    out["mismatch"] = mismatch(name, s, ref, reference, stricter)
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


def against(data: Mapping[str, Any]) -> tuple[str, frozenset[str]]:
    """The data's reference and stricter configurations (the defaults for files written before they were kept)."""
    return data.get("reference", REFERENCE), frozenset(data.get("stricter", STRICTER))


def scene_rows(record: Mapping[str, Any], reference: str = REFERENCE,
               stricter: Iterable[str] = STRICTER) -> list[dict[str, Any]]:
    """One summary per configuration of a scene, with its comparison against the reference."""
    summaries = {name: summarise(runs) for name, runs in record["runs"].items()}
    ref = summaries.get(reference)
    return [{"config": name, **s, **compare(name, s, ref, reference, stricter)} for name, s in summaries.items()]


def scene_table(record: Mapping[str, Any], reference: str = REFERENCE, stricter: Iterable[str] = STRICTER) -> str:
    """The per-configuration table of one scene."""
    lines = ["| config | status | wall s | J | root bd | bound | gap | bin | rows | nodes | build s | "
             f"1st inc s / J | vs {reference} | gap closed |",
             "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]
    for row in scene_rows(record, reference, stricter):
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
    """Every objective disagreement with the reference, as ``scene / config: why``."""
    return [f"{record['name']} / {row['config']}: {row['mismatch']}"
            for record in data["results"] for row in scene_rows(record, *against(data)) if row["mismatch"]]


def markdown(data: Mapping[str, Any], points: Iterable[float] = ANYTIME_POINTS) -> str:
    """Both tables of every scene, and the mismatches, as markdown."""
    at = anytime_points(data["time_limit"], points)
    reference, stricter = against(data)
    parts = [f"# {data.get('title', 'Encodings benchmark')} ({data.get('setting', 'SCIP, threads 1')}, "
             f"limit {data['time_limit']:g} s, {data['repeats']} run(s) each; medians)", ""]
    for record in data["results"]:
        parts += [f"## {record['name']}", "", scene_table(record, reference, stricter), ""]
        if record["runs"]:
            parts += [f"Anytime ({record['name']}): best objective found by t", "", anytime_table(record, at), ""]
    wrong = mismatches(data)
    if wrong:
        parts += [f"**OBJECTIVE MISMATCHES against {reference}:**", ""] + [f"- {w}" for w in wrong]
    else:
        parts.append(f"All proven objectives agree with {reference} (rel. {AGREE:g}).")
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

