"""``modcore plugins``: list the installed plugins and whether each can be used here."""

from __future__ import annotations

import argparse

from modcore.cli.common import EXIT_SOLVED

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``plugins`` command to the subcommand parsers ``sub``."""
    plugins = sub.add_parser("plugins", help="list installed plugins and their availability")
    plugins.add_argument("--quiet", action="store_true", help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    """Print one row per plugin (kind, name, plugin, status, description), then the broken plugins."""
    from modcore.plugin import default_registry

    registry = default_registry()
    rows = []
    for entry in registry.all_entries():
        ok, why = entry.availability()
        rows.append((entry.kind, entry.name, entry.source, "available" if ok else f"unavailable ({why})",
                     getattr(entry.cls, "description", "")))
    widths = [max([len(r[i]) for r in rows] + [len(h)]) for i, h in enumerate(("kind", "name", "plugin", "status"))]
    header = ("kind", "name", "plugin", "status", "description")
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)) + "  description")
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)) + "  " + row[4])
    for broken in registry.broken:
        print(f"broken plugin {broken.name!r}: {broken.reason}")
    return EXIT_SOLVED
