"""Corrupted result files against ``modcore verify``: 0 false passes and 0 tracebacks (issue 18, done-when 1).

Real results are made first (``modcore solve`` on five small scenes, seven
solves: an optimal single-integrator solve with SCIP, a time-limited feasible
one with 36 obstacles, a sliced one (m = 2), a double integrator, an
infeasible one, the exact strategy ``capped``, CP-SAT with the polish),
then every kind of corruption issue 18 lists, and more, is applied to every
result it fits, plus valid controls (each file as written, re-serialised
compactly with its keys shuffled, with a key of its own in ``extra``, without
the optional ``robot_model``).  Each file goes through ``modcore verify
SCENE FILE`` (in process, through ``modcore.cli.main``, with output
captured; ``--subprocess N`` also runs one file of each kind as a separate
``modcore`` process) and is classed:

- *accepted*: exit 0, or exit 1 saying "no solution to verify" (the file's
  checks passed; it only has no solution);
- *refused*: exit 1 with "verification FAILED" (a false file) or exit 2 with
  one ``modcore: error:`` line (a file that is no result file);
- *traceback*: any exception out of ``main``, or more than one stderr line.

A corrupted file accepted is a false pass; a valid control refused is a false
refusal.  Run::

    python benchmarks/corrupt_results.py [--work DIR] [--subprocess 40] [--markdown]

About 2-3 minutes on a loaded 2-core machine (the solves and the separate processes take most of it).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from modcore.cli import main
from modcore.costs import compute_costs
from modcore.scene_io import load_scene
from modcore.spec_dynamics import spec_robot_dynamics
from modcore.testing.scene_texts import (DOUBLE_INTEGRATOR_SCENE_TOML, EVERY_KEY_SCENE_TOML,
                                         INFEASIBLE_SCENE_TOML, renamed)

# one copy of each small scene, shared with the tests (modcore.testing.scene_texts)
TINY = renamed(EVERY_KEY_SCENE_TOML, "tiny")
DOUBLE = DOUBLE_INTEGRATOR_SCENE_TOML
INFEASIBLE = INFEASIBLE_SCENE_TOML

SQUARE = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "square.toml"

SOURCES: dict[str, tuple[str | Path, list[str]]] = {
    "tiny-optimal": (TINY, ["--time-limit", "30"]),
    "square-feasible": (SQUARE, ["--time-limit", "10"]),
    "tiny-sliced": (TINY, ["--time-limit", "30", "--slices", "2"]),
    "double-optimal": (DOUBLE, ["--time-limit", "30"]),
    "infeasible": (INFEASIBLE, ["--time-limit", "30"]),
    "tiny-capped": (TINY, ["--time-limit", "30", "--slicing", "capped"]),
    "tiny-cpsat-polish": (TINY, ["--time-limit", "30", "--backend", "cpsat", "--polish"]),
}
"""Each real result: the scene (TOML text or file) and the flags of its solve."""


@dataclass
class Case:
    """One file to verify: its kind, source, whether it is a valid control, the file and the scene."""

    kind: str
    source: str
    valid: bool
    path: Path
    scene: Path
    extra_args: tuple[str, ...] = ()


# ---- the real results -------------------------------------------------------------------------------


def make_sources(work: Path) -> dict[str, tuple[Path, Path]]:
    """Solve every source once (``modcore solve --json``); the scene file and result file of each."""
    made = {}
    for name, (scene, flags) in SOURCES.items():
        scene_path = scene if isinstance(scene, Path) else work / f"{name}.toml"
        if not isinstance(scene, Path):
            scene_path.write_text(scene)
        out = work / f"{name}.json"
        if not out.exists():
            start = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "modcore.cli", "solve", str(scene_path), "--json", str(out),
                                   "--quiet", *flags], capture_output=True, text=True)
            print(f"  solved {name}: exit {done.returncode} in {time.perf_counter() - start:.1f} s",
                  file=sys.stderr, flush=True)
            if not out.exists():
                raise SystemExit(f"{name}: no result written: {done.stderr.strip()}")
        made[name] = (scene_path, out)
    return made


# ---- corruptions ------------------------------------------------------------------------------------

Corruption = Callable[[dict[str, Any], Any], "dict[str, Any] | str | bytes | None"]
"""Takes the parsed result and its scene; returns the corrupted object, or raw text/bytes, or None (not applicable)."""


def _has_solution(d: dict[str, Any]) -> bool:
    return d.get("status") in ("optimal", "feasible")


def _solution_only(fn: Corruption) -> Corruption:
    return lambda d, s: fn(d, s) if _has_solution(d) else None


def _set(key: str, value: Any) -> Corruption:
    def corrupt(d: dict[str, Any], s: Any) -> dict[str, Any]:
        d[key] = value
        return d
    return corrupt


def _drop(key: str, solution: bool = False) -> Corruption:
    def corrupt(d: dict[str, Any], s: Any) -> dict[str, Any] | None:
        if key not in d:
            return None
        del d[key]
        return d
    return _solution_only(corrupt) if solution else corrupt


def _text_with(d: dict[str, Any], key: str, literal: str) -> str:
    """The file's JSON with ``key``'s value replaced by a literal token (NaN, Infinity, 1e400, ...)."""
    d[key] = "@@TOKEN@@"
    return json.dumps(d).replace('"@@TOKEN@@"', literal)


def _recosted(d: dict[str, Any], scene: Any) -> dict[str, Any]:
    """Costs recomputed after a change to the arrays, so that only the change itself is at fault."""
    dyn = spec_robot_dynamics(scene.robot.model)
    robot = np.asarray(d["robot"], float)
    obstacles = np.stack([np.asarray(d["obstacles"][o.name], float) for o in scene.obstacles]) if scene.obstacles \
        else np.zeros((0, len(robot), 3))
    costs = compute_costs(scene, robot, obstacles, dyn.pose_indices, dyn.position_indices)
    d["objective"], d["J_r"], d["J_o"] = costs.objective, costs.J_r, costs.J_o
    d["displacements"] = {n: (np.asarray(v)[-1] - np.asarray(v)[0]).tolist() for n, v in d["obstacles"].items()}
    return d


def _first_obstacle(d: dict[str, Any]) -> str | None:
    return next(iter(d.get("obstacles") or {}), None)


def _into_obstacle(d: dict[str, Any], s: Any) -> dict[str, Any] | None:
    name = _first_obstacle(d)
    if name is None:
        return None
    k = len(d["robot"]) // 2
    d["robot"][k][0], d["robot"][k][1] = d["obstacles"][name][k][0], d["obstacles"][name][k][1]
    return _recosted(d, s)


def _residual(d: dict[str, Any], s: Any) -> dict[str, Any]:
    d["controls"][1][0] += 0.3
    return _recosted(d, s)


def _over_u_max(d: dict[str, Any], s: Any) -> dict[str, Any] | None:
    """A control at 1.5 u_max with the states following it (dynamics right, bound broken)."""
    if s.robot.model != "single_integrator":
        return None
    u = 1.5 * s.robot.u_max
    delta = s.tau * (u - d["controls"][0][1])
    d["controls"][0][1] = u
    for k in range(1, len(d["robot"])):
        d["robot"][k][1] += delta
    return _recosted(d, s)


def _robot_start(d: dict[str, Any], s: Any) -> dict[str, Any]:
    for k in range(len(d["robot"])):
        d["robot"][k][0] += 0.05
    return _recosted(d, s)


def _obstacle_start(d: dict[str, Any], s: Any) -> dict[str, Any] | None:
    name = _first_obstacle(d)
    if name is None:
        return None
    for row in d["obstacles"][name]:
        row[1] += 0.05
    return _recosted(d, s)


def _obstacle_jump(d: dict[str, Any], s: Any) -> dict[str, Any] | None:
    """One obstacle jumps 5 m in a step (beyond s_max), costs recomputed."""
    name = _first_obstacle(d)
    if name is None:
        return None
    for row in d["obstacles"][name][2:]:
        row[0] += 5.0
    return _recosted(d, s)


def _ragged(d: dict[str, Any], s: Any) -> dict[str, Any]:
    d["robot"][2] = d["robot"][2][:-1]
    return d


def _deep_extra(d: dict[str, Any], s: Any) -> dict[str, Any]:
    nested: Any = 1
    for _ in range(200):
        nested = [nested]
    d.setdefault("extra", {})["deep"] = nested
    return d


CORRUPTIONS: dict[str, Corruption] = {
    # the status against the content
    "status-infeasible-with-arrays": _solution_only(_set("status", "infeasible")),
    "status-no_solution-with-arrays": _solution_only(_set("status", "no_solution")),
    "status-error-with-arrays": _solution_only(_set("status", "error")),
    "status-feasible-without-arrays": lambda d, s: None if _has_solution(d) else _set("status", "feasible")(d, s),
    "status-optimal-above-gap": _solution_only(lambda d, s: {**d, "status": "optimal", "mip_gap": 0.5}),
    "status-unknown": _set("status", "solved"),
    "status-number": _set("status", 1),
    "no-solution-with-objective": lambda d, s: None if _has_solution(d) else _set("objective", 1.0)(d, s),
    # displacements
    "displacements-99m": _solution_only(lambda d, s: (d["displacements"].__setitem__(
        next(iter(d["displacements"])), [99.0, 0.0, 0.0]), d)[1] if d["displacements"] else None),
    "displacements-removed": _drop("displacements", solution=True),
    "displacement-entry-removed": _solution_only(lambda d, s: (d["displacements"].pop(next(iter(d["displacements"]))),
                                                               d)[1] if d["displacements"] else None),
    "displacement-two-numbers": _solution_only(lambda d, s: (d["displacements"].__setitem__(
        next(iter(d["displacements"])), [0.0, 0.0]), d)[1] if d["displacements"] else None),
    # tau
    "tau-nan": lambda d, s: _text_with(d, "tau", "NaN"),
    "tau-infinity": lambda d, s: _text_with(d, "tau", "Infinity"),
    "tau-1e400": lambda d, s: _text_with(d, "tau", "1e400"),
    "tau-zero": _set("tau", 0.0),
    "tau-negative": lambda d, s: {**d, "tau": -d["tau"]},
    "tau-doubled": lambda d, s: {**d, "tau": 2 * d["tau"]},
    "tau-off-by-1e-6": lambda d, s: {**d, "tau": d["tau"] * (1 + 1e-6)},
    "tau-string": lambda d, s: {**d, "tau": str(d["tau"])},
    "tau-bool": _set("tau", True),
    # required keys missing
    **{f"missing-{key}": _drop(key) for key in ("scene", "status", "objective", "J_r", "J_o", "mip_gap", "backend",
                                               "encoding", "slicing", "solve_seconds", "tau")},
    **{f"missing-{key}": _drop(key, solution=True) for key in ("robot", "controls", "obstacles")},
    # types
    "robot-string": _solution_only(_set("robot", "[[0, 0, 0]]")),
    "controls-string": _solution_only(_set("controls", "none")),
    "obstacles-list": _solution_only(lambda d, s: {**d, "obstacles": list(d["obstacles"].values())}),
    "bool-in-robot": _solution_only(lambda d, s: (d["robot"][1].__setitem__(0, True), d)[1]),
    "bool-in-controls": _solution_only(lambda d, s: (d["controls"][0].__setitem__(1, False), d)[1]),
    "bool-in-obstacle": _solution_only(lambda d, s: (d["obstacles"][_first_obstacle(d)][1].__setitem__(0, True), d)[1]
                                       if _first_obstacle(d) else None),
    "string-in-robot": _solution_only(lambda d, s: (d["robot"][2].__setitem__(1, "0.5"), d)[1]),
    "null-in-controls": _solution_only(lambda d, s: (d["controls"][2].__setitem__(0, None), d)[1]),
    "nan-in-robot": _solution_only(lambda d, s: json.dumps(d).replace(
        json.dumps(d["robot"][2][0]), "NaN", 1) if d["robot"][2][0] != 0 else None),
    "objective-string": _solution_only(lambda d, s: {**d, "objective": str(d["objective"])}),
    "objective-nan": _solution_only(lambda d, s: _text_with(d, "objective", "NaN")),
    "solve_seconds-string": _set("solve_seconds", "1.2"),
    "slicing-string": _set("slicing", "uniform"),
    "slicing-m-zero": lambda d, s: {**d, "slicing": {**d["slicing"], "m": 0}},
    "slicing-m-missing": lambda d, s: {**d, "slicing": {k: v for k, v in d["slicing"].items() if k != "m"}},
    "backend-number": _set("backend", 3),
    # signs
    "mip_gap-negative": _set("mip_gap", -0.01),
    "solve_seconds-negative": _set("solve_seconds", -1.0),
    "J_o-negative": _solution_only(lambda d, s: {**d, "J_o": -abs(d["J_o"]) - 1.0}),
    "best_bound-above-objective": _solution_only(lambda d, s: {**d, "best_bound": d["objective"] * 2 + 1}),
    # the costs
    "objective-times-1.01": _solution_only(lambda d, s: {**d, "objective": d["objective"] * 1.01}),
    "objective-plus-1e-3": _solution_only(lambda d, s: {**d, "objective": d["objective"] + 1e-3}),
    "J_r-halved": _solution_only(lambda d, s: {**d, "J_r": d["J_r"] / 2}),
    "J_o-plus-1": _solution_only(lambda d, s: {**d, "J_o": d["J_o"] + 1.0}),
    "costs-null": _solution_only(lambda d, s: {**d, "objective": None, "J_r": None, "J_o": None}),
    # the scene's names and shapes
    "scene-renamed": lambda d, s: {**d, "scene": d["scene"] + "-other"},
    "robot_model-swapped": lambda d, s: {**d, "robot_model": "double_integrator" if s.robot.model ==
                                         "single_integrator" else "single_integrator"},
    "robot-row-dropped": _solution_only(lambda d, s: {**d, "robot": d["robot"][:-1]}),
    "robot-column-dropped": _solution_only(lambda d, s: {**d, "robot": [r[:-1] for r in d["robot"]]}),
    "robot-column-added": _solution_only(lambda d, s: {**d, "robot": [r + [0.0] for r in d["robot"]]}),
    "robot-ragged": _solution_only(_ragged),
    "controls-row-dropped": _solution_only(lambda d, s: {**d, "controls": d["controls"][:-1]}),
    "obstacle-renamed": _solution_only(lambda d, s: {**d, "obstacles": {("Z" + n if i == 0 else n): v for i, (n, v)
                                                     in enumerate(d["obstacles"].items())}} if d["obstacles"] else None),
    "obstacle-removed": _solution_only(lambda d, s: {**d, "obstacles": dict(list(d["obstacles"].items())[1:])}
                                       if d["obstacles"] else None),
    "obstacle-added": _solution_only(lambda d, s: {**d, "obstacles": {**d["obstacles"], "ghost": d["robot"] and
                                                   [[0.0, 9.0, 0.0]] * len(d["robot"])}}),
    "obstacle-two-columns": _solution_only(lambda d, s: (d["obstacles"].__setitem__(
        _first_obstacle(d), [r[:2] for r in d["obstacles"][_first_obstacle(d)]]), d)[1] if _first_obstacle(d) else None),
    # the solution itself (costs recomputed, so only the physics is wrong)
    "robot-into-obstacle": _solution_only(_into_obstacle),
    "dynamics-residual": _solution_only(_residual),
    "control-over-u_max": _solution_only(_over_u_max),
    "robot-start-moved": _solution_only(_robot_start),
    "obstacle-start-moved": _solution_only(_obstacle_start),
    "obstacle-jumps": _solution_only(_obstacle_jump),
    # structure and size
    "deep-in-extra": _deep_extra,
    "nan-in-extra": lambda d, s: json.dumps({**d, "extra": {**d.get("extra", {}), "x": "@@"}}).replace('"@@"', "NaN"),
    "top-level-array": lambda d, s: json.dumps([d]),
    "top-level-number": lambda d, s: "12.5",
    "truncated-half": lambda d, s: json.dumps(d)[: len(json.dumps(d)) // 2],
    "empty-file": lambda d, s: "",
    "binary-garbage": lambda d, s: bytes(random.Random(7).randrange(256) for _ in range(4096)),
    "not-utf8": lambda d, s: json.dumps(d).encode("utf-8").replace(b'"scene"', b'"sc\xffene"', 1),
    "huge-integer-literal": lambda d, s: json.dumps({**d, "solve_seconds": "@@"}).replace('"@@"', "9" * 100000),
}
"""Every corruption: issue 18's list (status with arrays, displacements, tau, missing keys, types, signs, depth)
and more (costs, names, shapes, physics, structure)."""

RAW_CORRUPTIONS = {
    "nested-100000": b"[" * 100000 + b"]" * 100000,
    "nested-100000-objects": b'{"a":' * 100000 + b"1" + b"}" * 100000,
    "sparse-300MiB": None,  # made with truncate: refused by its size, never read
    "a-folder": None,
}
"""Files that do not start from a result."""


def valid_controls(d: dict[str, Any]) -> dict[str, "dict[str, Any] | str"]:
    """The valid variants of a real result: as written, compact with shuffled keys, an extra key, no robot_model."""
    keys = list(d)
    random.Random(1).shuffle(keys)
    variants: dict[str, dict[str, Any] | str] = {
        "valid-as-written": "AS-WRITTEN",
        "valid-compact-shuffled": json.dumps({k: d[k] for k in keys}, separators=(",", ":")),
        "valid-extra-key": {**d, "extra": {**d.get("extra", {}), "note": "added by a reader"}},
    }
    if "robot_model" in d:
        variants["valid-without-robot_model"] = {k: v for k, v in d.items() if k != "robot_model"}
    return variants


def make_cases(work: Path, sources: dict[str, tuple[Path, Path]]) -> list[Case]:
    """Write every corrupted file and valid control; the cases, in order."""
    folder = work / "files"
    folder.mkdir(exist_ok=True)
    cases: list[Case] = []
    for source, (scene_path, result_path) in sources.items():
        scene = load_scene(scene_path)
        text = result_path.read_text()
        data = json.loads(text)
        for kind, make in {**valid_controls(data)}.items():
            path = folder / f"{source}.{kind}.json"
            if make == "AS-WRITTEN":
                path.write_text(text)
            else:
                path.write_text(make if isinstance(make, str) else json.dumps(make))
            cases.append(Case(kind, source, True, path, scene_path))
        for kind, corrupt in CORRUPTIONS.items():
            made = corrupt(copy.deepcopy(data), scene)
            if made is None:
                continue
            path = folder / f"{source}.{kind}.json"
            if isinstance(made, bytes):
                path.write_bytes(made)
            else:
                path.write_text(made if isinstance(made, str) else json.dumps(made))
            cases.append(Case(kind, source, False, path, scene_path))
    scene_path = sources["tiny-optimal"][0]
    for kind, content in RAW_CORRUPTIONS.items():
        path = folder / f"raw.{kind}.json"
        if kind == "sparse-300MiB":
            with open(path, "wb") as handle:
                handle.truncate(300 * 1024 * 1024)
        elif kind == "a-folder":
            path.mkdir(exist_ok=True)
        else:
            path.write_bytes(content)  # type: ignore[arg-type]
        cases.append(Case(kind, "raw", False, path, scene_path))
    return cases


# ---- running ----------------------------------------------------------------------------------------


def run_in_process(case: Case) -> tuple[int | None, str, str, str]:
    """``modcore verify SCENE FILE`` through ``main``: (exit code or None, stdout, stderr, traceback)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code: int | None = main(["verify", str(case.scene), str(case.path), *case.extra_args])
            trace = ""
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
            trace = ""
        except BaseException:  # noqa: BLE001 - a traceback is what this benchmark counts
            code, trace = None, traceback.format_exc()
    return code, out.getvalue(), err.getvalue(), trace


