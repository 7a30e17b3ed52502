"""``modcore bench [MATRIX]``: run a matrix of solves (skipping finished cells), store every run, print Table 1."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from modcore.cli.common import (EXIT_NO_SOLUTION, EXIT_SOLVED, integer, option_flag, output_path, positive_float,
                                save_output)
from modcore.errors import ModcoreError
from modcore.options import COMMON_SOLVE_OPTIONS

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` command and its flags to the subcommand parsers ``sub``."""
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
    # the domains of modcore solve's flags (modcore.options.COMMON_SOLVE_OPTIONS): one source
    bench.add_argument("--time-limit", type=option_flag(COMMON_SOLVE_OPTIONS["time_limit"]),
                       help="time limit per run, seconds, <= 1e9 (default 60)")
    bench.add_argument("--repeats", type=integer(1), help="runs of each cell (default 1)")
    bench.add_argument("--mip-gap", type=option_flag(COMMON_SOLVE_OPTIONS["mip_gap"]),
                       help="relative gap at which to stop")
    bench.add_argument("--seed", type=option_flag(COMMON_SOLVE_OPTIONS["seed"], int),
                       help="solver random seed (0-2147483647)")
    bench.add_argument("--workers", type=integer(1), help="local child processes at once (default 1)")
    bench.add_argument("--kill-after", type=positive_float,
                       help="kill a run's process after this many seconds (default time limit x 1.5 + 30)")
    bench.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler (needs modcore[dask])")
    bench.add_argument("--store", default="bench.sqlite", help="SQLite file of runs, appended to (default bench.sqlite)")
    bench.add_argument("--csv", help="also export the matrix's runs to this CSV file")
    bench.add_argument("--figures", metavar="DIR", help="write the Figs. 5/6 grid and the trade-off chart here")
    bench.add_argument("--rerun", action="store_true", help="run finished cells again (rows are appended)")
    bench.add_argument("--report-only", action="store_true", help="run nothing; report what the store holds")
    bench.add_argument("--details", action="store_true", help="also list every run (moved obstacles, displacement)")
    bench.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    bench.add_argument("--configs", help="only these named configurations of the matrix (comma-separated)")
    bench.add_argument("--compare", metavar="CONFIG", help="also print the configurations side by side against "
                       "this one: speed-up, gap closed, agreement, anytime (Markdown)")
    bench.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    """Run a matrix (skipping finished cells), store every run, print Table 1; 1 if a run failed."""
    from modcore.bench.matrix import Matrix, load_matrix, parse_list, with_overrides
    from modcore.bench.report import format_details, format_table, select_rows
    from modcore.bench.runner import latest_rows, pending_cells, run_matrix
    from modcore.bench.store import Store

    if args.matrix is None and not args.scenes and not args.report_only:
        raise ModcoreError("bench: give a matrix TOML file or --scene FILE (or --report-only)")
    matrix = load_matrix(args.matrix) if args.matrix else None
    overrides = {
        "scenes": tuple(str(Path(s).resolve()) for s in args.scenes) if args.scenes else None,
        "backends": parse_list(args.backends) if args.backends else None,
        "encodings": parse_list(args.encodings) if args.encodings else None,
        "slicings": parse_list(args.slicings) if args.slicings else None,
        "slices": _values(args.slices, int, "--slices"),
        "robot_models": parse_list(args.robot_models) if args.robot_models else None,
        "alpha_o": _values(args.alpha_o, float, "--alpha-o"),
        "time_limit": args.time_limit, "repeats": args.repeats, "mip_gap": args.mip_gap, "seed": args.seed,
        "workers": args.workers, "kill_after": args.kill_after,
    }
    if matrix is None and overrides["scenes"]:
        matrix = Matrix(scenes=overrides.pop("scenes"))
    if args.figures and Path(args.figures).exists() and not Path(args.figures).is_dir():
        raise ModcoreError(f"--figures {args.figures}: exists and is not a folder")
    # every output checked before any run; the CSV and figures written whole (temporary file, renamed)
    reading = (args.matrix, *(args.scenes or ()))
    _check_store(args.store, reading)
    csv_path = output_path(args.csv, "--csv", (*reading, args.store))
    if args.figures:
        _check_folder(args.figures, "--figures")
    with Store(args.store) as store:
        keys = None
        failed = 0
        if matrix is not None:
            matrix = with_overrides(matrix, **overrides)
            if args.configs:
                matrix = matrix.select_configs(parse_list(args.configs))
            if args.compare and matrix.configs and args.compare not in {c["name"] for c in matrix.configs}:
                raise ModcoreError(f"--compare {args.compare}: not a configuration of the matrix; known: "
                                   + ", ".join(c["name"] for c in matrix.configs))
            cells = matrix.cells()
            keys = {c.key for c in cells}
            if not args.report_only:
                todo, done = pending_cells(cells, store, args.rerun)
                if not args.quiet:
                    print(f"bench: {len(cells)} runs in the matrix, {len(done)} already finished in {args.store}, "
                          f"{len(todo)} to run" + (f" on dask {args.dask}" if args.dask else
                                                    f" on {matrix.workers} local process(es)"),
                          file=sys.stderr, flush=True)
                from modcore import interrupt

                try:  # SIGINT/SIGTERM: the running children are killed with their process groups; exit 130/143
                    with interrupt.handle_signals(raise_interrupt=True):
                        outcome = run_matrix(cells, store, workers=matrix.workers, dask_address=args.dask,
                                             progress=None if args.quiet else sys.stderr, rerun=args.rerun,
                                             sweep=matrix.name)
                except interrupt.Interrupted as stop:
                    print(f"modcore: bench stopped by {interrupt.signal_name()}: its running solves were killed; "
                          f"every finished run is in {args.store}", file=sys.stderr)
                    return 128 + stop.signum
                failed = outcome.failed
        all_rows = store.rows()
        rows = select_rows(all_rows, keys)
        print(format_table(rows, all_rows, markdown=args.markdown))
        if args.details:
            print()
            print(format_details(rows, all_rows, markdown=args.markdown))
        if args.compare:
            print()
            print(_comparison(latest_rows(all_rows, cells) if matrix is not None else rows, args.compare))
        print(f"\n{len(rows)} run(s) reported from {args.store}")
        if csv_path is not None:
            counts: list[int] = []
            line = save_output(csv_path, lambda path: counts.append(store.export_csv(path, rows)), "csv")
            print(f"{counts[-1] if counts else 0} run(s) exported: {line}")
        if args.figures:
            from modcore.bench.figures import write_figures

            try:
                for path in write_figures(rows, args.figures, all_rows):
                    print(f"figure written to {path}")
            except OSError as exc:  # each figure is whole or absent (atomic); the runs are safe in the store
                raise ModcoreError(f"--figures {args.figures}: a figure could not be written ({type(exc).__name__}: "
                                   f"{exc.strerror or exc}); every run is in {args.store}: "
                                   f"modcore bench --report-only --store {args.store} --figures DIR") from None
    return EXIT_NO_SOLUTION if failed else EXIT_SOLVED


