"""``modcore plot SCENE RESULT OUT.png``: draw a result file."""

from __future__ import annotations

import argparse

from modcore.cli.common import EXIT_SOLVED, load_scene, output_path, save_output
from modcore.errors import ModcoreError

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``plot`` command to the subcommand parsers ``sub``."""
    plot = sub.add_parser("plot", help="draw a result file as a PNG")
    plot.add_argument("scene", help="scene TOML file")
    plot.add_argument("result", help="result JSON file")
    plot.add_argument("output", help="PNG file to write")


def run(args: argparse.Namespace) -> int:
    """Draw the result; a result without a solution is bad input (2)."""
    from modcore.plot import plot_result
    from modcore.result import Result

    target = output_path(args.output, "output", (args.scene, args.result), figure=True)
    scene = load_scene(args.scene)
    result = Result.read_json(args.result)
    if not result.has_solution:
        raise ModcoreError(f"{args.result}: status {result.status.value}, nothing to draw")
    print(save_output(target, lambda path: plot_result(scene, result, path), "figure"))
    return EXIT_SOLVED
