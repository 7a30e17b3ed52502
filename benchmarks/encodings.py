"""Collision encodings and exact strategies side by side with SCIP: time to prove, bounds, gaps, anytime.

For every scene, every configuration of ``CONFIGS`` (an encoding, or the
warm-started exact strategy) solves the exact problem with SCIP (threads 1)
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
  ``extra.anytime.incumbents``; without one only the first and the final
  incumbent are known), next to the best uniform-m objective whose whole solve
  took no longer.

Every run is ``python -m modcore.cli solve SCENE --config CFG.toml --time-limit T
--json OUT --quiet`` in a child process of its own (as ``benchmarks/backends.py``):
a crash or a hang (killed after 3 T + 60 s) is recorded, not fatal.  Runs
are sequential, one SCIP at a time.  Reproduce (from the repository root):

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
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

ROOT = Path(__file__).resolve().parent.parent

DEFAULT_SCENES = (
    "examples/scenes/corridor.toml", "examples/scenes/fig2.toml", "benchmarks/scenes/grid9.toml",
    "benchmarks/scenes/grid16.toml", "benchmarks/scenes/grid25.toml", "examples/scenes/square.toml",
    "benchmarks/scenes/random20.toml",
)
COMMON: dict[str, Any] = {"backend": "scip", "encoding": "bigm", "slicing": "uniform", "slices": 1, "threads": 1}
"""Every run's config starts from this; a configuration overrides keys of it."""

NO_NLP_HEURISTICS = {"heuristics/subnlp/freq": -1, "heuristics/nlpdiving/freq": -1}
"""SCIP's NLP heuristics (Ipopt on the epigraph and cone rows) switched off."""

CONFIGS: dict[str, dict[str, Any]] = {
    "bigm": {"encoding": "bigm"},
    "bigm-tight": {"encoding": "bigm-tight"},
    "log2": {"encoding": "log2"},
    "indicator": {"encoding": "indicator"},
    "lazy": {"encoding": "lazy", "encoding_options": {"base": "bigm-tight"}},
    "segment": {"encoding": "segment"},
    "warmstart+bigm-tight": {"encoding": "bigm-tight", "slicing": "warmstart", "slices": 2},
    "warmstart-nocap": {"encoding": "bigm-tight", "slicing": "warmstart", "slices": 2,
                        "slicing_options": {"cap": False}},
    "warmstart+bigm": {"encoding": "bigm", "slicing": "warmstart", "slices": 2},
    "warmstart+cpsat": {"encoding": "bigm-tight", "slicing": "warmstart", "slices": 2,
                        "slicing_options": {"incumbent": "both"}},
    "warmstart+lazy": {"encoding": "lazy", "encoding_options": {"base": "bigm-tight"}, "slicing": "warmstart",
                       "slices": 2},
    "hull": {"encoding": "hull"},
    "hull-all": {"encoding": "hull", "encoding_options": {"pairs": "all"}},
    "warmstart+hull": {"encoding": "hull", "slicing": "warmstart", "slices": 2},
    "warmstart+bigm-tight-m3": {"encoding": "bigm-tight", "slicing": "warmstart", "slices": 3},
    "warmstart+tight>hull": {"encoding": "hull", "slicing": "warmstart", "slices": 2,
                             "slicing_options": {"incumbent_encoding": "bigm-tight"}},
    "bigm-nonlp": {"encoding": "bigm", "backend_options": {"parameters": NO_NLP_HEURISTICS}},
    "hull-nonlp": {"encoding": "hull", "backend_options": {"parameters": NO_NLP_HEURISTICS}},
    "warmstart+hull-nonlp": {"encoding": "hull", "slicing": "warmstart", "slices": 2,
                             "backend_options": {"parameters": NO_NLP_HEURISTICS}},
}
"""The exact configurations compared (one line each); ``bigm`` is the reference of the ratios."""

BASELINES: dict[str, dict[str, Any]] = {f"uniform-m{m}": {"slicing": "uniform", "slices": m} for m in range(2, 6)}
"""Uniform slicing with the paper's big-M: not exact, for the anytime table only."""

REFERENCE = "bigm"
STRICTER = frozenset({"segment"})
"""Configurations that solve a stricter problem: their optimum may only be >= bigm's."""
AGREE = 1e-4
"""Relative tolerance on proven objectives."""
ANYTIME_POINTS = (10.0, 30.0, 60.0, 120.0)


# ---- running ------------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    """One TOML value: bool, number, string, list or inline table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_key(key: str) -> str:
    """A TOML key: bare when it can be, else quoted (SCIP parameters hold '/')."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def config_toml(settings: Mapping[str, Any]) -> str:
    """A config mapping as the TOML ``modcore solve --config`` reads: keys first, then option tables."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in settings.items() if not isinstance(v, Mapping)]
    for table, content in settings.items():
        if isinstance(content, Mapping):
            lines += ["", f"[{table}]"] + [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in content.items()]
    return "\n".join(lines) + "\n"


def settings_of(name: str) -> dict[str, Any]:
    """The full config mapping of a configuration or baseline."""
    overrides = CONFIGS.get(name, BASELINES.get(name))
    if overrides is None:
        raise KeyError(f"unknown configuration {name!r}; known: {', '.join([*CONFIGS, *BASELINES])}")
    return {**COMMON, **overrides}


def _get(data: Mapping[str, Any], dotted: str) -> Any:
    """``data["a"]["b"]`` for ``"a.b"``; None where a key is missing."""
    value: Any = data
    for key in dotted.split("."):
        if not isinstance(value, Mapping) or key not in value:
            return None
        value = value[key]
    return value


