"""``modcore plugins [NAME]``: list the installed plugins, or show one with its options."""

from __future__ import annotations

import argparse
import shutil
import sys
import textwrap
from typing import Any

from modcore.cli.common import EXIT_BAD_INPUT, EXIT_SOLVED

__all__ = ["add_parser", "options_table", "run"]

OPTION_HEADER = ("option", "type", "default", "domain", "help")
MIN_HELP_WIDTH = 40
"""Narrower than this beside the other columns, each option's help is printed under its row."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``plugins`` command to the subcommand parsers ``sub``."""
    plugins = sub.add_parser("plugins", help="list installed plugins and their availability, or show one")
    plugins.add_argument("name", nargs="?", help="show this plugin: kind, status, description and its options")
    plugins.add_argument("--kind", choices=("backend", "encoding", "slicing", "dynamics"),
                         help="with NAME: only the plugin of this kind")
    plugins.add_argument("--options", action="store_true", help="also list each plugin's options")
    plugins.add_argument("--quiet", action="store_true", help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    """List every plugin (with ``--options``, their options too), or show the one named; 2 for an unknown name."""
    from modcore.plugin import default_registry

    registry = default_registry()
    if args.name is not None:
        return _show(registry, args.name, args.kind)
    rows = []
    for entry in registry.all_entries():
        rows.append((entry.kind, entry.name, entry.source, _status(entry), getattr(entry.cls, "description", "")))
    widths = [max([len(r[i]) for r in rows] + [len(h)]) for i, h in enumerate(("kind", "name", "plugin", "status"))]
    header = ("kind", "name", "plugin", "status", "description")
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)) + "  description")
    for row, entry in zip(rows, registry.all_entries()):
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)) + "  " + row[4])
        if args.options:
            for line in options_table(entry.cls, indent="    ", empty=False):
                print(line)
    for broken in registry.broken:
        print(f"broken plugin {broken.name!r}: {broken.reason}")
    return EXIT_SOLVED


def _status(entry) -> str:  # type: ignore[no-untyped-def]
    ok, why = entry.availability()
    return "available" if ok else f"unavailable ({why})"


def _show(registry, name: str, kind: str | None) -> int:  # type: ignore[no-untyped-def]
    """Print each plugin ``name`` stands for (either spelling, or an alias; of ``kind`` when given): fields and options."""
    from modcore.plugin.registry import KINDS

    found = (registry.find(k, name) for k in KINDS if kind in (None, k))
    entries = [e for e in found if e is not None]
    if not entries:
        known = ", ".join(sorted({e.name for e in registry.all_entries() if kind in (None, e.kind)})) or "none"
        what = f"no {kind} plugin" if kind else "no plugin"
        print(f"modcore: error: {what} named {name!r}; installed: {known}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for i, entry in enumerate(entries):
        if i:
            print()
        fields: tuple[tuple[str, Any], ...]
        fields = (("kind", entry.kind), ("name", entry.name), ("plugin", entry.source), ("status", _status(entry)),
                  ("class", f"{entry.cls.__module__}.{entry.cls.__qualname__}"),
                  ("description", getattr(entry.cls, "description", "")))
        if entry.kind == "encoding":  # what scenes it takes (docs/scene-format.md)
            from modcore.encoding import SHAPES

            fields += (("shapes", ", ".join(s for s in SHAPES if s in getattr(entry.cls, "shapes", ()))),
                       ("contacts", "yes" if getattr(entry.cls, "contacts", False) else "no"))
        for label, value in fields:
            print(f"{label:<12} {value}")
        lines = options_table(entry.cls, indent="  ", empty=False)
        print("options:" if lines else f"{'options':<12} none")
        for line in lines:
            print(line)
    return EXIT_SOLVED


def options_table(cls: type, indent: str = "", empty: bool = True, width: int | None = None) -> list[str]:
    """The options of a plugin class as table lines: option, type, default, domain, help (wrapped).

    Parameters
    ----------
    cls
        A plugin class.
    indent
        Put before every line.
    empty
        When the class has no options: True gives one line ``(none)``, False no line.
    width
        Wrap the help column to this total width (default: the terminal's, at least 100).

    Returns
    -------
    list[str]
        The header and one or more lines per option.
    """
    from modcore.options import declared_options

    options = declared_options(cls)
    if not options:
        return [f"{indent}(none)"] if empty else []
    rows = [(key, o.type_name(), repr(o.default), o.domain() or "-", o.help or "-") for key, o in options.items()]
    widths = [max(len(r[i]) for r in [OPTION_HEADER, *rows]) for i in range(4)]
    lead = len(indent) + sum(widths) + 2 * 4
    total = width or max(100, shutil.get_terminal_size((120, 24)).columns)
    beside = total - lead >= MIN_HELP_WIDTH  # else each help goes under its row, indented
    lines = []
    for row in [OPTION_HEADER, *rows]:
        head = indent + "  ".join(c.ljust(w) for c, w in zip(row[:4], widths))
        if beside:
            wrapped = textwrap.wrap(row[4], total - lead) or [""]
            lines.append(head + "  " + wrapped[0])
            lines += [" " * lead + more for more in wrapped[1:]]
        else:
            lines.append(head.rstrip())
            if row is OPTION_HEADER:
                continue
            lines += [indent + "    " + more for more in textwrap.wrap(row[4], total - len(indent) - 4)]
    return lines
