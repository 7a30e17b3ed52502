"""``modcore verify SCENE RESULT``: re-check a result file against its scene, independently of the solve."""

from __future__ import annotations

import argparse

from modcore.cli.common import EXIT_NO_SOLUTION, EXIT_SOLVED, load_scene
from modcore.errors import ModcoreError

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``verify`` command to the subcommand parsers ``sub``."""
    verify = sub.add_parser("verify", help="re-check a result file against its scene")
    verify.add_argument("scene", help="scene TOML file")
    verify.add_argument("result", help="result JSON file")
    verify.add_argument("--quiet", action="store_true", help="print nothing but the verdict's exit code")


def run(args: argparse.Namespace) -> int:
    """Verify; 0 when the verification passes, 1 when it fails or the file has no solution."""
    from modcore.result import Result
    from modcore.verify import verify

    scene = load_scene(args.scene)
    result = Result.read_json(args.result)
    if result.scene != scene.name:
        raise ModcoreError(f"{args.result}: belongs to scene {result.scene!r}, not {scene.name!r} ({args.scene})")
    if not result.has_solution:
        if not args.quiet:
            print(f"{args.result}: status {result.status.value}, no solution to verify")
        return EXIT_NO_SOLUTION
    report = verify(scene, result)
    if not args.quiet:
        print(f"{args.result}: {report.summary()}")
        if report.objective is not None:
            print(f"  J = {report.objective:.6g}  (J_r = {report.J_r:.6g}, J_o = {report.J_o:.6g}), recomputed")
        if report.worst_between_steps:
            w = report.worst_between_steps
            print(f"  between steps (information): worst clearance {w['clearance']:+.4f} m "
                  f"to {w['obstacle']!r} between steps {w['between_steps'][0]} and {w['between_steps'][1]}")
    return EXIT_SOLVED if report.ok else EXIT_NO_SOLUTION
