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
from broken_plugins.encodings import (
    BigMWithoutSeparationEncoding,
    CappedBigMEncoding,
    ContinuousSidesEncoding,
    EveryOtherStepEncoding,
    ForgetsSideEncoding,
    MiscountsRowsEncoding,
    OneSizeEncoding,
    PaperBigM,
    SceneBoxBigMEncoding,
    SegmentMissesLastTransitionEncoding,
    SizesByNameEncoding,
    SkipsLastStepEncoding,
    StaleBigMEncoding,
    StricterInfeasibleEncoding,
)
from broken_plugins.slicings import (
    AlwaysSlicesSlicing,
    DropsStepSlicing,
    NoGoalTrackingSlicing,
    ObstaclesResetSlicing,
    RebuildsObstaclesSlicing,
    RecedingLoop,
    ReportsOptimalSlicing,
    RestartsFromWindowStartSlicing,
    StartsAtSolvedEndSlicing,
    StartsOneStepEarlySlicing,
    StartsOneStepLateSlicing,
    WholeLimitPerWindowSlicing,
    WindowLoop,
)
from modcore.testing import as_subject, check_plugin, checks_for, run_checks
from modcore.testing import checks_slicing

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
    assert result == "fail" and "returned after" in message and "allowed 4.2 s" in message
    assert out["check_reports_infeasible"][0] == "pass"


def test_encoding_that_forgets_a_side_loses_feasible_points() -> None:
    out = _outcomes(ForgetsSideEncoding, "check_loses_no_feasible_point", "check_separation_on_random_scenes")
    result, message = out["check_loses_no_feasible_point"]
    assert result == "fail" and "fixed_obstacle:" in message and "cuts off feasible points" in message
    assert "fixed_obstacle_mirrored:" not in message  # passing above is still allowed
    assert out["check_separation_on_random_scenes"][0] == "pass"  # what it returns is separated


def test_the_base_of_the_broken_encodings_passes_every_check() -> None:
    """The mutants' faults, not the way they are written, make them fail: their correct base passes strictly."""
    report = run_checks(PaperBigM, strict=True)
    assert report.ok, report.failure_text()
    assert len(report.outcomes) >= 14


@pytest.mark.parametrize("mutant", [OneSizeEncoding, SizesByNameEncoding])
def test_sizes_paired_wrongly_fail_on_mixed_sizes_alone(mutant: type) -> None:
    control = "check_loses_no_feasible_point" if mutant is OneSizeEncoding else "check_exact_on_reference[corridor_small]"
    out = _outcomes(mutant, "check_exact_on_reference[mixed_sizes]", control)
    result, message = out["check_exact_on_reference[mixed_sizes]"]
    assert result == "fail" and message.startswith("mixed_sizes: expected J* = 3.66325331")
    assert "got J = " in message and "below the optimum" in message and "overlaps obstacle" in message
    assert "cuts off" not in message  # the hint names the cause seen (J < J*), not the other one
    assert out[control][0] == "pass"  # one obstacle, or names in sorted order: right


def test_capped_m_fails_where_the_optimum_needs_m_above_15_only() -> None:
    out = _outcomes(CappedBigMEncoding, "check_exact_on_reference[large_m]", "check_exact_on_reference[last_step]")
    result, message = out["check_exact_on_reference[large_m]"]
    assert result == "fail" and "above the optimum" in message and "cuts off feasible points" in message
    assert "an M too small" in message
    assert out["check_exact_on_reference[last_step]"][0] == "pass"


def test_a_step_left_out_is_caught_by_the_reference_that_step_decides() -> None:
    last, middle = "check_exact_on_reference[last_step]", "check_exact_on_reference[middle_step]"
    out = _outcomes(SkipsLastStepEncoding, last, middle)
    assert out[last][0] == "fail" and "overlaps obstacle 'G' at step 11" in out[last][1]
    assert out[middle][0] == "pass"
    out = _outcomes(EveryOtherStepEncoding, last, middle)
    assert out[middle][0] == "fail" and "overlaps obstacle 'M' at step 6" in out[middle][1]
    assert out[last][0] == "pass"  # steps 1, 3, ..., 11: the last one is kept


