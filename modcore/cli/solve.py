"""``modcore solve SCENE``: solve a scene, verify the answer, print a summary, write JSON and PNG."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from modcore.cli.common import (EXIT_NO_SOLUTION, EXIT_SOLVED, integer, load_scene, nonnegative_float,
                                option_flag, output_path, positive_float, save_output)
from modcore.config import DEFAULT_MOVED_THRESHOLD, SolveConfig, load_config
from modcore.errors import ModcoreError
from modcore.input_limits import DEFAULT_MAX_MODEL_SIZE
from modcore.options import COMMON_SOLVE_OPTIONS

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``solve`` command and its flags to the subcommand parsers ``sub``."""
    solve = sub.add_parser("solve", help="solve a scene and verify the answer")
    solve.add_argument("scene", help="scene TOML file")
    solve.add_argument("--backend", help="MIQP backend plugin (default scip)")
    solve.add_argument("--encoding", help="collision-encoding plugin (default bigm)")
    solve.add_argument("--slicing", help="horizon-slicing plugin (default uniform)")
    solve.add_argument("--slices", type=integer(1), help="number of slices m (default 1: exact)")
    solve.add_argument("--time-limit", type=option_flag(COMMON_SOLVE_OPTIONS["time_limit"]),
                       help="time limit of the whole command in seconds (build, presolve, every window), <= 1e9")
    solve.add_argument("--mip-gap", type=option_flag(COMMON_SOLVE_OPTIONS["mip_gap"]),
                       help="relative gap at which to stop")
    solve.add_argument("--threads", type=option_flag(COMMON_SOLVE_OPTIONS["threads"], int),
                       help="solver threads (1-1024; the backend may allow fewer: scip 64)")
    solve.add_argument("--seed", type=option_flag(COMMON_SOLVE_OPTIONS["seed"], int),
                       help="solver random seed (0-2147483647)")
    solve.add_argument("--max-model-size", type=integer(0), metavar="N",
                       help=f"refuse a scene whose model is estimated above N variables (default "
                            f"{DEFAULT_MAX_MODEL_SIZE:,}; 0: no limit)")
    solve.add_argument("--no-size-limit", dest="max_model_size", action="store_const", const=0,
                       help="no model-size limit (for a machine with the memory)")
    solve.add_argument("--compare-exact", action="store_true", default=None,
                       help="also solve unsliced in the same run and report epsilon, deltas and the bound")
    solve.add_argument("--reference-objective", type=positive_float,
                       help="the known optimum J*, to report epsilon against")
    solve.add_argument("--objective-cap", type=positive_float,
                       help="cost of a known solution: the model is cut to what can do as well (same optimum)")
    solve.add_argument("--polish", action="store_true", default=None,
                       help="re-solve the QP with the backend's binaries fixed (qpsolvers)")
    solve.add_argument("--continuous-safety", action="store_const", const=True, default=None,
                       help="keep every separation along each step's segment, not only at the steps (no corner "
                            "cut); overrides the scene's continuous_safety")
    solve.add_argument("--no-continuous-safety", dest="continuous_safety", action="store_const", const=False,
                       help="separation at the steps only (the paper's model), whatever the scene says")
    solve.add_argument("--obstacle-model", metavar="NAME",
                       help="the obstacle dynamics plugin that moves every obstacle (default obstacle)")
    solve.add_argument("--config", help="config TOML naming backend, encoding, slicing and options")
    solve.add_argument("--json", help="write the result JSON here")
    solve.add_argument("--plot", help="write a PNG figure here (with --compare-exact: exact and sliced side by side)")
    solve.add_argument("--animate", metavar="OUT.gif|OUT.mp4",
                       help="write an animation of robot and obstacles moving step by step (.mp4 needs "
                            "modcore[video])")
    solve.add_argument("--moved-threshold", type=nonnegative_float, metavar="METRES",
                       help="name an obstacle as moved only when displaced by more (default 0.01: 1 cm); "
                            "config moved_threshold")
    solve.add_argument("--verbose", action="store_true", default=None, help="show the solver's log")
    solve.add_argument("--quiet", action="store_true", help="print nothing but errors")
    solve.add_argument("--progress", choices=("auto", "line", "plain", "off"), default="auto",
                       help="progress on stderr while solving: a status line updated in place (line), plain lines "
                            "at most one a second (plain), none (off); auto: line on a terminal, else plain")


