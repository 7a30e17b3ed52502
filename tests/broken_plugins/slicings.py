"""Broken slicing strategies, each with one fault a real author could make, and the check that must catch it.

Most are built on :class:`WindowLoop`, a slicing loop written by hand against
docs/plugins.md as a third party would write it (``sub_scene`` for each
window, keep a part, start the next window at its end, join): correct as it
stands -- it passes the whole suite -- and each mutant overrides one small
method with its fault.  :class:`RecedingLoop` is the same loop with windows
longer than their kept parts (``W = 2 C``), where "the end of the solved
window" and "the end of the kept part" differ.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from modcore.backend import Status
from modcore.result import Result
from modcore.scene import ObstacleSpec, Scene
from modcore.slicing import SlicingStrategy, WindowSolver, join_trajectories, split_transitions, sub_scene
from modcore_plugins.receding import receding_schedule
from modcore_plugins.uniform import UniformSlicing


class WindowLoop(SlicingStrategy):
    """Uniform slicing written out by hand: the correct base of the mutants below (not a mutant itself)."""

    name = "hand_uniform"
    description = "uniform slicing written out by hand (the base of the broken slicings)"

    def schedule(self, scene: Scene, slices: int) -> list[tuple[int, int]]:
        """``(solved, kept)`` transitions of each window."""
        return [(n, n) for n in split_transitions(scene.horizon - 1, slices)]

    def window_limit(self, solver: WindowSolver, count: int) -> float | None:
        """Each window's share of the overall time limit."""
        return None if solver.time_limit is None else solver.time_limit / count

    def window_scene(self, scene: Scene, index: int, count: int, horizon: int, robot_state: np.ndarray,
                     obstacle_states: np.ndarray) -> Scene:
        """The scene of window ``index`` (0-based) of ``count``."""
        return sub_scene(scene, horizon, robot_state, obstacle_states)

    def keep(self, part: Result, kept: int) -> Result:
        """The first ``kept`` transitions of a window's result."""
        return dataclasses.replace(part, robot=part.robot[: kept + 1], controls=part.controls[:kept],  # type: ignore[index]
                                   obstacles={n: v[: kept + 1] for n, v in (part.obstacles or {}).items()})

    def next_start(self, window: Scene, part: Result, kept_part: Result, kept: int) -> tuple[np.ndarray, np.ndarray]:
        """Robot state and obstacle states the next window starts from: the end of the kept part."""
        return kept_part.robot[-1], kept_part.obstacle_array(window)[:, -1]  # type: ignore[index]

    def finish(self, scene: Scene, parts: list[Result], windows: list[tuple[int, int]]) -> Result:
        """The joined result."""
        robot, controls, obstacles = join_trajectories(parts)
        return Result(scene.name, Status.FEASIBLE, parts[0].backend, parts[0].encoding,
                      {"lengths": [kept for _, kept in windows]}, scene.tau, sum(p.solve_seconds for p in parts),
                      robot=robot, controls=controls, obstacles=obstacles, robot_model=scene.robot.model,
                      message=f"{len(windows)} windows solved in turn")

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices == 1:
            return solver.solve_window(scene, time_limit=solver.time_limit)
        windows = self.schedule(scene, slices)
        limit = self.window_limit(solver, len(windows))
        robot_state = solver.robot_dynamics(scene).initial_state(scene.robot)
        obstacle_states = np.array([o.start_state for o in scene.obstacles], float).reshape(-1, 3)
        parts = []
        for index, (solved, kept) in enumerate(windows):
            window = self.window_scene(scene, index, len(windows), solved + 1, robot_state, obstacle_states)
            part = solver.solve_window(window, time_limit=limit)
            if not part.has_solution:
                return Result(scene.name, Status.NO_SOLUTION, part.backend, part.encoding, {}, scene.tau,
                              part.solve_seconds, message=f"window {index + 1}: {part.message}")
            kept_part = self.keep(part, kept)
            parts.append(kept_part)
            if index + 1 < len(windows):
                robot_state, obstacle_states = self.next_start(window, part, kept_part, kept)
        return self.finish(scene, parts, windows)


