"""The suite can fail: each deliberately broken plugin is failed on the check named for its fault.

Each test runs the check that must catch the fault, and a check the plugin
still passes, so a failure is shown to be specific and not the suite failing
everything.  The broken plugins are in ``tests/broken_plugins``.
"""

from __future__ import annotations

import pytest

from broken_plugins.backends import DropsIntegralityBackend, IgnoresTimeLimitBackend
from broken_plugins import dynamics
from broken_plugins.dynamics import StepMismatchDynamics
from broken_plugins.encodings import ForgetsSideEncoding
from broken_plugins.slicings import DropsStepSlicing
from modcore.testing import check_plugin, run_checks

pytestmark = pytest.mark.solver


def _outcomes(plugin: type, *checks: str) -> dict[str, tuple[str, str]]:
    report = run_checks(plugin, only=list(checks))
    return {o.name: (o.result, o.message) for o in report.outcomes}


def test_backend_that_drops_integrality_fails_verification() -> None:
    out = _outcomes(DropsIntegralityBackend, "check_solutions_pass_verify", "check_reaches_optimum[fixed_obstacle]",
                    "check_reaches_optimum[free_path]", "check_declaration")
    result, message = out["check_solutions_pass_verify"]
    assert result == "fail" and "modcore.verify rejects" in message and "overlaps" in message
    assert out["check_reaches_optimum[fixed_obstacle]"][0] == "fail"
    assert out["check_reaches_optimum[free_path]"][0] == "pass"  # no obstacle: nothing to relax
    assert out["check_declaration"][0] == "pass"


def test_backend_that_ignores_the_time_limit_fails_the_time_limit_check() -> None:
    out = _outcomes(IgnoresTimeLimitBackend, "check_respects_time_limit", "check_reports_infeasible")
    result, message = out["check_respects_time_limit"]
    assert result == "fail" and "returned after" in message and "allowed 3.1 s" in message
    assert out["check_reports_infeasible"][0] == "pass"


def test_encoding_that_forgets_a_side_loses_feasible_points() -> None:
    out = _outcomes(ForgetsSideEncoding, "check_loses_no_feasible_point", "check_separation_on_random_scenes")
    result, message = out["check_loses_no_feasible_point"]
    assert result == "fail" and "fixed_obstacle:" in message and "cuts off feasible points" in message
    assert "fixed_obstacle_mirrored:" not in message  # passing above is still allowed
    assert out["check_separation_on_random_scenes"][0] == "pass"  # what it returns is separated


def test_slicing_that_drops_a_step_fails_the_joined_trajectory_check() -> None:
    out = _outcomes(DropsStepSlicing, "check_joined_trajectory_verified", "check_one_slice_equals_unsliced")
    result, message = out["check_joined_trajectory_verified"]
    assert result == "fail" and "corridor_small, m = 2" in message
    assert out["check_one_slice_equals_unsliced"][0] == "pass"


def test_dynamics_whose_step_disagrees_with_its_matrices_fails_the_step_check() -> None:
    out = _outcomes(StepMismatchDynamics, "check_step_matches_matrices", "check_matrices_well_formed")
    result, message = out["check_step_matches_matrices"]
    assert result == "fail" and "A x + B u" in message
    assert out["check_matrices_well_formed"][0] == "pass"


@pytest.mark.parametrize("mutant, check, says, still_passes", [
    (dynamics.TauSquaredDoubleIntegrator, "check_matches_continuous_model", "wrong power of tau",
     "check_bounds_follow_scene"),
    (dynamics.HalfTauDoubleIntegrator, "check_steps_compose", "one step of 0.1 s", "check_matrices_well_formed"),
    (dynamics.EulerAsExactDoubleIntegrator, "check_matches_continuous_model", "discretisation = 'euler'",
     "check_bounds_follow_scene"),
    (dynamics.UndeclaredVelocityDoubleIntegrator, "check_matches_continuous_model", "(2, 3) (vx, vy)",
     "check_solution_respects_bounds"),
    (dynamics.IgnoresVMaxDoubleIntegrator, "check_bounds_follow_scene", "the model ignores v_max",
     "check_matches_spec_model"),
    (dynamics.IgnoresVMaxDoubleIntegrator, "check_solution_respects_bounds", "> v_max = 0.6", "check_steps_compose"),
    (dynamics.MarginControlsSingleIntegrator, "check_bounds_follow_scene", "0.9 x u_max, narrower",
     "check_solution_respects_bounds"),
    (dynamics.SlackControlsSingleIntegrator, "check_solution_respects_bounds", "> u_max = 1",
     "check_matches_spec_model"),
    (dynamics.SwappedLimitsDoubleIntegrator, "check_bounds_follow_scene", "u_max and v_max are swapped",
     "check_matches_continuous_model"),
    (dynamics.SwappedBoxSingleIntegrator, "check_bounds_follow_scene", "x and y of the position box are swapped",
     "check_solution_respects_bounds"),
    (dynamics.SymmetricSBoundsObstacle, "check_solution_respects_bounds", "s_y leaves its scene bounds [0, 0.6]",
     "check_matches_spec_model"),
    (dynamics.ThetaOutOfPathSingleIntegrator, "check_matches_spec_model", "path term is (0, 1, 2)",
     "check_solution_respects_bounds"),
], ids=lambda v: v.name if isinstance(v, type) else None)
def test_dynamics_mutant_fails_its_check_naming_the_cause(mutant: type, check: str, says: str,
                                                          still_passes: str) -> None:
    out = _outcomes(mutant, check, still_passes)
    result, message = out[check]
    assert result == "fail" and says in message, message
    assert out[still_passes][0] == "pass", out[still_passes][1]


def test_check_plugin_raises_an_assertion_naming_the_failed_checks() -> None:
    with pytest.raises(AssertionError, match="check_step_matches_matrices"):
        check_plugin(StepMismatchDynamics)
    report = check_plugin(StepMismatchDynamics, raise_on_failure=False)
    assert report.failed == ["check_step_matches_matrices"]


def test_expected_failure_with_a_reason_is_not_a_failure() -> None:
    report = check_plugin(StepMismatchDynamics, expected_failed_checks={"check_step_matches_matrices": "known, #12"})
    assert report.ok and report.outcome("check_step_matches_matrices").result == "xfail"
    with pytest.raises(ValueError, match="needs a reason"):
        check_plugin(StepMismatchDynamics, expected_failed_checks={"check_step_matches_matrices": " "})
    with pytest.raises(ValueError, match="unknown checks"):
        check_plugin(StepMismatchDynamics, expected_failed_checks={"check_nothing": "why"})
