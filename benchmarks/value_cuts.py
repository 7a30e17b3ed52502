"""Value cuts and presolve rows against bigm: root bound / best known objective, and time to prove.

For every scene, every configuration of ``CONFIGS`` solves the exact problem
with SCIP (threads 1) under the same time limit, one run at a time, each
``python -m modcore.cli solve`` in a child process of its own (a crash is
recorded, not fatal).  Per run: status, objective, SCIP's root bound, the
final bound, the value cuts' own decomposition bound (equal shares, from
``model.encoding``), the sub-solves' seconds (from their records, so also for
a run whose sub-solves came from the disk cache) and the whole time
``sub-solves + model + solve``.  The root ratio is ``root bound / best
known`` with best known the lowest verified objective of the run or the
value given in ``BEST_KNOWN`` (benchmarks/ENCODINGS.md), whichever is lower.

Every run starts with an empty sub-solve cache (a fresh ``MODCORE_CACHE_DIR``):
its ``total s`` is the whole process, sub-solves solved in it.  With
``--shared-cache`` the runs of one scene share one folder (the second
value-cuts configuration reuses the first's sub-solves; its ``total s`` still
counts their recorded seconds).  ``--repeats N`` runs the whole matrix N
times, interleaved (repeat, scene, configuration), and reports per cell the
median total seconds, the statuses and, where neither this configuration nor
``bigm`` proved, the share of ``bigm``'s gap it closed:
``1 - (best - bound) / (best - bound_bigm)`` on the median final bounds.

    python benchmarks/value_cuts.py --time-limit 60 --sub-time-limit 5 --json vc.json --markdown vc.md
    python benchmarks/value_cuts.py --scenes ref:corridor_small,ref:mixed_sizes,ref:fig2_small \
        --configs bigm,bigm+nlp-off,value-cuts+nlp-off --repeats 3 --time-limit 60
    python benchmarks/value_cuts.py --scenes corridor_oneway --configs bigm,value-cuts --time-limit 30
    python benchmarks/value_cuts.py --table-from vc.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Mapping

ROOT = Path(__file__).resolve().parent.parent



def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML for {value!r}")


def config_toml(config: Mapping[str, Any]) -> str:
    """A solve config as TOML: plain keys first, then one table per options mapping."""
    plain = [f"{k} = {_toml(v)}" for k, v in config.items() if not isinstance(v, Mapping)]
    tables = [f"[{k}]\n" + "".join(f"{json.dumps(str(a))} = {_toml(b)}\n" for a, b in v.items())
              for k, v in config.items() if isinstance(v, Mapping)]
    return "\n".join(plain) + "\n\n" + "\n".join(tables)

SCENES = {
    "corridor": "examples/scenes/corridor.toml",
    "corridor_oneway": "examples/scenes/corridor_oneway.toml",
    "grid9": "benchmarks/scenes/grid9.toml",
    "grid16": "benchmarks/scenes/grid16.toml",
    "grid25": "benchmarks/scenes/grid25.toml",
    "random20": "benchmarks/scenes/random20.toml",
    "fig2": "examples/scenes/fig2.toml",
}
"""Scene files by name; ``ref:NAME`` is the conformance reference NAME (modcore.testing.references), written out."""
BEST_KNOWN = {"corridor": 8.428143, "corridor_oneway": 9.293527, "grid9": 19.4252, "grid16": 19.34594, "grid25": 19.612, "random20": 16.54352, "fig2": 127.5578}
"""Best objectives in benchmarks/ENCODINGS.md (120 s and 600 s runs; the one-way corridor's: run 3's
``capped+bigm-tight`` incumbent); the corridors' are not proven."""

SCIP_PARAMETERS = {"heuristics/mpec/freq": -1, "separating/aggregation/freq": -1, "presolving/maxrestarts": 0}
"""``+scip-params``: the main solve without the mpec heuristic, the aggregation separator and restarts (SCIP
statistics of ``mixed_sizes``, loaded machine: mpec 1.7-11.6 s, aggregation 1.2-2.8 s, 2 restarts at the root)."""

