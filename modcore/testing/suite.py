"""The conformance suite as data: named checks, the checks of each plugin kind, and running them.

A :class:`Check` is one independent, named test of a plugin (its pytest id is
its name, e.g. ``check_reaches_optimum[fig2_small]``).  :func:`checks_for`
lists the checks that apply to a plugin -- chosen by its kind and its
declared capabilities -- and :func:`run_checks` runs them and returns a
:class:`SuiteReport` with one :class:`CheckOutcome` per check.  A check
passes by returning (optionally a one-line note), fails by raising
AssertionError (or anything else), and skips by raising
:class:`~modcore.testing.harness.CheckSkipped`; in strict mode a skip is a
failure unless ``expected_failed_checks`` lists it with a reason, or it is a
:class:`~modcore.testing.harness.SizeLimitSkipped` (the backend's declared
licence limit refuses the check's model; ``check_size_limit_declared`` holds
that declaration to account).

The public entry points, modelled on scikit-learn's ``check_estimator`` /
``parametrize_with_checks``:

* ``check_backend(ScipBackend)`` (or a registered name, or an instance with
  options) runs every applicable check and raises AssertionError listing the
  failures; ``raise_on_failure=False`` returns the :class:`SuiteReport`
  instead.  ``check_encoding``, ``check_slicing``, ``check_dynamics`` and
  ``check_plugin`` (any kind) work alike.
* In a plugin author's own pytest file::

      from modcore.testing import parametrize_with_checks

      @parametrize_with_checks([MyEncoding])
      def test_modcore_conformance(plugin, check):
          check(plugin)

  gives one test per check, its id the check's name;
  ``expected_failed_checks={"check_name": "reason"}`` marks those xfail.
"""

from __future__ import annotations

import os
import sys
import sysconfig
import textwrap
import time
import traceback
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Iterable, Mapping

from modcore.testing.harness import CheckSkipped, SizeLimitSkipped, Subject, as_subject, require_available

CheckFunction = Callable[..., "str | None"]
STRICT_ENV = "MODCORE_STRICT"
"""Environment variable that turns strict mode on (``1``): a skipped check fails."""


@dataclass(frozen=True)
class Check:
    """One named check: ``function(subject, **params)``, which raises AssertionError on failure."""

    name: str
    function: CheckFunction
    kind: str
    params: Mapping[str, Any] = field(default_factory=dict)
    expected_reason: str | None = None
    static: bool = False
    strict: bool | None = None

    @property
    def base_name(self) -> str:
        """The name without its bracketed case (``check_reaches_optimum``)."""
        return self.name.split("[", 1)[0]

    @property
    def description(self) -> str:
        """First line of the check function's docstring."""
        doc = (self.function.__doc__ or "").strip()
        return doc.splitlines()[0].replace("``", "") if doc else ""

    def run(self, plugin: Any) -> str | None:
        """Run the check on ``plugin`` (name, class, instance or Subject); raises on failure or skip.

        A check that runs the plugin (not ``static``) is skipped when a module
        the plugin declares in ``requires_modules`` is missing.
        """
        subject = as_subject(plugin, self.kind)
        if not self.static:
            require_available(subject)
        return self.function(subject, **dict(self.params))

    def __call__(self, plugin: Any) -> str | None:
        """Run the check; under pytest a skip becomes ``pytest.skip`` (``pytest.fail`` in strict mode)."""
        try:
            return self.run(plugin)
        except CheckSkipped as exc:
            if "pytest" not in sys.modules or "PYTEST_CURRENT_TEST" not in os.environ:
                raise
            import pytest

            strict = strict_mode() if self.strict is None else self.strict
            if strict and not self.expected_reason and not isinstance(exc, SizeLimitSkipped):
                pytest.fail(f"{self.name} was skipped ({exc}); in strict mode a skip fails unless "
                            f"expected_failed_checks lists it with a reason", pytrace=False)
            pytest.skip(str(exc))
        return None  # pragma: no cover - pytest.skip raised

    def __repr__(self) -> str:
        return self.name


