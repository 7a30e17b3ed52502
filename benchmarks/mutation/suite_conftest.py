"""pytest set-up of a mutation run (``run.py`` copies it to ``build/mutation/TARGET/tests/conftest.py``).

Two things make mutmut's verdicts honest here:

* The suite must import the mutated copy.  mutmut puts its ``mutants/`` directory first
  on ``sys.path``; the editable install's finder comes after ``sys.path``, so the copy
  wins.  Under mutmut the session stops (exit code 4, which mutmut reports as a bad test
  command) when a mutated module is imported from anywhere else or has no trampolines.
* No solve may outlive a test run.  The suite caches reference solves per process
  (``modcore.testing.harness.cached``) and mutmut forks every mutant from the process
  that ran the unmutated suite, so each session starts with an empty cache.  In mutmut's
  stats run (which records the functions each test calls) the cache is cleared before
  every test as well: a check that reused another check's solve would not be recorded as
  calling the plugin, and mutmut would never run it on a mutant.
"""

from __future__ import annotations

import importlib
import sys
import tomllib
from pathlib import Path

import pytest

TARGET = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())["tool"]["modcore-mutation"]


def _mutant_under_test() -> str | None:
    """mutmut's active mutant ("" none, "stats", "fail", a name), or None outside mutmut."""
    if "mutmut" not in sys.modules:
        return None
    from mutmut.mutation.trampoline import get_mutant_under_test

    return get_mutant_under_test()


def _clear_solves() -> None:
    from modcore.testing.harness import clear_cache

    clear_cache()


def _check_mutated_copy(root: Path) -> None:
    """Stop the session unless every mutated module comes from ``root`` and carries trampolines."""
    for module_name in sorted({f.split(":", 1)[0] for f in TARGET["functions"]}):
        module = importlib.import_module(module_name)
        origin = Path(module.__file__ or "").resolve()
        if not origin.is_relative_to(root):
            pytest.exit(f"mutation run: {module_name} was imported from {origin}, not from the mutated copy "
                        f"under {root}; the suite would test the unmutated code", returncode=4)
        if not any("__mutmut_" in name for name in vars(module)):
            pytest.exit(f"mutation run: {module_name} ({origin}) has no mutmut trampolines", returncode=4)


def pytest_sessionstart(session: pytest.Session) -> None:
    """Forget the solves of an earlier session; under mutmut, insist on the mutated copy."""
    _clear_solves()
    if _mutant_under_test() is not None:
        _check_mutated_copy(Path(session.config.rootpath).resolve())


def pytest_runtest_setup(item: pytest.Item) -> None:
    """In mutmut's stats run, every check solves for itself (so that it is recorded as calling the plugin)."""
    if _mutant_under_test() == "stats":
        _clear_solves()
