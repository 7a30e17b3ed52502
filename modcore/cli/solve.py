"""``modcore solve SCENE``: solve a scene, verify the answer, print a summary, write JSON and PNG."""

from __future__ import annotations

import argparse
import sys

from modcore.cli.common import (EXIT_NO_SOLUTION, EXIT_SOLVED, integer, load_scene, nonnegative_float,
                                option_flag, output_path, positive_float, save_output)
from modcore.config import SolveConfig, load_config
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
    solve.add_argument("--plot", help="write a PNG figure here")
    solve.add_argument("--verbose", action="store_true", default=None, help="show the solver's log")
    solve.add_argument("--quiet", action="store_true", help="print nothing but errors")
    solve.add_argument("--progress", choices=("auto", "line", "plain", "off"), default="auto",
                       help="progress on stderr while solving: a status line updated in place (line), plain lines "
                            "at most one a second (plain), none (off); auto: line on a terminal, else plain")


def run(args: argparse.Namespace) -> int:
    """Solve; 0 with a solution, 1 without (infeasible, none in time, rejected)."""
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
    )
    scene = load_scene(args.scene)
    # every output checked before the solve starts; each written whole (temporary file, renamed) or to a fallback
    reading = (args.scene, args.config)
    json_path = output_path(args.json, "--json", reading)
    plot_path = output_path(args.plot, "--plot", reading, figure=True)
    if json_path is not None and plot_path is not None and json_path.resolve() == plot_path.resolve():
        raise ModcoreError(f"--plot {args.plot}: the same file as --json {args.json}")
    from modcore.cli.progress import ProgressDisplay, choose_mode

    progress_mode = choose_mode(args.progress, sys.stderr, args.quiet, bool(config.verbose))
    display = None if progress_mode == "off" else ProgressDisplay(sys.stderr, progress_mode)
    planner = Planner(config, on_progress=display)
    try:
        result = planner.solve(scene)
    finally:
        if display is not None:
            display.close()  # the status line is cleared before the summary
    written = []
    if json_path is not None:
        written.append(save_output(json_path, lambda path: path.write_text(result.to_json() + "\n", encoding="utf-8"),
                                   "result"))
    if plot_path is not None and result.has_solution:
        from modcore.plot import plot_result

        written.append(save_output(plot_path, lambda path: plot_result(scene, result, path), "figure"))
    if not args.quiet:
        print(summary(scene, result, args, written))
    return EXIT_SOLVED if result.status.has_solution else EXIT_NO_SOLUTION


def summary(scene, result, args: argparse.Namespace, written: list[str] | None = None) -> str:  # type: ignore[no-untyped-def]
    """The lines ``modcore solve`` prints: status, model size, costs, moved obstacles, verdict, files.

    ``written`` holds the lines saying where each output went (:func:`modcore.cli.common.save_output`);
    without it the flags' paths are listed.
    """
    lines = [f"scene {scene.name!r}: {result.status.value} in {result.solve_seconds:.2f} s "
             f"(backend {result.backend}, encoding {result.encoding}, "
             f"slicing {result.slicing.get('strategy')} m={result.slicing.get('m')})"]
    model = result.model
    if model:
        lines.append(f"  model: {model.get('variables')} variables, {model.get('binaries')} binaries, {model.get('rows')} rows")
    if result.has_solution:
        gap = "n/a" if result.mip_gap is None else f"{result.mip_gap:.2e}"
        lines.append(f"  J = {result.objective:.6g}  (J_r = {result.J_r:.6g}, J_o = {result.J_o:.6g}, gap {gap})")
        moved = result.moved_obstacles()
        if moved:
            parts = [f"{n} by {float((d[0] ** 2 + d[1] ** 2) ** 0.5):.3g}" for n, d in result.displacements.items() if n in moved]
            lines.append("  moved: " + ", ".join(parts))
        else:
            lines.append("  moved: none")
        from modcore.verify import Verification

        v = result.verification
        if v:  # the clearance between steps is told in words by the geometric check below
            v = {**v, "min_clearance_between_steps": None}
        lines.append("  " + Verification(**v).summary() if v else "  not verified")
        lines += geometry_lines(scene, result)
    elif result.message:
        lines.append(f"  {result.message}")
    lines += slicing_lines(result)
    if written is not None:
        lines += [f"  {line}" for line in written]
    else:
        for target, label in ((args.json, "result"), (args.plot if result.has_solution else None, "figure")):
            if target:
                lines.append(f"  {label} written to {target}")
    return "\n".join(lines)


def geometry_lines(scene, result) -> list[str]:  # type: ignore[no-untyped-def]
    """The shapely verifier's verdict in plain words: corner cuts (with the flag that removes them), overlaps."""
    from modcore.geometry_check import check_geometry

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
