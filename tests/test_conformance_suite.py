"""The suite's machinery: check selection, parametrize_with_checks, strict skips, the pytest plugin, ``modcore check``."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from broken_plugins.dynamics import StepMismatchDynamics
from modcore.backend import Capabilities
from modcore.cli import main
from modcore.plugin import build_registry, hookimpl, manager
from modcore.testing import CheckOutcome, Subject, SuiteReport, checks_for, parametrize_with_checks, run_checks
from modcore.testing.checks_common import known_features
from modcore.testing.harness import as_subject
from modcore_plugins.backends.scip import ScipBackend
from modcore_plugins.dynamics.single_integrator import SingleIntegrator

MODCORE = Path(sys.executable).with_name("modcore")


class _ContinuousBackend(ScipBackend):
    """A backend that declares no binaries and no warm start (never solved here)."""

    name = "continuous_probe"
    description = "test: declares a continuous QP solver"
    capabilities = Capabilities(binary=False, quadratic_objective=True, warm_start=False)


class _TwinDynamics(SingleIntegrator):
    """A dynamics model named like the big-M encoding, to make a name ambiguous."""

    name = "bigm"
    description = "test: a dynamics model sharing the name of an encoding"


class _ExtraPlugins:
    """A plugin object registering the broken dynamics and the twin (as an entry point would)."""

    @hookimpl
    def modcore_register_dynamics(self, registry) -> None:  # type: ignore[no-untyped-def]
        registry.add_dynamics(StepMismatchDynamics)
        registry.add_dynamics(_TwinDynamics)


@pytest.fixture
def extra_registry(monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    registry = build_registry(extra_plugins=[("test-extra", _ExtraPlugins())])
    monkeypatch.setattr(manager, "_default", registry)
    return registry


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=600)


def test_checks_are_chosen_by_kind_and_capabilities() -> None:
    scip = [c.name for c in checks_for("scip")]
    assert "check_accepts_warm_start" in scip  # SCIP declares warm starts
    declared = as_subject("scip").make().capabilities.features()
    missing = known_features() - declared
    assert ("check_refuses_outside_capabilities" in scip) == bool(missing)
    qp = [c.name for c in checks_for(_ContinuousBackend)]
    assert "check_refuses_outside_capabilities" in qp and "check_accepts_warm_start" not in qp
    assert "check_reaches_optimum[fig2_small]" in scip and "check_reports_infeasible" in scip
    assert "check_matches_spec_model" in [c.name for c in checks_for("double_integrator")]
    assert "check_matches_spec_model" in [c.name for c in checks_for(StepMismatchDynamics)]  # inherits spec_model
    own = type("OwnModel", (SingleIntegrator,), {"name": "own_model", "spec_model": None})
    assert "check_matches_spec_model" not in [c.name for c in checks_for(own)]
    assert len(set(scip)) == len(scip)


def test_a_stricter_encoding_is_checked_for_soundness_not_exactness() -> None:
    from modcore_plugins.encodings.bigm import BigMEncoding

    class Stricter(BigMEncoding):
        name = "stricter_probe"
        exact = False

    names = [c.name for c in checks_for(Stricter)]
    assert "check_never_below_optimum" in names and "check_loses_no_feasible_point" not in names
    assert "check_loses_no_feasible_point" in [c.name for c in checks_for("bigm")]


def test_parametrize_with_checks_ids_are_check_names_and_expected_ones_xfail() -> None:
    mark = parametrize_with_checks([StepMismatchDynamics],
                                   expected_failed_checks={"check_step_matches_matrices": "known fault"})
    names, params = mark.args
    assert names == "plugin, check"
    assert [p.id for p in params] == [c.name for c in checks_for(StepMismatchDynamics)]
    marked = {p.id: p.marks for p in params if p.marks}
    assert list(marked) == ["check_step_matches_matrices"]
    assert marked["check_step_matches_matrices"][0].kwargs["reason"] == "known fault"


def test_two_plugins_get_prefixed_ids() -> None:
    _, params = parametrize_with_checks(["single_integrator", "obstacle"]).args
    assert "single_integrator-check_declaration" in [p.id for p in params]


def test_name_lookup_needs_a_kind_when_ambiguous(extra_registry) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(LookupError, match="several kinds"):
        as_subject("bigm")
    assert as_subject("bigm", "encoding").kind == "encoding"


STRICT_TEST_FILE = """
from modcore.testing import parametrize_with_checks
from modcore.backend import Capabilities
from modcore_plugins.backends.scip import ScipBackend
from modcore_plugins.dynamics.single_integrator import SingleIntegrator


class NeedsMissingModule(SingleIntegrator):
    name = "needs_missing_module"
    description = "a model whose solver module is not installed"
    requires_modules = ("no_such_module_for_modcore_tests",)


@parametrize_with_checks([NeedsMissingModule], strict={strict}, expected_failed_checks={expected})
def test_conformance(plugin, check):
    check(plugin)
