"""The paper's solver three ways on the T = 20 Fig. 2 scene: hand-written CPLEX, modcore's cplex backend, SCIP.

    python benchmarks/native_backends.py                          # fig2.toml at T = 20, 3 repeats
    python benchmarks/native_backends.py --horizon 20 --repeats 3 --time-limit 120 --threads 1 --json runs.json

Every run is a whole process, timed from outside (Python's start, the
imports, reading the scene, building, solving, writing the answer):

- ``hand-cplex``: this file run as ``--hand-cplex SCENE``: the paper's MIQP
  transcribed by hand straight into the ``cplex`` API (no modcore import):
  the single integrator's pose and controls, each obstacle's pose and
  velocity, the reachable boxes, four binaries per obstacle and step with one
  big M from the boxes, at most three of them 1, and the objective of the
  spec; it prints its objective, status and solver seconds as JSON;
- ``modcore-cplex``: ``modcore solve SCENE --backend cplex --encoding bigm``;
- ``modcore-scip``: ``modcore solve SCENE --backend scip --encoding bigm``;
- ``modcore-scip-mod``: the same with ``profile = "mod"`` (SCIP's NLP heuristics off, issue 15 item 2) given
  by a config file (``[backend_options] profile = "mod"``): the best open configuration measured on this scene.

The three are run in turn, round after round (``--repeats`` rounds), so that
a change of the machine's load falls on all of them; the table gives each
one's median, the ratio to ``hand-cplex`` and the objectives (which must
agree to 1e-4).  The scene must fit the CPLEX Community Edition (1000
variables and 1000 rows): the sizes are printed, and a horizon whose model
does not fit is said so and refused.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENE = ROOT / "examples" / "scenes" / "fig2.toml"
CONFIGS = ("hand-cplex", "modcore-cplex", "modcore-scip", "modcore-scip-mod")
PROFILE_CONFIG = '[backend_options]\nprofile = "mod"\n'


# ---- the hand transcription (no modcore: the paper's form in the cplex API) --------------------------------
def hand_cplex(scene_path: str, time_limit: float, threads: int | None) -> dict[str, Any]:
    """Solve the scene's paper-form MIQP written directly with the cplex API; the answer as a dict."""
    import cplex

    start = time.perf_counter()
    scene = tomllib.loads(Path(scene_path).read_text())
    T, tau = int(scene["horizon"]), float(scene["tau"])
    w = scene["weights"]
    alpha_r, alpha_o, alpha_re = float(w["alpha_r"]), float(w["alpha_o"]), float(w["alpha_re"])
    robot = scene["robot"]
    assert robot.get("model", "single_integrator") == "single_integrator", "the hand transcription is the single integrator's"
    r_robot, u_max = float(robot["radius"]), float(robot["u_max"])
    start_xy, goal = [float(v) for v in robot["start"]], [float(v) for v in robot["goal"]]
    box = robot.get("bounds", {})
    inf = cplex.infinity

    c = cplex.Cplex()
    for stream in (c.set_log_stream, c.set_results_stream, c.set_warning_stream, c.set_error_stream):
        stream(None)
    names: dict[str, int] = {}

    def add(name: str, lb: float, ub: float, obj: float = 0.0, kind: str = "C") -> int:
        index = c.variables.get_num()
        c.variables.add(obj=[obj], lb=[lb], ub=[ub], types=kind if kind == "B" else "")
        names[name] = index
        return index

    # robot pose (x, y, theta) at each step, boxes from the start, u_max and the scene's bounds
    p = [[0] * 3 for _ in range(T)]
    reach: list[list[tuple[float, float]]] = []
    for k in range(T):
        row = []
        for a in range(3):
            s = start_xy[a] if a < 2 else 0.0
            lo, hi = s - u_max * tau * k, s + u_max * tau * k
            axis = "xy"[a] if a < 2 else None
            if axis and axis in box:
                lo, hi = max(lo, float(box[axis][0])), min(hi, float(box[axis][1]))
            row.append((lo, hi))
            p[k][a] = add(f"p{k}_{a}", lo, hi)
        reach.append(row)
    u = [[add(f"u{k}_{a}", -u_max, u_max) for a in range(3)] for k in range(T - 1)]
    # obstacles: pose (x, y, theta), velocity bounded by s_max and s_bounds per axis
    obstacles = []
    for i, o in enumerate(scene.get("obstacles", [])):
        s_max = float(o.get("s_max", 0.0))
        sb = o.get("s_bounds", {})
        vel = [(max(-s_max, float(sb[ax][0])), min(s_max, float(sb[ax][1]))) if ax in sb else (-s_max, s_max)
               for ax in ("x", "y", "theta")]
        pos0 = [float(o["position"][0]), float(o["position"][1]), float(o.get("theta", 0.0))]
        pose, boxes = [], []
        for k in range(T):
            b = [(pos0[a] + vel[a][0] * tau * k, pos0[a] + vel[a][1] * tau * k) for a in range(3)]
            boxes.append(b)
            pose.append([add(f"o{i}_{k}_{a}", b[a][0], b[a][1]) for a in range(3)])
        weight = float(o.get("weight", 1.0))
        speed = [[add(f"s{i}_{k}_{a}", vel[a][0], vel[a][1]) for a in range(3)] for k in range(T - 1)]
        obstacles.append({"pose": pose, "speed": speed, "R": r_robot + float(o["radius"]), "boxes": boxes,
                          "weight": weight})

    rows, senses, rhs = [], [], []

    def row(terms: list[tuple[int, float]], sense: str, side: float) -> None:
        rows.append(cplex.SparsePair(ind=[j for j, _ in terms], val=[v for _, v in terms]))
        senses.append(sense)
        rhs.append(side)

    for a in range(3):  # start, and dynamics q_{k+1} = q_k + tau u_k
        row([(p[0][a], 1.0)], "E", start_xy[a] if a < 2 else 0.0)
        for k in range(T - 1):
            row([(p[k + 1][a], 1.0), (p[k][a], -1.0), (u[k][a], -tau)], "E", 0.0)
    for ob in obstacles:
        for a in range(3):
            for k in range(T - 1):
                row([(ob["pose"][k + 1][a], 1.0), (ob["pose"][k][a], -1.0), (ob["speed"][k][a], -tau)], "E", 0.0)
    # one big M from the boxes: the largest R - side distance any pair can reach
    big_m = 0.0
    for ob in obstacles:
        for k in range(T):
            for a in range(2):
                (plo, phi), (olo, ohi) = reach[k][a], ob["boxes"][k][a]
                big_m = max(big_m, ob["R"] + max(ohi - plo, phi - olo))
    for i, ob in enumerate(obstacles):
        for k in range(T):
            b = [add(f"b{i}_{k}_{j}", 0.0, 1.0, kind="B") for j in range(4)]
            for j, (a, sign) in enumerate(((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))):
                row([(p[k][a], sign), (ob["pose"][k][a], -sign), (b[j], big_m)], "G", ob["R"])
            row([(bj, 1.0) for bj in b], "L", 3.0)
    c.linear_constraints.add(lin_expr=rows, senses="".join(senses), rhs=rhs)

    # objective: alpha_r (sum |p_{k+1} - p_k|^2 + alpha_re |p_T - goal|^2) + alpha_o sum w tau |s|^2
    quad = {}
    for k in range(T - 1):
        for a in range(3):
            quad[u[k][a]] = quad.get(u[k][a], 0.0) + 2.0 * alpha_r * tau * tau  # (tau u)^2, Q = 2 x weight
    for a in range(2):
        quad[p[T - 1][a]] = quad.get(p[T - 1][a], 0.0) + 2.0 * alpha_r * alpha_re
        c.objective.set_linear(p[T - 1][a], -2.0 * alpha_r * alpha_re * goal[a])
    for ob in obstacles:
        for k in range(T - 1):
            for a in range(3):
                quad[ob["speed"][k][a]] = 2.0 * alpha_o * ob["weight"] * tau
    c.objective.set_quadratic_coefficients([(j, j, v) for j, v in quad.items()])
    c.objective.set_offset(alpha_r * alpha_re * (goal[0] ** 2 + goal[1] ** 2))
    c.parameters.timelimit.set(time_limit)
    if threads is not None:
        c.parameters.threads.set(threads)
    built = time.perf_counter()
    c.solve()
    solved = time.perf_counter()
    status = c.solution.get_status_string()
    objective = c.solution.get_objective_value() if c.solution.get_solution_type() != 0 else None
    return {"status": status, "objective": objective, "bound": c.solution.MIP.get_best_objective(),
            "nodes": c.solution.progress.get_num_nodes_processed(), "variables": c.variables.get_num(),
            "rows": c.linear_constraints.get_num(), "binaries": c.variables.get_num_binary(), "big_m": big_m,
            "build_seconds": built - start, "solve_seconds": solved - built}


