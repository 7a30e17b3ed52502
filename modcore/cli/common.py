"""What every ``modcore`` command shares: exit codes, the one-line-error parser, flag types, scene loading.

Public names: :data:`EXIT_SOLVED`, :data:`EXIT_NO_SOLUTION`, :data:`EXIT_BAD_INPUT`,
:class:`Parser`, :func:`positive_float`, :func:`nonnegative_float`, :func:`integer`,
:func:`load_scene`, :func:`robot_models`, :func:`check_writable`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable

from modcore.errors import ModcoreError

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_NO_SOLUTION",
    "EXIT_SOLVED",
    "Parser",
    "check_writable",
    "integer",
    "load_scene",
    "nonnegative_float",
    "positive_float",
    "robot_models",
]

EXIT_SOLVED, EXIT_NO_SOLUTION, EXIT_BAD_INPUT = 0, 1, 2
"""0 a solution or a passed check; 1 no solution or a failed check; 2 bad input or an unknown plugin."""


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``modcore: error: MESSAGE (see 'modcore CMD --help')`` and exit with :data:`EXIT_BAD_INPUT`."""
        self.exit(EXIT_BAD_INPUT, f"modcore: error: {message} (see 'modcore {self.prog.split()[-1]} --help')\n")


def _finite_number(text: str, positive: bool) -> float:
    """A flag's finite number, > 0 (``positive``) or >= 0; argparse.ArgumentTypeError names what was wrong."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (value > 0 if positive else value >= 0) or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number {'>' if positive else '>='} 0, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A flag's finite number > 0 (the value as typed in, the number out)."""
    return _finite_number(text, positive=True)


def nonnegative_float(text: str) -> float:
    """A flag's finite number >= 0 (the value as typed in, the number out)."""
    return _finite_number(text, positive=False)


def integer(minimum: int) -> Callable[[str], int]:
    """A flag type for an integer >= ``minimum``.

    Parameters
    ----------
    minimum
        The smallest value accepted.

    Returns
    -------
    Callable[[str], int]
        The parser argparse calls on the flag's text.
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    return parse


def load_scene(path: str):  # type: ignore[no-untyped-def]
    """Read a scene file, knowing the installed robot models (a bad file raises one SceneError line).

    Parameters
    ----------
    path
        The scene TOML file.

    Returns
    -------
    modcore.scene.Scene
        The scene.
    """
    from modcore.plugin import default_registry
    from modcore.scene_io import load_scene as read

    return read(path, known_models=robot_models(default_registry()))


def robot_models(registry) -> list[str]:  # type: ignore[no-untyped-def]
    """Names of the registered dynamics that are robot models (not the obstacle model).

    Parameters
    ----------
    registry
        A :class:`modcore.plugin.PluginRegistry`.

    Returns
    -------
    list[str]
        The names, sorted.
    """
    from modcore.dynamics import RobotDynamics

    return [n for n in registry.names("dynamics") if issubclass(registry.entries["dynamics"][n].cls, RobotDynamics)]


def check_writable(target: str | None) -> None:
    """Refuse, before any work, an output file whose folder does not exist.

    Parameters
    ----------
    target
        The file to be written, or None for none.
    """
    if target and not Path(target).resolve().parent.is_dir():
        raise ModcoreError(f"cannot write {target}: folder {Path(target).parent} does not exist")
