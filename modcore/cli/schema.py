"""``modcore schema result|scene``: print the JSON Schema of a result file (or of a scene as read), or its key table."""

from __future__ import annotations

import argparse
import json

from modcore.cli.common import EXIT_SOLVED

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``schema`` command to the subcommand parsers ``sub``."""
    schema = sub.add_parser("schema", help="print the JSON Schema of the result file (or the scene file), "
                                           "every key described")
    schema.add_argument("which", choices=("result", "scene"),
                        help="result: the JSON that solve --json writes; scene: the scene TOML as read")
    schema.add_argument("--markdown", action="store_true",
                        help="print the keys and their descriptions as a Markdown table instead (the docs' table)")


def run(args: argparse.Namespace) -> int:
    """Print the schema (or its Markdown table) on stdout; 0."""
    from modcore.result_schema import result_schema, scene_schema, schema_markdown

    schema = result_schema() if args.which == "result" else scene_schema()
    print(schema_markdown(schema) if args.markdown else json.dumps(schema, indent=2))
    return EXIT_SOLVED
