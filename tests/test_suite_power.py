"""The power of the conformance suite, measured: every mutant is caught, and no check is vacuous.

``tests/broken_plugins`` is a catalogue of deliberately wrong plugins of every
kind, each naming (``must_fail``) the check that must catch its fault.  Here:

- each mutant is failed by the check it names (a fault the suite lets through
  is the worst bug this project can have);
- every check the suite runs on a built-in plugin is named by at least one
  mutant (a check no wrong plugin can fail checks nothing: rewrite or remove it);
- each mutant is otherwise a plausible plugin: its declaration passes, unless
  the declaration is its fault;
- the catalogue holds at least 40 mutants.

That every built-in passes strictly is ``tests/test_conformance_builtin.py``.
"""

from __future__ import annotations

from collections import defaultdict

import pytest

from broken_plugins import catalogue, must_fail
from modcore.plugin import default_registry
from modcore.testing import Subject, as_subject, checks_for, run_checks

MUTANTS = catalogue()
MINIMUM_MUTANTS = 40


def _kind(mutant: type) -> str:
    return as_subject(mutant).kind


def _base(name: str) -> str:
    return name.split("[", 1)[0]


def builtin_check_names() -> dict[str, set[str]]:
    """Base names of every check the suite runs on some built-in plugin, by kind."""
    names: dict[str, set[str]] = defaultdict(set)
    for entry in default_registry().all_entries():
        if entry.cls.__module__.startswith("modcore_plugins."):
            names[entry.kind] |= {c.base_name for c in checks_for(Subject(entry.kind, entry.cls))}
    return names


def test_the_catalogue_is_large_and_covers_every_kind() -> None:
    kinds = {_kind(m) for m in MUTANTS}
    assert len(MUTANTS) >= MINIMUM_MUTANTS, f"{len(MUTANTS)} mutants; the catalogue needs {MINIMUM_MUTANTS}"
    assert kinds == {"backend", "encoding", "slicing", "dynamics"}, kinds
    names = [m.name for m in MUTANTS]  # type: ignore[attr-defined]
    assert len(set(names)) == len(names), "two mutants share a name"


def test_every_check_fails_at_least_one_mutant() -> None:
    named: dict[str, set[str]] = defaultdict(set)
    for mutant in MUTANTS:
        named[_kind(mutant)] |= {_base(n) for n in must_fail(mutant)}
    vacuous = {kind: sorted(checks - named[kind]) for kind, checks in builtin_check_names().items()}
    vacuous = {kind: checks for kind, checks in vacuous.items() if checks}
    assert not vacuous, (f"checks that no mutant in tests/broken_plugins is known to fail: {vacuous}; write the "
                         "wrong plugin each must catch (or the check checks nothing)")


@pytest.mark.parametrize("mutant", [m for m in MUTANTS if "check_declaration" not in map(_base, must_fail(m))],
                         ids=lambda m: m.name)
def test_mutant_declares_itself_properly(mutant: type) -> None:
    outcome = run_checks(mutant, only=["check_declaration"]).outcome("check_declaration")
    assert outcome.result == "pass", f"{mutant.__name__} is not a plausible plugin: {outcome.message}"


@pytest.mark.solver
@pytest.mark.parametrize("mutant", MUTANTS, ids=lambda m: m.name)
def test_mutant_is_failed_by_the_check_it_names(mutant: type) -> None:
    wanted = must_fail(mutant)
    report = run_checks(mutant, only=list(wanted))
    for name in wanted:
        outcomes = [o for o in report.outcomes if name in (o.name, _base(o.name))]
        assert outcomes, f"{mutant.__name__}: no check {name!r} ran"
        assert any(o.result == "fail" for o in outcomes), (
            f"{mutant.__name__} ({(mutant.__doc__ or '').strip().splitlines()[0]}) passes {name}: "
            + "; ".join(f"{o.name} {o.result}: {o.message}" for o in outcomes)
        )


def test_docs_list_every_mutant() -> None:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "conformance.md").read_text(encoding="utf-8")
    missing = [m.name for m in MUTANTS if f"`{m.name}`" not in text]  # type: ignore[attr-defined]
    assert not missing, (f"docs/conformance.md does not list {missing}; regenerate its catalogue with "
                         "`python benchmarks/mutation/catalogue.py`")