FIELDS = {
    "status": "status", "objective": "objective", "best_bound": "best_bound", "mip_gap": "mip_gap",
    "wall": "solve_seconds", "binaries": "model.binaries", "rows": "model.rows",
    "build_seconds": "model.build_seconds", "nodes": "extra.nodes", "root_bound": "extra.anytime.root_bound",
    "first_incumbent_seconds": "extra.anytime.first_incumbent_seconds",
    "first_incumbent_objective": "extra.anytime.first_incumbent_objective",
    "incumbents": "extra.anytime.incumbents", "verified": "verification.ok", "warm_start": "slicing.warm_start",
    "message": "message",
}
"""What a run keeps from its result JSON: our name -> dotted key (missing -> None)."""


def collect(data: Mapping[str, Any]) -> dict[str, Any]:
    """The benchmark's fields of one result JSON."""
    run = {name: _get(data, key) for name, key in FIELDS.items()}
    run["message"] = str(run["message"] or "")[:300]
    return run


def run_once(scene: Path, settings: Mapping[str, Any], time_limit: float) -> dict[str, Any]:
    """One ``modcore solve`` in a child process with ``settings`` as its config file; what it reported."""
    with tempfile.TemporaryDirectory() as folder:
        config, out = Path(folder) / "config.toml", Path(folder) / "result.json"
        config.write_text(config_toml(settings), encoding="utf-8")
        command = [sys.executable, "-m", "modcore.cli", "solve", str(scene), "--config", str(config),
                   "--time-limit", str(time_limit), "--json", str(out), "--quiet"]
        start = time.perf_counter()
        try:
            proc = subprocess.run(command, capture_output=True, text=True, timeout=3 * time_limit + 60, cwd=ROOT)
        except subprocess.TimeoutExpired:
            return {"status": "killed", "process_seconds": time.perf_counter() - start}
        elapsed = time.perf_counter() - start
        if not out.exists():
            return {"status": "crashed" if proc.returncode < 0 else "error", "process_seconds": elapsed,
                    "returncode": proc.returncode, "message": (proc.stderr or proc.stdout).strip()[-300:]}
        run = collect(json.loads(out.read_text(encoding="utf-8")))
        run.update(process_seconds=elapsed, returncode=proc.returncode)
        return run


def _fmt_seconds(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f} s"


def run_benchmark(scenes: Iterable[Path], configs: list[str], baselines: list[str], time_limit: float,
                  repeats: int = 1, log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every configuration and baseline on every scene, ``repeats`` times each; all runs, by scene."""
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    results = []
    for scene in scenes:
        record: dict[str, Any] = {"scene": str(scene), "name": scene.stem, "runs": {}, "baselines": {}}
        for name in [*configs, *baselines]:
            kind = "runs" if name in configs else "baselines"
            for repeat in range(repeats):
                run = run_once(scene, settings_of(name), time_limit)
                record[kind].setdefault(name, []).append(run)
                log(f"{scene.stem:12s} {name:22s} {repeat + 1}/{repeats}: {run['status']!s:11s} "
                    f"J = {run.get('objective')!s:20.20s} {_fmt_seconds(run.get('wall'))}")
        results.append(record)
    return {"time_limit": time_limit, "repeats": repeats,
            "configs": {n: settings_of(n) for n in [*configs, *baselines]}, "results": results}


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


def _names(text: str, known: Mapping[str, Any], what: str, parser: argparse.ArgumentParser) -> list[str]:
    """A comma-separated selection, checked against ``known`` ('none' or '' selects nothing)."""
    names = [n.strip() for n in text.split(",") if n.strip() and n.strip() != "none"]
    unknown = [n for n in names if n not in known]
    if unknown:
        parser.error(f"unknown {what}: {', '.join(unknown)}; known: {', '.join(known)}")
    return names


def select_scenes(text: str | None, parser: argparse.ArgumentParser) -> list[Path]:
    """The default scenes, or those named by stem (or given as paths) in ``text``."""
    defaults = {Path(s).stem: ROOT / s for s in DEFAULT_SCENES}
    if not text:
        return list(defaults.values())
    scenes = []
    for item in (s.strip() for s in text.split(",") if s.strip()):
        path = defaults.get(item) or Path(item)
        if not path.exists():
            parser.error(f"no scene {item!r}: give a stem of {', '.join(defaults)} or a TOML path")
        scenes.append(path)
    return scenes


def main(argv: list[str] | None = None) -> int:
    """Parse the flags, run (or re-read) the benchmark, write the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", help="comma-separated scene stems (or TOML paths); default: all seven")
    parser.add_argument("--configs", default=",".join(CONFIGS),
                        help=f"exact configurations (default: {','.join(CONFIGS)})")
    parser.add_argument("--baselines", default=",".join(BASELINES),
                        help="uniform-m baselines for the anytime table, or 'none'")
    parser.add_argument("--time-limit", type=float, default=120.0, help="seconds per run (default 120)")
    parser.add_argument("--repeats", type=int, default=1, help="runs per scene and configuration (default 1)")
    parser.add_argument("--anytime", default=",".join(f"{p:g}" for p in ANYTIME_POINTS), help="time points, s")
    parser.add_argument("--json", help="write every run here")
    parser.add_argument("--markdown", help="write the tables here (they are printed too)")
    parser.add_argument("--csv", help="write one line per run here")
    parser.add_argument("--table-from", metavar="JSON", help="render an earlier --json file, run nothing")
    args = parser.parse_args(argv)
    points = [float(p) for p in args.anytime.split(",") if p.strip()]
    if args.table_from:
        data = json.loads(Path(args.table_from).read_text(encoding="utf-8"))
    else:
        configs = _names(args.configs, CONFIGS, "configuration", parser)
        baselines = _names(args.baselines, BASELINES, "baseline", parser)
        data = run_benchmark(select_scenes(args.scenes, parser), configs, baselines, args.time_limit, args.repeats)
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