# ---- the runs -----------------------------------------------------------------------------------------------
def scene_at(horizon: int, source: Path, folder: Path) -> Path:
    """``source`` with its horizon (and name) changed, written into ``folder``."""
    text = source.read_text()
    text = re.sub(r"(?m)^horizon\s*=\s*\d+", f"horizon = {horizon}", text, count=1)
    text = re.sub(r'(?m)^name\s*=\s*"([^"]*)"', lambda m: f'name = "{m.group(1)}_t{horizon}"', text, count=1)
    path = folder / f"{source.stem}_t{horizon}.toml"
    path.write_text(text)
    return path


def modcore_size(scene: Path) -> dict[str, int]:
    """The big-M model's size as modcore's cplex backend would give it to CPLEX."""
    from modcore.formulation import build_model
    from modcore.plugin import default_registry
    from modcore.scene_io import load_scene

    registry = default_registry()
    loaded = load_scene(scene)
    built = build_model(loaded, registry.get("dynamics", loaded.robot.model)(), registry.get("dynamics", "obstacle")(),
                        registry.get("encoding", "bigm")())
    m = built.model
    return {"variables": m.n_variables, "rows": m.n_rows, "binaries": m.n_binaries}


def run_once(config: str, scene: Path, time_limit: float, threads: int | None) -> dict[str, Any]:
    """One whole process of ``config``; its wall time, status and objective."""
    if config == "hand-cplex":
        command = [sys.executable, __file__, "--hand-cplex", str(scene), "--time-limit", str(time_limit)]
        if threads is not None:
            command += ["--threads", str(threads)]
    else:
        backend, _, profile = config.split("-", 1)[1].partition("-")
        out = Path(tempfile.gettempdir()) / f"native_backends_{os.getpid()}_{backend}{profile}.json"
        command = ["modcore", "solve", str(scene), "--backend", backend, "--encoding", "bigm",
                   "--time-limit", str(time_limit), "--json", str(out), "--quiet"]
        if profile:
            settings = scene.parent / f"profile_{profile}.toml"
            settings.write_text(PROFILE_CONFIG)
            command += ["--config", str(settings)]
        if threads is not None:
            command += ["--threads", str(threads)]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, timeout=2 * time_limit + 60)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        return {"config": config, "seconds": seconds, "status": "failed", "objective": None,
                "message": (done.stderr or done.stdout).strip().splitlines()[-1:]}
    if config == "hand-cplex":
        answer = json.loads(done.stdout.strip().splitlines()[-1])
        return {"config": config, "seconds": seconds, "status": answer["status"], "objective": answer["objective"],
                "solver_seconds": answer["solve_seconds"], "nodes": answer["nodes"], "size": {
                    k: answer[k] for k in ("variables", "rows", "binaries")}}
    result = json.loads(out.read_text())
    out.unlink()
    return {"config": config, "seconds": seconds, "status": result["status"], "objective": result["objective"],
            "solver_seconds": result.get("solve_seconds")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    parser.add_argument("--horizon", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--time-limit", type=float, default=120.0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--hand-cplex", metavar="SCENE", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.hand_cplex:
        print(json.dumps(hand_cplex(args.hand_cplex, args.time_limit, args.threads)))
        return 0
    folder = Path(tempfile.mkdtemp(prefix="native_backends_"))
    scene = scene_at(args.horizon, args.scene, folder)
    size = modcore_size(scene)
    print(f"scene {scene.name}: modcore bigm model {size['variables']} variables, {size['rows']} rows, "
          f"{size['binaries']} binaries")
    if size["variables"] > 1000 or size["rows"] > 1000:
        print(f"T = {args.horizon} does not fit the CPLEX Community Edition (1000 variables and 1000 rows); "
              "choose a smaller --horizon", file=sys.stderr)
        return 2
    runs = []
    for round_ in range(args.repeats):
        for config in CONFIGS:
            run = run_once(config, scene, args.time_limit, args.threads)
            run["round"] = round_
            runs.append(run)
            print(f"  round {round_ + 1} {config:<14} {run['seconds']:7.2f} s  {run['status']:<28} "
                  f"J = {run['objective']}", flush=True)
    table = summarise(runs)
    print()
    print(table)
    if args.json:
        args.json.write_text(json.dumps({"scene": scene.name, "size": size, "runs": runs}, indent=1))
    return 0


def summarise(runs: list[dict[str, Any]]) -> str:
    """The markdown table: median whole-process seconds, ratio to the hand transcription, objectives."""
    median = {c: statistics.median(r["seconds"] for r in runs if r["config"] == c) for c in CONFIGS}
    lines = ["| configuration | median process s | runs (s) | ratio to hand-cplex | median solver s | status | J |",
             "|---|---|---|---|---|---|---|"]
    for config in CONFIGS:
        mine = [r for r in runs if r["config"] == config]
        solver = [r.get("solver_seconds") for r in mine if r.get("solver_seconds") is not None]
        objectives = sorted({f"{r['objective']:.6f}" for r in mine if r["objective"] is not None})
        lines.append(f"| {config} | {median[config]:.2f} | {', '.join(format(r['seconds'], '.2f') for r in mine)} | "
                     f"{median[config] / median['hand-cplex']:.2f} | "
                     f"{statistics.median(solver):.3f} | {', '.join(sorted({r['status'] for r in mine}))} | "
                     f"{', '.join(objectives)} |" if solver else f"| {config} | {median[config]:.2f} | - | - | - | - | - |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
