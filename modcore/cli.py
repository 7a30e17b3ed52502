"""The ``modcore`` command line: solve, verify, plot, plugins.

Exit codes: 0 a solution (optimal or feasible) or a passed check, 1 no
solution (infeasible, none in time, rejected) or a failed check, 2 bad input
or an unknown plugin.  Bad input never reaches the user as a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Sequence

from modcore.config import SolveConfig, load_config
from modcore.errors import ModcoreError

EXIT_SOLVED, EXIT_NO_SOLUTION, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line and exits 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"modcore: error: {message} (see 'modcore {self.prog.split()[-1]} --help')\n")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def _integer(minimum: int):  # type: ignore[no-untyped-def]
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    return parse


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(prog="modcore", description="Minimum Obstacle Displacement planning.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    solve = sub.add_parser("solve", help="solve a scene and verify the answer")
    solve.add_argument("scene", help="scene TOML file")
    solve.add_argument("--backend", help="MIQP backend plugin (default scip)")
    solve.add_argument("--encoding", help="collision-encoding plugin (default bigm)")
    solve.add_argument("--slicing", help="horizon-slicing plugin (default uniform)")
    solve.add_argument("--slices", type=_integer(1), help="number of slices m (default 1: exact)")
    solve.add_argument("--time-limit", type=_positive_float, help="time limit in seconds")
    solve.add_argument("--mip-gap", type=_nonnegative_float, help="relative gap at which to stop")
    solve.add_argument("--threads", type=_integer(1), help="solver threads")
    solve.add_argument("--seed", type=_integer(0), help="solver random seed")
    solve.add_argument("--compare-exact", action="store_true", default=None,
                       help="also solve unsliced in the same run and report epsilon, deltas and the bound")
    solve.add_argument("--reference-objective", type=_positive_float,
                       help="the known optimum J*, to report epsilon against")
    solve.add_argument("--objective-cap", type=_positive_float,
                       help="cost of a known solution: the model is cut to what can do as well (same optimum)")
    solve.add_argument("--polish", action="store_true", default=None,
                       help="re-solve the QP with the backend's binaries fixed (qpsolvers)")
    solve.add_argument("--obstacle-model", metavar="NAME",
                       help="the obstacle dynamics plugin that moves every obstacle (default obstacle)")
    solve.add_argument("--config", help="config TOML naming backend, encoding, slicing and options")
    solve.add_argument("--json", help="write the result JSON here")
    solve.add_argument("--plot", help="write a PNG figure here")
    solve.add_argument("--verbose", action="store_true", default=None, help="show the solver's log")
    solve.add_argument("--quiet", action="store_true", help="print nothing but errors")

    verify = sub.add_parser("verify", help="re-check a result file against its scene")
    verify.add_argument("scene", help="scene TOML file")
    verify.add_argument("result", help="result JSON file")
    verify.add_argument("--quiet", action="store_true", help="print nothing but the verdict's exit code")

    plot = sub.add_parser("plot", help="draw a result file as a PNG")
    plot.add_argument("scene", help="scene TOML file")
    plot.add_argument("result", help="result JSON file")
    plot.add_argument("output", help="PNG file to write")

    plugins = sub.add_parser("plugins", help="list installed plugins and their availability")
    plugins.add_argument("--quiet", action="store_true", help=argparse.SUPPRESS)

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

    bench = sub.add_parser("bench", help="run a matrix of solves, store every run, print the paper's Table 1")
    bench.add_argument("matrix", nargs="?", help="matrix TOML file (scenes, backends, slices, robot_models, ...)")
    bench.add_argument("--scene", action="append", dest="scenes", metavar="FILE",
                       help="a scene file (repeatable; replaces the matrix's scenes)")
    bench.add_argument("--backends", help="comma-separated backend plugins (default scip)")
    bench.add_argument("--encodings", help="comma-separated encoding plugins (default bigm)")
    bench.add_argument("--slicings", help="comma-separated slicing plugins (default uniform)")
    bench.add_argument("--slices", help="values of m, e.g. 1-5 or 1,2,4 (default 1)")
    bench.add_argument("--robot-models", help="comma-separated robot models replacing each scene's, "
                       "e.g. single_integrator,double_integrator (default: the scene's)")
    bench.add_argument("--alpha-o", help="comma-separated alpha_o values replacing each scene's")
    bench.add_argument("--time-limit", type=_positive_float, help="time limit per run, seconds (default 60)")
    bench.add_argument("--repeats", type=_integer(1), help="runs of each cell (default 1)")
    bench.add_argument("--mip-gap", type=_nonnegative_float, help="relative gap at which to stop")
    bench.add_argument("--seed", type=_integer(0), help="solver random seed")
    bench.add_argument("--workers", type=_integer(1), help="local child processes at once (default 1)")
    bench.add_argument("--kill-after", type=_positive_float,
                       help="kill a run's process after this many seconds (default time limit x 1.5 + 30)")
    bench.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler (needs modcore[dask])")
    bench.add_argument("--store", default="bench.sqlite", help="SQLite file of runs, appended to (default bench.sqlite)")
    bench.add_argument("--csv", help="also export the matrix's runs to this CSV file")
    bench.add_argument("--figures", metavar="DIR", help="write the Figs. 5/6 grid and the trade-off chart here")
    bench.add_argument("--rerun", action="store_true", help="run finished cells again (rows are appended)")
    bench.add_argument("--report-only", action="store_true", help="run nothing; report what the store holds")
    bench.add_argument("--details", action="store_true", help="also list every run (moved obstacles, displacement)")
    bench.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    bench.add_argument("--quiet", action="store_true", help="no progress lines")

    scene = sub.add_parser("scene", help="generate a scene file (random clutter, a grid, letters)")
    kinds = scene.add_subparsers(dest="kind", required=True, parser_class=_Parser)
    random_p = kinds.add_parser("random", help="N obstacles at random in a W x H workspace, from a seed")
    random_p.add_argument("--obstacles", type=_integer(0), required=True, help="number of obstacles")
    random_p.add_argument("--seed", type=_integer(0), required=True, help="random seed (numpy default_rng)")
    random_p.add_argument("--width", type=_positive_float, default=24.0, help="workspace width, m (default 24)")
    random_p.add_argument("--height", type=_positive_float, default=24.0, help="workspace height, m (default 24)")
    random_p.add_argument("--radius", type=_positive_float, nargs=2, default=(0.6, 1.0), metavar=("LOW", "HIGH"),
                          help="obstacle radii drawn uniformly from [LOW, HIGH] (default 0.6 1.0)")
    grid_p = kinds.add_parser("grid", help="a ROWS x COLUMNS block of obstacles between start and goal")
    grid_p.add_argument("--rows", type=_integer(1), required=True)
    grid_p.add_argument("--columns", type=_integer(1), required=True)
    grid_p.add_argument("--pitch", type=_positive_float, default=1.9, help="centre distance, m (default 1.9)")
    grid_p.add_argument("--radius", type=_positive_float, default=0.7, help="obstacle radius (default 0.7)")
    grid_p.add_argument("--length", type=_positive_float, default=24.0, help="start-goal distance (default 24)")
    grid_p.add_argument("--half-height", type=_positive_float, default=5.5, help="robot |y| bound (default 5.5)")
    letters_p = kinds.add_parser("letters", help="TEXT drawn with square obstacles (letters A B C I O R T)")
    letters_p.add_argument("text")
    letters_p.add_argument("--pitch", type=_positive_float, default=2.5, help="pixel distance, m (default 2.5)")
    letters_p.add_argument("--radius", type=_positive_float, default=1.0, help="obstacle radius (default 1.0)")
    letters_p.add_argument("--width", type=_positive_float, default=79.0, help="workspace width (default 79)")
    letters_p.add_argument("--height", type=_positive_float, default=18.0, help="workspace height (default 18)")
    for kind in (random_p, grid_p, letters_p):
        kind.add_argument("--horizon", type=_integer(2), default=16, help="T, states (default 16)")
        kind.add_argument("--tau", type=_positive_float, default=1.0, help="seconds per step (default 1)")
        kind.add_argument("--s-max", type=_nonnegative_float, default=1.0, help="obstacle speed bound (default 1)")
        kind.add_argument("--model", default="single_integrator", help="robot model (default single_integrator)")
        kind.add_argument("--robot-radius", type=_nonnegative_float, default=0.3, help="robot radius (default 0.3)")
        kind.add_argument("--u-max", type=_positive_float, default=2.0, help="robot control bound (default 2)")
        kind.add_argument("--v-max", type=_positive_float, help="robot speed bound (double integrator)")
        kind.add_argument("--name", help="scene name")
        kind.add_argument("--output", "-o", help="write the TOML here (default: print it)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``modcore`` command; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        code = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at the interpreter's exit
        return code
    except ModcoreError as exc:
        print(f"modcore: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("modcore: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``modcore plugins | head``): not an error of ours, and no traceback.
        _silence_stdout()
        return 0


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def _load_scene(path: str):  # type: ignore[no-untyped-def]
    from modcore.plugin import default_registry
    from modcore.scene_io import load_scene

    return load_scene(path, known_models=_robot_models(default_registry()))


def _robot_models(registry) -> list[str]:  # type: ignore[no-untyped-def]
    from modcore.dynamics import RobotDynamics

    return [n for n in registry.names("dynamics") if issubclass(registry.entries["dynamics"][n].cls, RobotDynamics)]


def _cmd_solve(args: argparse.Namespace) -> int:
    from modcore.planner import Planner

    config = load_config(args.config) if args.config else SolveConfig()
    config = config.merged(
        backend=args.backend,
        encoding=args.encoding,
        slicing=args.slicing,
        slices=args.slices,
        time_limit=args.time_limit,
        mip_gap=args.mip_gap,
        threads=args.threads,
        seed=args.seed,
        verbose=args.verbose,
        compare_exact=args.compare_exact,
        reference_objective=args.reference_objective,
        polish=args.polish,
        objective_cap=args.objective_cap,
        obstacle_model=args.obstacle_model,
    )
    scene = _load_scene(args.scene)
    for target in (args.json, args.plot):
        if target and not Path(target).resolve().parent.is_dir():
            raise ModcoreError(f"cannot write {target}: folder {Path(target).parent} does not exist")
    planner = Planner(config)
    result = planner.solve(scene)
    if args.json:
        result.write_json(args.json)
    if args.plot and result.has_solution:
        from modcore.plot import plot_result

        plot_result(scene, result, args.plot)
    if not args.quiet:
        print(_summary(scene, result, args))
    return EXIT_SOLVED if result.status.has_solution else EXIT_NO_SOLUTION


def _summary(scene, result, args: argparse.Namespace) -> str:  # type: ignore[no-untyped-def]
    lines = [f"scene {scene.name!r}: {result.status.value} in {result.solve_seconds:.2f} s "
             f"(backend {result.backend}, encoding {result.encoding}, "
             f"slicing {result.slicing.get('strategy')} m={result.slicing.get('m')})"]
    model = result.model
    if model:
        lines.append(f"  model: {model.get('variables')} variables, {model.get('binaries')} binaries, {model.get('rows')} rows")
    if result.has_solution:
        gap = "n/a" if result.mip_gap is None else f"{result.mip_gap:.2e}"
        lines.append(f"  J = {result.objective:.6g}  (J_r = {result.J_r:.6g}, J_o = {result.J_o:.6g}, gap {gap})")
        moved = result.moved_obstacles()
        if moved:
            parts = [f"{n} by {float((d[0] ** 2 + d[1] ** 2) ** 0.5):.3g}" for n, d in result.displacements.items() if n in moved]
            lines.append("  moved: " + ", ".join(parts))
        else:
            lines.append("  moved: none")
        from modcore.verify import Verification

        v = result.verification
        lines.append("  " + Verification(**v).summary() if v else "  not verified")
    elif result.message:
        lines.append(f"  {result.message}")
    lines += _slicing_lines(result)
    for target, label in ((args.json, "result"), (args.plot if result.has_solution else None, "figure")):
        if target:
            lines.append(f"  {label} written to {target}")
    return "\n".join(lines)


def _slicing_lines(result) -> list[str]:  # type: ignore[no-untyped-def]
    """Per-slice figures and epsilon of a sliced result, when there are any."""
    extra = result.extra
    lines = []
    slices = extra.get("slices") or []
    if slices:
        lines.append("  slices: " + "; ".join(
            f"{i + 1}: {s['status']} {s['solve_seconds']:.2f} s"
            + (f", J_r {s['J_r']:.4g}, J_o {s['J_o']:.4g}" if s.get("J_r") is not None else "")
            for i, s in enumerate(slices)))
    if "epsilon" in extra:
        line = f"  epsilon = {extra['epsilon']:.4g} against J* = {extra['J_star']:.6g} ({extra.get('J_star_status')})"
        if "epsilon_bound" in extra:
            m = len(extra.get("deltas", []))
            line += (f"; bound m*delta_max/J* = {extra['epsilon_bound']:.4g} (m = {m}); "
                     f"deltas " + ", ".join(f"{d:.4g}" for d in extra["deltas"]))
        lines.append(line)
    return lines


def _cmd_verify(args: argparse.Namespace) -> int:
    from modcore.result import Result
    from modcore.verify import verify

    scene = _load_scene(args.scene)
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


def _cmd_plot(args: argparse.Namespace) -> int:
    from modcore.plot import plot_result
    from modcore.result import Result

    scene = _load_scene(args.scene)
    result = Result.read_json(args.result)
    if not result.has_solution:
        raise ModcoreError(f"{args.result}: status {result.status.value}, nothing to draw")
    plot_result(scene, result, args.output)
    print(f"figure written to {args.output}")
    return EXIT_SOLVED


def _cmd_plugins(args: argparse.Namespace) -> int:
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


def _cmd_check(args: argparse.Namespace) -> int:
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


def _cmd_bench(args: argparse.Namespace) -> int:
    """Run a matrix (skipping finished cells), store every run, print Table 1; 1 if a run failed."""
    from modcore.bench.matrix import Matrix, load_matrix, parse_list, with_overrides
    from modcore.bench.report import format_details, format_table, select_rows
    from modcore.bench.runner import pending_cells, run_matrix
    from modcore.bench.store import Store

    if args.matrix is None and not args.scenes and not args.report_only:
        raise ModcoreError("bench: give a matrix TOML file or --scene FILE (or --report-only)")
    matrix = load_matrix(args.matrix) if args.matrix else None
    overrides = {
        "scenes": tuple(str(Path(s).resolve()) for s in args.scenes) if args.scenes else None,
        "backends": parse_list(args.backends) if args.backends else None,
        "encodings": parse_list(args.encodings) if args.encodings else None,
        "slicings": parse_list(args.slicings) if args.slicings else None,
        "slices": _bench_list(args.slices, int, "--slices"),
        "robot_models": parse_list(args.robot_models) if args.robot_models else None,
        "alpha_o": _bench_list(args.alpha_o, float, "--alpha-o"),
        "time_limit": args.time_limit, "repeats": args.repeats, "mip_gap": args.mip_gap, "seed": args.seed,
        "workers": args.workers, "kill_after": args.kill_after,
    }
    if matrix is None and overrides["scenes"]:
        matrix = Matrix(scenes=overrides.pop("scenes"))
    if args.figures and Path(args.figures).exists() and not Path(args.figures).is_dir():
        raise ModcoreError(f"--figures {args.figures}: exists and is not a folder")
    with Store(args.store) as store:
        keys = None
        failed = 0
        if matrix is not None:
            matrix = with_overrides(matrix, **overrides)
            cells = matrix.cells()
            keys = {c.key for c in cells}
            if not args.report_only:
                todo, done = pending_cells(cells, store, args.rerun)
                if not args.quiet:
                    print(f"bench: {len(cells)} runs in the matrix, {len(done)} already finished in {args.store}, "
                          f"{len(todo)} to run" + (f" on dask {args.dask}" if args.dask else
                                                    f" on {matrix.workers} local process(es)"),
                          file=sys.stderr, flush=True)
                outcome = run_matrix(cells, store, workers=matrix.workers, dask_address=args.dask,
                                     progress=None if args.quiet else sys.stderr, rerun=args.rerun,
                                     sweep=matrix.name)
                failed = outcome.failed
        all_rows = store.rows()
        rows = select_rows(all_rows, keys)
        print(format_table(rows, all_rows, markdown=args.markdown))
        if args.details:
            print()
            print(format_details(rows, all_rows, markdown=args.markdown))
        print(f"\n{len(rows)} run(s) reported from {args.store}")
        if args.csv:
            count = store.export_csv(args.csv, rows)
            print(f"{count} run(s) exported to {args.csv}")
        if args.figures:
            from modcore.bench.figures import write_figures

            for path in write_figures(rows, args.figures, all_rows):
                print(f"figure written to {path}")
    return EXIT_NO_SOLUTION if failed else EXIT_SOLVED


def _bench_list(text: str | None, kind: type, flag: str):  # type: ignore[no-untyped-def]
    from modcore.bench.matrix import parse_list

    if text is None:
        return None
    try:
        return parse_list(text, kind)
    except ValueError:
        raise ModcoreError(f"bench: {flag} {text!r}: expected comma-separated {kind.__name__} values") from None


def _cmd_scene(args: argparse.Namespace) -> int:
    """Generate a scene (random, grid, letters) and write or print its TOML."""
    from modcore.scenegen import RobotSetup, grid_scene, letters_scene, random_scene, scene_to_toml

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
    if args.output:
        if not Path(args.output).resolve().parent.is_dir():
            raise ModcoreError(f"cannot write {args.output}: folder {Path(args.output).parent} does not exist")
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"scene {scene.name!r} ({len(scene.obstacles)} obstacles) written to {args.output}")
    else:
        print(text, end="")
    return EXIT_SOLVED


_COMMANDS = {"solve": _cmd_solve, "verify": _cmd_verify, "plot": _cmd_plot, "plugins": _cmd_plugins,
             "check": _cmd_check, "bench": _cmd_bench, "scene": _cmd_scene}


if __name__ == "__main__":
    sys.exit(main())
