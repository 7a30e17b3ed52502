"""Bad output paths against every writer of ``modcore``: refused before the solve, or saved to a named fallback.

Issue 18, done-when 2.  Each row is one bad path for one flag (``solve
--json``, ``solve --plot``, ``plot OUT``, ``scene -o``, ``bench --store``,
``bench --csv``, ``bench --figures``): an existing folder, a missing folder,
the scene or config being read, a special file, a read-only file, an
unknown figure suffix, a path without a suffix, a file that is not SQLite,
a file where a folder must be, and three failures of the final write that no
check can foresee (a full disk, ENOSPC; a read-only file system, EROFS; the
output folder removed while the solve runs).  The commands run in process
through ``modcore.cli.main`` with the real SCIP solve of a small scene;
``Planner.solve`` and the bench runner are wrapped only to count whether a
solve started, and the write failures are injected by making ``os.replace``
of the final rename fail with that errno (or, for the removed folder, by
removing it from inside the wrapped solve).

Outcomes: ``refused before solve`` (exit 2, one ``modcore: error:`` line, no
solve started); ``written to PATH`` (the path the message names holds the
file); ``fallback PATH`` (the final write failed, the file is at the path
the message names and, for a result, passes ``modcore verify``); anything
else is ``LOST`` or a ``TRACEBACK``.  Run::

    python benchmarks/output_paths.py [--markdown]

About a minute on a loaded 2-core machine.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import io
import os
import re
import shutil
import sys
import tempfile
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable
from unittest import mock

import modcore.atomic_write as atomic_write
from modcore.cli import main
from modcore.planner import Planner
from modcore.testing.scene_texts import EVERY_KEY_SCENE_TOML, renamed

SCENE = renamed(EVERY_KEY_SCENE_TOML, "paths")
"""The scene every row solves (T = 6, one movable and one fixed obstacle; one copy shared with the tests)."""


@dataclass
class Row:
    """One bad path: the flag, what is wrong, the command (with {W} for the work folder), how the write fails."""

    flag: str
    bad: str
    argv: list[str]
    fail_write: int | None = None  # errno of the final rename, None: no injected failure
    remove_folder: str | None = None  # a folder removed while the solve runs
    expect: str = "refused"  # refused, written or fallback


def rows() -> list[Row]:
    """Every row of the table."""
    solve = ["solve", "{W}/scene.toml", "--time-limit", "20", "--quiet"]
    bench = ["bench", "--scene", "{W}/scene.toml", "--time-limit", "20", "--quiet"]
    out: list[Row] = []
    for flag, target, figure in (("--json", "r.json", False), ("--plot", "f.png", True)):
        out += [
            Row(f"solve {flag}", "an existing folder", [*solve, flag, "{W}/folder"]),
            Row(f"solve {flag}", "a missing folder", [*solve, flag, "{W}/missing/" + target]),
            Row(f"solve {flag}", "the scene being read", [*solve, flag, "{W}/scene.toml"]),
            Row(f"solve {flag}", "the config being read", [*solve, "--config", "{W}/config.toml", flag,
                                                          "{W}/config.toml"]),
            Row(f"solve {flag}", "a special file (/dev/null)", [*solve, flag, "/dev/null"]),
            Row(f"solve {flag}", "a pipe (FIFO)", [*solve, flag, "{W}/fifo"]),
            Row(f"solve {flag}", "a read-only file", [*solve, flag, "{W}/readonly" + Path(target).suffix]),
            Row(f"solve {flag}", "full disk at the final write (ENOSPC)", [*solve, flag, "{W}/out/" + target],
                fail_write=errno.ENOSPC, expect="fallback"),
            Row(f"solve {flag}", "read-only file system at the final write (EROFS)",
                [*solve, flag, "{W}/out/" + target], fail_write=errno.EROFS, expect="fallback"),
            Row(f"solve {flag}", "the folder removed during the solve", [*solve, flag, "{W}/gone/" + target],
                remove_folder="{W}/gone", expect="fallback"),
        ]
        if figure:
            out += [
                Row("solve --plot", "an unknown suffix (.gif)", [*solve, flag, "{W}/f.gif"]),
                Row("solve --plot", "no suffix (writes .png, says so)", [*solve[:-1], flag, "{W}/figure"],
                    expect="written"),
            ]
    out += [
        Row("solve --json --plot", "the same file twice", [*solve, "--json", "{W}/same.png", "--plot", "{W}/same.png"]),
        Row("plot OUT", "an existing folder", ["plot", "{W}/scene.toml", "{W}/good.json", "{W}/folder"]),
        Row("plot OUT", "the result being read", ["plot", "{W}/scene.toml", "{W}/good.json", "{W}/good.json"]),
        Row("plot OUT", "an unknown suffix (.bmp)", ["plot", "{W}/scene.toml", "{W}/good.json", "{W}/f.bmp"]),
        Row("plot OUT", "full disk at the final write (ENOSPC)", ["plot", "{W}/scene.toml", "{W}/good.json",
                                                                 "{W}/out/p.png"], fail_write=errno.ENOSPC,
            expect="fallback"),
    ]
    scene = ["scene", "random", "--obstacles", "3", "--seed", "1"]
    out += [
        Row("scene -o", "an existing folder", [*scene, "-o", "{W}/folder"]),
        Row("scene -o", "a missing folder", [*scene, "-o", "{W}/missing/s.toml"]),
        Row("scene -o", "a special file (/dev/null)", [*scene, "-o", "/dev/null"]),
        Row("scene -o", "a read-only file", [*scene, "-o", "{W}/readonly.toml"]),
        Row("scene -o", "full disk at the final write (ENOSPC)", [*scene, "-o", "{W}/out/s.toml"],
            fail_write=errno.ENOSPC, expect="fallback"),
    ]
    out += [
        Row("bench --store", "an existing folder", [*bench, "--store", "{W}/folder"]),
        Row("bench --store", "a file that is not SQLite", [*bench, "--store", "{W}/notsqlite.db"]),
        Row("bench --store", "a special file (/dev/null)", [*bench, "--store", "/dev/null"]),
        Row("bench --store", "a read-only file", [*bench, "--store", "{W}/readonly.db"]),
        Row("bench --store", "under a file, not a folder", [*bench, "--store", "{W}/scene.toml/runs.db"]),
        Row("bench --store", "the scene being read", [*bench, "--store", "{W}/scene.toml"]),
        Row("bench --csv", "an existing folder", [*bench, "--store", "{W}/runs.db", "--csv", "{W}/folder"]),
        Row("bench --csv", "a missing folder", [*bench, "--store", "{W}/runs.db", "--csv", "{W}/missing/r.csv"]),
        Row("bench --csv", "the scene being read", [*bench, "--store", "{W}/runs.db", "--csv", "{W}/scene.toml"]),
        Row("bench --csv", "the store being written", [*bench, "--store", "{W}/runs.db", "--csv", "{W}/runs.db"]),
        Row("bench --csv", "a special file (/dev/null)", [*bench, "--store", "{W}/runs.db", "--csv", "/dev/null"]),
        Row("bench --csv", "full disk at the final write (ENOSPC)",
            ["bench", "--report-only", "--store", "{W}/runs.db", "--csv", "{W}/out/r.csv"], fail_write=errno.ENOSPC,
            expect="fallback"),
        Row("bench --figures", "a file, not a folder", [*bench, "--store", "{W}/runs.db", "--figures",
                                                        "{W}/scene.toml"]),
        Row("bench --figures", "under a file", [*bench, "--store", "{W}/runs.db", "--figures", "{W}/scene.toml/figs"]),
    ]
    return out


def prepare(work: Path) -> None:
    """The scene, a config, a good result, a folder, a FIFO, read-only files, a non-SQLite file, an empty store."""
    (work / "scene.toml").write_text(SCENE)
    (work / "config.toml").write_text('backend = "scip"\n')
    for folder in ("folder", "out", "gone"):
        (work / folder).mkdir(exist_ok=True)
    fifo = work / "fifo"
    if not fifo.exists():
        os.mkfifo(fifo)
    for name in ("readonly.json", "readonly.png", "readonly.toml", "readonly.db"):
        path = work / name
        if name.endswith(".db"):
            shutil.copyfile(work / "runs.db", path) if (work / "runs.db").exists() else path.write_bytes(b"")
        else:
            path.write_text("keep me\n")
        path.chmod(0o444)
    (work / "notsqlite.db").write_text("not a database\n")
    code, _, err, _ = run(["solve", str(work / "scene.toml"), "--json", str(work / "good.json"), "--quiet",
                           "--time-limit", "20"])
    assert code == 0, err
    code, _, err, _ = run(["bench", "--scene", str(work / "scene.toml"), "--store", str(work / "runs.db"),
                           "--time-limit", "20", "--quiet"])
    assert code == 0, err


def run(argv: list[str]) -> tuple[int | None, str, str, str]:
    """``modcore ARGV`` in process: (exit code or None for an exception, stdout, stderr, traceback)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code: int | None = main(argv)
            trace = ""
        except SystemExit as exc:
            code, trace = (exc.code if isinstance(exc.code, int) else 2), ""
        except BaseException:  # noqa: BLE001 - counted, not hidden
            code, trace = None, traceback.format_exc()
    return code, out.getvalue(), err.getvalue(), trace


