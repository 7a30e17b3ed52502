"""Broken slicing strategies, each with one fault a real author could make, and the check that must catch it.

Most are built on :class:`WindowLoop`, a slicing loop written by hand against
docs/plugins.md as a third party would write it (``sub_scene`` for each
window, keep a part, start the next window at its end, join): correct as it
stands -- it passes the whole suite -- and each mutant overrides one small
method with its fault.  :class:`RecedingLoop` is the same loop with windows
longer than their kept parts (each looks one slice ahead), where "the end of
the solved window" and "the end of the kept part" differ.  The loop writes the
per-window records of ``extra["slices"]`` by hand and reports a window without
a solution as the docs say (``error`` if it failed, else ``no_solution``,
naming it).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from modcore.backend import Status
from modcore.result import Result
from modcore.scene import ObstacleSpec, Scene
from modcore.slicing import (
    SlicingStrategy,
    WindowSolver,
    join_trajectories,
    slice_costs,
    split_transitions,
    sub_scene,
)
try:  # the layout by kind (issue 13)
    from modcore_plugins.strategies.sliced.receding import receding_schedule, sliced_schedule
    from modcore_plugins.strategies.sliced.uniform import UniformSlicing
except ModuleNotFoundError:  # the flat layout before it
    from modcore_plugins.receding import receding_schedule, sliced_schedule  # type: ignore[no-redef]
    from modcore_plugins.uniform import UniformSlicing  # type: ignore[no-redef]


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

    def record(self, part: Result, solved: int, kept: int) -> dict[str, Any]:
        """The ``extra["slices"]`` record of one window."""
        return {"transitions": kept, "window": solved, "status": part.status.value, "J_window": part.objective,
                "solve_seconds": part.solve_seconds, "mip_gap": part.mip_gap}

    def share(self, scene: Scene, result: Result, records: list[dict[str, Any]], solver: WindowSolver) -> None:
        """Add each slice's share of the full objective to its record."""
        lengths = [r["transitions"] for r in records]
        for record, cost in zip(records, slice_costs(scene, result, lengths, solver.robot_dynamics(scene))):
            record.update({"J": cost.objective, "J_r": cost.J_r, "J_o": cost.J_o})

    def finish(self, scene: Scene, parts: list[Result], windows: list[tuple[int, int]]) -> Result:
        """The joined result."""
        robot, controls, obstacles = join_trajectories(parts)
        return Result(scene.name, Status.FEASIBLE, parts[0].backend, parts[0].encoding,
                      {"lengths": [kept for _, kept in windows]}, scene.tau, sum(p.solve_seconds for p in parts),
                      robot=robot, controls=controls, obstacles=obstacles, robot_model=scene.robot.model,
                      message=f"{len(windows)} windows solved in turn")

    def none_found(self, scene: Scene, part: Result, index: int, windows: list[tuple[int, int]],
                   records: list[dict[str, Any]]) -> Result:
        """The result when window ``index`` (0-based) has no solution."""
        status = Status.ERROR if part.status is Status.ERROR else Status.NO_SOLUTION
        return Result(scene.name, status, part.backend, part.encoding, {"lengths": [k for _, k in windows]},
                      scene.tau, sum(r["solve_seconds"] for r in records), robot_model=scene.robot.model,
                      message=f"window {index + 1} of {len(windows)} ended {part.status.value}: {part.message}",
                      extra={"slices": records})

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices == 1:
            return solver.solve_window(scene, time_limit=solver.time_limit)
        windows = self.schedule(scene, slices)
        limit = self.window_limit(solver, len(windows))
        robot_state = solver.robot_dynamics(scene).initial_state(scene.robot)
        obstacle_states = np.array([o.start_state for o in scene.obstacles], float).reshape(-1, 3)
        parts, records = [], []
        for index, (solved, kept) in enumerate(windows):
            window = self.window_scene(scene, index, len(windows), solved + 1, robot_state, obstacle_states)
            part = solver.solve_window(window, time_limit=limit)
            records.append(self.record(part, solved, kept))
            if not part.has_solution:
                return self.none_found(scene, part, index, windows, records)
            kept_part = self.keep(part, kept)
            parts.append(kept_part)
            if index + 1 < len(windows):
                robot_state, obstacle_states = self.next_start(window, part, kept_part, kept)
        result = self.finish(scene, parts, windows)
        result.extra["slices"] = records
        result.recompute_costs(scene, solver.robot_dynamics(scene))
        self.share(scene, result, records, solver)
        return result


