"""Every built-in plugin passes the conformance suite -- the gate each later plugin of ours passes in CI.

The built-ins are found, not listed: every registered class that lives in
``modcore_plugins`` is checked, so a new built-in plugin is gated the day it
is registered.  The run is strict: a skipped check fails unless
:data:`EXPECTED_FAILED_CHECKS` lists it with a reason.
"""

from __future__ import annotations

from typing import Any

import pytest

from modcore.plugin import default_registry
from modcore.testing import Subject, checks_for, parametrize_with_checks

REQUIRED = ("scip", "bigm", "uniform", "single_integrator", "double_integrator", "obstacle")
"""Plugins that must be present (the issue's list); the test fails if one is not registered."""

EXPECTED_FAILED_CHECKS: dict[str, dict[str, str]] = {}
"""``{plugin name: {check name: reason}}`` for known failures and skips; every entry needs a reason.

Each entry is a bug or limit the suite found, to be fixed by the plugin's owner and then removed."""


def builtin_plugins() -> list[Subject]:
    """Every registered plugin class from the ``modcore_plugins`` package, by kind then name."""
    return [Subject(e.kind, e.cls) for e in default_registry().all_entries()
            if e.cls.__module__.startswith("modcore_plugins.")]


def _expected(subject: Subject) -> dict[str, str]:
    """The subject's known failures that still name one of its checks (a fixed plugin's entry may be stale)."""
    names = {c.name for c in checks_for(subject)} | {c.base_name for c in checks_for(subject)}
    return {k: v for k, v in EXPECTED_FAILED_CHECKS.get(subject.name, {}).items() if k in names}


def test_required_builtins_are_registered() -> None:
    names = {s.name for s in builtin_plugins()}
    assert set(REQUIRED) <= names, f"missing built-in plugins: {sorted(set(REQUIRED) - names)}"


@pytest.mark.solver
@parametrize_with_checks(builtin_plugins(), expected_failed_checks=_expected, strict=True)
def test_builtin_plugin_conforms(plugin: Any, check: Any) -> None:
    check(plugin)
