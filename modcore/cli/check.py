"""``modcore check NAME``: run the conformance suite on one installed plugin and print its table."""

from __future__ import annotations

import argparse
import sys

from modcore.cli.common import EXIT_BAD_INPUT, EXIT_NO_SOLUTION, EXIT_SOLVED

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``check`` command and its flags to the subcommand parsers ``sub``."""
    check = sub.add_parser("check", help="run the conformance suite on an installed plugin")
    check.add_argument("name", help="registered plugin name (see 'modcore plugins')")
    check.add_argument("--kind", choices=("backend", "encoding", "slicing", "dynamics"),
                       help="plugin kind, for a name registered under several kinds")
    check.add_argument("--check", action="append", metavar="CHECK", dest="only",
                       help="run only this check (name or base name; repeatable)")
    check.add_argument("--expect-fail", action="append", default=[], metavar="CHECK=REASON",
                       help="a check expected to fail, with the reason (repeatable)")
    check.add_argument("--strict", action="store_true", help="a skipped check fails unless expected (CI)")
    check.add_argument("--list", action="store_true", help="list the checks that apply, run nothing")


def run(args: argparse.Namespace) -> int:
    """Run the conformance suite on one installed plugin; print a table; 0 all passed, 1 a failure, 2 unknown."""
    import shutil

    from modcore.testing.harness import as_subject
    from modcore.testing.suite import checks_for, run_checks

    try:
        subject = as_subject(args.name, args.kind)
    except LookupError as exc:
        print(f"modcore: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    expected = {}
    for text in args.expect_fail:
        name, sep, reason = text.partition("=")
        if not sep or not name.strip() or not reason.strip():
            print(f"modcore: error: --expect-fail {text!r}: write CHECK=REASON (a reason is required)", file=sys.stderr)
            return EXIT_BAD_INPUT
        expected[name.strip()] = reason.strip()
    if args.list:
        for item in checks_for(subject):
            print(f"{item.name:<45} {item.description}")
        return EXIT_SOLVED
    total = len(checks_for(subject)) if args.only is None else len(args.only)
    done = []

    def progress(outcome) -> None:  # type: ignore[no-untyped-def]
        done.append(outcome)
        print(f"[{len(done)}/{total}] {outcome.name} {outcome.result.upper()} ({outcome.seconds:.1f} s)",
              file=sys.stderr, flush=True)

    try:
        report = run_checks(subject, expected_failed_checks=expected, only=args.only, strict=args.strict,
                            progress=progress)
    except ValueError as exc:
        print(f"modcore: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(report.table(width=max(100, shutil.get_terminal_size((120, 24)).columns)))
    return EXIT_SOLVED if report.ok else EXIT_NO_SOLUTION
