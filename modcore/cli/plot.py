"""``modcore plot SCENE RESULT [OUT.png] [--animate OUT.gif|OUT.mp4]``: draw a result file, or animate it."""

from __future__ import annotations

import argparse
from pathlib import Path

from modcore.cli.common import EXIT_SOLVED, load_scene, nonnegative_float, output_path, save_output
from modcore.config import DEFAULT_MOVED_THRESHOLD
from modcore.errors import ModcoreError

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``plot`` command to the subcommand parsers ``sub``."""
    plot = sub.add_parser("plot", help="draw a result file as a figure, or animate it")
    plot.add_argument("scene", help="scene TOML file")
    plot.add_argument("result", help="result JSON file")
    plot.add_argument("output", nargs="?", help="figure file to write (PNG, PDF, SVG, ...)")
    plot.add_argument("--animate", metavar="OUT.gif|OUT.mp4",
                      help="write an animation of robot and obstacles moving step by step (.mp4 needs "
                           "modcore[video])")
    plot.add_argument("--moved-threshold", type=nonnegative_float, metavar="METRES", default=DEFAULT_MOVED_THRESHOLD,
                      help="draw an obstacle as moved only when displaced by more (default 0.01: 1 cm)")


def run(args: argparse.Namespace) -> int:
    """Draw and/or animate the result; a result without a solution, or nothing to write, is bad input (2)."""
    from modcore.animate import animation_path
    from modcore.result import Result

    if args.output is None and args.animate is None:
        raise ModcoreError("plot: give an output figure file, --animate OUT.gif|OUT.mp4, or both")
    reading = (args.scene, args.result)
    target = output_path(args.output, "output", reading, figure=True)
    movie = animation_path(args.animate, "--animate", reading)
    if target is not None and movie is not None and target.resolve() == movie.resolve():
        raise ModcoreError(f"--animate {args.animate}: the same file as the figure {args.output}")
    scene = load_scene(args.scene)
    result = Result.read_json(args.result)
    if not result.has_solution:
        raise ModcoreError(f"{args.result}: status {result.status.value}, nothing to draw")
    threshold = args.moved_threshold
    if target is not None:
        from modcore.plot import plot_result

        print(save_output(target, lambda path: plot_result(scene, result, path, moved_threshold=threshold), "figure"))
    if movie is not None:
        from modcore.animate import write_animation

        def animate(path: Path) -> None:
            write_animation(scene, result, path, moved_threshold=threshold)

        print(save_output(movie, animate, "animation"))
    return EXIT_SOLVED
