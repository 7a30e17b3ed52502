"""The conformance suite of one plugin as pytest tests: the test command of a mutation run.

``run.py`` copies this file to ``build/mutation/TARGET/tests/test_conformance.py``; the
plugin it checks is named in ``[tool.modcore-mutation]`` of that directory's
``pyproject.toml``.  One test per check (``parametrize_with_checks``), strict: a skip
fails, as in ``modcore check NAME --strict``.  It is not under ``tests/``, and its name
is not ``test_*.py``, so the project's own test run never collects it.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from modcore.testing import parametrize_with_checks

TARGET = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())["tool"]["modcore-mutation"]


@parametrize_with_checks([TARGET["plugin"]], kind=TARGET["kind"], strict=True)
def test_conformance(plugin, check):  # type: ignore[no-untyped-def]
    """One conformance check of the plugin (mutated by mutmut)."""
    check(plugin)