def test_never_below_optimum_fails_when_no_case_has_a_solution() -> None:
    out = _outcomes(StricterInfeasibleEncoding, "check_never_below_optimum")
    result, message = out["check_never_below_optimum"]
    assert result == "fail" and "status infeasible" in message and "standing still is feasible" in message


def test_never_below_optimum_fails_a_stricter_encoding_that_admits_overlap() -> None:
    out = _outcomes(SegmentMissesLastTransitionEncoding, "check_never_below_optimum")
    result, message = out["check_never_below_optimum"]
    assert result == "fail" and "last_step: expected J >= J* = 1.065469062" in message
    assert "overlaps obstacle 'G' at step 11" in message


def test_state_kept_between_encodes_is_caught_without_a_solve() -> None:
    out = _outcomes(StaleBigMEncoding, "check_no_state_between_encodes", "check_exact_on_reference[last_step]")
    result, message = out["check_no_state_between_encodes"]
    assert result == "fail" and "fig2_small" in message and "instead of" in message and "keep nothing on self" in message
    assert out["check_exact_on_reference[last_step]"][0] == "pass"  # each solve makes a fresh instance


def test_an_m_too_small_only_at_the_box_corners_is_caught_by_the_point_check_alone() -> None:
    """No optimum goes where this M is too small; the extreme trajectories do."""
    out = _outcomes(BigMWithoutSeparationEncoding, "check_keeps_separated_points",
                    "check_exact_on_reference[large_m]", "check_refuses_overlapping_points")
    result, message = out["check_keeps_separated_points"]
    assert result == "fail" and "large_m, robot at u_max towards (+1" in message and "ended infeasible" in message
    assert "cuts off feasible points" in message
    assert out["check_exact_on_reference[large_m]"][0] == "pass"
    assert out["check_refuses_overlapping_points"][0] == "pass"


def test_side_variables_left_continuous_admit_overlapping_points() -> None:
    out = _outcomes(ContinuousSidesEncoding, "check_refuses_overlapping_points", "check_keeps_separated_points")
    result, message = out["check_refuses_overlapping_points"]
    assert result == "fail" and "40 of 40 overlapping trajectories are admitted" in message
    assert "overlaps obstacle" in message and "binaries not binary" in message
    assert out["check_keeps_separated_points"][0] == "pass"


def test_model_checks_name_what_they_found() -> None:
    out = _outcomes(MiscountsRowsEncoding, "check_reports_counts", "check_model_well_formed")
    assert out["check_reports_counts"] == ("fail", out["check_reports_counts"][1])
    assert "reports 192 rows but added 240" in out["check_reports_counts"][1]
    assert out["check_model_well_formed"][0] == "pass"
    out = _outcomes(SceneBoxBigMEncoding, "check_model_well_formed", "check_reports_counts")
    result, message = out["check_model_well_formed"]
    assert result == "fail" and "not finite" in message and "'broken_scene_box_m_separation'" in message
    assert out["check_reports_counts"][0] == "pass"


def test_slicing_that_drops_a_step_fails_the_joined_trajectory_check() -> None:
    out = _outcomes(DropsStepSlicing, "check_joined_trajectory_verified", "check_one_slice_equals_unsliced")
    result, message = out["check_joined_trajectory_verified"]
    assert result == "fail" and "corridor_small, m = 2" in message
    assert out["check_one_slice_equals_unsliced"][0] == "pass"


def test_the_base_of_the_broken_slicings_passes_every_check() -> None:
    """The slicing mutants fail by their faults: the hand-written loop they override passes strictly."""
    report = run_checks(WindowLoop, strict=True)
    assert report.ok, report.failure_text()
    assert {o.name for o in report.outcomes} >= {"check_windows_continue", "check_windows_keep_the_scene",
                                                 "check_epsilon_within_bound", "check_shares_time_limit"}
    assert "3 windows given 1, 1, 1 s" in report.outcome("check_shares_time_limit").message
    receding = _outcomes(RecedingLoop, "check_windows_continue")["check_windows_continue"]
    assert receding[0] == "pass" and "free_path m=10: 9 windows" in receding[1]