def _comparison(rows: list[dict], reference: str) -> str:
    """The runs' configurations side by side against ``reference`` (modcore/bench/compare.py), as Markdown."""
    from modcore.bench.compare import comparison_data, markdown

    data = comparison_data(rows, reference, title="Configurations against " + reference)
    names = {name for record in data["results"] for name in record["runs"]}
    if reference not in names:
        raise ModcoreError(f"--compare {reference}: no exact configuration of that name among the runs; "
                           f"known: {', '.join(sorted(names)) or 'none'}")
    return markdown(data)


def _values(text: str | None, kind: type, flag: str):  # type: ignore[no-untyped-def]
    """A flag's comma-separated values (ranges like 1-5 allowed), None when the flag was not given."""
    from modcore.bench.matrix import parse_list

    if text is None:
        return None
    try:
        return parse_list(text, kind)
    except ValueError:
        raise ModcoreError(f"bench: {flag} {text!r}: expected comma-separated {kind.__name__} values") from None


SQLITE_HEADER = b"SQLite format 3\x00"
"""The first 16 bytes of every SQLite database file."""


def _check_store(store: str, reading: tuple[str | None, ...]) -> None:
    """Refuse, before any run, a ``--store`` that is a folder, a special or read-only file, not SQLite, or an input."""
    import os
    import stat

    path = Path(store)
    for source in reading:
        if source is not None and Path(source).exists() and path.exists() and os.path.samefile(source, path):
            raise ModcoreError(f"--store {store}: is the input file {source}")
    if path.exists():
        info = path.stat()
        if stat.S_ISDIR(info.st_mode):
            raise ModcoreError(f"--store {store}: is a folder; give an SQLite file name")
        if not stat.S_ISREG(info.st_mode):
            raise ModcoreError(f"--store {store}: is not a regular file (a device, pipe or socket)")
        with open(path, "rb") as handle:
            head = handle.read(len(SQLITE_HEADER))
        if info.st_size and head != SQLITE_HEADER:
            raise ModcoreError(f"--store {store}: exists and is not an SQLite file; give a new name or a bench store")
        if not info.st_mode & 0o222 or not os.access(path, os.W_OK):
            raise ModcoreError(f"--store {store}: is read-only")
    _check_folder(path.parent if str(path.parent) else Path("."), "--store")


def _check_folder(folder: str | Path, flag: str) -> None:
    """A folder that exists and is writable, or whose nearest existing ancestor is (it will be made)."""
    import os

    folder = Path(folder)
    ancestor = folder
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ModcoreError(f"{flag} {folder}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ModcoreError(f"{flag} {folder}: folder {ancestor} is not writable")
