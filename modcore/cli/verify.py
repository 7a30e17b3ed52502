"""``modcore verify SCENE RESULT``: re-check a result file against its scene, independently of the solve."""

from __future__ import annotations

import argparse

from modcore.cli.common import EXIT_NO_SOLUTION, EXIT_SOLVED, load_scene, nonnegative_float

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``verify`` command to the subcommand parsers ``sub``."""
    verify = sub.add_parser("verify", help="re-check a result file against its scene")
    verify.add_argument("scene", help="scene TOML file")
    verify.add_argument("result", help="result JSON file")
    verify.add_argument("--mip-gap", type=nonnegative_float,
                        help="the relative gap the solve was asked for: an 'optimal' file above it fails "
                             "(default: the file's config, else 0)")
    verify.add_argument("--quiet", action="store_true", help="print nothing but the verdict's exit code")


def run(args: argparse.Namespace) -> int:
    """Verify the whole file; 0 it passes, 1 it is false or has no solution, 2 it cannot be read as a result."""
    from modcore.json_limits import read_json_file
    from modcore.spec_dynamics import spec_robot_dynamics
    from modcore.verify_file import verify_data

    scene = load_scene(args.scene)
    data = read_json_file(args.result)
    dynamics = None
    if spec_robot_dynamics(scene.robot.model) is None:  # a plugin's model: the composition layer passes it
        from modcore.plugin import default_registry

        dynamics = default_registry().get("dynamics", scene.robot.model)()
    report = verify_data(scene, data, dynamics, requested_gap=args.mip_gap, source=args.result)
    if not report.ok:
        if not args.quiet:
            more = f" (and {len(report.failures) - 1} more)" if len(report.failures) > 1 else ""
            print(f"{args.result}: verification FAILED: {report.failures[0]}{more}")
        return EXIT_NO_SOLUTION
    if data["status"] not in ("optimal", "feasible"):
        if not args.quiet:
            print(f"{args.result}: status {data['status']}, no solution to verify")
        return EXIT_NO_SOLUTION
    if not args.quiet:
        print(f"{args.result}: {report.summary()}")
        if report.objective is not None:
            print(f"  J = {report.objective:.6g}  (J_r = {report.J_r:.6g}, J_o = {report.J_o:.6g}), recomputed")
        if report.worst_between_steps:
            w = report.worst_between_steps
            print(f"  between steps (information): worst clearance {w['clearance']:+.4f} m "
                  f"to {w['obstacle']!r} between steps {w['between_steps'][0]} and {w['between_steps'][1]}")
    return EXIT_SOLVED if report.ok else EXIT_NO_SOLUTION
