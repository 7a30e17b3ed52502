"""Issue 16.4, a plan for any scene: the default command on the paper's domains, before and after the first plan.

For SQUARE-36, ROBOT-74 and RANDOM-100 (single integrator, and the double
integrator of ``benchmarks/table1.toml``: u_max = 1 m/s^2, v_max = 2 m/s) it runs
``modcore solve SCENE --time-limit L`` as a user would, one process at a time:

* ``after``: the default command (uniform m = 1 with its ``first_plan = "auto"``:
  short windows first, then the exact solve from that plan, capped at its cost);
* ``before``: the same with ``[slicing_options] first_plan = "never"`` in a
  config file, the plain exact SCIP solve the default command ran before.

Per run: status, J, the best bound and gap, the seconds to the first verified
plan (``after``: the window pass, ``slicing.warm_start.seconds``; ``before``:
SCIP's first incumbent, ``extra.anytime.first_incumbent_seconds``; both from the
strategy's start) and the whole process's wall time against ``1.1 L + 2``.
The medians over ``--repeats`` go into a markdown table.

    python benchmarks/first_plan.py [--time-limit 20] [--repeats 3] [--models si,di] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import modcore
from modcore.scenegen import scene_to_toml

ROOT = Path(__file__).resolve().parent.parent
SCENES = {"SQUARE-36": "square", "ROBOT-74": "robot", "RANDOM-100": "random"}
MODCORE = Path(sys.executable).with_name("modcore")
BEFORE_CONFIG = '[slicing_options]\nfirst_plan = "never"\n'


def scene_file(name: str, model: str, out: Path) -> Path:
    """The bundled scene, or its double-integrator variant (Table 1's values) written to ``out``."""
    path = ROOT / "examples" / "scenes" / f"{SCENES[name]}.toml"
    if model == "si":
        return path
    scene = modcore.load_scene(path)
    robot = dataclasses.replace(scene.robot, model="double_integrator", u_max=1.0, v_max=2.0)
    target = out / f"{SCENES[name]}_di.toml"
    target.write_text(scene_to_toml(dataclasses.replace(scene, robot=robot),
                                    "double-integrator variant for benchmarks/first_plan.py"))
    return target


def run_once(scene: Path, variant: str, limit: float, out: Path, tag: str) -> dict[str, Any]:
    """One ``modcore solve`` process; its result file read back."""
    result_path = out / f"{tag}.json"
    command = [str(MODCORE), "solve", str(scene), "--time-limit", str(limit), "--json", str(result_path), "--quiet"]
    if variant == "before":
        config = out / "before.toml"
        config.write_text(BEFORE_CONFIG)
        command += ["--config", str(config)]
    began = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, timeout=10 * limit + 60)
    wall = time.perf_counter() - began
    row: dict[str, Any] = {"wall": wall, "exit": done.returncode, "status": "none", "J": None, "bound": None,
                           "gap": None, "first": None}
    if not result_path.exists():
        row["status"] = f"no file ({done.stderr.strip().splitlines()[-1:]})"
        return row
    data = json.loads(result_path.read_text())
    row.update(status=data["status"], J=data.get("objective"), bound=data.get("best_bound"), gap=data.get("mip_gap"))
    warm = (data.get("slicing") or {}).get("warm_start") or {}
    if warm.get("source") == "windows" and warm.get("status") in ("feasible", "optimal"):
        row["first"] = warm.get("seconds")
        row["free_path_cost"] = warm.get("free_path_cost")
    else:
        row["first"] = ((data.get("extra") or {}).get("anytime") or {}).get("first_incumbent_seconds")
    return row


def median(values: list[Any]) -> float | None:
    numbers = [v for v in values if isinstance(v, (int, float))]
    return statistics.median(numbers) if numbers else None


def fmt(value: Any, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--models", default="si,di", help="si, di or both (comma-separated)")
    parser.add_argument("--scenes", default=",".join(SCENES), help="comma-separated, of " + ", ".join(SCENES))
    parser.add_argument("--out", default="/tmp/first_plan_runs", help="folder for the result files")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    limit = args.time_limit
    lines = [f"| domain | model | command | status | first plan [s] | J | bound | gap | process wall [s] "
             f"(<= {1.1 * limit + 2:g}) | runs |", "|---|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for name in args.scenes.split(","):
        for model in args.models.split(","):
            scene = scene_file(name, model, out)
            for variant in ("before", "after"):
                rows = [run_once(scene, variant, limit, out, f"{SCENES[name]}_{model}_{variant}_{r}")
                        for r in range(args.repeats)]
                for r in rows:
                    print(json.dumps({"domain": name, "model": model, "variant": variant, **r}), flush=True)
                statuses = "/".join(sorted({r["status"] for r in rows}))
                lines.append(f"| {name} | {model.upper()} | {variant} | {statuses} | {fmt(median([r['first'] for r in rows]), 3)} "
                             f"| {fmt(median([r['J'] for r in rows]))} | {fmt(median([r['bound'] for r in rows]))} "
                             f"| {fmt(median([r['gap'] for r in rows]), 3)} | {fmt(median([r['wall'] for r in rows]), 3)} "
                             f"(max {fmt(max(r['wall'] for r in rows), 3)}) | {len(rows)} |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