def run(args: argparse.Namespace) -> int:
    """Solve; 0 with a solution, 1 without (infeasible, none in time, rejected), 130/143 stopped by SIGINT/SIGTERM."""
    from modcore.planner import Planner

    config = load_config(args.config) if args.config else SolveConfig()
    config = config.merged(
        backend=args.backend,
        encoding=args.encoding,
        slicing=args.slicing,
        slices=args.slices,
        time_limit=args.time_limit,
        mip_gap=args.mip_gap,
        threads=args.threads,
        seed=args.seed,
        verbose=args.verbose,
        compare_exact=args.compare_exact,
        reference_objective=args.reference_objective,
        polish=args.polish,
        objective_cap=args.objective_cap,
        obstacle_model=args.obstacle_model,
        max_model_size=args.max_model_size,
        continuous_safety=args.continuous_safety,
        moved_threshold=args.moved_threshold,
    )
    scene = load_scene(args.scene)
    # every output checked before the solve starts; each written whole (temporary file, renamed) or to a fallback
    reading = (args.scene, args.config)
    json_path = output_path(args.json, "--json", reading)
    plot_path = output_path(args.plot, "--plot", reading, figure=True)
    if json_path is not None and plot_path is not None and json_path.resolve() == plot_path.resolve():
        raise ModcoreError(f"--plot {args.plot}: the same file as --json {args.json}")
    from modcore.animate import animation_path

    animate_path = animation_path(args.animate, "--animate", reading)
    if animate_path is not None and any(p is not None and p.resolve() == animate_path.resolve()
                                        for p in (json_path, plot_path)):
        raise ModcoreError(f"--animate {args.animate}: the same file as another output")
    started = time.perf_counter()
    from modcore.cli.progress import ProgressDisplay, choose_mode

    progress_mode = choose_mode(args.progress, sys.stderr, args.quiet, bool(config.verbose))
    display = None if progress_mode == "off" else ProgressDisplay(sys.stderr, progress_mode)
    planner = Planner(config, on_progress=display)
    windows: list = []  # each window's result: with --compare-exact the last one is the exact solve's
    if config.compare_exact:
        planner.add_window_listener(lambda window_scene, window_result, outcome: windows.append(window_result))
    from modcore import interrupt

    try:
        with interrupt.handle_signals():  # SIGINT/SIGTERM: stop, keep the best verified plan, exit 130/143
            result = planner.solve(scene)
    finally:
        if display is not None:
            display.close()  # the status line is cleared before the summary
    stopped = interrupt.exit_code()
    exact = windows[-1] if config.compare_exact and "J_star_seconds" in result.extra and windows else None
    if exact is not None:  # a window's result names no slicing of its own
        exact.slicing = {"strategy": "exact", "m": 1, **exact.slicing}
    solved = time.perf_counter()
    written = []
    if json_path is not None:
        written.append(save_output(json_path, lambda path: path.write_text(result.to_json() + "\n", encoding="utf-8"),
                                   "result"))
    threshold = config.moved_threshold
    if stopped is not None and (plot_path is not None or animate_path is not None):
        written.append("figure and animation not drawn: the solve was stopped by a signal")
    if plot_path is not None and result.has_solution and stopped is None:
        from modcore.plot import plot_result, plot_results

        if exact is not None and exact.has_solution:
            titles = [_panel_title("exact", scene, exact), _panel_title("sliced", scene, result)]
            written.append(save_output(plot_path, lambda path: plot_results(scene, [exact, result], path, titles,
                                                                            threshold), "figure"))
        else:
            written.append(save_output(plot_path, lambda path: plot_result(scene, result, path,
                                                                           moved_threshold=threshold), "figure"))
    if animate_path is not None and result.has_solution and stopped is None:
        from modcore.animate import write_animation

        def animate(path: Path) -> None:
            write_animation(scene, result, path, moved_threshold=threshold)

        written.append(save_output(animate_path, animate, "animation"))
    if not args.quiet:
        timing = {"solve": solved - started, "total": time.perf_counter() - started}
        print(summary(scene, result, args, written, timing, threshold))
    if stopped is not None:
        return stopped  # 130 SIGINT, 143 SIGTERM (README: exit codes), the result file written first
    return EXIT_SOLVED if result.status.has_solution else EXIT_NO_SOLUTION


def _panel_title(kind: str, scene, result) -> str:  # type: ignore[no-untyped-def]
    """A compare figure's panel title: which plan, its slicing, costs and time."""
    m = result.slicing.get("m", 1)
    how = "exact (m = 1)" if kind == "exact" else f"sliced ({result.slicing.get('strategy')}, m = {m})"
    return (f"{scene.name} {how}: J = {result.objective:.4g} (J_r {result.J_r:.4g}, J_o {result.J_o:.4g}), "
            f"{result.solve_seconds:.1f} s")