def test_obstacles_that_lose_their_displacements_pass_the_verifier_but_not_continuity() -> None:
    """The issue's gap: on fig2_small the joined trajectory verifies, yet window 2 starts the obstacles over."""
    subject = as_subject(ObstaclesResetSlicing)
    case = (("fig2_small", 2),)
    assert checks_slicing.check_joined_trajectory_verified(subject, cases=case)
    with pytest.raises(AssertionError, match="displacements are lost between windows") as caught:
        checks_slicing.check_windows_continue(subject, cases=case)
    assert "window 2 starts neither from the scene's start" in str(caught.value)
    assert "its robot starts at window 1's step 6" in str(caught.value)


@pytest.mark.parametrize("mutant, seen", [
    (StartsAtSolvedEndSlicing, "starts at step 8 (window 1's step 8 (its last state, the end of the solved window))"),
    (StartsOneStepEarlySlicing, "kept parts only up to step 4 (window 1 from step 0); no window starts at step 4: "
                                "window 2 starts at step 3"),
    (StartsOneStepLateSlicing, "window 2 (8 states) starts at step 5"),
    (RestartsFromWindowStartSlicing, "no window starts at step 6: window 2 starts at the scene's start (step 0)"),
])
def test_a_window_started_in_the_wrong_place_is_named(mutant: type, seen: str) -> None:
    result, message = _outcomes(mutant, "check_windows_continue")["check_windows_continue"]
    assert result == "fail" and seen in message, message
    assert "kept part ended" in message


def test_no_goal_tracking_breaks_the_epsilon_bound_and_is_named_as_the_cause() -> None:
    out = _outcomes(NoGoalTrackingSlicing, "check_epsilon_within_bound", "check_windows_continue")
    result, message = out["check_epsilon_within_bound"]
    assert result == "fail" and "corridor_small, m = 2: epsilon = 6." in message and "is not below m = 2" in message
    assert "weights.alpha_re = 0 (the scene's 10)" in message
    assert out["check_windows_continue"][0] == "pass"  # its windows do start in the right places


def test_a_strategy_may_declare_its_epsilon_unbounded() -> None:
    class Unbounded(NoGoalTrackingSlicing):
        name = "broken_unbounded"
        epsilon_bounded = False

    assert "check_epsilon_within_bound" in {c.name for c in checks_for(NoGoalTrackingSlicing)}
    assert "check_epsilon_within_bound" not in {c.name for c in checks_for(Unbounded)}


def test_sliced_m_1_status_and_epsilon_faults_are_named() -> None:
    result, message = _outcomes(AlwaysSlicesSlicing, "check_one_slice_equals_unsliced")["check_one_slice_equals_unsliced"]
    assert result == "fail" and "no window was the whole scene (T = 11)" in message and "6, 6 states" in message
    result, message = _outcomes(ReportsOptimalSlicing, "check_not_below_optimum")["check_not_below_optimum"]
    assert result == "fail" and "one_obstacle, m = 2: reported optimal" in message
    result, message = _outcomes(RebuildsObstaclesSlicing, "check_windows_keep_the_scene")["check_windows_keep_the_scene"]
    assert result == "fail" and "obstacle A: velocity bounds x (-1, 1), y (-1, 1) (the scene's x (0, 0), y (-1, 0))" in message


def test_a_window_given_the_whole_limit_is_named() -> None:
    result, message = _outcomes(WholeLimitPerWindowSlicing, "check_shares_time_limit")["check_shares_time_limit"]
    assert result == "fail" and "window 2 of 3 was given time_limit = 3 s when 0 s of the overall 3 s were left" in message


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
