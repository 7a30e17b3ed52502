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

Sub-solve bounds are cached on disk in a fresh folder for the run
(``MODCORE_CACHE_DIR``), so the second value-cuts configuration of a scene
reuses the first's sub-solves; its ``total s`` still counts them.

    python benchmarks/value_cuts.py --time-limit 60 --sub-time-limit 5 --json vc.json --markdown vc.md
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
    "grid16": "benchmarks/scenes/grid16.toml",
    "grid25": "benchmarks/scenes/grid25.toml",
    "random20": "benchmarks/scenes/random20.toml",
    "fig2": "examples/scenes/fig2.toml",
}
"""Scene files by name; ``ref:NAME`` is the conformance reference NAME (modcore.testing.references), written out."""
BEST_KNOWN = {"corridor": 8.428143, "grid16": 19.34594, "grid25": 19.612, "random20": 16.54352, "fig2": 127.5578}
"""Best objectives in benchmarks/ENCODINGS.md (120 s and 600 s runs); the corridor's is not proven."""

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
}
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
        "groups": encoding.get("groups"), "presolve": encoding.get("presolve"),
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


def markdown(data: Mapping[str, Any]) -> str:
    """The table: per scene and configuration, status, J, bounds, root / best known, times, vs bigm."""
    lines = ["| scene | config | status | J | root bd | decomp. bd | root / best | final bd | total s | sub s | vs bigm |",
             "|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|"]
    known = {**BEST_KNOWN, **data.get("best_known", {})}
    for scene, runs in data["runs"].items():
        objectives = [r["objective"] for r in runs.values() if r.get("objective") is not None and r.get("verified")]
        best = min(objectives + ([known[scene]] if known.get(scene) is not None else []), default=None)
        ref = runs.get(REFERENCE, {})
        for name, run in runs.items():
            ratio = "" if best is None or run.get("root_bound") is None else f"{run['root_bound'] / best:.3f}"
            versus = ""
            if name != REFERENCE and run.get("status") == "optimal":
                if ref.get("status") == "optimal":
                    versus = f"{ref['total'] / max(run['total'], 1e-9):.2f}x"
                elif ref.get("total"):
                    versus = f">= {ref['total'] / max(run['total'], 1e-9):.2f}x"
            lines.append(f"| {scene} | {name} | {run.get('status')} | {_num(run.get('objective'), 7)} | "
                         f"{_num(run.get('root_bound'))} | {_num(run.get('decomposition_bound'))} | {ratio} | "
                         f"{_num(run.get('best_bound'))} | "
                         f"{_num(run.get('total'), 4)} | {_num(run.get('sub_seconds'), 3)} | {versus} |")
    lines.append("")
    lines.append(f"best known: the lowest verified J of the run or {known} (ENCODINGS.md, references); time limit "
                 f"{data['time_limit']} s, sub-solves {data['sub_time_limit']} s each")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default="corridor,corridor_oneway,grid16,grid25,random20")
    parser.add_argument("--configs", default="bigm,presolve,value-cuts,value-cuts+presolve")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--sub-time-limit", type=float, default=5.0)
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
    data: dict[str, Any] = {"time_limit": args.time_limit, "sub_time_limit": args.sub_time_limit, "runs": {}}
    with tempfile.TemporaryDirectory() as cache:
        for scene in scenes:
            data["runs"][scene] = {}
            path = scene_path(scene, Path(cache))
            for name in configs:
                run = run_once(path, settings(name, args.sub_time_limit), args.time_limit, Path(cache))
                data["runs"][scene][name] = run
                data["best_known"] = {k: v for k, v in BEST_KNOWN.items() if v is not None}
                print(f"{scene} {name}: {run.get('status')} J={run.get('objective')} root={run.get('root_bound')} "
                      f"total={run.get('total')} sub={run.get('sub_seconds')}", file=sys.stderr, flush=True)
                if args.json:
                    args.json.write_text(json.dumps(data, indent=1), encoding="utf-8")
    table = markdown(data)
    if args.markdown:
        args.markdown.write_text(table, encoding="utf-8")
    print(table, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