class RecedingLoop(WindowLoop):
    """The hand-written loop with receding windows: solve ``W = 2 C`` transitions, keep ``C`` (not a mutant)."""

    name = "hand_receding"
    description = "receding-horizon slicing written out by hand (the base of the broken slicings)"

    def schedule(self, scene: Scene, slices: int) -> list[tuple[int, int]]:
        transitions = scene.horizon - 1
        commit = -(-transitions // slices)
        return receding_schedule(transitions, min(transitions, 2 * commit), commit)


# ---- the joined trajectory --------------------------------------------------------

class DropsStepSlicing(UniformSlicing):
    """Uniform slicing whose slices cover only ``T - 2`` transitions: the joined trajectory is a step short.

    Must fail ``check_joined_trajectory_verified``.
    """

    name = "broken_drops_step"
    description = "broken on purpose: the joined trajectory misses the last step"
    must_fail = "check_joined_trajectory_verified"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices == 1:
            return solver.solve_window(scene)
        return super().run(scene.replace(horizon=scene.horizon - 1), slices, solver)


class LengthsInStatesSlicing(WindowLoop):
    """Reports ``slicing["lengths"]`` as each window's states (``n + 1``) instead of its transitions.

    The lengths then add up to ``T - 1 + m``, not ``T - 1``: a reader of the
    result (or a benchmark) splits the trajectory at the wrong steps.  Must
    fail ``check_joined_trajectory_verified`` (the lengths' sum).
    """

    name = "broken_lengths_in_states"
    description = "broken on purpose: slice lengths counted in states"
    must_fail = "check_joined_trajectory_verified"

    def finish(self, scene: Scene, parts: list[Result], windows: list[tuple[int, int]]) -> Result:
        result = super().finish(scene, parts, windows)
        result.slicing["lengths"] = [kept + 1 for _, kept in windows]
        return result


# ---- where each window starts ----------------------------------------------------------

class StartsAtSolvedEndSlicing(RecedingLoop):
    """Receding windows whose next window starts at the end of the *solved* window, not of the kept part.

    The join keeps ``C`` transitions of each window, but the next window
    starts ``W - C`` steps further on, where the first window planned to be:
    the joined trajectory jumps.  Must fail ``check_windows_continue``.
    """

    name = "broken_starts_at_solved_end"
    description = "broken on purpose: the next window starts at the solved window's end"
    must_fail = "check_windows_continue"

    def next_start(self, window: Scene, part: Result, kept_part: Result, kept: int) -> tuple[np.ndarray, np.ndarray]:
        return part.robot[-1], part.obstacle_array(window)[:, -1]  # type: ignore[index]


class StartsOneStepEarlySlicing(RecedingLoop):
    """Receding windows whose next window starts at step ``C - 1`` of the last (``robot[kept - 1]``, off by one).

    The join keeps ``C`` transitions (``C + 1`` states), one more than the
    next window continues from: the kept part is one step too long.  Must fail
    ``check_windows_continue``.
    """

    name = "broken_starts_one_step_early"
    description = "broken on purpose: the next window starts one step before the kept end"
    must_fail = "check_windows_continue"

    def next_start(self, window: Scene, part: Result, kept_part: Result, kept: int) -> tuple[np.ndarray, np.ndarray]:
        return part.robot[kept - 1], part.obstacle_array(window)[:, kept - 1]  # type: ignore[index]


class StartsOneStepLateSlicing(RecedingLoop):
    """Receding windows whose next window starts at step ``C + 1`` of the last (``robot[kept + 1]``, off by one).

    The kept part is one step short of where the next window starts, and the
    last window overruns the horizon by a step.  Must fail
    ``check_windows_continue``.
    """

    name = "broken_starts_one_step_late"
    description = "broken on purpose: the next window starts one step after the kept end"
    must_fail = "check_windows_continue"

    def next_start(self, window: Scene, part: Result, kept_part: Result, kept: int) -> tuple[np.ndarray, np.ndarray]:
        return part.robot[kept + 1], part.obstacle_array(window)[:, kept + 1]  # type: ignore[index]


class RestartsFromWindowStartSlicing(WindowLoop):
    """Reads the next start from the window's *scene* instead of its result: every window starts at the start.

    ``window.robot.start_state`` and ``window.obstacles`` were meant to be the
    end of the window (stale state): each window re-plans from where the
    previous one started -- the scene's start -- and the join glues their
    first parts together.  Must fail ``check_windows_continue``.
    """

    name = "broken_restarts_from_window_start"
    description = "broken on purpose: each window starts where the previous one started"
    must_fail = "check_windows_continue"

    def next_start(self, window: Scene, part: Result, kept_part: Result, kept: int) -> tuple[np.ndarray, np.ndarray]:
        state = np.zeros(np.shape(part.robot)[1])  # type: ignore[arg-type]
        state[:2] = window.robot.start
        if window.robot.start_state is not None:
            state = np.asarray(window.robot.start_state, float)
        return state, np.array([o.start_state for o in window.obstacles], float).reshape(-1, 3)


class ObstaclesResetSlicing(WindowLoop):
    """Moves the robot on between windows but takes the obstacles from the window's scene: they start over.

    Every window starts the obstacles where the scene has them, so what the
    previous window displaced is lost (a displaced obstacle jumps back at each
    boundary).  On ``fig2_small`` the joined trajectory still verifies (the
    jump is within ``s_max``); must fail ``check_windows_continue``.
    """

    name = "broken_obstacles_reset"
    description = "broken on purpose: obstacles lose their displacements between windows"
    must_fail = "check_windows_continue"

    def next_start(self, window: Scene, part: Result, kept_part: Result, kept: int) -> tuple[np.ndarray, np.ndarray]:
        return kept_part.robot[-1], np.array([o.start_state for o in window.obstacles], float).reshape(-1, 3)  # type: ignore[index]


# ---- what each window is -------------------------------------------------------------

class NoGoalTrackingSlicing(WindowLoop):
    """Drops the goal-tracking term on every window but the last (``alpha_re = 0``): "J^s excludes it anyway".

    Without it an intermediate window has no reason to move towards the goal,
    and the last cannot make up the distance: epsilon is far above ``m``
    (spec section 1 puts the term on every window but the last).  Must fail
    ``check_epsilon_within_bound`` and ``check_windows_keep_the_scene``.
    """

    name = "broken_no_goal_tracking"
    description = "broken on purpose: intermediate windows have no goal-tracking term"
    must_fail = ("check_epsilon_within_bound", "check_windows_keep_the_scene")

    def window_scene(self, scene: Scene, index: int, count: int, horizon: int, robot_state: np.ndarray,
                     obstacle_states: np.ndarray) -> Scene:
        window = super().window_scene(scene, index, count, horizon, robot_state, obstacle_states)
        if index == count - 1:
            return window
        return window.replace(weights=dataclasses.replace(scene.weights, alpha_re=0.0))


class RebuildsObstaclesSlicing(WindowLoop):
    """Builds each window's obstacles anew as ``ObstacleSpec(name, position, radius, s_max)``.

    The per-axis ``s_bounds``, position ``bounds`` and ``weight`` are lost: on
    ``corridor_small`` the one-way obstacles may move both ways within a
    window.  Must fail ``check_windows_keep_the_scene``.
    """

    name = "broken_rebuilds_obstacles"
    description = "broken on purpose: windows lose the obstacles' s_bounds, bounds and weight"
    must_fail = "check_windows_keep_the_scene"

    def window_scene(self, scene: Scene, index: int, count: int, horizon: int, robot_state: np.ndarray,
                     obstacle_states: np.ndarray) -> Scene:
        window = super().window_scene(scene, index, count, horizon, robot_state, obstacle_states)
        obstacles = tuple(ObstacleSpec(o.name, o.position, o.radius, o.s_max, theta=o.theta) for o in window.obstacles)
        return window.replace(obstacles=obstacles)


# ---- m = 1, status, epsilon --------------------------------------------------------------

class AlwaysSlicesSlicing(WindowLoop):
    """Slices in two even when ``m = 1`` ("never one big solve, it is too slow on large scenes").

    ``m = 1`` must be the exact, unsliced solve.  Must fail
    ``check_one_slice_equals_unsliced``.
    """

    name = "broken_always_slices"
    description = "broken on purpose: m = 1 is sliced in two"
    must_fail = "check_one_slice_equals_unsliced"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        return super().run(scene, max(slices, 2), solver)


class ReportsOptimalSlicing(WindowLoop):
    """Reports the joined result ``optimal`` when every window was proven optimal.

    Each proof covers its window only; the joined trajectory is feasible.
    Must fail ``check_not_below_optimum`` (optimal with epsilon > 0).
    """

    name = "broken_reports_optimal"
    description = "broken on purpose: a sliced answer reported optimal"
    must_fail = "check_not_below_optimum"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        self._proven = True
        result = super().run(scene, slices, solver)
        if slices > 1 and result.has_solution and self._proven:
            result.status = Status.OPTIMAL
        return result

    def keep(self, part: Result, kept: int) -> Result:
        self._proven = self._proven and part.status is Status.OPTIMAL
        return super().keep(part, kept)


class EpsilonOverJsSlicing(WindowLoop):
    """Also solves unsliced and reports ``extra["epsilon"] = (J^s - J*) / J^s``: the wrong denominator.

    The spec's epsilon is relative to ``J*``.  Must fail
    ``check_not_below_optimum`` (the reported epsilon is checked).
    """

    name = "broken_epsilon_over_js"
    description = "broken on purpose: reports epsilon relative to J^s"
    must_fail = "check_not_below_optimum"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        result = super().run(scene, slices, solver)
        if slices == 1 or not result.has_solution:
            return result
        exact = solver.solve_window(scene)
        dynamics = solver.robot_dynamics(scene)
        result.recompute_costs(scene, dynamics)
        if exact.objective and result.objective:
            result.extra["epsilon"] = (result.objective - exact.objective) / result.objective
        return result


# ---- the time limit ----------------------------------------------------------------------

class WholeLimitPerWindowSlicing(WindowLoop):
    """Gives every window the whole time limit ("a window may need it all").

    ``m`` windows may then take ``m`` times the limit.  Must fail
    ``check_shares_time_limit``.
    """

    name = "broken_whole_limit_per_window"
    description = "broken on purpose: each window gets the whole time limit"
    must_fail = "check_shares_time_limit"

    def window_limit(self, solver: WindowSolver, count: int) -> float | None:
        return solver.time_limit


class NoWindowLimitSlicing(RecedingLoop):
    """Passes no ``time_limit`` to its windows (so each gets the planner's overall one).

    Must fail ``check_shares_time_limit``.
    """

    name = "broken_no_window_limit"
    description = "broken on purpose: windows are solved without a time limit"
    must_fail = "check_shares_time_limit"

    def window_limit(self, solver: WindowSolver, count: int) -> Any:
        return None