class RecedingLoop(WindowLoop):
    """The hand-written loop with receding windows: keep slice i, solve it with slice i + 1 (not a mutant)."""

    name = "hand_receding"
    description = "receding-horizon slicing written out by hand (the base of the broken slicings)"

    def schedule(self, scene: Scene, slices: int) -> list[tuple[int, int]]:
        return sliced_schedule(scene.horizon - 1, slices)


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


# ---- m windows (sliced strategies) and their records ----------------------------------------

class SolvesSmallScenesWholeSlicing(WindowLoop):
    """Solves a short scene (``T <= 20``) in one window whatever ``m`` ("slicing a small scene only costs epsilon").

    The answer is the exact optimum, so every epsilon and window check
    passes, but ``m = 2`` was asked for and one window was solved: the
    strategy does not do what it declares (``exact = False``: ``m`` windows
    joined).  Must fail ``check_joins_m_windows`` (no ``slicing["lengths"]``).
    """

    name = "broken_solves_small_scenes_whole"
    description = "broken on purpose: short scenes are solved in one window whatever m"
    must_fail = "check_joins_m_windows"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if scene.horizon <= 20:
            return solver.solve_window(scene, time_limit=solver.time_limit)
        return super().run(scene, slices, solver)


class CeilRecedingSlicing(RecedingLoop):
    """Receding windows of ``W = 2 C``, ``C = ceil((T-1)/m)``, the window that reaches the end kept whole.

    For ``T - 1 = 11`` and ``m = 2`` (``C = 6``, ``W = 11``) the first window
    already reaches the end: one whole-horizon window, the ``m = 2`` asked for
    never made (the fault ``receding`` had until issue 12).  Must fail
    ``check_joins_m_windows``.
    """

    name = "broken_ceil_receding"
    description = "broken on purpose: receding windows of twice ceil((T-1)/m), so fewer than m"
    must_fail = "check_joins_m_windows"

    def schedule(self, scene: Scene, slices: int) -> list[tuple[int, int]]:
        transitions = scene.horizon - 1
        commit = -(-transitions // slices)
        return receding_schedule(transitions, min(transitions, 2 * commit), commit)

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if len(self.schedule(scene, slices)) == 1:
            return solver.solve_window(scene, time_limit=solver.time_limit)
        return super().run(scene, slices, solver)


class RecordsWindowObjectiveSlicing(WindowLoop):
    """Records each slice's ``J``, ``J_r``, ``J_o`` as its window's own objective (goal-tracking term included).

    ``extra["slices"]`` should hold the slice's share of the full objective
    (``slice_costs``: the shares add up to ``J^s``); the window's own
    objective counts ``alpha_re |p_end - p_goal|^2`` of an intermediate end.
    Must fail ``check_slice_records``.
    """

    name = "broken_records_window_objective"
    description = "broken on purpose: slice records carry the windows' objectives, not their shares of J"
    must_fail = "check_slice_records"

    def record(self, part: Result, solved: int, kept: int) -> dict[str, Any]:
        return {**super().record(part, solved, kept), "J": part.objective, "J_r": part.J_r, "J_o": part.J_o}

    def share(self, scene: Scene, result: Result, records: list[dict[str, Any]], solver: WindowSolver) -> None:
        return None


class RecordsSolvedTransitionsSlicing(RecedingLoop):
    """Receding windows whose records say ``transitions`` = the solved window, not the kept part.

    A reader of ``extra["slices"]`` (or ``modcore solve``) then splits the
    trajectory at the wrong steps.  Must fail ``check_slice_records``.
    """

    name = "broken_records_solved_transitions"
    description = "broken on purpose: slice records count the solved transitions as kept"
    must_fail = "check_slice_records"

    def record(self, part: Result, solved: int, kept: int) -> dict[str, Any]:
        return {**super().record(part, solved, kept), "transitions": solved}

    def share(self, scene: Scene, result: Result, records: list[dict[str, Any]], solver: WindowSolver) -> None:
        lengths = result.slicing["lengths"]
        for record, cost in zip(records, slice_costs(scene, result, lengths, solver.robot_dynamics(scene))):
            record.update({"J": cost.objective, "J_r": cost.J_r, "J_o": cost.J_o})


class UniformDeclaredExactSlicing(UniformSlicing):
    """Uniform slicing declaring ``exact = True`` ("it is exact: m = 1 is the unsliced solve").

    ``exact`` promises ``J*`` for *every* ``m``; uniform slicing gives
    epsilon +0.6 on ``corridor_small`` at ``m = 2``.  Must fail
    ``check_exact_for_every_m``.
    """

    name = "broken_uniform_declared_exact"
    description = "broken on purpose: uniform slicing declared exact"
    exact = True
    must_fail = "check_exact_for_every_m"


# ---- a window without a solution -------------------------------------------------------------

class ErrorAsNoSolutionSlicing(WindowLoop):
    """Reports ``no_solution`` whenever a window has none, also when that window ended ``error``.

    ``error`` says something broke (a backend crash, a solution the verifier
    rejected); ``no_solution`` that the solve stopped with none found.  The
    user is told to wait longer instead of to look for the fault.  Must fail
    ``check_reports_no_solution``.
    """

    name = "broken_error_as_no_solution"
    description = "broken on purpose: a window that failed is reported as no solution found"
    must_fail = "check_reports_no_solution"

    def none_found(self, scene: Scene, part: Result, index: int, windows: list[tuple[int, int]],
                   records: list[dict[str, Any]]) -> Result:
        result = super().none_found(scene, part, index, windows, records)
        result.status = Status.NO_SOLUTION
        return result


class AssumesSolutionSlicing(WindowLoop):
    """Never asks whether a window has a solution ("each window is small, SCIP always finds one").

    On a window without one it slices ``None`` and raises TypeError: the user
    gets a traceback instead of ``no_solution``.  Must fail
    ``check_reports_no_solution``.
    """

    name = "broken_assumes_solution"
    description = "broken on purpose: crashes on a window without a solution"
    must_fail = "check_reports_no_solution"

    def none_found(self, scene: Scene, part: Result, index: int, windows: list[tuple[int, int]],
                   records: list[dict[str, Any]]) -> Result:
        kept = self.keep(part, windows[index][1])  # what the loop would do next: part.robot is None
        return kept


class HoldsLastStateSlicing(WindowLoop):
    """When a window finds none, returns the kept parts so far with the robot and obstacles held still to the end.

    "Never leave the user with nothing": a plan nobody solved for, reported
    ``feasible`` (it may even pass the verifier).  Must fail
    ``check_reports_no_solution``.
    """

    name = "broken_holds_last_state"
    description = "broken on purpose: a window without a solution is replaced by standing still"
    must_fail = "check_reports_no_solution"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        self._parts: list[Result] = []
        return super().run(scene, slices, solver)

    def keep(self, part: Result, kept: int) -> Result:
        kept_part = super().keep(part, kept)
        self._parts.append(kept_part)
        return kept_part

    def none_found(self, scene: Scene, part: Result, index: int, windows: list[tuple[int, int]],
                   records: list[dict[str, Any]]) -> Result:
        if not self._parts:
            return super().none_found(scene, part, index, windows, records)
        rest = sum(k for _, k in windows[index:])
        last = self._parts[-1]
        still = dataclasses.replace(
            last, robot=np.repeat(last.robot[-1:], rest + 1, axis=0),  # type: ignore[index]
            controls=np.zeros((rest, np.shape(last.controls)[1])),
            obstacles={n: np.repeat(v[-1:], rest + 1, axis=0) for n, v in (last.obstacles or {}).items()})
        result = self.finish(scene, self._parts + [still], windows[:index] + [(rest, rest)])
        result.message = f"window {index + 1} found none; the robot waits where window {index} left it"
        return result


class CountsWindowsFromZeroSlicing(WindowLoop):
    """Names the window without a solution by its 0-based index ("window 1" for the second).

    The message then points at the wrong window.  Must fail
    ``check_reports_no_solution``.
    """

    name = "broken_counts_windows_from_zero"
    description = "broken on purpose: the message names the window before the one that found none"
    must_fail = "check_reports_no_solution"

    def none_found(self, scene: Scene, part: Result, index: int, windows: list[tuple[int, int]],
                   records: list[dict[str, Any]]) -> Result:
        result = super().none_found(scene, part, index, windows, records)
        result.message = f"window {index} of {len(windows)} ended {part.status.value}: {part.message}"
        return result


# ---- what the result says ------------------------------------------------------------------

class ForgetsRobotModelSlicing(WindowLoop):
    """Builds the joined ``Result`` without ``robot_model`` (it defaults to None).

    A reader of the result file (``modcore verify``) then cannot tell which
    robot model the trajectory follows.  Must fail
    ``check_result_describes_the_solve``.
    """

    name = "broken_forgets_robot_model"
    description = "broken on purpose: the joined result has no robot model"
    must_fail = "check_result_describes_the_solve"

    def finish(self, scene: Scene, parts: list[Result], windows: list[tuple[int, int]]) -> Result:
        result = super().finish(scene, parts, windows)
        result.robot_model = None
        return result


# ---- the time limit, again -------------------------------------------------------------------

class DividesNoLimitSlicing(WindowLoop):
    """Shares the time limit as ``solver.time_limit / m`` without asking whether there is one.

    With no time limit (``solver.time_limit is None``) it raises TypeError.
    Must fail ``check_shares_time_limit``.
    """

    name = "broken_divides_no_limit"
    description = "broken on purpose: crashes when the solve has no time limit"
    must_fail = "check_shares_time_limit"

    def window_limit(self, solver: WindowSolver, count: int) -> float | None:
        return solver.time_limit / count  # type: ignore[operator]


class ReprovesOneSliceSlicing(WindowLoop):
    """With ``m = 1`` solves the scene, then again capped at its cost "to prove it", each with the whole limit.

    The second solve is given the whole limit when none is left: ``m = 1``
    may take twice the limit.  Must fail ``check_shares_time_limit``.
    """

    name = "broken_reproves_one_slice"
    description = "broken on purpose: m = 1 is solved twice, each with the whole time limit"
    must_fail = "check_shares_time_limit"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices > 1:
            return super().run(scene, slices, solver)
        first = solver.solve_window(scene, time_limit=solver.time_limit)
        if not first.has_solution:
            return first
        second = solver.solve_window(scene, time_limit=solver.time_limit, objective_cap=first.objective)
        better = second.has_solution and second.objective <= first.objective  # type: ignore[operator]
        return second if better else first


class OneSliceThroughLoopSlicing(WindowLoop):
    """Has no ``m = 1`` case: one window of the whole scene through the loop ("the loop handles it").

    Its answer is ``J*``, but the loop reports a join, ``feasible``, where
    the unsliced solve proved ``optimal``.  Must fail
    ``check_one_slice_equals_unsliced``.
    """

    name = "broken_one_slice_through_loop"
    description = "broken on purpose: m = 1 goes through the window loop and is reported feasible"
    must_fail = "check_one_slice_equals_unsliced"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices > 1:
            return super().run(scene, slices, solver)
        part = solver.solve_window(scene, time_limit=solver.time_limit)
        if not part.has_solution:
            return self.none_found(scene, part, 0, [(scene.horizon - 1, scene.horizon - 1)], [])
        return self.finish(scene, [part], [(scene.horizon - 1, scene.horizon - 1)])


class ObstaclesOneStepStaleSlicing(WindowLoop):
    """Starts the next window's robot at the kept end but its obstacles one step earlier (``[:, kept - 1]``).

    The obstacle arrays are indexed by their own count of states, off by
    one: an obstacle still moving on the kept part's last step starts the
    next window where it was a step before (on ``corridor_small`` with
    ``m = 5`` three obstacles do).  Must fail ``check_windows_continue``.
    """

    name = "broken_obstacles_one_step_stale"
    description = "broken on purpose: the next window's obstacles start a step before the kept end"
    must_fail = "check_windows_continue"

    def next_start(self, window: Scene, part: Result, kept_part: Result, kept: int) -> tuple[np.ndarray, np.ndarray]:
        return kept_part.robot[-1], part.obstacle_array(window)[:, kept - 1]  # type: ignore[index]


class MissingSolveSecondsSlicing(WindowLoop):
    """Returns its joined result with ``solve_seconds = None`` ("the planner times the solve anyway").

    A Result's ``solve_seconds`` is a number; outside the planner (a
    strategy that calls another, a benchmark) None breaks every sum.  Must
    fail ``check_result_describes_the_solve``.
    """

    name = "broken_missing_solve_seconds"
    description = "broken on purpose: the joined result has no solve_seconds"
    must_fail = "check_result_describes_the_solve"

    def finish(self, scene: Scene, parts: list[Result], windows: list[tuple[int, int]]) -> Result:
        result = super().finish(scene, parts, windows)
        result.solve_seconds = None  # type: ignore[assignment]
        return result