def summary(scene, result, args: argparse.Namespace, written: list[str] | None = None,  # type: ignore[no-untyped-def]
            timing: dict[str, float] | None = None, moved_threshold: float = DEFAULT_MOVED_THRESHOLD) -> str:
    """The lines ``modcore solve`` prints: status, model size, costs, moved obstacles, verdict, time, files.

    ``written`` holds the lines saying where each output went (:func:`modcore.cli.common.save_output`);
    without it the flags' paths are listed.  ``timing`` holds the command's wall seconds (``solve``: every
    solve it ran with their verification; ``total``: with the outputs written); ``moved_threshold`` (metres)
    is the displacement below which an obstacle is counted, not named.
    """
    exact_seconds = result.extra.get("J_star_seconds")
    took = f"in {result.solve_seconds:.2f} s" if exact_seconds is None else (
        f"in {result.solve_seconds:.2f} s {'sliced' if (result.slicing.get('m') or 1) > 1 else 'solve'} + "
        f"{exact_seconds:.2f} s exact = "
        f"{result.solve_seconds + exact_seconds:.2f} s")
    lines = [f"scene {scene.name!r}: {result.status.value} {took} "
             f"(backend {result.backend}, encoding {result.encoding}, "
             f"slicing {result.slicing.get('strategy')} m={result.slicing.get('m')})"]
    model = result.model
    if model:
        lines.append(f"  model: {model.get('variables')} variables, {model.get('binaries')} binaries, {model.get('rows')} rows")
    if result.has_solution:
        gap = "n/a" if result.mip_gap is None else f"{result.mip_gap:.2e}"
        if result.mip_gap is not None and result.bound_source == "continuous_relaxation":
            gap += " against the continuous relaxation, a weak bound: optimality not proven"
        lines.append(f"  J = {result.objective:.6g}  (J_r = {result.J_r:.6g}, J_o = {result.J_o:.6g}, gap {gap})")
        lines.append("  " + moved_line(result, moved_threshold))
        from modcore.verify import Verification

        v = result.verification
        if v:  # the clearance between steps is told in words by the geometric check below
            v = {**v, "min_clearance_between_steps": None}
        lines.append("  " + Verification(**v).summary() if v else "  not verified")
        lines += geometry_lines(scene, result, getattr(args, "continuous_safety", None))
    elif result.message:
        lines.append(f"  {result.message}")
    lines += slicing_lines(result)
    lines.append("  " + time_line(result, timing))
    if written is not None:
        lines += [f"  {line}" for line in written]
    else:
        for target, label in ((args.json, "result"), (args.plot if result.has_solution else None, "figure")):
            if target:
                lines.append(f"  {label} written to {target}")
    return "\n".join(lines)


def moved_line(result, threshold: float = DEFAULT_MOVED_THRESHOLD) -> str:  # type: ignore[no-untyped-def]
    """``moved: A by 2 m, B by 1.5 m; 3 obstacles moved < 1 cm``: named above ``threshold`` metres, counted below."""
    distances = {name: math.hypot(float(d[0]), float(d[1])) for name, d in result.displacements.items()}
    named = [f"{name} by {distance:.3g} m" for name, distance in distances.items() if distance > threshold]
    small = sum(1 for distance in distances.values() if 0 < distance <= threshold)
    unit = f"{threshold * 100:g} cm" if threshold < 1 else f"{threshold:g} m"
    parts = [", ".join(named) if named else f"none by more than {unit}"]
    if small:
        parts.append(f"{small} obstacle{'s' if small != 1 else ''} moved < {unit} (not named; --moved-threshold)")
    return "moved: " + "; ".join(parts)


def time_line(result, timing: dict[str, float] | None = None) -> str:  # type: ignore[no-untyped-def]
    """``time: ...``: the strategy's seconds, the exact reference solve's (``--compare-exact``) and the total."""
    strategy = f"{result.slicing.get('strategy')} m={result.slicing.get('m')}"
    parts = [f"{result.solve_seconds:.2f} s {strategy}"]
    exact = result.extra.get("J_star_seconds")
    if exact is not None:
        parts.append(f"{exact:.2f} s exact solve (--compare-exact)")
    line = "time: " + " + ".join(parts)
    if timing is not None:
        line += f"; {timing['total']:.2f} s total wall time of the command (every solve, verification, outputs)"
    elif exact is not None:
        line += f" = {result.solve_seconds + exact:.2f} s"
    return line


def geometry_lines(scene, result, continuous_safety: bool | None = None) -> list[str]:  # type: ignore[no-untyped-def]
    """The shapely verifier's verdict in plain words: corner cuts (with the flag that removes them), overlaps."""
    from modcore.geometry_check import check_geometry

    if continuous_safety is not None:  # --continuous-safety / --no-continuous-safety override the scene's key
        scene = scene.replace(continuous_safety=continuous_safety)
    return ["  " + line for line in check_geometry(scene, result).summary_lines()]


def slicing_lines(result) -> list[str]:  # type: ignore[no-untyped-def]
    """Per-slice figures and epsilon of a sliced result, when there are any."""
    extra = result.extra
    lines = []
    slices = extra.get("slices") or []
    if slices:
        lines.append("  slices: " + "; ".join(
            f"{i + 1}: {s['status']} {s['solve_seconds']:.2f} s"
            + (f", J_r {s['J_r']:.4g}, J_o {s['J_o']:.4g}" if s.get("J_r") is not None else "")
            for i, s in enumerate(slices)))
    if "epsilon" in extra:
        line = f"  epsilon = {extra['epsilon']:.4g} against J* = {extra['J_star']:.6g} ({extra.get('J_star_status')})"
        if "epsilon_bound" in extra:
            m = len(extra.get("deltas", []))
            line += (f"; bound m*delta_max/J* = {extra['epsilon_bound']:.4g} (m = {m}); "
                     f"deltas " + ", ".join(f"{d:.4g}" for d in extra["deltas"]))
        lines.append(line)
    return lines