def strict_mode() -> bool:
    """True when ``MODCORE_STRICT`` is set to a true value (the pytest option sets it too)."""
    return os.environ.get(STRICT_ENV, "").strip().lower() in {"1", "true", "yes", "on"}


def make_check(function: CheckFunction, kind: str, case: str | None = None, **params: Any) -> Check:
    """A check named after ``function`` (plus ``[case]`` when given)."""
    name = function.__name__ + (f"[{case}]" if case else "")
    return Check(name, function, kind, params)


def checks_for(plugin: Any, kind: str | None = None) -> list[Check]:
    """Every check that applies to ``plugin``, by its kind and declared capabilities."""
    from modcore.testing import checks_backend, checks_common, checks_dynamics, checks_encoding, checks_slicing

    subject = as_subject(plugin, kind)
    by_kind: dict[str, Callable[[Subject], list[Check]]] = {
        "backend": checks_backend.backend_checks,
        "encoding": checks_encoding.encoding_checks,
        "slicing": checks_slicing.slicing_checks,
        "dynamics": checks_dynamics.dynamics_checks,
    }
    return checks_common.common_checks(subject) + by_kind[subject.kind](subject)


def expected_reasons(checks: list[Check], expected_failed_checks: Mapping[str, str] | None) -> list[Check]:
    """``checks`` with ``expected_reason`` set from a ``{check name or base name: reason}`` mapping."""
    expected = dict(expected_failed_checks or {})
    for key, reason in expected.items():
        if not isinstance(reason, str) or not reason.strip():
            raise ValueError(f"expected_failed_checks[{key!r}] needs a reason (a non-empty string)")
    known = {c.name for c in checks} | {c.base_name for c in checks}
    unknown = sorted(set(expected) - known)
    if unknown:
        raise ValueError(f"expected_failed_checks names unknown checks {unknown}; known: {', '.join(sorted(known))}")
    return [replace(c, expected_reason=expected.get(c.name, expected.get(c.base_name))) for c in checks]


@dataclass
class CheckOutcome:
    """How one check ended: ``pass``, ``fail``, ``skip``, ``xfail`` (failed as expected) or ``xpass``."""

    name: str
    result: str
    seconds: float
    message: str = ""

    @property
    def ok(self) -> bool:
        """True unless the check failed (an unexpected skip in strict mode is a ``fail``)."""
        return self.result != "fail"


