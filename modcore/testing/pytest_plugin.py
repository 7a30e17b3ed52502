"""The pytest plugin of modcore (entry point ``pytest11``): ``pytest --modcore-plugin NAME``.

Installed with modcore, it adds these options to every pytest run:

``--modcore-plugin NAME``
    Run the conformance suite on the installed plugin ``NAME`` (repeatable);
    one test item per check, its id ``NAME::check_name``.  The tests pytest
    collected otherwise are deselected unless ``--modcore-with-tests``.
``--modcore-kind KIND``
    The kind, for a name registered under several kinds.
``--modcore-strict``
    A skipped check fails unless it is expected, and an expected failure that
    passes fails too (the entry is stale: remove it); what CI runs.  The same
    as ``MODCORE_STRICT=1``, and it applies to ``parametrize_with_checks`` too.
``--modcore-expect-fail CHECK=REASON``
    Mark a check as expected to fail (repeatable); a reason is required.

Without ``--modcore-plugin`` the plugin does nothing but register the options,
and it imports nothing from modcore until it is asked to run the suite.
"""

from __future__ import annotations

import os
from typing import Any, Iterator

import pytest

KINDS = ("backend", "encoding", "slicing", "dynamics")


def pytest_addoption(parser: pytest.Parser) -> None:
    """Register the ``--modcore-*`` options."""
    group = parser.getgroup("modcore", "modcore conformance suite")
    group.addoption("--modcore-plugin", action="append", default=[], metavar="NAME",
                    help="run the modcore conformance suite on the installed plugin NAME (repeatable)")
    group.addoption("--modcore-kind", choices=KINDS, default=None,
                    help="plugin kind, for a name registered under several kinds")
    group.addoption("--modcore-strict", action="store_true", default=False,
                    help="a skipped conformance check fails unless it is expected, and so does an expected "
                         "failure that passes (CI)")
    group.addoption("--modcore-expect-fail", action="append", default=[], metavar="CHECK=REASON",
                    help="mark a conformance check as expected to fail, with the reason (repeatable)")
    group.addoption("--modcore-with-tests", action="store_true", default=False,
                    help="with --modcore-plugin, also run the tests collected as usual")


def pytest_configure(config: pytest.Config) -> None:
    """Turn strict mode on for the run when asked; declare the marker."""
    config.addinivalue_line("markers", "modcore_check: a check of the modcore conformance suite")
    if config.getoption("modcore_strict"):
        from modcore.testing.suite import STRICT_ENV

        os.environ[STRICT_ENV] = "1"


def _expected(config: pytest.Config) -> dict[str, str]:
    expected = {}
    for text in config.getoption("modcore_expect_fail"):
        check, sep, reason = text.partition("=")
        if not sep or not check.strip() or not reason.strip():
            raise pytest.UsageError(f"--modcore-expect-fail {text!r}: write CHECK=REASON (a reason is required)")
        expected[check.strip()] = reason.strip()
    return expected


class ModcoreSuite(pytest.Collector):
    """The checks of one plugin, collected as test items."""

    def __init__(self, *, plugin_name: str, kind: str | None, expected: dict[str, str], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.plugin_name, self.kind, self.expected = plugin_name, kind, expected

    def collect(self) -> Iterator["ModcoreCheckItem"]:
        """One item per applicable check."""
        from modcore.testing.harness import as_subject
        from modcore.testing.suite import checks_for, expected_reasons

        try:
            subject = as_subject(self.plugin_name, self.kind)
        except LookupError as exc:
            raise pytest.UsageError(f"--modcore-plugin {self.plugin_name}: {exc}") from None
        try:
            checks = expected_reasons(checks_for(subject), self.expected)
        except ValueError as exc:
            raise pytest.UsageError(f"--modcore-expect-fail: {exc}") from None
        for check in checks:
            item = ModcoreCheckItem.from_parent(self, name=check.name, subject=subject, check=check)
            item.add_marker(pytest.mark.modcore_check)
            if check.expected_reason:
                strict = bool(self.config.getoption("modcore_strict"))
                item.add_marker(pytest.mark.xfail(reason=check.expected_reason, strict=strict))
            yield item


class ModcoreCheckItem(pytest.Item):
    """One conformance check of one plugin."""

    def __init__(self, *, subject: Any, check: Any, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.subject, self.check = subject, check

    def runtest(self) -> None:
        """Run the check; a skip becomes pytest's skip (a failure in strict mode)."""
        self.check(self.subject)

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: Any = None) -> str:
        """The check's own message for an assertion; the usual traceback for a crash."""
        if isinstance(excinfo.value, AssertionError):
            return f"{self.subject.kind} {self.subject.name!r} fails {self.check.name}: {excinfo.value}"
        return str(super().repr_failure(excinfo))

    def reportinfo(self) -> tuple[Any, int | None, str]:
        """Where the check comes from, for pytest's report."""
        return self.path, None, f"modcore {self.subject.kind} {self.subject.name}: {self.check.name}"


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config, items: list[pytest.Item]) -> None:
    """Replace (or extend) the collected items with the suite of every ``--modcore-plugin``."""
    names = config.getoption("modcore_plugin")
    if not names:
        return
    if not config.getoption("modcore_with_tests") and items:
        config.hook.pytest_deselected(items=list(items))
        items[:] = []
    expected = _expected(config)
    for name in names:
        suite = ModcoreSuite.from_parent(session, name=f"modcore[{name}]", nodeid=f"modcore[{name}]",
                                         plugin_name=name, kind=config.getoption("modcore_kind"), expected=expected)
        checks = list(suite.collect())
        # Report the suite as collected, so that pytest's "collected N items" counts the checks.
        collected: list[pytest.Item | pytest.Collector] = list(checks)
        config.hook.pytest_collectreport(report=pytest.CollectReport(suite.nodeid, "passed", None, collected))
        items.extend(checks)