def run_row(row: Row, work: Path) -> tuple[str, str]:
    """Run one row; (outcome, the message line)."""
    argv = [a.replace("{W}", str(work)) for a in row.argv]
    target = argv[-1]  # every row's path under test is its last argument
    started: list[str] = []
    real_solve = Planner.solve
    real_replace = os.replace
    removed = row.remove_folder.replace("{W}", str(work)) if row.remove_folder else None
    if removed:
        Path(removed).mkdir(exist_ok=True)

    def counting_solve(self, scene):  # type: ignore[no-untyped-def]
        started.append("solve")
        result = real_solve(self, scene)
        if removed:
            shutil.rmtree(removed)
        return result

    def failing_replace(source, destination):  # type: ignore[no-untyped-def]
        if row.fail_write is not None and Path(destination).resolve() == Path(target).resolve():
            raise OSError(row.fail_write, os.strerror(row.fail_write), str(destination))
        return real_replace(source, destination)

    def counting_run_matrix(*args, **kwargs):  # type: ignore[no-untyped-def]
        started.append("bench")
        return real_run_matrix(*args, **kwargs)

    import modcore.bench.runner as runner

    real_run_matrix = runner.run_matrix
    with contextlib.ExitStack() as stack, contextlib.chdir(work / "cwd"):
        stack.enter_context(mock.patch.object(Planner, "solve", counting_solve))
        stack.enter_context(mock.patch.object(atomic_write.os, "replace", failing_replace))
        stack.enter_context(mock.patch.object(runner, "run_matrix", counting_run_matrix))
        code, stdout, stderr, trace = run(argv)
    lines = [line for line in (stderr + stdout).splitlines() if line.strip()]
    if trace or code is None:
        return "TRACEBACK", trace.strip().splitlines()[-1]
    if code == 2 and stderr.startswith("modcore: error:") and len(stderr.strip().splitlines()) == 1:
        message = stderr.strip().removeprefix("modcore: error: ")
        return ("refused before solve" if not started else "REFUSED AFTER THE SOLVE"), message
    fallback = next((line for line in lines if "saved instead to" in line), None)
    if fallback:
        path = Path(fallback.rsplit("saved instead to ", 1)[1].strip())
        if not path.is_file() or path.stat().st_size == 0:
            return "LOST (the fallback named is missing)", fallback
        outcome = f"fallback {path.relative_to(work) if path.is_relative_to(work) else path}"
        if path.suffix == ".json":
            vcode, vout, _, _ = run(["verify", str(work / "scene.toml"), str(path), "--quiet"])
            outcome += ", verify exit 0" if vcode == 0 else f", VERIFY EXIT {vcode}"
        return outcome, fallback.removeprefix("modcore: warning: ")
    written = next((line for line in lines if "written to" in line), None)
    if written and code in (0, 1):
        path = Path(re.split(r"written to ", written)[1].split()[0])
        path = path if path.is_absolute() else work / "cwd" / path
        return (f"written to {path.name}" if path.is_file() else "LOST (not where it says)"), written.strip()
    return f"LOST (exit {code})", (lines or [""])[-1]


