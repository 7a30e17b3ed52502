"""Mutation testing of a built-in plugin with mutmut 3, the conformance suite as the test command.

Usage (from anywhere, in the project's venv, with ``pip install 'mutmut>=3,<4'``)::

    python benchmarks/mutation/run.py TARGET            # TARGET: uniform, bigm, scip (targets/*.toml)
    python benchmarks/mutation/run.py TARGET --summary  # only summarise the last run
    python benchmarks/mutation/run.py TARGET 'NAME'...  # only these mutants (names or globs, see summary.md)
    python benchmarks/mutation/run.py TARGET --rev HEAD # the packages of a commit, not the working tree

Why a work directory: mutmut names a mutant after its file's path (``plugins/modcore_plugins/encodings/bigm.py``
would be module ``plugins.modcore_plugins.encodings.bigm``) and activates it only in the module of that
name, so it cannot run from the repository root, where the plugins live under ``plugins/``.
``build/mutation/TARGET/`` holds links ``modcore_plugins -> plugins/modcore_plugins`` (and
``modcore``), the target's ``[tool.mutmut]`` as its ``pyproject.toml``, and a ``tests/`` directory
with one test per conformance check of the plugin (``suite_tests.py``, ``suite_conftest.py``).
mutmut copies the packages into ``mutants/`` and puts it first on ``sys.path``, ahead of the
editable install's finder, so the suite and the entry points of group ``modcore`` import the
mutated copy (the conftest stops the run if they do not).

By default the links point at the working tree (uncommitted edits included; ``source.json``
lists them); ``--rev REV`` exports ``modcore/`` and ``plugins/modcore_plugins/`` of a commit
into ``build/mutation/TARGET/src/`` instead, suite included, so that a run can be repeated.

mutmut mutates whole files; the target's ``functions`` are turned into mutant-name globs for
``mutmut run``, so only the mutants of those functions are run and counted.  Every run starts
from a fresh ``mutants/`` (the suite changes under mutmut's cached stats otherwise); ``--keep``
reuses it.  The run is polite on a shared machine: ``nice -n 10``, one mutant at a time
(``--max-children 1``), one BLAS/OpenMP thread.  Results: ``build/mutation/TARGET/summary.json``
and ``summary.md`` (counts, seconds per mutant, every survivor with its diff).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import io
import json
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import time
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
PACKAGES = {"modcore": ROOT / "modcore", "modcore_plugins": ROOT / "plugins" / "modcore_plugins"}
"""Package name -> its directory in the repository (what the work directory links to)."""
CLASS_SEPARATOR = "\u01c1"
"""mutmut's separator in a method's mangled name (``xǁClassǁmethod``)."""
QUIET_THREADS = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def load_target(name: str) -> dict[str, Any]:
    """The target's TOML (``targets/NAME.toml``), with the file's text under ``"_text"``."""
    path = HERE / "targets" / f"{name}.toml"
    if not path.exists():
        known = ", ".join(sorted(p.stem for p in (HERE / "targets").glob("*.toml")))
        sys.exit(f"no mutation target {name!r}; known: {known} (benchmarks/mutation/targets/*.toml)")
    text = path.read_text()
    data = tomllib.loads(text)
    data["_text"] = text
    return data


def mutant_glob(function: str) -> str:
    """mutmut's name glob for the mutants of ``module:function`` or ``module:Class.method``."""
    module, _, qualname = function.partition(":")
    cls, _, method = qualname.rpartition(".")
    mangled = f"x{CLASS_SEPARATOR}{cls}{CLASS_SEPARATOR}{method}" if cls else f"x_{method}"
    return f"{module}.{mangled}__mutmut_*"


def export_packages(work: Path, rev: str) -> dict[str, Path]:
    """``modcore/`` and ``plugins/modcore_plugins/`` of commit ``rev`` in ``work/src`` (their mtimes now)."""
    src = work / "src"
    shutil.rmtree(src, ignore_errors=True)
    src.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev, "modcore", "plugins/modcore_plugins"],
                             check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(src, filter="data")
    now = time.time()
    for path in src.rglob("*"):
        os.utime(path, (now, now))  # newer than any earlier mutants/: mutmut re-mutates a file older than its copy only
    return {"modcore": src / "modcore", "modcore_plugins": src / "plugins" / "modcore_plugins"}


def describe_source(rev: str | None) -> dict[str, Any]:
    """The commit the packages come from, and the files under them that differ from it (working tree)."""
    git = ["git", "-C", str(ROOT)]
    commit = subprocess.run([*git, "rev-parse", rev or "HEAD"], capture_output=True, text=True).stdout.strip()
    if rev is not None:
        return {"rev": rev, "commit": commit}
    changed = subprocess.run([*git, "status", "--porcelain", "--", "modcore", "plugins/modcore_plugins"],
                             capture_output=True, text=True).stdout.splitlines()
    return {"rev": "working tree", "commit": commit, "uncommitted": [line[3:] for line in changed]}


def prepare(work: Path, target: dict[str, Any], keep: bool, rev: str | None) -> None:
    """Lay out the work directory: package links, pyproject.toml, tests/; a fresh mutants/ unless ``keep``."""
    work.mkdir(parents=True, exist_ok=True)
    if not keep:
        shutil.rmtree(work / "mutants", ignore_errors=True)
    packages = PACKAGES if rev is None else export_packages(work, rev)
    for name, directory in packages.items():
        link = work / name
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(os.path.relpath(directory, work), target_is_directory=True)
    (work / "pyproject.toml").write_text(target["_text"])
    tests = work / "tests"
    tests.mkdir(exist_ok=True)
    shutil.copyfile(HERE / "suite_tests.py", tests / "test_conformance.py")
    shutil.copyfile(HERE / "suite_conftest.py", tests / "conftest.py")
    (work / "source.json").write_text(json.dumps(describe_source(rev), indent=1))