@dataclass
class SuiteReport:
    """The outcomes of one plugin's checks, with a readable table."""

    kind: str
    name: str
    outcomes: list[CheckOutcome] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when no check failed."""
        return all(o.ok for o in self.outcomes)

    @property
    def failed(self) -> list[str]:
        """Names of the failed checks."""
        return [o.name for o in self.outcomes if not o.ok]

    def outcome(self, name: str) -> CheckOutcome:
        """The outcome of the check ``name``."""
        for o in self.outcomes:
            if o.name == name:
                return o
        raise KeyError(f"no check {name!r} ran; ran: {', '.join(o.name for o in self.outcomes)}")

    def table(self, width: int = 100) -> str:
        """A table of check, result, seconds and message; long messages wrap under their column, never cut."""
        header = ("check", "result", "seconds", "message")
        name_w = max([len(header[0])] + [len(o.name) for o in self.outcomes])
        n = len(self.outcomes)
        lines = [f"{self.kind} {self.name!r}: {n} check{'' if n == 1 else 's'}", ""]
        lines.append(f"{header[0]:<{name_w}}  {header[1]:<6}  {header[2]:>7}  {header[3]}")
        lines.append(f"{'-' * name_w}  ------  -------  {'-' * 7}")
        indent = " " * (name_w + 19)
        room = max(40, width - len(indent))
        for o in self.outcomes:
            message = textwrap.wrap(" ".join(o.message.split()), room, break_long_words=False,
                                    break_on_hyphens=False) or [""]
            lines.append(f"{o.name:<{name_w}}  {o.result.upper():<6}  {o.seconds:7.2f}  {message[0]}")
            lines += [indent + part for part in message[1:]]
        counts = {r: sum(o.result == r for o in self.outcomes) for r in ("pass", "fail", "skip", "xfail", "xpass")}
        summary = ", ".join(f"{n} {r}" for r, n in counts.items() if n)
        total = sum(o.seconds for o in self.outcomes)
        lines += ["", f"{'PASSED' if self.ok else 'FAILED'}: {summary} in {total:.1f} s"]
        return "\n".join(lines)

    def failure_text(self) -> str:
        """Every failure with its full message (for an AssertionError)."""
        return "\n".join(f"{o.name}: {o.message}" for o in self.outcomes if not o.ok)


def _raising_frame(exc: BaseException) -> traceback.FrameSummary:
    """The innermost frame of ``exc`` outside numpy, scipy and the standard library.

    A plugin that passes numpy a bad array raises inside ``fromnumeric.py``;
    the line to fix is the plugin's own call.
    """
    frames = traceback.extract_tb(exc.__traceback__)
    libraries = [sysconfig.get_paths()["stdlib"]] + [
        os.path.dirname(path) for name in ("numpy", "scipy")
        if (module := sys.modules.get(name)) is not None and (path := getattr(module, "__file__", None))
    ]
    own = [f for f in frames if not any(f.filename.startswith(root + os.sep) for root in libraries)]
    return (own or frames)[-1]


def run_check(check: Check, subject: Subject, strict: bool = False) -> CheckOutcome:
    """Run one check and classify how it ended (never raises)."""
    start = time.perf_counter()
    try:
        note = check.run(subject)
        result, message = ("xpass", f"passed though expected to fail ({check.expected_reason})") if \
            check.expected_reason else ("pass", note or "")
        if result == "xpass" and strict:
            result, message = "fail", (f"passed though expected_failed_checks says it fails "
                                       f"({check.expected_reason}); in strict mode remove the entry")
    except CheckSkipped as exc:
        result, message = "skip", str(exc)
        if strict and not check.expected_reason and not isinstance(exc, SizeLimitSkipped):
            result, message = "fail", f"skipped in strict mode: {exc}"
    except AssertionError as exc:
        result, message = ("xfail" if check.expected_reason else "fail"), str(exc) or "assertion failed"
        if check.expected_reason:
            message = f"expected: {check.expected_reason} -- {message}"
    except Exception as exc:  # noqa: BLE001 - a crash in the plugin is a failure of the check, not of the suite
        where = _raising_frame(exc)
        result = "xfail" if check.expected_reason else "fail"
        message = f"raised {type(exc).__name__}: {exc} (at {where.filename}:{where.lineno})"
    return CheckOutcome(check.name, result, time.perf_counter() - start, message)


def run_checks(
    plugin: Any,
    kind: str | None = None,
    expected_failed_checks: Mapping[str, str] | None = None,
    only: list[str] | None = None,
    strict: bool = False,
    progress: Callable[[CheckOutcome], None] | None = None,
) -> SuiteReport:
    """Run the checks of ``plugin`` (all, or those whose name or base name is in ``only``)."""
    subject = as_subject(plugin, kind)
    checks = expected_reasons(checks_for(subject), expected_failed_checks)
    if only is not None:
        wanted = set(only)
        checks = [c for c in checks if c.name in wanted or c.base_name in wanted]
        missing = wanted - {c.name for c in checks} - {c.base_name for c in checks}
        if missing:
            raise ValueError(f"no such check for {subject.kind} {subject.name!r}: {', '.join(sorted(missing))}")
    report = SuiteReport(subject.kind, subject.name)
    for check in checks:
        outcome = run_check(check, subject, strict)
        report.outcomes.append(outcome)
        if progress is not None:
            progress(outcome)
    return report


# ---- public entry points (scikit-learn's check_estimator / parametrize_with_checks) ----------------

ExpectedFailures = Mapping[str, str] | Callable[[Subject], Mapping[str, str]] | None


def _expected(expected_failed_checks: ExpectedFailures, subject: Subject) -> Mapping[str, str]:
    if callable(expected_failed_checks):
        return expected_failed_checks(subject) or {}
    return expected_failed_checks or {}


def check_plugin(
    plugin: Any,
    kind: str | None = None,
    *,
    expected_failed_checks: ExpectedFailures = None,
    strict: bool = False,
    raise_on_failure: bool = True,
) -> SuiteReport:
    """Run every check that applies to ``plugin`` (a registered name, a class or an instance).

    Parameters
    ----------
    kind
        The plugin kind, needed only for a name registered under several kinds.
    expected_failed_checks
        ``{check name: reason}`` (or a function of the subject returning it):
        these may fail (``xfail``) and, in strict mode, skip.
    strict
        A skipped check fails unless it is expected, and an expected failure
        that passes fails too (its entry is stale); what CI does.
    raise_on_failure
        Raise AssertionError listing every failed check; otherwise return the report.
    """
    subject = as_subject(plugin, kind)
    report = run_checks(subject, expected_failed_checks=_expected(expected_failed_checks, subject), strict=strict)
    if raise_on_failure and not report.ok:
        raise AssertionError(f"{subject.kind} {subject.name!r} fails the modcore conformance suite:\n"
                             + report.failure_text())
    return report


def check_backend(plugin: Any, **kwargs: Any) -> SuiteReport:
    """:func:`check_plugin` for a backend."""
    return check_plugin(plugin, "backend", **kwargs)


def check_encoding(plugin: Any, **kwargs: Any) -> SuiteReport:
    """:func:`check_plugin` for a collision encoding."""
    return check_plugin(plugin, "encoding", **kwargs)


def check_slicing(plugin: Any, **kwargs: Any) -> SuiteReport:
    """:func:`check_plugin` for a slicing strategy."""
    return check_plugin(plugin, "slicing", **kwargs)


def check_dynamics(plugin: Any, **kwargs: Any) -> SuiteReport:
    """:func:`check_plugin` for a robot or obstacle dynamics model."""
    return check_plugin(plugin, "dynamics", **kwargs)


def parametrize_with_checks(
    plugins: Iterable[Any],
    *,
    expected_failed_checks: ExpectedFailures = None,
    strict: bool | None = None,
    kind: str | None = None,
) -> Any:
    """A ``pytest.mark.parametrize("plugin, check", ...)`` over every check of every plugin.

    Parameters
    ----------
    plugins
        Names, classes or instances.
    expected_failed_checks
        ``{check name or base name: reason}`` (or a function of the subject
        returning it); those checks are marked ``xfail`` with the reason, and
        may skip in strict mode.
    strict
        Make every unexpected skip fail, and every expected failure that passes
        (``xfail(strict=True)``); None leaves it to ``--modcore-strict``
        or the environment variable ``MODCORE_STRICT``.
    kind
        The plugin kind, for a name registered under several kinds.
    """
    import pytest

    subjects = [as_subject(p, kind) for p in plugins]
    params = []
    for subject in subjects:
        checks = expected_reasons(checks_for(subject), _expected(expected_failed_checks, subject))
        for check in checks:
            check = replace(check, strict=strict)
            xfail_strict = strict_mode() if strict is None else strict
            marks = [pytest.mark.xfail(reason=check.expected_reason, strict=xfail_strict)] \
                if check.expected_reason else []
            ident = check.name if len(subjects) == 1 else f"{subject.name}-{check.name}"
            params.append(pytest.param(subject, check, id=ident, marks=marks))
    return pytest.mark.parametrize("plugin, check", params)