def main_benchmark() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    parser.add_argument("--work", help="work folder (default: a new temporary folder)")
    args = parser.parse_args()
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="modcore-paths-"))
    (work / "cwd").mkdir(parents=True, exist_ok=True)
    prepare(work)
    table = []
    for row in rows():
        if row.expect == "fallback" and row.remove_folder:
            (work / "gone").mkdir(exist_ok=True)
        outcome, message = run_row(row, work)
        expected_ok = (outcome.startswith("refused before solve") if row.expect == "refused"
                       else outcome.startswith(row.expect if row.expect != "written" else "written to")
                       and "VERIFY EXIT" not in outcome)
        table.append((row, outcome, message.replace(str(work) + "/", ""), expected_ok))
    bad = [t for t in table if not t[3]]
    if args.markdown:
        print("| flag | bad path | outcome | message |")
        print("|---|---|---|---|")
        for row, outcome, message, _ in table:
            print(f"| `{row.flag}` | {row.bad} | {outcome} | {message[:140].replace('|', '/')} |")
    else:
        for row, outcome, message, ok in table:
            print(f"{row.flag:<20} {row.bad:<48} {outcome:<40} {message[:110]}" + ("" if ok else "   <-- UNEXPECTED"))
    print(f"\n{len(table)} bad paths: {sum(1 for t in table if t[1].startswith('refused before solve'))} refused before "
          f"the solve, {sum(1 for t in table if t[1].startswith('fallback'))} saved to a named fallback, "
          f"{sum(1 for t in table if t[1].startswith('written'))} written where the message says; "
          f"{sum(1 for t in table if 'LOST' in t[1] or 'TRACEBACK' in t[1])} lost or tracebacks; "
          f"{len(bad)} not as expected")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main_benchmark())
