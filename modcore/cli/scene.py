"""``modcore scene random|grid|letters``: generate a scene file."""

from __future__ import annotations

import argparse

from modcore.cli.common import (EXIT_SOLVED, Parser, integer, nonnegative_float, output_path, positive_float,
                                save_output)
from modcore.errors import ModcoreError

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``scene`` command, its three generators and their flags to the subcommand parsers ``sub``."""
    scene = sub.add_parser("scene", help="generate a scene file (random clutter, a grid, letters)")
    kinds = scene.add_subparsers(dest="kind", required=True, parser_class=Parser)
    random_p = kinds.add_parser("random", help="N obstacles at random in a W x H workspace, from a seed")
    random_p.add_argument("--obstacles", type=integer(0), required=True, help="number of obstacles")
    random_p.add_argument("--seed", type=integer(0), required=True, help="random seed (numpy default_rng)")
    random_p.add_argument("--width", type=positive_float, default=24.0, help="workspace width, m (default 24)")
    random_p.add_argument("--height", type=positive_float, default=24.0, help="workspace height, m (default 24)")
    random_p.add_argument("--radius", type=positive_float, nargs=2, default=(0.6, 1.0), metavar=("LOW", "HIGH"),
                          help="obstacle radii drawn uniformly from [LOW, HIGH] (default 0.6 1.0)")
    grid_p = kinds.add_parser("grid", help="a ROWS x COLUMNS block of obstacles between start and goal")
    grid_p.add_argument("--rows", type=integer(1), required=True)
    grid_p.add_argument("--columns", type=integer(1), required=True)
    grid_p.add_argument("--pitch", type=positive_float, default=1.9, help="centre distance, m (default 1.9)")
    grid_p.add_argument("--radius", type=positive_float, default=0.7, help="obstacle radius (default 0.7)")
    grid_p.add_argument("--length", type=positive_float, default=24.0, help="start-goal distance (default 24)")
    grid_p.add_argument("--half-height", type=positive_float, default=5.5, help="robot |y| bound (default 5.5)")
    letters_p = kinds.add_parser("letters", help="TEXT drawn with square obstacles (letters A B C I O R T)")
    letters_p.add_argument("text")
    letters_p.add_argument("--pitch", type=positive_float, default=2.5, help="pixel distance, m (default 2.5)")
    letters_p.add_argument("--radius", type=positive_float, default=1.0, help="obstacle radius (default 1.0)")
    letters_p.add_argument("--width", type=positive_float, default=79.0, help="workspace width (default 79)")
    letters_p.add_argument("--height", type=positive_float, default=18.0, help="workspace height (default 18)")
    for kind in (random_p, grid_p, letters_p):
        kind.add_argument("--horizon", type=integer(2), default=16, help="T, states (default 16)")
        kind.add_argument("--tau", type=positive_float, default=1.0, help="seconds per step (default 1)")
        kind.add_argument("--s-max", type=nonnegative_float, default=1.0, help="obstacle speed bound (default 1)")
        kind.add_argument("--model", default="single_integrator", help="robot model (default single_integrator)")
        kind.add_argument("--robot-radius", type=nonnegative_float, default=0.3, help="robot radius (default 0.3)")
        kind.add_argument("--u-max", type=positive_float, default=2.0, help="robot control bound (default 2)")
        kind.add_argument("--v-max", type=positive_float, help="robot speed bound (double integrator)")
        kind.add_argument("--name", help="scene name")
        kind.add_argument("--output", "-o", help="write the TOML here (default: print it)")


def run(args: argparse.Namespace) -> int:
    """Generate a scene (random, grid, letters) and write or print its TOML."""
    from modcore.scenegen import RobotSetup, grid_scene, letters_scene, random_scene, scene_to_toml

    target = output_path(args.output, "-o")  # checked before any work
    robot = RobotSetup(model=args.model, radius=args.robot_radius, u_max=args.u_max, v_max=args.v_max)
    common = {"horizon": args.horizon, "tau": args.tau, "s_max": args.s_max, "robot": robot, "name": args.name}
    try:
        if args.kind == "random":
            low, high = args.radius
            scene = random_scene(args.obstacles, args.seed, width=args.width, height=args.height,
                                 radius=(min(low, high), max(low, high)), **common)
            how = (f"modcore scene random --obstacles {args.obstacles} --seed {args.seed} --width {args.width:g} "
                   f"--height {args.height:g} --radius {low:g} {high:g}")
        elif args.kind == "grid":
            scene = grid_scene(args.rows, args.columns, args.pitch, args.radius, length=args.length,
                               half_height=args.half_height, **common)
            how = f"modcore scene grid --rows {args.rows} --columns {args.columns} --pitch {args.pitch:g} --radius {args.radius:g}"
        else:
            scene = letters_scene(args.text, args.pitch, args.radius, args.width, args.height, **common)
            how = f"modcore scene letters {args.text} --pitch {args.pitch:g} --radius {args.radius:g}"
    except ValueError as exc:
        raise ModcoreError(f"scene {args.kind}: {exc}") from None
    how += f" --horizon {args.horizon} --tau {args.tau:g} --s-max {args.s_max:g} --u-max {args.u_max:g}"
    text = scene_to_toml(scene, f"Generated by: {how}\n{len(scene.obstacles)} obstacles.")
    if target is not None:
        line = save_output(target, lambda path: path.write_text(text, encoding="utf-8"), "scene")
        print(f"{line} ({scene.name!r}, {len(scene.obstacles)} obstacles)")
    else:
        print(text, end="")
    return EXIT_SOLVED
