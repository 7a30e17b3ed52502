"""The backend checks' own machinery: what is chosen, the probes' exact values, and what failures say.

That every backend mutant fails the check it names is ``tests/test_suite_power.py``;
here the messages of a few (cheap ones) are held to naming the cause, and
the values the checks compare against (the market split optimum, the dive's
solution) are recomputed apart from the checks.
"""

from __future__ import annotations

import numpy as np
import pytest

from broken_plugins.backends import (
    BoundFromIncumbentBackend,
    CachesByNameAndSizeBackend,
    DropsUndeclaredIndicatorRowsBackend,
    GapStopReportedOptimalBackend,
    IndicatorRowsAlwaysOnBackend,
    InfeasibleAsNoSolutionBackend,
    LimitStopReportedOptimalBackend,
)
from modcore.backend import Capabilities
from modcore.testing import checks_for, run_checks
from modcore.testing.checks_backend import closest_split, dive_solution, gap_probe, known_solutions
from modcore.testing.references import stand_still_objective, time_limit_scene
from modcore.verify import verify
from modcore_plugins.backends.scip import ScipBackend


def _names(plugin: object) -> set[str]:
    return {c.base_name for c in checks_for(plugin)}


def test_checks_follow_the_declared_capabilities() -> None:
    every = _names("scip")
    assert {"check_uses_indicator_rows", "check_uses_lazy_rows", "check_uses_cuts", "check_honours_mip_gap",
            "check_reports_honest_bound", "check_accepts_warm_start", "check_honours_threads",
            "check_answers_each_model"} <= every
    assert "check_refuses_outside_capabilities" not in every  # SCIP declares every feature

    plain = type("PlainScip", (ScipBackend,), {"name": "plain_scip", "capabilities": Capabilities()})
    names = _names(plain)
    assert not names & {"check_uses_indicator_rows", "check_uses_lazy_rows", "check_uses_cuts",
                        "check_accepts_warm_start"}
    assert {"check_refuses_outside_capabilities", "check_honours_mip_gap", "check_reports_honest_bound"} <= names

    no_gap = type("NoGapScip", (ScipBackend,), {"name": "no_gap", "capabilities": Capabilities(mip_gap=False)})
    assert "check_honours_mip_gap" not in _names(no_gap)
    qp = type("QpScip", (ScipBackend,), {"name": "qp_scip", "capabilities": Capabilities(binary=False)})
    assert not _names(qp) & {"check_reports_honest_bound", "check_honours_mip_gap", "check_uses_cuts"}
    assert "check_honours_mip_gap" not in _names("cpsat")  # its gap is on the grid, not the model


def test_closest_split_is_exact_against_brute_force() -> None:
    rng = np.random.default_rng(3)
    for trial in range(6):
        a = rng.integers(0, 100, size=(2 + trial % 3, 13)).astype(float)
        b = np.floor(a.sum(axis=1) / 2) + 2 * trial
        bits = ((np.arange(2**13)[:, None] >> np.arange(13)) & 1).astype(float)
        assert closest_split(a, b) == np.abs(bits @ a.T - b).sum(axis=1).min()


def test_the_gap_probe_optimum_is_attained_and_its_lp_bound_is_the_constant() -> None:
    probe = gap_probe()
    assert probe.optimum == 101.0 and probe.constant == 100.0
    model = probe.model
    assert model.n_binaries == 30 and model.n_rows == 4 and not model.has_quadratic_objective
    # every point of the model costs at least the constant: the slacks are >= 0 and cost 1 each
    assert np.all(model.lb[~model.binary] == 0) and np.all(model.q[~model.binary] == 1)


def test_the_dive_is_a_verified_solution_far_better_than_standing_still() -> None:
    scene = time_limit_scene()
    dive = dive_solution(scene)
    assert dive is not None
    report = verify(scene, dive)
    assert report.ok, report.failures
    assert dive.objective == pytest.approx(report.objective, rel=1e-9)
    assert dive.objective < 1.1 < stand_still_objective(scene)
    known = known_solutions(scene)
    assert min(known.values()) <= dive.objective


@pytest.mark.solver
@pytest.mark.parametrize("mutant, check, says", [
    (LimitStopReportedOptimalBackend, "check_respects_time_limit", "it reported optimal"),
    (BoundFromIncumbentBackend, "check_reports_honest_bound", "is above J = 1.05"),
    (CachesByNameAndSizeBackend, "check_answers_each_model", "the model before it had the same name and size"),
    (IndicatorRowsAlwaysOnBackend, "check_uses_indicator_rows", "IndicatorProbe"),
    (InfeasibleAsNoSolutionBackend, "check_reports_infeasible", "no_solution says only that none was found"),
    (DropsUndeclaredIndicatorRowsBackend, "check_refuses_outside_capabilities", "indicator: returned optimal with a point "
                                                                                 "violating the model"),
    (GapStopReportedOptimalBackend, "check_honours_mip_gap", "reported optimal with gap"),
], ids=lambda v: getattr(v, "__name__", None) if isinstance(v, type) else None)
def test_a_backend_mutant_fails_naming_the_cause(mutant: type, check: str, says: str) -> None:
    outcome = run_checks(mutant, only=[check]).outcome(check)
    assert outcome.result == "fail" and says in outcome.message, outcome.message