def run_as_process(case: Case) -> tuple[int | None, str, str, str]:
    """The same as a separate ``modcore`` process, as a user's script runs it."""
    done = subprocess.run([sys.executable, "-m", "modcore.cli", "verify", str(case.scene), str(case.path),
                           *case.extra_args], capture_output=True, text=True, timeout=120)
    trace = done.stderr if "Traceback" in done.stderr else ""
    return done.returncode, done.stdout, done.stderr, trace


CHILD = r"""
import contextlib, io, json, sys, traceback
from modcore.cli import main
out = []
for scene, path in json.load(sys.stdin):
    o, e = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        try:
            code, trace = main(["verify", scene, path]), ""
        except SystemExit as exc:
            code, trace = (exc.code if isinstance(exc.code, int) else 2), ""
        except BaseException:
            code, trace = None, traceback.format_exc()
    out.append([code, o.getvalue(), e.getvalue(), trace])
json.dump(out, sys.__stdout__)
"""
"""Runs every case through another tree's ``modcore verify`` in one process (``--against-tree``)."""


def run_against_tree(cases: list[Case], tree: Path) -> list[tuple[int | None, str, str, str]]:
    """Every case verified by the ``modcore`` of another checkout (e.g. before this work), in one child process."""
    env = {**os.environ, "PYTHONPATH": f"{tree}{os.pathsep}{tree / 'plugins'}"}
    done = subprocess.run([sys.executable, "-c", CHILD], input=json.dumps([[str(c.scene), str(c.path)] for c in cases]),
                          capture_output=True, text=True, env=env, timeout=3600, cwd=tree)  # not this checkout
    if done.returncode != 0:
        raise SystemExit(f"--against-tree {tree}: {done.stderr.strip().splitlines()[-1:]}")
    return [tuple(row) for row in json.loads(done.stdout)]  # type: ignore[misc]


