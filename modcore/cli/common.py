"""What every ``modcore`` command shares: exit codes, the one-line-error parser, flag types, scene loading.

Public names: :data:`EXIT_SOLVED`, :data:`EXIT_NO_SOLUTION`, :data:`EXIT_BAD_INPUT`,
:class:`Parser`, :func:`positive_float`, :func:`nonnegative_float`, :func:`integer`,
:func:`load_scene`, :func:`robot_models`, :func:`check_writable`, :func:`output_path`,
:func:`save_output`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Callable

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
    "option_flag",
    "output_path",
    "positive_float",
    "robot_models",
    "save_output",
]

EXIT_SOLVED, EXIT_NO_SOLUTION, EXIT_BAD_INPUT = 0, 1, 2
"""0 a solution or a passed check; 1 no solution or a failed check; 2 bad input or an unknown plugin."""


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``modcore: error: MESSAGE (see 'modcore CMD --help')`` and exit with :data:`EXIT_BAD_INPUT`."""
        command = " ".join(["modcore", *self.prog.split()[1:]])  # "modcore" itself, or "modcore solve"
        message = message.replace("\n", " ")
        if len(message) > 300:
            message = message[:260] + f" ... ({len(message):,} characters)"
        self.exit(EXIT_BAD_INPUT, f"modcore: error: {message} (see '{command} --help')\n")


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


def option_flag(option: Any, parse: Callable[[str], Any] = float) -> Callable[[str], Any]:
    """A flag type that parses the text with ``parse`` and checks it against a declared Option's domain.

    Parameters
    ----------
    option
        A :class:`modcore.options.Option` (e.g. ``COMMON_SOLVE_OPTIONS["threads"]``).
    parse
        ``int`` or ``float``: how the flag's text becomes a value.

    Returns
    -------
    Callable[[str], Any]
        The parser argparse calls; a value outside the domain is one line naming the range.
    """

    def check(text: str) -> Any:
        shown = text if len(text) <= 40 else text[:30] + "..."
        try:
            value = parse(text)
        except ValueError:
            kind = "an integer" if parse is int else "a number"
            raise argparse.ArgumentTypeError(f"must be {kind}, got {shown!r}") from None
        try:
            return option.check(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {_flag_domain(option, parse)}, got {shown}") from None

    return check


def _flag_domain(option: Any, parse: Callable[[str], Any]) -> str:
    """``a finite number > 0 and <= 1e+09``, ``an integer >= 1 and <= 1024``: an Option's range in a flag's words."""
    parts = []
    for bound, sign in ((option.low, ">="), (option.above, ">"), (option.high, "<="), (option.below, "<")):
        if bound is not None:
            parts.append(f"{sign} {bound if isinstance(bound, int) else format(bound, 'g')}")
    kind = "an integer" if parse is int else "a finite number"
    return " and ".join([f"{kind} {parts[0]}", *parts[1:]]) if parts else kind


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
    from modcore.dynamics import RobotDynamics
    from modcore.plugin import default_registry
    from modcore.plugin.registry import RegisteredNames
    from modcore.scene_io import load_scene as read

    # the scene's own model is looked up alone (a lazy registry loads that plugin only); a refusal lists them all
    return read(path, known_models=RegisteredNames(default_registry(), "dynamics", RobotDynamics))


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


def check_writable(target: str | None, flag: str = "output", reading: tuple[str | None, ...] = ()) -> None:
    """Refuse, before any work, an output file that cannot or must not be written (see :func:`output_path`).

    Parameters
    ----------
    target
        The file to be written, or None for none.
    flag
        The flag that named it, for the message.
    reading
        The files the command reads (never overwritten).
    """
    output_path(target, flag, reading)


def output_path(
    target: str | None, flag: str, reading: tuple[str | None, ...] = (), figure: bool = False
) -> Path | None:
    """The path an output flag will write, checked before any work (:func:`modcore.atomic_write.check_output_path`).

    Parameters
    ----------
    target
        The flag's value, or None when the flag was not given.
    flag
        The flag (``--json``, ``--plot``, ``-o``), for the message.
    reading
        The files the command reads (scene, config, result): never overwritten.
    figure
        A figure: the suffix must be one matplotlib writes; none means ``.png``.

    Returns
    -------
    pathlib.Path or None
        The path to write (a figure without a suffix gains ``.png``).

    Raises
    ------
    modcore.atomic_write.OutputRefused
        One line naming the flag and the fault (exit 2).
    """
    if target is None:
        return None
    from modcore.atomic_write import PLOT_SUFFIXES, check_output_path

    return check_output_path(target, flag, reading, PLOT_SUFFIXES if figure else None)


def save_output(target: Path, write: Callable[[Path], object], what: str) -> str:
    """Write an output atomically, or to a named fallback file if that fails; the line that says where.

    Parameters
    ----------
    target
        The checked path (:func:`output_path`).
    write
        Writes the content to the path it is given.
    what
        ``result``, ``figure``, ``scene``, ... for the message and the fallback's name.

    Returns
    -------
    str
        ``WHAT written to PATH``, or where the fallback went and why; a
        fallback is also told on stderr, so that ``--quiet`` does not hide it.

    Raises
    ------
    ModcoreError
        When no folder at all could take the file (the content is then lost; the message says so).
    """
    import sys

    from modcore.atomic_write import write_with_fallback

    try:
        written = write_with_fallback(target, write, what)
    except OSError as exc:
        raise ModcoreError(f"{what} could not be written to {target} nor to a fallback file in the current or "
                           f"temporary folder ({type(exc).__name__}: {exc.strerror or exc})") from None
    line = written.describe(what, target)
    if written.fallback:
        print(f"modcore: warning: {line}", file=sys.stderr, flush=True)
    return line