def run_mutmut(work: Path, names: list[str]) -> int:
    """``mutmut run --max-children 1 NAMES`` in ``work``, niced, one thread per library."""
    env = {**os.environ, **QUIET_THREADS, "PYTHONDONTWRITEBYTECODE": "1"}
    command = ["nice", "-n", "10", sys.executable, "-m", "mutmut", "run", "--max-children", "1", *names]
    print("+ cd", work, "&&", " ".join(command), flush=True)
    return subprocess.call(command, cwd=work, env=env)


def status_of(code: int | None) -> str:
    """mutmut's name for an exit code (killed, survived, timeout, no tests, ...)."""
    from mutmut.stats import status_by_exit_code

    return str(status_by_exit_code[code])


def summarise(work: Path, names: list[str], wall_seconds: float | None) -> dict[str, Any]:
    """Counts, seconds per mutant and survivors of the mutants matching ``names``; writes summary.json/.md."""
    import fnmatch

    mutants: dict[str, dict[str, Any]] = {}
    for meta_path in sorted((work / "mutants").rglob("*.py.meta")):
        meta = json.loads(meta_path.read_text())
        for key, code in meta["exit_code_by_key"].items():
            if any(fnmatch.fnmatchcase(key, n) for n in names):
                mutants[key] = {"status": status_of(code), "exit_code": code,
                                "seconds": meta["durations_by_key"].get(key),
                                "estimated_seconds": meta["estimated_durations_by_key"].get(key)}
    counts = Counter(m["status"] for m in mutants.values())
    seconds = [m["seconds"] for m in mutants.values() if m["seconds"] is not None]
    # Every mutant that was tried counts: "no tests" (no check calls the function) is not killed.
    tried = len(mutants) - counts["not checked"] - counts["check was interrupted by user"]
    summary: dict[str, Any] = {
        "mutants": len(mutants),
        "counts": dict(sorted(counts.items())),
        "score": None if not tried else (counts["killed"] + counts["timeout"]) / tried,
        "seconds_per_mutant": None if not seconds else {
            "mean": statistics.fmean(seconds), "median": statistics.median(seconds),
            "max": max(seconds), "sum": sum(seconds)},
        "wall_seconds": wall_seconds,
        "source": json.loads(source.read_text()) if (source := work / "source.json").exists() else None,
        "globs": names,
        "by_mutant": mutants,
    }
    (work / "summary.json").write_text(json.dumps(summary, indent=1, ensure_ascii=False))
    survivors = [k for k, m in mutants.items() if m["status"] not in ("killed", "timeout")]
    lines = [f"# mutation run in {work.relative_to(ROOT)}", "", f"source: {json.dumps(summary['source'])}", "",
             f"{len(mutants)} mutants: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) +
             ("" if summary["score"] is None else f"; score (killed + timeout) / tried = {summary['score']:.1%}"), ""]
    if seconds:
        lines += [f"seconds per mutant: mean {statistics.fmean(seconds):.1f}, median {statistics.median(seconds):.1f}, "
                  f"max {max(seconds):.1f}; sum {sum(seconds):.0f}" +
                  ("" if wall_seconds is None else f"; wall time of the whole run {wall_seconds:.0f}"), ""]
    for key in survivors:
        diff = subprocess.run([sys.executable, "-m", "mutmut", "show", key], cwd=work, capture_output=True,
                              text=True).stdout.strip()
        lines += [f"## {key}: {mutants[key]['status']}", "", "```diff", diff, "```", ""]
    (work / "summary.md").write_text("\n".join(lines))
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("target", help="a file name in benchmarks/mutation/targets/ without .toml")
    parser.add_argument("mutants", nargs="*", help="run only these mutant names or globs (default: the target's)")
    parser.add_argument("--summary", action="store_true", help="only summarise the last run")
    parser.add_argument("--keep", action="store_true", help="reuse mutants/ and mutmut's stats from the last run")
    parser.add_argument("--rev", help="mutate and test the packages of this commit (default: the working tree)")
    args = parser.parse_args(argv)

    target = load_target(args.target)
    try:
        version = importlib.metadata.version("mutmut")
    except importlib.metadata.PackageNotFoundError:
        version = ""
    if not version.startswith("3."):
        sys.exit(f"needs mutmut 3 in this Python ({sys.executable}), found {version or 'none'}: "
                 "pip install 'mutmut>=3,<4'")
    work = ROOT / "build" / "mutation" / args.target
    names = args.mutants or [mutant_glob(f) for f in target["tool"]["modcore-mutation"]["functions"]]
    wall = None
    if not args.summary:
        prepare(work, target, keep=args.keep or bool(args.mutants), rev=args.rev)
        start = time.perf_counter()
        code = run_mutmut(work, names)
        wall = time.perf_counter() - start
        (work / "run.json").write_text(json.dumps({"mutants": names, "exit_code": code, "wall_seconds": wall}, indent=1))
        if code != 0:
            print(f"mutmut exited with {code} after {wall:.0f} s", file=sys.stderr)
            return code
    if wall is None and (record := work / "run.json").exists():
        wall = json.loads(record.read_text())["wall_seconds"]
    summary = summarise(work, names, wall)
    print(json.dumps({k: v for k, v in summary.items() if k not in ("by_mutant", "globs")}, indent=1))
    print(f"details: {(work / 'summary.md').relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
