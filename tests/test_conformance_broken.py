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
from broken_plugins import slicings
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
    assert "corridor_small m=2 window 2 error: error" in report.outcome("check_reports_no_solution").message
    receding = _outcomes(RecedingLoop, "check_windows_continue", "check_joins_m_windows")
    assert receding["check_windows_continue"][0] == "pass" and "free_path m=10: 10 windows" in receding[
        "check_windows_continue"][1]
    assert "corridor_small m=2: kept [6, 5] of [11, 5]" in receding["check_joins_m_windows"][1]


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
    (StartsAtSolvedEndSlicing, "starts at step 11 (window 1's step 11 (its last state, the end of the solved window))"),
    (StartsOneStepEarlySlicing, "kept parts only up to step 6 (window 1 from step 0); no window starts at step 6: "
                                "window 2 starts at step 5"),
    (StartsOneStepLateSlicing, "window 2 (6 states) starts at step 7"),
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
    # "of N" counts the windows solved: the planner's overall deadline may stop the strategy before the m-th.
    assert result == "fail" and "window 2 of 2 solved" in message or "window 2 of 3 solved" in message
    assert "was given time_limit = 3 s when 0 s of the overall 3 s were left" in message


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


# ---- issue 12, round 2: m windows or J*, records, no solution, what the result says, no limit -------

def test_sliced_and_exact_strategies_get_their_own_checks() -> None:
    """``exact`` decides: m windows joined and their records, or J* for every m."""
    sliced = {c.name for c in checks_for("uniform")}
    exact = {c.name for c in checks_for("warmstart")}
    assert {"check_joins_m_windows", "check_slice_records"} <= sliced and "check_exact_for_every_m" not in sliced
    assert "check_exact_for_every_m" in exact and not exact & {"check_joins_m_windows", "check_slice_records"}
    assert {"check_reports_no_solution", "check_result_describes_the_solve"} <= sliced & exact


def test_receding_makes_m_windows_each_keeping_its_slice() -> None:
    """The derived schedule: m windows, kept parts the uniform split, each looking one slice ahead."""
    from broken_plugins.slicings import sliced_schedule
    from modcore.plugin import default_registry
    from modcore.slicing import split_transitions

    RecedingHorizon = default_registry().get("slicing", "receding")

    assert sliced_schedule(11, 2) == [(11, 6), (5, 5)]
    assert sliced_schedule(11, 3) == [(8, 4), (7, 4), (3, 3)]
    for transitions in (5, 11, 39):
        for m in range(1, transitions + 1):
            schedule = RecedingHorizon().schedule(transitions, m)
            assert [kept for _, kept in schedule] == split_transitions(transitions, m)
            assert all(kept <= solved for solved, kept in schedule) and schedule[-1][0] == schedule[-1][1]
    assert RecedingHorizon(window=4, commit=2).schedule(11, 1) == [(4, 2)] * 4 + [(3, 3)]  # the options fix it


def test_one_window_for_m_2_fails_only_the_m_windows_checks() -> None:
    """The first run's gap: a short scene solved whole passes every epsilon and window check, not m windows."""
    mutant = slicings.SolvesSmallScenesWholeSlicing
    out = _outcomes(mutant, "check_joins_m_windows", "check_windows_continue", "check_epsilon_within_bound",
                    "check_not_below_optimum")
    result, message = out["check_joins_m_windows"]
    assert result == "fail" and "corridor_small, m = 2: the result has no list slicing['lengths'] (1 window solved, " \
        "of 12 states)" in message and "declares exact = True" in message
    assert all(out[name][0] == "pass" for name in out if name != "check_joins_m_windows"), out


@pytest.mark.parametrize("mutant, check, says", [
    (slicings.CeilRecedingSlicing, "check_joins_m_windows", "no list slicing['lengths'] (1 window solved"),
    (slicings.RecordsWindowObjectiveSlicing, "check_slice_records",
     "extra['slices'][0] (kept part 1, window 1) J = 14.5"),
    (slicings.RecordsSolvedTransitionsSlicing, "check_slice_records",
     "transitions = 11, but the window's kept part has 6"),
    (slicings.UniformDeclaredExactSlicing, "check_exact_for_every_m", "J* = 3.229302731 (epsilon = +0.6013"),
    (slicings.ErrorAsNoSolutionSlicing, "check_reports_no_solution",
     "(window 2 made to end error): reported no_solution, not error"),
    (slicings.AssumesSolutionSlicing, "check_reports_no_solution",
     "infeasible_walled_goal, m = 2: the strategy raised TypeError"),
    (slicings.HoldsLastStateSlicing, "check_reports_no_solution", "returned robot, controls, obstacles"),
    (slicings.CountsWindowsFromZeroSlicing, "check_reports_no_solution",
     "does not name the window that found none, window 1"),
    (slicings.ForgetsRobotModelSlicing, "check_result_describes_the_solve", "robot_model = None, not the scene's"),
    (slicings.DividesNoLimitSlicing, "check_shares_time_limit", "(with no time limit: solver.time_limit is None)"),
    (slicings.ReprovesOneSliceSlicing, "check_shares_time_limit",
     "corridor_small, m = 1: window 2 of 2 solved was given time_limit = 2 s"),
    (slicings.OneSliceThroughLoopSlicing, "check_one_slice_equals_unsliced",
     "one_obstacle, m = 1: reported feasible (J = 1.2038815), the unsliced solve optimal"),
    (slicings.ObstaclesOneStepStaleSlicing, "check_windows_continue", "corridor_small, m = 5: the strategy raised "
                                                                     "SceneError: robot.start: lies inside obstacle"),
    (slicings.MissingSolveSecondsSlicing, "check_result_describes_the_solve",
     "solve_seconds = None as the strategy returned it"),
], ids=lambda v: v.name if isinstance(v, type) else None)
def test_round_2_slicing_mutant_fails_its_check_naming_the_cause(mutant: type, check: str, says: str) -> None:
    result, message = _outcomes(mutant, check)[check]
    assert result == "fail" and says in message, message


def test_a_window_made_to_fail_ends_error_without_arrays() -> None:
    """The recorder's injected error: the window's result is error with no arrays, and uniform reports it."""
    subject = as_subject("uniform")
    run = checks_slicing.run_sliced(subject, "corridor_small", 2, fail_window=2)
    assert len(run.windows) == 2 and run.windows[0].robot is not None and run.windows[1].status.value == "error"
    assert run.windows[1].robot is None and run.result.status.value == "error" and run.result.robot is None
    assert run.result.message.startswith("window 2 of 2 ended error: injected by the conformance suite")
    assert [r["status"] for r in run.result.extra["slices"]] == [run.windows[0].status.value, "error"]