COMMON: dict[str, Any] = {"backend": "scip", "slicing": "uniform", "slices": 1, "threads": 1}
CONFIGS: dict[str, dict[str, Any]] = {
    "bigm": {"encoding": "bigm"},
    "bigm-tight": {"encoding": "bigm-tight"},
    "presolve": {"encoding": "value-cuts", "encoding_options": {"value": False, "presolve": True}},
    "value-cuts": {"encoding": "value-cuts", "encoding_options": {}},
    "value-cuts+presolve": {"encoding": "value-cuts", "encoding_options": {"presolve": True}},
    "value-cuts/hull": {"encoding": "value-cuts", "encoding_options": {"base": "hull"}},
    "capped+bigm-tight": {"encoding": "bigm-tight", "slicing": "capped", "slices": 2},
    "capped+value-cuts": {"encoding": "value-cuts", "encoding_options": {"presolve": True}, "slicing": "capped",
                          "slices": 2},
    "bigm+nlp-off": {"encoding": "bigm", "backend_options": {"parameters": {"heuristics/mpec/freq": -1}}},
    "value-cuts+nlp-off": {"encoding": "value-cuts", "encoding_options": {},
                           "backend_options": {"parameters": {"heuristics/mpec/freq": -1}}},
    "value-cuts1+nlp-off": {"encoding": "value-cuts", "encoding_options": {"share_steps": [1]},
                            "backend_options": {"parameters": {"heuristics/mpec/freq": -1}}},
    "value-cuts-all+nlp-off": {"encoding": "value-cuts", "encoding_options": {"skip_implied": False},
                               "backend_options": {"parameters": {"heuristics/mpec/freq": -1}}},
    "bigm+scip-params": {"encoding": "bigm", "backend_options": {"parameters": dict(SCIP_PARAMETERS)}},
    "value-cuts+scip-params": {"encoding": "value-cuts", "encoding_options": {"skip_implied": False},
                               "backend_options": {"parameters": dict(SCIP_PARAMETERS)}},
    "capped+value-cuts+nlp-off": {"encoding": "value-cuts", "encoding_options": {}, "slicing": "capped",
                                  "slices": 2, "backend_options": {"parameters": {"heuristics/mpec/freq": -1}}},
}
"""``+nlp-off``: SCIP's ``mpec`` heuristic off in the main solve (it took 1.7-11.6 s of 8-16 s on
``mixed_sizes``, loaded machine, SCIP statistics); the sub-solves have their own settings."""
REFERENCE = "bigm"


def settings(name: str, sub_time_limit: float) -> dict[str, Any]:
    """The full config of a configuration (value-cuts: its sub-solve limit and the disk cache)."""
    config = {**COMMON, **CONFIGS[name]}
    if config["encoding"] == "value-cuts":
        config["encoding_options"] = {**config["encoding_options"], "cache": "disk",
                                      "sub_time_limit": sub_time_limit}
    return config


def run_once(scene: Path, config: Mapping[str, Any], time_limit: float, cache: Path) -> dict[str, Any]:
    """One solve in a child process; the fields of its result JSON this benchmark reports."""
    with tempfile.TemporaryDirectory() as folder:
        cfg, out = Path(folder) / "config.toml", Path(folder) / "result.json"
        cfg.write_text(config_toml(config), encoding="utf-8")
        command = [sys.executable, "-m", "modcore.cli", "solve", str(scene), "--config", str(cfg),
                   "--time-limit", str(time_limit), "--json", str(out), "--quiet"]
        env = {**os.environ, "MODCORE_CACHE_DIR": str(cache)}
        start = time.perf_counter()
        try:
            proc = subprocess.run(command, capture_output=True, text=True, timeout=6 * time_limit + 600, cwd=ROOT,
                                  env=env)
        except subprocess.TimeoutExpired:
            return {"status": "killed", "process_seconds": time.perf_counter() - start}
        elapsed = time.perf_counter() - start
        if not out.exists():
            return {"status": "crashed" if proc.returncode < 0 else "error", "process_seconds": elapsed,
                    "message": (proc.stderr or proc.stdout).strip()[-300:]}
        data = json.loads(out.read_text(encoding="utf-8"))
    encoding = (data.get("model") or {}).get("encoding") or {}
    subs = encoding.get("sub_bounds") or []
    sub_seconds = sum(float(s.get("seconds") or 0.0) for s in subs)
    build = float((data.get("model") or {}).get("build_seconds") or 0.0)
    cached = bool(subs) and all(s.get("cached") for s in subs)
    wall = float(data.get("solve_seconds") or 0.0)
    return {
        "status": data.get("status"), "objective": data.get("objective"), "best_bound": data.get("best_bound"),
        "gap": data.get("mip_gap"), "root_bound": ((data.get("extra") or {}).get("anytime") or {}).get("root_bound"),
        "decomposition_bound": encoding.get("decomposition_bound"), "value_cuts": encoding.get("value_cuts"),
        "groups": encoding.get("groups"), "presolve": encoding.get("presolve"), "skipped": encoding.get("skipped"),
        "nodes": (data.get("extra") or {}).get("nodes"),
        "sub_seconds": round(sub_seconds, 2), "wall": wall,
        "total": round(wall + (build if not cached else build + sub_seconds), 2),
        "binaries": (data.get("model") or {}).get("binaries"), "rows": (data.get("model") or {}).get("rows"),
        "verified": (data.get("verification") or {}).get("ok"), "process_seconds": round(elapsed, 2),
    }


