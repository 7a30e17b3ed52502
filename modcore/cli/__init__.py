"""The ``modcore`` command line: solve, verify, plot, plugins, check, bench, scene, schema.

One module per command (``modcore.cli.solve``, ``.verify``, ``.plot``,
``.plugins``, ``.check``, ``.bench``, ``.scene``, ``.schema``), each with
``add_parser(sub)`` and ``run(args) -> int``; what they share (exit codes,
the one-line-error parser, flag types, scene loading) is in
``modcore.cli.common``.

Exit codes: 0 a solution (optimal or feasible) or a passed check, 1 no
solution (infeasible, none in time, rejected) or a failed check, 2 bad input
or an unknown plugin.  Bad input never reaches the user as a traceback.

Public names: :func:`main`, :func:`build_parser`, the exit codes.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
from types import ModuleType
from typing import Sequence

from modcore.cli import bench, check, plot, plugins, scene, schema, solve, verify
from modcore.cli.common import EXIT_BAD_INPUT, EXIT_NO_SOLUTION, EXIT_SOLVED, Parser
from modcore.errors import ModcoreError

__all__ = ["EXIT_BAD_INPUT", "EXIT_NO_SOLUTION", "EXIT_SOLVED", "build_parser", "main"]

COMMANDS: dict[str, ModuleType] = {"solve": solve, "verify": verify, "plot": plot, "plugins": plugins,
                                   "check": check, "bench": bench, "scene": scene, "schema": schema}
"""Each command's module, in the order ``modcore --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand.

    Returns
    -------
    argparse.ArgumentParser
        ``modcore`` with one subparser per entry of :data:`COMMANDS`.
    """
    parser = Parser(prog="modcore", description="Minimum Obstacle Displacement planning.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in COMMANDS.values():
        module.add_parser(sub)
    parser.set_defaults(_subparsers=sub.choices)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``modcore`` command.

    Parameters
    ----------
    argv
        The arguments after ``modcore``; None reads ``sys.argv``.

    Returns
    -------
    int
        The exit code (0, 1, 2, or 130 when interrupted).
    """
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # reported by the command's parser: "see 'modcore solve --help'", not 'modcore modcore'
        getattr(args, "_subparsers", {}).get(args.command, parser).error(
            f"unrecognized arguments: {' '.join(unknown)}")
    try:
        code = COMMANDS[args.command].run(args)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at the interpreter's exit
        if argv is None:
            # The command is done: the interpreter's final garbage collections skip what is left (0.9-1.1 s of
            # the process's wall time once cvxpy is loaded, 0.1 s after this, measured under load; the OS takes
            # the memory back).  Only as the command (argv from sys.argv), never for a caller of main(argv).
            gc.freeze()
        return code
    except ModcoreError as exc:
        print(f"modcore: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("modcore: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``modcore plugins | head``): not an error of ours, and no traceback.
        _silence_stdout()
        return 0


def _one_line(message: str, limit: int = 2000) -> str:
    """A message on one line and at most ``limit`` characters: a refusal never echoes a huge value."""
    message = " ".join(message.splitlines())
    return message if len(message) <= limit else f"{message[:limit - 40]} ... ({len(message):,} characters)"


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