"""


@pytest.mark.parametrize(
    ("strict", "expected", "summary"),
    [
        (False, {}, "2 passed, 8 skipped"),
        (True, {}, "8 failed, 2 passed"),
        (True, {"check_step_matches_matrices": "module not installed on CI"}, "7 failed, 2 passed, 1 skipped"),
    ],
)
def test_a_skip_fails_in_strict_mode_unless_listed(tmp_path: Path, strict: bool, expected: dict, summary: str) -> None:
    (tmp_path / "test_strict.py").write_text(STRICT_TEST_FILE.format(strict=strict, expected=expected))
    out = _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_strict.py"], tmp_path)
    assert summary in out.stdout, out.stdout
    if strict:
        assert "in strict mode a skip fails" in out.stdout


def test_pytest_plugin_runs_the_suite_on_an_installed_plugin(tmp_path: Path) -> None:
    args = [sys.executable, "-m", "pytest", "--modcore-plugin", "obstacle",
            "--modcore-expect-fail", "check_declaration=only to see an xpass", "-v", "-p", "no:cacheprovider"]
    out = _run(args, tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "modcore[obstacle]::check_solution_respects_bounds PASSED" in out.stdout
    assert re.search(r"\d+ passed, 1 xpassed", out.stdout), out.stdout


def test_in_strict_mode_an_expected_failure_that_passes_fails(tmp_path: Path) -> None:
    out = _run([sys.executable, "-m", "pytest", "--modcore-plugin", "obstacle", "--modcore-strict",
                "--modcore-expect-fail", "check_declaration=a stale entry", "-p", "no:cacheprovider",
                "-k", "check_declaration"], tmp_path)
    assert out.returncode == 1 and "XPASS(strict)" in out.stdout and "1 failed" in out.stdout, out.stdout
    report = run_checks("obstacle", only=["check_declaration"], strict=True,
                        expected_failed_checks={"check_declaration": "a stale entry"})
    outcome = report.outcome("check_declaration")
    assert outcome.result == "fail" and "remove the entry" in outcome.message and not report.ok


def test_table_wraps_long_messages_instead_of_cutting_them() -> None:
    words = " ".join(f"word{i}" for i in range(60)) + " THE-END"
    report = SuiteReport("encoding", "probe", [CheckOutcome("check_probe", "fail", 0.5, words)])
    for width in (60, 100, 200):
        lines = report.table(width=width).splitlines()
        assert all(len(line) <= max(width, 40 + 30) for line in lines), width
        assert " ".join(" ".join(lines).split()).count("THE-END") == 1 and "..." not in "".join(lines)


def test_pytest_plugin_refuses_an_unknown_name(tmp_path: Path) -> None:
    out = _run([sys.executable, "-m", "pytest", "--modcore-plugin", "no_such_plugin", "-p", "no:cacheprovider"],
               tmp_path)
    assert out.returncode == 4 and "no plugin named 'no_such_plugin'" in out.stderr


def test_cli_check_prints_a_table_and_exits_0(tmp_path: Path) -> None:
    out = _run([str(MODCORE), "check", "single_integrator"], tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "dynamics 'single_integrator': 10 checks"
    assert lines[2].split() == ["check", "result", "seconds", "message"]
    assert any(line.startswith("check_step_matches_matrices") and " PASS " in line for line in lines)
    assert lines[-1].startswith("PASSED: 10 pass")


def test_cli_check_exits_1_on_a_failed_check(extra_registry, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["check", "broken_step_mismatch"]) == 1
    out = capsys.readouterr().out
    assert "check_step_matches_matrices" in out and " FAIL " in out and out.rstrip().splitlines()[-1].startswith("FAILED")
    assert main(["check", "broken_step_mismatch", "--expect-fail", "check_step_matches_matrices=known"]) == 0


def test_cli_check_exits_2_for_unknown_or_ambiguous_names(extra_registry, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["check", "no_such_plugin"]) == 2
    assert "no plugin named 'no_such_plugin'" in capsys.readouterr().err
    assert main(["check", "bigm"]) == 2
    assert "several kinds (encoding, dynamics)" in capsys.readouterr().err
    assert main(["check", "bigm", "--kind", "encoding", "--list"]) == 0
    assert "check_loses_no_feasible_point" in capsys.readouterr().out
    assert main(["check", "single_integrator", "--check", "check_nothing"]) == 2
    assert main(["check", "single_integrator", "--expect-fail", "no-reason"]) == 2


def test_cli_check_runs_selected_checks(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["check", "double_integrator", "--check", "check_matches_spec_model"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == "dynamics 'double_integrator': 1 check" and "check_matches_spec_model" in out


def test_module_is_quiet_without_the_option(tmp_path: Path) -> None:
    (tmp_path / "test_plain.py").write_text(textwrap.dedent("""
        import sys
        def test_plain():
            assert "modcore.testing.suite" not in sys.modules
    """))
    out = _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_plain.py"], tmp_path)
    assert "1 passed" in out.stdout, out.stdout


PLUGINS_DOC = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"


def test_plugins_doc_names_every_hook_check_and_reference_problem() -> None:
    from modcore.plugin import spec
    from modcore.testing import ONE_OBSTACLE_PROBLEMS, REFERENCE_PROBLEMS

    text = PLUGINS_DOC.read_text(encoding="utf-8")
    hooks = [name for name in vars(spec) if name.startswith("modcore_")]
    assert hooks and all(f"`{h}(registry)`" in text for h in hooks), [h for h in hooks if h not in text]
    from modcore.plugin import default_registry

    plugins = [Subject(e.kind, e.cls) for e in default_registry().all_entries()] + [StepMismatchDynamics]
    bases = {c.base_name for p in plugins for c in checks_for(p)}
    assert all(f"`{b}" in text for b in bases), sorted(b for b in bases if b not in text)
    assert all(f"`{n}`" in text or f"`{n.replace('_mirrored', '')}` (and `_mirrored`)" in text
               for n in {*REFERENCE_PROBLEMS, *ONE_OBSTACLE_PROBLEMS})


def test_a_crash_is_reported_at_the_plugins_line_not_inside_numpy() -> None:
    import numpy as np

    from modcore.testing.suite import _raising_frame

    def plugin_code() -> None:
        np.reshape(np.arange(3), (2, 2))

    with pytest.raises(ValueError) as info:
        plugin_code()
    frame = _raising_frame(info.value)
    assert frame.filename == __file__ and frame.name == "plugin_code"