def scene_path(name: str, folder: Path) -> Path:
    """The scene file of ``name``: a file of ``SCENES``, or a reference problem written to ``folder``."""
    if not name.startswith("ref:"):
        return ROOT / SCENES[name]
    from modcore.scenegen import scene_to_toml
    from modcore.testing.references import reference_problem

    problem = reference_problem(name[4:])
    path = folder / f"{name[4:]}.toml"
    path.write_text(scene_to_toml(problem.scene, f"reference {name[4:]}: J* = {problem.objective}"), encoding="utf-8")
    BEST_KNOWN[name] = float(problem.objective) if problem.objective is not None else None  # type: ignore[assignment]
    return path


def _num(value: Any, digits: int = 5) -> str:
    return "" if value is None else f"{float(value):.{digits}g}"


def median_run(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The run of median total seconds (the upper median of an even count), with every repeat's totals and statuses."""
    ordered = sorted(runs, key=lambda r: float(r.get("total") or r.get("process_seconds") or 0.0))
    run = dict(ordered[len(ordered) // 2])
    run["totals"] = [r.get("total") for r in runs]
    run["statuses"] = [r.get("status") for r in runs]
    bounds = sorted(float(r["best_bound"]) for r in runs if r.get("best_bound") is not None)
    if bounds:
        run["median_bound"] = bounds[len(bounds) // 2]
    return run


def gap_closed(best: float | None, bound: float | None, reference_bound: float | None) -> float | None:
    """The share of the reference's gap to ``best`` that ``bound`` closes: ``1 - (best - bound) / (best - ref)``."""
    if best is None or bound is None or reference_bound is None or best - reference_bound <= 0:
        return None
    return 1.0 - (best - bound) / (best - reference_bound)


def markdown(data: Mapping[str, Any]) -> str:
    """The table: per scene and configuration, status, J, bounds, root / best known, times, vs bigm."""
    lines = ["| scene | config | status | J | root bd | decomp. bd | root / best | final bd | total s | sub s | vs bigm "
             "| bigm gap closed |",
             "|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]
    known = {**BEST_KNOWN, **data.get("best_known", {})}
    for scene, runs in data["runs"].items():
        objectives = [r["objective"] for r in runs.values() if r.get("objective") is not None and r.get("verified")]
        best = min(objectives + ([known[scene]] if known.get(scene) is not None else []), default=None)
        ref = runs.get(REFERENCE, {})
        for name, run in runs.items():
            ratio = "" if best is None or run.get("root_bound") is None else f"{run['root_bound'] / best:.3f}"
            versus, closed = "", ""
            proved = all(s == "optimal" for s in run.get("statuses") or [run.get("status")])
            ref_proved = all(s == "optimal" for s in ref.get("statuses") or [ref.get("status")])
            if name != REFERENCE and proved:
                if ref_proved:
                    versus = f"{ref['total'] / max(run['total'], 1e-9):.2f}x"
                elif ref.get("total"):
                    versus = f">= {ref['total'] / max(run['total'], 1e-9):.2f}x"
            if name != REFERENCE and not ref_proved:
                share = gap_closed(best, run.get("median_bound", run.get("best_bound")),
                                   ref.get("median_bound", ref.get("best_bound")))
                closed = "" if share is None else f"{100 * share:.0f} %"
            status = run.get("status") if not run.get("statuses") else "/".join(
                sorted(set(str(s) for s in run["statuses"])))
            total = _num(run.get("total"), 4)
            if run.get("totals") and len(run["totals"]) > 1:
                total += " (" + ", ".join(_num(t, 3) for t in run["totals"]) + ")"
            lines.append(f"| {scene} | {name} | {status} | {_num(run.get('objective'), 7)} | "
                         f"{_num(run.get('root_bound'))} | {_num(run.get('decomposition_bound'))} | {ratio} | "
                         f"{_num(run.get('median_bound', run.get('best_bound')))} | "
                         f"{total} | {_num(run.get('sub_seconds'), 3)} | {versus} | {closed} |")
    lines.append("")
    repeats = data.get("repeats", 1)
    lines.append(f"best known: the lowest verified J of the run or {known} (ENCODINGS.md, references); time limit "
                 f"{data['time_limit']} s, sub-solves {data['sub_time_limit']} s each; "
                 + (f"medians of {repeats} interleaved repeats (each repeat's total in brackets), "
                    if repeats > 1 else "")
                 + ("sub-solves cached across the runs of a scene" if data.get("shared_cache")
                    else "every run with an empty sub-solve cache"))
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default="corridor,corridor_oneway,grid16,grid25,random20")
    parser.add_argument("--configs", default="bigm,presolve,value-cuts,value-cuts+presolve")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--sub-time-limit", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=1, help="run the matrix this many times; medians")
    parser.add_argument("--shared-cache", action="store_true",
                        help="the runs of a scene share one sub-solve cache (default: every run starts empty)")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--table-from", type=Path)
    args = parser.parse_args(argv)
    if args.table_from:
        print(markdown(json.loads(args.table_from.read_text(encoding="utf-8"))), end="")
        return 0
    scenes = [s for s in args.scenes.split(",") if s]
    configs = [c for c in args.configs.split(",") if c]
    for name in scenes:
        if name not in SCENES and not name.startswith("ref:"):
            parser.error(f"--scenes: unknown scene {name!r}; known: {', '.join(SCENES)}")
    for name in configs:
        if name not in CONFIGS:
            parser.error(f"--configs: unknown configuration {name!r}; known: {', '.join(CONFIGS)}")
    if args.repeats < 1:
        parser.error(f"--repeats: must be >= 1, got {args.repeats}")
    data: dict[str, Any] = {"time_limit": args.time_limit, "sub_time_limit": args.sub_time_limit,
                            "repeats": args.repeats, "shared_cache": args.shared_cache, "runs": {}, "all_runs": {}}
    with tempfile.TemporaryDirectory() as folder:
        paths = {scene: scene_path(scene, Path(folder)) for scene in scenes}
        for repeat in range(args.repeats):
            for scene in scenes:
                shared = Path(folder) / f"cache-{scene.replace(':', '_')}"
                for name in configs:
                    cache = shared if args.shared_cache else Path(tempfile.mkdtemp(dir=folder, prefix="cache-"))
                    run = run_once(paths[scene], settings(name, args.sub_time_limit), args.time_limit, cache)
                    runs = data["all_runs"].setdefault(scene, {}).setdefault(name, [])
                    runs.append(run)
                    data["runs"].setdefault(scene, {})[name] = median_run(runs)
                    data["best_known"] = {k: v for k, v in BEST_KNOWN.items() if v is not None}
                    print(f"[{repeat + 1}/{args.repeats}] {scene} {name}: {run.get('status')} J={run.get('objective')} "
                          f"root={run.get('root_bound')} bound={run.get('best_bound')} total={run.get('total')} "
                          f"sub={run.get('sub_seconds')}", file=sys.stderr, flush=True)
                    if args.json:
                        args.json.write_text(json.dumps(data, indent=1), encoding="utf-8")
    table = markdown(data)
    if args.markdown:
        args.markdown.write_text(table, encoding="utf-8")
    print(table, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