def classify(code: int | None, stdout: str, stderr: str, trace: str) -> str:
    """accepted, refused-false (exit 1), refused-unreadable (exit 2), or traceback."""
    if trace or code is None or len(stderr.strip().splitlines()) > 1:
        return "traceback"
    if code == 0 or (code == 1 and "no solution to verify" in stdout):
        return "accepted"
    if code == 1 and "verification FAILED" in stdout:
        return "refused-false"
    if code == 2 and stderr.startswith("modcore: error:"):
        return "refused-unreadable"
    return f"other (exit {code})"


def main_benchmark() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", help="folder for the results and files (default: a new temporary folder)")
    parser.add_argument("--subprocess", type=int, default=0, metavar="N",
                        help="also run up to N cases (one per kind first) as separate processes")
    parser.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    parser.add_argument("--list", action="store_true", help="list every case's verdict")
    parser.add_argument("--against-tree", metavar="DIR", help="also verify every file with the modcore of another "
                        "checkout (git archive COMMIT modcore plugins | tar -x -C DIR), for a before/after count")
    args = parser.parse_args()
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="modcore-corrupt-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"work folder {work}", file=sys.stderr)
    sources = make_sources(work)
    cases = make_cases(work, sources)
    start = time.perf_counter()
    verdicts = []
    for case in cases:
        code, stdout, stderr, trace = run_in_process(case)
        verdict = classify(code, stdout, stderr, trace)
        message = (stdout.strip().splitlines() or [""])[0] or stderr.strip()
        verdicts.append((case, verdict, message.replace(f"{case.path}: ", "").replace("modcore: error: ", "")))
    seconds = time.perf_counter() - start
    corrupted = [v for v in verdicts if not v[0].valid]
    controls = [v for v in verdicts if v[0].valid]
    false_passes = [v for v in corrupted if v[1] == "accepted"]
    tracebacks = [v for v in verdicts if v[1] == "traceback"]
    false_refusals = [v for v in controls if v[1] != "accepted"]
    kinds = sorted({v[0].kind for v in corrupted})
    bar = "|" if args.markdown else ""
    print(f"\n{len(verdicts)} files: {len(corrupted)} corrupted ({len(kinds)} kinds) from {len(sources)} real results, "
          f"{len(controls)} valid controls; verified in process in {seconds:.1f} s")
    print(f"false passes: {len(false_passes)}   tracebacks: {len(tracebacks)}   "
          f"false refusals of valid controls: {len(false_refusals)}")
    counts: dict[str, int] = {}
    for _, verdict, _ in corrupted:
        counts[verdict] = counts.get(verdict, 0) + 1
    print("corrupted files by verdict: " + ", ".join(f"{k} {n}" for k, n in sorted(counts.items())))
    if args.markdown:
        print("\n| kind | files | refused (exit 1) | refused (exit 2) | accepted | traceback | a message |")
        print("|---|---|---|---|---|---|---|")
    for kind in kinds + sorted({v[0].kind for v in controls}):
        rows = [v for v in verdicts if v[0].kind == kind]
        n = {k: sum(1 for v in rows if v[1] == k) for k in ("refused-false", "refused-unreadable", "accepted",
                                                              "traceback")}
        message = rows[0][2][:90].replace("|", "/")
        if args.markdown:
            print(f"| {kind} | {len(rows)} | {n['refused-false']} | {n['refused-unreadable']} | {n['accepted']} | "
                  f"{n['traceback']} | {message} |")
        elif args.list:
            print(f"{kind:<34} {len(rows):>3} {n}  {message}")
    for case, verdict, message in false_passes + tracebacks + false_refusals:
        print(f"PROBLEM {case.source}/{case.kind}: {verdict}: {message[:200]}")
    if args.subprocess:
        chosen, seen = [], set()
        for case in cases:
            if case.kind not in seen:
                chosen.append(case)
                seen.add(case.kind)
        chosen = chosen[: args.subprocess]
        start = time.perf_counter()
        mismatches = 0
        for case in chosen:
            outside = classify(*run_as_process(case))
            inside = next(v for c, v, _ in verdicts if c is case)
            if outside != inside:
                mismatches += 1
                print(f"PROBLEM as a process {case.source}/{case.kind}: {outside}, in process {inside}")
        print(f"as separate processes: {len(chosen)} files (one per kind), {mismatches} verdicts differ from the "
              f"in-process run, {time.perf_counter() - start:.1f} s")
    if args.against_tree:
        start = time.perf_counter()
        before = [classify(*row) for row in run_against_tree(cases, Path(args.against_tree))]
        passed = sum(1 for case, verdict in zip(cases, before) if not case.valid and verdict == "accepted")
        crashed = sum(1 for verdict in before if verdict == "traceback")
        refused_valid = sum(1 for case, verdict in zip(cases, before) if case.valid and verdict != "accepted")
        kinds_passed = sorted({case.kind for case, verdict in zip(cases, before) if not case.valid and verdict == "accepted"})
        print(f"the tree {args.against_tree}: false passes {passed}, tracebacks {crashed}, false refusals of valid "
              f"controls {refused_valid} ({time.perf_counter() - start:.1f} s); kinds passed: {', '.join(kinds_passed)}")
    return 1 if false_passes or tracebacks or false_refusals else 0


if __name__ == "__main__":
    sys.exit(main_benchmark())
