"""Checks of a horizon-slicing strategy: its windows, its joined trajectory, ``m = 1`` exact, epsilon, time.

The strategy runs inside a :class:`~modcore.planner.Planner` with the
reference backend and encoding (SCIP, big-M), in a registry where it stands
under its own name, exactly as a user would run it -- except that the planner
is a :class:`RecordingPlanner`: every window the strategy solves through the
:class:`~modcore.slicing.WindowSolver` protocol is recorded (its scene, its
time limit, its trajectory), so that the checks can see where each window
started and what the joined trajectory is made of.  ``J*`` is the known
optimum of the reference problem (:mod:`modcore.testing.references`), and
``epsilon = (J^s - J*) / J*`` (spec section 1) is computed here and shown.
A strategy may report its own epsilon as ``result.extra["epsilon"]``; it must
then agree with the check's to :data:`EPSILON_TOLERANCE`.

What makes a window legal (:func:`check_windows_continue`): it starts either
from the scene's start (a solve of the whole scene, or the first window of a
pass, is always legal) or from a state an earlier window reached, which fixes
its first step in the scene's horizon; and the returned trajectory must be
made of windows' kept parts: it follows one window from its first step up to
the step where the next window starts, and so on to the end.  A strategy that
joins windows and an exact one (one window of the whole scene) both fit.

What ``m`` means depends on what the strategy declares
(:attr:`~modcore.slicing.SlicingStrategy.exact`): a *sliced* strategy joins
``m`` windows for ``m > 1`` (:func:`check_joins_m_windows`) and records each
(:func:`check_slice_records`); an *exact* one returns ``J*`` for every ``m``
(:func:`check_exact_for_every_m`).  Every strategy must report a scene with no
solution as such (:func:`check_reports_no_solution`; the recorder can also make
one window end ``error``, as a crash or a rejected solution would) and say
truthfully what it solved (:func:`check_result_describes_the_solve`).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modcore.backend import Status
from modcore.config import SolveConfig
from modcore.planner import Planner
from modcore.plugin import PluginRegistry
from modcore.progress import ProgressCallback
from modcore.result import Result
from modcore.scene import AXES, Scene, Weights
from modcore.slicing import slice_costs
from modcore.testing.harness import (
    REFERENCE_BACKEND,
    REFERENCE_ENCODING,
    Subject,
    cached,
    reference_plugin,
    registry_with,
    relative_error,
)
from modcore.testing.references import reference_problem
from modcore.testing.suite import Check, CheckFunction, make_check
from modcore.verify import verify

TIME_LIMIT = 120.0
"""Overall time limit of one sliced solve (SCIP proves each reference in under 5 s)."""
OPTIMUM_TOLERANCE = 1e-4
"""Relative slack of ``J^s >= J*`` and of ``m = 1`` against the unsliced solve (solver tolerance)."""
EPSILON_TOLERANCE = 1e-3
"""Largest difference allowed between a reported ``extra["epsilon"]`` and the check's."""
STATE_TOLERANCE = 1e-4
"""Largest difference (any component) at which two states are the same state.

A window's start may be its predecessor's state clipped into the bounds
(``modcore.slicing.sub_scene``: a solver may stop a hair outside); the faults
the continuity check looks for move a state by centimetres."""

SLICED_CASES = (("corridor_small", 2), ("corridor_small", 3), ("corridor_small", 5), ("double_integrator", 2),
                ("free_path", 10))
"""(problem, m) whose joined trajectories are verified; ``m = T - 1`` on the free path is one step a slice.

With ``m = 5`` on the corridor uniform slicing moves an obstacle on the last
kept step of three windows (the others' obstacles rest there): a window that
starts the obstacles a step early or late is seen."""
OPTIMUM_CASES = (("one_obstacle", 2), ("fig2_small", 2), ("corridor_small", 2), ("corridor_small", 3))
"""(problem, m) whose ``J^s`` is compared with ``J*``."""
WINDOW_CASES = tuple(dict.fromkeys(SLICED_CASES + OPTIMUM_CASES))
"""Every sliced case above: their windows are checked, and their epsilon bounded (the solves are shared)."""
EXACT_CASES = ("one_obstacle", "corridor_small")
"""Problems solved with ``m = 1`` and unsliced."""
TIME_LIMIT_CASES = (("corridor_small", 3, 3.0), ("corridor_small", 1, 2.0))
"""(problem, m, overall limit in seconds) of :func:`check_shares_time_limit` (padded windows)."""
NO_LIMIT_CASE = ("one_obstacle", 2)
"""(problem, m) solved with no time limit at all (``solver.time_limit is None``)."""
NO_SOLUTION_CASES = (("infeasible_walled_goal", 1), ("infeasible_walled_goal", 2))
"""(problem, m) with no solution: the scene has none, and with ``m = 2`` neither has its first window."""
ERROR_CASE = ("corridor_small", 2, 2)
"""(problem, m, window): the recorder makes that window end ``error`` (sliced strategies only)."""
NO_SOLUTION_STATUSES = (Status.NO_SOLUTION, Status.INFEASIBLE)
"""What a strategy may report for a scene that has no solution (``error`` says something broke)."""
INJECTED_ERROR = ("injected by the conformance suite: this window ended error, as when the backend fails or "
                  "the verifier rejects its solution")
"""The message of a window made to end ``error``."""
RECORD_KEYS = ("transitions", "window", "status", "solve_seconds", "J_window", "mip_gap")
"""Keys of every ``extra["slices"]`` record of a sliced strategy."""
SHARE_KEYS = ("J", "J_r", "J_o")
"""Keys a record has, too, when the joined result has a solution: the slice's share (``slice_costs``)."""
SHARE_TOLERANCE = 1e-6
"""Relative slack of a record's ``J``, ``J_r``, ``J_o`` against the suite's ``slice_costs``."""


def limit_slack(limit: float) -> float:
    """Seconds a window's limit may exceed what is left of the overall ``limit`` (model building, overruns)."""
    return 0.1 * limit + 0.5


def is_exact(subject: Subject) -> bool:
    """True when the strategy declares itself exact (``J*`` for every ``m``), not sliced."""
    return bool(getattr(subject.cls, "exact", False))


def slicing_checks(subject: Subject) -> list[Check]:
    """The checks of a slicing strategy: by what it declares (``exact``; the epsilon bound if ``epsilon_bounded``)."""
    functions: list[CheckFunction] = [check_one_slice_equals_unsliced, check_joined_trajectory_verified,
                                      check_windows_continue, check_windows_keep_the_scene]
    functions += [check_exact_for_every_m] if is_exact(subject) else [check_joins_m_windows, check_slice_records]
    functions.append(check_not_below_optimum)
    if getattr(subject.cls, "epsilon_bounded", True):
        functions.append(check_epsilon_within_bound)
    functions += [check_reports_no_solution, check_result_describes_the_solve, check_shares_time_limit]
    return [make_check(f, "slicing") for f in functions]


# ---- the recording window solver --------------------------------------------------

_WINDOW_SIGNATURE = inspect.signature(Planner.solve_window)


@dataclass(frozen=True)
class WindowCall:
    """One ``solve_window`` call the strategy made: what it asked for and what it got.

    ``time_limit`` is the limit it passed (None: the planner's overall one);
    ``began`` is the time since the strategy started, ``left`` what was then
    left of the overall limit (None without one).  The arrays are copies.
    """

    scene: Scene
    time_limit: float | None
    effective_limit: float | None
    options: dict[str, Any]
    began: float
    seconds: float
    left: float | None
    status: Status
    robot: np.ndarray | None
    obstacles: dict[str, np.ndarray] | None
    solve_seconds: float | None = None
    objective: float | None = None
    mip_gap: float | None = None
    backend: str | None = None
    encoding: str | None = None


class RecordingPlanner(Planner):
    """A planner that records every window the strategy solves (the strategy gets it as its WindowSolver).

    With ``pad = True`` every window returns only once it has used its whole
    time limit (sleeping, not computing): the strategy then meets the case in
    which each window needs all the time it is given, whatever this machine's
    speed.  Padding stops at the first window given more than was left.
    With ``fail_window = k`` the ``k``-th window (from 1) ends ``error``, its
    arrays dropped (:data:`INJECTED_ERROR`), as when the backend fails or the
    verifier rejects a window's solution.
    """

    def __init__(self, config: SolveConfig, registry: PluginRegistry, pad: bool = False,
                 fail_window: int | None = None) -> None:
        super().__init__(config, registry)
        self.pad = pad
        self.fail_window = fail_window
        self.windows: list[WindowCall] = []
        self.returned: Trajectories | None = None
        self.returned_seconds: Any = None
        self._began = time.perf_counter()
        self.strategy = _Returning(self.strategy, self)  # type: ignore[assignment]

    def solve(self, scene: Scene, on_progress: ProgressCallback | None = None) -> Result:
        """The planner's solve, with the record started afresh."""
        self.windows, self.returned = [], None
        self._began = time.perf_counter()
        return super().solve(scene, on_progress)

    def solve_window(self, scene: Scene, *args: Any, **kwargs: Any) -> Result:  # type: ignore[override]
        """The planner's ``solve_window``, recorded (and padded to its limit when asked)."""
        arguments = dict(_WINDOW_SIGNATURE.bind(self, scene, *args, **kwargs).arguments)
        for key in ("self", "scene"):
            arguments.pop(key, None)
        given = arguments.pop("time_limit", None)
        overall = self.config.time_limit
        effective = given if given is not None else overall
        began = time.perf_counter() - self._began
        left = None if overall is None else overall - began
        result = super().solve_window(scene, *args, **kwargs)
        if self.fail_window == len(self.windows) + 1:
            result = dataclasses.replace(result, status=Status.ERROR, message=INJECTED_ERROR, verification={})
            result.drop_solution()
        seconds = time.perf_counter() - self._began - began
        if self.pad and effective is not None and left is not None:
            if effective > left + limit_slack(overall):  # type: ignore[arg-type]
                self.pad = False
            else:
                time.sleep(max(0.0, effective - seconds))
                seconds = time.perf_counter() - self._began - began
        robot, obstacles = _copy_arrays(result)
        self.windows.append(WindowCall(scene, given, effective, arguments, began, seconds, left, result.status,
                                       robot, obstacles, result.solve_seconds, result.objective, result.mip_gap,
                                       result.backend, result.encoding))
        return result


Trajectories = tuple[np.ndarray, "dict[str, np.ndarray] | None"]
"""A copy of a result's robot and obstacle arrays."""


def _copy_arrays(result: Result) -> tuple[np.ndarray | None, dict[str, np.ndarray] | None]:
    """Copies of ``result``'s robot and obstacle arrays (None where it has none)."""
    robot = None if result.robot is None else np.array(result.robot, float)
    obstacles = None if result.obstacles is None else {n: np.array(v, float) for n, v in result.obstacles.items()}
    return robot, obstacles


class _Returning:
    """The strategy under test, keeping a copy of what it returns (before the planner verifies it)."""

    def __init__(self, strategy: Any, planner: RecordingPlanner) -> None:
        self._strategy, self._planner = strategy, planner

    def run(self, scene: Scene, slices: int, solver: Any) -> Result:
        """The strategy's ``run``; its result's arrays are copied to ``planner.returned``."""
        result = self._strategy.run(scene, slices, solver)
        robot, obstacles = _copy_arrays(result) if isinstance(result, Result) else (None, None)
        self._planner.returned = None if robot is None else (robot, obstacles)
        self._planner.returned_seconds = getattr(result, "solve_seconds", None)
        return result

    def __getattr__(self, name: str) -> Any:
        return getattr(self._strategy, name)


@dataclass
class SlicedRun:
    """A sliced solve of a reference problem: the result and the windows it was made of."""

    scene: Scene
    slices: int
    result: Result
    windows: list[WindowCall] = field(default_factory=list)
    seconds: float = 0.0
    returned: Trajectories | None = None
    """The arrays the strategy returned, before the planner verified them (and dropped them if rejected)."""
    returned_seconds: Any = None
    """The ``solve_seconds`` the strategy returned (the planner puts its own wall time in for a missing one)."""

    @property
    def label(self) -> str:
        """``problem, m = k``."""
        return f"{self.scene.name}, m = {self.slices}"


def planner_for(subject: Subject, slices: int, time_limit: float | None = TIME_LIMIT, pad: bool = False,
                fail_window: int | None = None) -> RecordingPlanner:
    """A recording planner running the strategy under test with SCIP and big-M."""
    reference_plugin("backend", REFERENCE_BACKEND)  # skips when SCIP is missing
    config = SolveConfig(backend=REFERENCE_BACKEND, encoding=REFERENCE_ENCODING, slicing=subject.name,
                         slices=slices, time_limit=time_limit, slicing_options=dict(subject.options))
    return RecordingPlanner(config, registry_with(subject), pad=pad, fail_window=fail_window)


def run_sliced(subject: Subject, problem: str, slices: int, time_limit: float | None = TIME_LIMIT,
               fail_window: int | None = None) -> SlicedRun:
    """Solve reference ``problem`` with ``slices`` slices, recording the windows (window ``fail_window`` fails)."""
    scene = reference_problem(problem).scene
    planner = planner_for(subject, slices, time_limit, fail_window=fail_window)
    start = time.perf_counter()
    result = planner.solve(scene)
    return SlicedRun(scene, slices, result, list(planner.windows), time.perf_counter() - start, planner.returned,
                     planner.returned_seconds)


def sliced(subject: Subject, problem: str, slices: int, time_limit: float | None = TIME_LIMIT,
           fail_window: int | None = None) -> SlicedRun:
    """The (cached) sliced solve of reference ``problem`` with ``slices`` slices."""
    return cached((subject.key(), "sliced", problem, slices, time_limit, fail_window),
                  lambda: run_sliced(subject, problem, slices, time_limit, fail_window))


def unsliced(problem: str) -> Result:
    """The (cached) unsliced solve of reference ``problem`` with SCIP and big-M (no strategy involved)."""
    reference_plugin("backend", REFERENCE_BACKEND)
    config = SolveConfig(backend=REFERENCE_BACKEND, encoding=REFERENCE_ENCODING, time_limit=TIME_LIMIT)
    scene = reference_problem(problem).scene
    return cached(("slicing", "unsliced", problem), lambda: Planner(config).solve_window(scene))


def _attempt(subject: Subject, problem: str, slices: int, time_limit: float | None = TIME_LIMIT,
             fail_window: int | None = None) -> SlicedRun | str:
    """The sliced run, or a one-line description of the exception the strategy raised."""
    try:
        return sliced(subject, problem, slices, time_limit, fail_window)
    except Exception as exc:  # noqa: BLE001 - a crash of the strategy fails this case, the others still run
        where = "" if fail_window is None else f" (window {fail_window} made to end error)"
        return f"{problem}, m = {slices}{where}: the strategy raised {type(exc).__name__}: {exc}"


def _describe(result: Result) -> str:
    j = "n/a" if result.objective is None else f"{result.objective:.10g}"
    return f"status {result.status.value}, J = {j}" + (f" ({result.message})" if result.message else "")


def _fmt(values: Any) -> str:
    """A state as ``(1.5, -0.15, 0)``."""
    return "(" + ", ".join(f"{float(v):.6g}" for v in np.ravel(values)) + ")"


# ---- m = 1, the joined trajectory, J^s >= J* --------------------------------------------

def _whole_window(run: SlicedRun) -> bool:
    """True when some window was the whole scene from its start."""
    dynamics = reference_plugin("dynamics", run.scene.robot.model)
    origin = _origin(run.scene, dynamics)
    return any(w.scene.horizon == run.scene.horizon and _close(_start(w, run.scene, dynamics), origin)
               for w in run.windows)


def check_one_slice_equals_unsliced(subject: Subject, problems: tuple[str, ...] = EXACT_CASES) -> str:
    """With ``m = 1`` it solves the whole horizon as one window and returns its optimum (= the unsliced solve, ``J*``).

    The status too is the unsliced solve's (``optimal``: SCIP proves these in seconds).
    """
    failures, notes = [], []
    for problem in problems:
        ref = reference_problem(problem)
        run = _attempt(subject, problem, 1)
        if isinstance(run, str):
            failures.append(run)
            continue
        one = run.result
        if not one.has_solution or one.objective is None:
            failures.append(f"{problem}, m = 1: {_describe(one)}; m = 1 is the unsliced problem and must be "
                            "solved exactly (call solver.solve_window(scene))")
            continue
        if not _whole_window(run):
            horizons = ", ".join(str(w.scene.horizon) for w in run.windows) or "none"
            failures.append(f"{problem}, m = 1: no window was the whole scene (T = {ref.scene.horizon}) from its "
                            f"start: the windows had {horizons} states (J = {one.objective:.8g}, J* = "
                            f"{ref.objective:.8g}); m = 1 is the exact, unsliced solve: one "
                            "solver.solve_window(scene) of the whole horizon")
            continue
        exact = unsliced(problem)
        for label, target in (("the unsliced solve", exact.objective), ("J*", ref.objective)):
            if target is not None and relative_error(one.objective, target) > OPTIMUM_TOLERANCE:
                failures.append(f"{problem}, m = 1: J = {one.objective:.10g} differs from {label} {target:.10g}; "
                                "with m = 1 a strategy must solve the whole horizon as one window")
        if one.status is not exact.status:
            failures.append(f"{problem}, m = 1: reported {one.status.value} (J = {one.objective:.8g}), the unsliced "
                            f"solve {exact.status.value}; m = 1 is the unsliced solve and says what it says: return "
                            "solver.solve_window(scene)'s result (a loop over one window reports a join, feasible)")
        notes.append(f"{problem} J = {one.objective:.8g} {one.status.value}")
    assert not failures, "; ".join(failures)
    assert notes, "no m = 1 case was checked"
    return "; ".join(notes)


def check_joined_trajectory_verified(subject: Subject, cases: tuple[tuple[str, int], ...] = SLICED_CASES) -> str:
    """The joined trajectory of ``m > 1`` slices has every step, is continuous and passes ``modcore.verify``."""
    failures, checked = [], []
    for problem, m in cases:
        scene = reference_problem(problem).scene
        run = _attempt(subject, problem, m)
        label = f"{problem}, m = {m}"
        if isinstance(run, str):
            failures.append(run)
            continue
        result = run.result
        if not result.has_solution:
            failures.append(f"{label}: {_describe(result)}; every slice of this small problem has a solution, "
                            "and the joined trajectory must keep T states (share the boundary state once)")
            continue
        dynamics = reference_plugin("dynamics", scene.robot.model)
        robot = np.asarray(result.robot)
        if robot.shape[0] != scene.horizon:
            failures.append(f"{label}: joined robot trajectory has {robot.shape[0]} states, the scene {scene.horizon}")
            continue
        report = verify(scene, result, dynamics)
        if not report.ok:
            failures.append(f"{label}: " + "; ".join(report.failures))
        lengths = result.slicing.get("lengths")
        if lengths is not None and sum(lengths) != scene.horizon - 1:
            failures.append(f"{label}: slice lengths {lengths} cover {sum(lengths)} transitions, not T - 1 = "
                            f"{scene.horizon - 1}")
        checked.append(f"{problem} m={m}")
    assert not failures, "; ".join(failures)
    assert checked, "no sliced case was checked"
    return ", ".join(checked) + " verified"


def check_not_below_optimum(subject: Subject, cases: tuple[tuple[str, int], ...] = OPTIMUM_CASES) -> str:
    """``J^s >= J*`` on the joined trajectory, never ``optimal`` above it; shows epsilon and checks a reported one.

    Stops at the first case that fails (its message lists what is wrong there).
    """
    notes = []
    for problem, m in cases:
        ref = reference_problem(problem)
        run = _attempt(subject, problem, m)
        label = f"{problem}, m = {m}"
        assert not isinstance(run, str), run
        result = run.result
        assert result.objective is not None, (f"{label}: {_describe(result)}; every slice of this small problem "
                                              "has a solution")
        J_star, J_s = float(ref.objective), float(result.objective)  # type: ignore[arg-type]
        epsilon = (J_s - J_star) / J_star
        failures = []
        if epsilon < -OPTIMUM_TOLERANCE:
            failures.append(f"J^s = {J_s:.10g} is below the optimum J* = {J_star:.10g}; the joined trajectory "
                            "must break a constraint (or its costs are not the full objective)")
        if result.status is Status.OPTIMAL and epsilon > OPTIMUM_TOLERANCE:
            failures.append(f"reported optimal with J^s = {J_s:.8g} > J* = {J_star:.8g} (epsilon = {epsilon:.3g}); "
                            "a sliced answer is feasible, not optimal: each window's proof covers its window only, "
                            "so report `feasible` unless the whole problem was proven")
        reported = result.extra.get("epsilon")
        if reported is not None and not abs(float(reported) - epsilon) <= EPSILON_TOLERANCE:
            failures.append(f"reports extra['epsilon'] = {float(reported):.6g}, but (J^s - J*) / J* = {epsilon:.6g} "
                            f"(J^s = {J_s:.8g}, J* = {J_star:.8g}); epsilon is relative to J*, with J^s the full "
                            "objective of the joined trajectory (tracking terms excluded)")
        assert not failures, f"{label}: " + "; ".join(failures)
        notes.append(f"{problem} m={m}: eps {epsilon:+.4f}" + ("" if reported is None else f" (reported {float(reported):+.4f})"))
    assert notes, "no case was compared with J*"
    return "; ".join(notes)


# ---- the windows ---------------------------------------------------------------------

CONTINUITY_RULE = ("each window must start where the previous window's kept part ended (the robot's whole state "
                   "and every obstacle's state) or from the scene's start, and the returned trajectory must be "
                   "the windows' kept parts joined")


def _origin(scene: Scene, dynamics: Any) -> tuple[np.ndarray, np.ndarray]:
    """The scene's start: robot state and obstacle states ``(n, 3)`` in scene order."""
    obstacles = np.array([o.start_state for o in scene.obstacles], float).reshape(len(scene.obstacles), 3)
    return np.asarray(dynamics.initial_state(scene.robot), float), obstacles


def _start(window: WindowCall, scene: Scene, dynamics: Any) -> tuple[np.ndarray, np.ndarray]:
    """Where ``window`` starts, obstacles in the scene's order (NaN for one the window lacks)."""
    by_name = {o.name: o.start_state for o in window.scene.obstacles}
    obstacles = np.array([by_name.get(n, (np.nan,) * 3) for n in scene.obstacle_names], float)
    try:
        robot = np.asarray(dynamics.initial_state(window.scene.robot), float)
    except Exception:  # noqa: BLE001 - a start state of the wrong length matches nothing
        robot = np.full(len(dynamics.state_names), np.nan)
    return robot, obstacles.reshape(len(scene.obstacles), 3)


def _states(robot: np.ndarray | None, obstacles: dict[str, np.ndarray] | None,
            scene: Scene) -> tuple[np.ndarray, np.ndarray] | None:
    """Robot ``(L, nx)`` and obstacles ``(n, L, 3)`` of a trajectory, obstacles in scene order (NaN if missing)."""
    if robot is None or np.ndim(robot) != 2:
        return None
    robot = np.asarray(robot, float)
    length = robot.shape[0]
    rows = []
    for name in scene.obstacle_names:
        states = None if obstacles is None else obstacles.get(name)
        states = np.asarray(states, float) if states is not None else None
        rows.append(states if states is not None and states.shape == (length, 3) else np.full((length, 3), np.nan))
    return robot, np.array(rows, float).reshape(len(scene.obstacles), length, 3)


def _at(states: tuple[np.ndarray, np.ndarray], step: int) -> tuple[np.ndarray, np.ndarray]:
    return states[0][step], states[1][:, step]


def _close(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    """The same robot state and the same obstacle states, to :data:`STATE_TOLERANCE`."""
    return all(np.shape(x) == np.shape(y) and (np.size(x) == 0 or bool(np.all(np.abs(x - y) <= STATE_TOLERANCE)))
               for x, y in zip(a, b))


@dataclass
class _Windows:
    """The recorded windows of a run, and the steps of the scene at which each may start (``offsets``)."""

    run: SlicedRun
    starts: list[tuple[np.ndarray, np.ndarray]]
    trajectories: list[tuple[np.ndarray, np.ndarray] | None]
    offsets: list[set[int]]
    failure: str | None


def _analyse(run: SlicedRun) -> _Windows:
    """Each window's possible first steps, and the first window whose start no rule allows.

    A window may start at step 0 (the scene's start) or at step ``o + j`` when
    its start is step ``j >= 1`` of an earlier window that may start at ``o``.
    """
    scene = run.scene
    dynamics = reference_plugin("dynamics", scene.robot.model)
    origin = _origin(scene, dynamics)
    starts = [_start(w, scene, dynamics) for w in run.windows]
    trajectories = [_states(w.robot, w.obstacles, scene) for w in run.windows]
    offsets: list[set[int]] = []
    failure = None
    for i, window in enumerate(run.windows):
        found = {0} if _close(starts[i], origin) else set()
        for k in range(i):
            states = trajectories[k]
            for j in range(1, 0 if states is None else states[0].shape[0]):
                if _close(starts[i], _at(states, j)):  # type: ignore[arg-type]
                    found |= {o + j for o in offsets[k]}
        offsets.append(found)
        if failure is not None:
            continue
        if not found:
            failure = _bad_start(i, run, starts, trajectories, origin)
        elif min(found) + window.scene.horizon > scene.horizon:
            first = min(found)
            failure = (f"window {i + 1} ({window.scene.horizon} states) starts at step {first}"
                       f"{_where(i, starts, trajectories)} and would end at step {first + window.scene.horizon - 1}, "
                       f"past the scene's last step {scene.horizon - 1}")
    return _Windows(run, starts, trajectories, offsets, failure)


def _where(i: int, starts: list[Any], trajectories: list[Any]) -> str:
    """`` (window k's step j)`` for the latest earlier window state that window ``i`` starts from."""
    for k in range(i - 1, -1, -1):
        states = trajectories[k]
        for j in range(states[0].shape[0] - 1 if states is not None else 0, 0, -1):
            if _close(starts[i], _at(states, j)):
                last = " (its last state, the end of the solved window)" if j == states[0].shape[0] - 1 else ""
                return f" (window {k + 1}'s step {j}{last})"
    return ""


def _bad_start(i: int, run: SlicedRun, starts: list[Any], trajectories: list[Any], origin: Any) -> str:
    """Why window ``i`` (0-based) starts nowhere legal, told against the last earlier window with a trajectory."""
    scene, start = run.scene, starts[i]
    head = f"window {i + 1} starts neither from the scene's start nor from a state an earlier window reached"
    earlier = [k for k in range(i) if trajectories[k] is not None]
    if not earlier:
        return f"{head}: its robot starts at {_fmt(start[0])}, the scene's start is {_fmt(origin[0])}"
    k = earlier[-1]
    states = trajectories[k]
    gaps = np.max(np.abs(states[0] - start[0]), axis=1) if states[0].shape[1:] == start[0].shape else None
    if gaps is None or np.all(np.isnan(gaps)):
        return f"{head}: its robot start {_fmt(start[0])} does not fit the robot model's state"
    reached = [j for j in range(1, len(gaps)) if gaps[j] <= STATE_TOLERANCE]
    if reached:
        j = reached[-1]
        names = scene.obstacle_names
        moved = [n for n, a, b in zip(names, states[1][:, j], start[1]) if not np.all(np.abs(a - b) <= STATE_TOLERANCE)]
        shown = ", ".join(f"{n} at {_fmt(start[1][names.index(n)])}, window {k + 1} left it at "
                          f"{_fmt(states[1][names.index(n), j])}" for n in moved[:3])
        reset = ("; they start where the scene starts them: the obstacles' displacements are lost between windows"
                 if np.all(np.abs(start[1] - origin[1]) <= STATE_TOLERANCE) else "")
        return (f"{head}: its robot starts at window {k + 1}'s step {j}, but the obstacles do not start where "
                f"window {k + 1} left them ({shown}){reset}")
    if gaps[0] <= STATE_TOLERANCE:
        return (f"{head}: its robot starts where window {k + 1} started (window {k + 1}'s step 0, "
                f"{_fmt(start[0])}), not where window {k + 1}'s kept part ended")
    j = int(np.nanargmin(gaps))
    return (f"{head}: its robot starts at {_fmt(start[0])}; window {k + 1}'s nearest state is its step {j} "
            f"{_fmt(states[0][j])} (off by {gaps[j]:.3g}), its last {_fmt(states[0][-1])}")


def _coverage(windows: _Windows, returned: Trajectories) -> str | None:
    """None when the returned trajectory is made of windows' kept parts; else where and why it is not."""
    scene = windows.run.scene
    joined = _states(returned[0], returned[1], scene)
    T = scene.horizon
    if joined is None or joined[0].shape[0] != T:
        length = "no" if joined is None else joined[0].shape[0]
        return f"the returned trajectory has {length} states, the scene {T}"
    piece: dict[int, tuple[int, int]] = {}  # step -> (window, its first step) of a kept part ending there
    for t in range(T - 1):
        if t and t not in piece:
            continue
        for i, states in enumerate(windows.trajectories):
            if states is None or t not in windows.offsets[i] or not _close(_at(joined, t), _at(states, 0)):
                continue
            for step in range(1, min(states[0].shape[0], T - t)):
                if not _close(_at(joined, t + step), _at(states, step)):
                    break
                piece.setdefault(t + step, (i, t))
    return None if T - 1 in piece else _stall(windows, joined, piece)


def _stall(windows: _Windows, joined: Any, piece: dict[int, tuple[int, int]]) -> str:
    """Where the returned trajectory stops being windows' kept parts, and what the windows did there."""
    if not piece:
        return ("the returned trajectory is no window's from its first step on (its step 1 is "
                f"{_fmt(joined[0][1])}; the windows that start at the scene's start have other states there)")
    last = max(piece)
    i, first = piece[last]
    head = (f"the returned trajectory is the windows' kept parts only up to step {last} (window {i + 1} from "
            f"step {first})")
    starting = [k for k, offsets in enumerate(windows.offsets) if last in offsets and k != i]
    if starting:
        k = starting[0]
        return (f"{head}; window {k + 1} starts there, but the trajectory's step {last + 1} "
                f"{_fmt(joined[0][last + 1])} is not window {k + 1}'s next state")
    if i + 1 >= len(windows.offsets):
        return f"{head}; no window starts at step {last} and none was solved after window {i + 1}"
    at = sorted(windows.offsets[i + 1])
    where = "the scene's start (step 0)" if at == [0] else "step " + ", ".join(map(str, at))
    return f"{head}; no window starts at step {last}: window {i + 2} starts at {where}"


def check_windows_continue(subject: Subject, cases: tuple[tuple[str, int], ...] = WINDOW_CASES) -> str:
    """Each window starts where the previous kept part ended (robot and obstacles); the result is their kept parts.

    Stops at the first case that fails (its message says what it saw).
    """
    notes = []
    for problem, m in cases:
        run = _attempt(subject, problem, m)
        assert not isinstance(run, str), run
        assert run.windows, (f"{run.label}: the strategy solved no window; it must solve through "
                             "solver.solve_window (the planner), which builds, solves and verifies each window")
        windows = _analyse(run)
        assert windows.failure is None, f"{run.label}: {windows.failure}; {CONTINUITY_RULE}"
        assert run.returned is not None, (f"{run.label}: the strategy returned no trajectory ({_describe(run.result)}); "
                                          "every window of this small problem has a solution")
        stall = _coverage(windows, run.returned)
        assert stall is None, f"{run.label}: {stall}; {CONTINUITY_RULE}"
        notes.append(f"{problem} m={m}: {len(run.windows)} window{'' if len(run.windows) == 1 else 's'}")
    assert notes, "no sliced case was checked"
    return "; ".join(notes) + " continue"


def _interval(values: Any) -> tuple[float, float]:
    return (float(values[0]), float(values[1]))


def _box(bounds: Any) -> dict[str, tuple[float, float]]:
    return {axis: _interval(v) for axis, v in dict(bounds or {}).items()}


def _same(a: Any, b: Any) -> bool:
    """Equal numbers (to 1e-9 relative), tuples and boxes of them, or equal other values."""
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return bool(a == b)


def scene_changes(scene: Scene, window: Scene) -> list[str]:
    """What ``window`` changes of ``scene`` besides the horizon and the start states (empty: nothing)."""
    changes = []
    if not 2 <= window.horizon <= scene.horizon:
        changes.append(f"horizon {window.horizon} (the scene's is {scene.horizon})")
    if not _same(window.tau, scene.tau):
        changes.append(f"tau = {window.tau:g} (the scene's {scene.tau:g})")
    for f in dataclasses.fields(Weights):
        a, b = getattr(window.weights, f.name), getattr(scene.weights, f.name)
        if not _same(a, b):
            changes.append(f"weights.{f.name} = {a:g} (the scene's {b:g})")
    robot, original = window.robot, scene.robot
    for key in ("model", "radius", "u_max", "v_max"):
        if not _same(getattr(robot, key), getattr(original, key)):
            changes.append(f"robot.{key} = {getattr(robot, key)!r} (the scene's {getattr(original, key)!r})")
    if not _same(_interval(robot.goal), _interval(original.goal)):
        changes.append(f"robot.goal = {_fmt(robot.goal)} (the scene's {_fmt(original.goal)})")
    if not _same(_box(robot.bounds), _box(original.bounds)):
        changes.append(f"robot.bounds = {_box(robot.bounds)} (the scene's {_box(original.bounds)})")
    names, expected = [o.name for o in window.obstacles], scene.obstacle_names
    if names != expected:
        changes.append(f"obstacles {names} (the scene's {expected}, in this order)")
        return changes
    for obstacle, spec in zip(window.obstacles, scene.obstacles):
        for key in ("radius", "weight"):
            if not _same(getattr(obstacle, key), getattr(spec, key)):
                changes.append(f"obstacle {spec.name}: {key} = {getattr(obstacle, key)!r} (the scene's "
                               f"{getattr(spec, key)!r})")
        speeds = {axis: (_interval(obstacle.velocity_bound(axis)), _interval(spec.velocity_bound(axis)))
                  for axis in AXES}
        speeds = {axis: pair for axis, pair in speeds.items() if not _same(*pair)}
        if speeds:
            changes.append(f"obstacle {spec.name}: velocity bounds "
                           + ", ".join(f"{axis} {_fmt(a)}" for axis, (a, _) in speeds.items()) + " (the scene's "
                           + ", ".join(f"{axis} {_fmt(b)}" for axis, (_, b) in speeds.items()) + ")")
        if not _same(_box(obstacle.bounds), _box(spec.bounds)):
            changes.append(f"obstacle {spec.name}: bounds {_box(obstacle.bounds)} (the scene's {_box(spec.bounds)})")
    return changes


def check_windows_keep_the_scene(subject: Subject, cases: tuple[tuple[str, int], ...] = WINDOW_CASES) -> str:
    """Each window is the scene with only its horizon and start states changed (weights, goal, obstacles kept).

    Stops at the first window that changes something (its message lists every change).
    """
    count = 0
    for problem, m in cases:
        run = _attempt(subject, problem, m)
        assert not isinstance(run, str), run
        assert run.windows, f"{run.label}: the strategy solved no window (it must solve through solver.solve_window)"
        for i, window in enumerate(run.windows):
            changes = scene_changes(run.scene, window.scene)
            count += 1
            hint = (" (the goal-tracking term alpha_r alpha_re |p_end - p_goal|^2 belongs on every window but the "
                    "last, and the goal term on the last: spec section 1)"
                    if any("alpha_re" in c or "goal" in c for c in changes) else "")
            assert not changes, (f"{run.label}, window {i + 1} of {len(run.windows)}: {'; '.join(changes)}{hint}; a "
                                 "window may change only the horizon and the start states (robot start and "
                                 "start_state, obstacle positions and theta): build it with modcore.slicing.sub_scene")
    assert count, "no window was checked"
    return f"{count} windows of {len(cases)} cases keep the scene"


# ---- m windows and their records (sliced strategies); J* for every m (exact ones) ----------

def _lengths_problem(lengths: Any, m: int, transitions: int) -> str | None:
    """None when ``lengths`` is ``m`` positive integers summing to ``transitions``; else what is wrong."""
    if not isinstance(lengths, (list, tuple)):
        return ("has no list slicing['lengths']" if lengths is None
                else f"has slicing['lengths'] = {lengths!r}, not a list")
    if not all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in lengths):
        return f"has slicing['lengths'] = {list(lengths)}, not positive whole numbers of transitions"
    if len(lengths) != m or sum(lengths) != transitions:
        return (f"has slicing['lengths'] = {list(lengths)}: {len(lengths)} kept parts covering {sum(lengths)} "
                f"transitions, not m = {m} covering T - 1 = {transitions}")
    return None


def _pieces(run: SlicedRun, windows: _Windows, lengths: list[int]) -> tuple[list[int], str | None]:
    """For kept part ``i`` (``lengths[i]`` transitions from step ``b_i``), the window it follows; or why none.

    The window must start at step ``b_i`` (as :func:`_analyse` places it) and
    have the returned trajectory's states from ``b_i`` to ``b_{i+1}``; the last
    such window is taken.
    """
    assert run.returned is not None
    joined = _states(run.returned[0], run.returned[1], run.scene)
    found: list[int] = []
    begin = 0
    for i, length in enumerate(lengths):
        candidates = []
        for k, states in enumerate(windows.trajectories):
            if (states is None or begin not in windows.offsets[k] or joined is None
                    or states[0].shape[0] < length + 1 or joined[0].shape[0] < begin + length + 1):
                continue
            if all(_close(_at(joined, begin + step), _at(states, step)) for step in range(length + 1)):
                candidates.append(k)
        if not candidates:
            starting = [k + 1 for k, offsets in enumerate(windows.offsets) if begin in offsets]
            seen = ("no window starts there" if not starting else
                    f"window{'s' if len(starting) > 1 else ''} {', '.join(map(str, starting))} start"
                    f"{'' if len(starting) > 1 else 's'} there but the returned trajectory leaves "
                    f"{'them' if len(starting) > 1 else 'it'} before step {begin + length}")
            return found, (f"kept part {i + 1} of {len(lengths)} (steps {begin} to {begin + length}, by "
                           f"slicing['lengths'] = {lengths}) is no window's: {seen}; {len(run.windows)} window"
                           f"{'' if len(run.windows) == 1 else 's'} solved")
        found.append(candidates[-1])
        begin += length
    return found, None


def _joined_parts(run: SlicedRun) -> tuple[list[int], list[int]]:
    """``slicing["lengths"]`` and the window each kept part follows; AssertionError naming what is wrong."""
    lengths = run.result.slicing.get("lengths")
    transitions = run.scene.horizon - 1
    problem = _lengths_problem(lengths, run.slices, transitions)
    hint = ("a sliced strategy (exact = False) makes m windows for m > 1 and reports their kept transitions in "
            "slicing['lengths'], m entries summing to T - 1 (a strategy that solves the whole horizon whatever m "
            "declares exact = True, and must then return J*)")
    assert problem is None, (f"{run.label}: the result {problem} ({len(run.windows)} window"
                             f"{'' if len(run.windows) == 1 else 's'} solved, of "
                             f"{', '.join(str(w.scene.horizon) for w in run.windows) or 'no'} states); {hint}")
    assert run.returned is not None, (f"{run.label}: the strategy returned no trajectory ({_describe(run.result)}); "
                                      "every window of this small problem has a solution")
    pieces, failure = _pieces(run, _analyse(run), list(lengths))  # type: ignore[arg-type]
    assert failure is None, f"{run.label}: {failure}; {hint}, each kept part a window's first steps"
    return list(lengths), pieces  # type: ignore[arg-type]


def check_joins_m_windows(subject: Subject, cases: tuple[tuple[str, int], ...] = WINDOW_CASES) -> str:
    """For ``m > 1`` the answer is ``m`` windows' kept parts joined, as ``slicing["lengths"]`` says (if not ``exact``).

    ``slicing["lengths"]`` has ``m`` positive entries summing to ``T - 1``,
    and kept part ``i`` is the first ``lengths[i]`` transitions of a window
    that starts where part ``i - 1`` ended.  Stops at the first case that fails.
    """
    notes = []
    for problem, m in cases:
        run = _attempt(subject, problem, m)
        assert not isinstance(run, str), run
        lengths, pieces = _joined_parts(run)
        solved = [run.windows[k].scene.horizon - 1 for k in pieces]
        notes.append(f"{problem} m={m}: kept {lengths}" + ("" if solved == lengths else f" of {solved}"))
    assert notes, "no sliced case was checked"
    return "; ".join(notes)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _agrees(value: Any, expected: float | None, rel: float = 1e-9) -> bool:
    """``value`` equals ``expected`` (a number, to ``rel``; or both None)."""
    if expected is None or value is None:
        return value is None and expected is None
    return _number(value) and math.isclose(float(value), float(expected), rel_tol=rel, abs_tol=1e-9)


def _record_problems(record: Any, window: WindowCall, kept: int | None) -> list[str]:
    """What is wrong with one ``extra["slices"]`` record of ``window`` (``kept``: its kept transitions, if known)."""
    if not isinstance(record, dict):
        return [f"is {type(record).__name__}, not a dict"]
    missing = [k for k in RECORD_KEYS if k not in record]
    if missing:
        return [f"lacks {', '.join(missing)} (has {', '.join(map(str, record)) or 'nothing'})"]
    problems = []
    solved = window.scene.horizon - 1
    if kept is not None and record["transitions"] != kept:
        problems.append(f"transitions = {record['transitions']!r}, but the window's kept part has {kept}")
    elif kept is None and not (isinstance(record["transitions"], int) and 0 < record["transitions"] <= solved):
        problems.append(f"transitions = {record['transitions']!r}, not the kept part of a window of {solved}")
    if record["window"] != solved:
        problems.append(f"window = {record['window']!r}, but the window solved {solved} transitions")
    if record["status"] != window.status.value:
        problems.append(f"status = {record['status']!r}, but the window ended {window.status.value}")
    seconds = record["solve_seconds"]
    if not (_number(seconds) and (window.solve_seconds or 0.0) - 1e-6 <= seconds <= window.seconds + 0.1):
        problems.append(f"solve_seconds = {seconds!r}, but the window's solve took {window.solve_seconds!r} s "
                        f"({window.seconds:.3g} s with building)")
    if not _agrees(record["J_window"], window.objective):
        problems.append(f"J_window = {record['J_window']!r}, but the window's objective is {window.objective!r}")
    if not _agrees(record["mip_gap"], window.mip_gap):
        problems.append(f"mip_gap = {record['mip_gap']!r}, but the window's is {window.mip_gap!r}")
    return problems


def _records(run: SlicedRun) -> list[Any]:
    records = run.result.extra.get("slices") if isinstance(run.result.extra, dict) else None
    assert isinstance(records, list), (f"{run.label}: extra['slices'] is {records!r}, not a list of one record per "
                                       "window (modcore solve prints them); " + RECORDS_RULE)
    return records


RECORDS_RULE = ("a sliced strategy records every window in extra['slices'] (as modcore.slicing.solve_in_windows "
                "does): transitions (kept), window (solved), status, solve_seconds, J_window and mip_gap of the "
                "window's solve, and, with a solution, J, J_r, J_o, the slice's share of the full objective "
                "(modcore.slicing.slice_costs)")


def check_slice_records(subject: Subject, cases: tuple[tuple[str, int], ...] = WINDOW_CASES,
                        failing: tuple[tuple[str, int], ...] = NO_SOLUTION_CASES[1:],
                        error_case: tuple[str, int, int] = ERROR_CASE) -> str:
    """``extra["slices"]`` records each window: kept and solved steps, its solve, its share of ``J`` (if not ``exact``).

    With a solution: one record per kept part, in order, agreeing with the
    window it follows and with the suite's ``slice_costs``; with none: one per
    window solved, the last the window that found none.  Stops at the first
    case that fails.
    """
    count = 0
    for problem, m in cases:
        run = _attempt(subject, problem, m)
        assert not isinstance(run, str), run
        lengths, pieces = _joined_parts(run)
        records = _records(run)
        assert len(records) == len(lengths), (f"{run.label}: extra['slices'] has {len(records)} records for "
                                              f"{len(lengths)} kept parts; {RECORDS_RULE}")
        assert run.result.has_solution, f"{run.label}: {_describe(run.result)}; every window here has a solution"
        dynamics = reference_plugin("dynamics", run.scene.robot.model)
        shares = slice_costs(run.scene, run.result, lengths, dynamics)
        for i, (record, k, share) in enumerate(zip(records, pieces, shares)):
            problems = _record_problems(record, run.windows[k], lengths[i])
            if not problems:
                for key, value in zip(SHARE_KEYS, (share.objective, share.J_r, share.J_o)):
                    if not _agrees(record.get(key), value, SHARE_TOLERANCE):
                        problems.append(f"{key} = {record.get(key)!r}, but the slice's share of the joined "
                                        f"trajectory's {key} is {value:.8g}")
            assert not problems, (f"{run.label}: extra['slices'][{i}] (kept part {i + 1}, window {k + 1}) "
                                  + "; ".join(problems) + f"; {RECORDS_RULE}")
            count += 1
    for problem, m, fail in [(p, n, None) for p, n in failing] + [error_case]:
        run = _attempt(subject, problem, m, fail_window=fail)
        assert not isinstance(run, str), run
        label = run.label + ("" if fail is None else f" (window {fail} made to end error)")
        records = _records(run)
        assert len(records) == len(run.windows), (f"{label}: {_describe(run.result)}, with {len(records)} records in "
                                                  f"extra['slices'] for {len(run.windows)} windows solved; with no "
                                                  f"solution the records end with the window that found none; "
                                                  f"{RECORDS_RULE}")
        for i, (record, window) in enumerate(zip(records, run.windows)):
            problems = _record_problems(record, window, None)
            assert not problems, f"{label}: extra['slices'][{i}] " + "; ".join(problems) + f"; {RECORDS_RULE}"
            count += 1
    assert count, "no record was checked"
    return f"{count} records of {len(cases) + len(failing) + 1} cases agree with their windows"


def check_exact_for_every_m(subject: Subject, cases: tuple[tuple[str, int], ...] = WINDOW_CASES) -> str:
    """An ``exact`` strategy returns the optimum ``J*`` (to 1e-4) for every ``m``: ``m`` only tunes how.

    Stops at the first case that fails.
    """
    notes = []
    for problem, m in cases:
        ref = reference_problem(problem)
        run = _attempt(subject, problem, m)
        assert not isinstance(run, str), run
        result = run.result
        assert result.objective is not None and ref.objective is not None, (
            f"{run.label}: {_describe(result)}; an exact strategy (exact = True) returns J* = {ref.objective:.10g} "
            "for every m, and this small problem is proven in seconds")
        error = relative_error(float(result.objective), ref.objective)
        assert error <= OPTIMUM_TOLERANCE, (
            f"{run.label}: J = {result.objective:.10g}, but J* = {ref.objective:.10g} (epsilon = "
            f"{(result.objective - ref.objective) / ref.objective:+.4g}, {_describe(result)}); the strategy declares "
            "exact = True, which promises J* for every m (m tunes only the incumbent pass); a strategy that returns "
            "m windows joined is sliced: declare exact = False")
        notes.append(f"{problem} m={m}: J* {result.status.value}")
    assert notes, "no case was compared with J*"
    return "; ".join(notes)


# ---- epsilon and the time limit --------------------------------------------------------

def check_epsilon_within_bound(subject: Subject, cases: tuple[tuple[str, int], ...] = WINDOW_CASES) -> str:
    """``epsilon = (J^s - J*) / J* < m``, the paper's observed bound, on every reference case (if ``epsilon_bounded``).

    Stops at the first case that fails.
    """
    notes = []
    for problem, m in cases:
        ref = reference_problem(problem)
        run = _attempt(subject, problem, m)
        assert not isinstance(run, str), run
        result = run.result
        assert result.objective is not None and ref.objective is not None, (
            f"{run.label}: {_describe(result)}; every slice of this small problem has a solution")
        epsilon = (float(result.objective) - ref.objective) / ref.objective
        if not epsilon < m:
            seen = sorted({c for w in run.windows for c in scene_changes(run.scene, w.scene)
                           if "alpha_re" in c or "goal" in c})
            cause = (f"its windows have {', '.join(seen)}: a window without the goal-tracking term "
                     "alpha_r alpha_re |p_end - p_goal|^2 has no reason to move towards the goal, and the last "
                     "cannot make up the distance" if seen else
                     "its windows keep the scene's weights and goal, so look at where each window ends (the "
                     "goal-tracking term should pull it towards the goal) and at what is kept of it")
            raise AssertionError(f"{run.label}: epsilon = {epsilon:.4g} is not below m = {m} (J^s = "
                                 f"{result.objective:.8g}, J* = {ref.objective:.8g}); {cause}; a strategy that does "
                                 "not promise epsilon < m declares epsilon_bounded = False")
        notes.append(f"{problem} m={m}: eps {epsilon:+.3f}")
    assert notes, "no case was compared with J*"
    return "; ".join(notes)


# ---- no solution, and what the result says ----------------------------------------------

def _failed_window(run: SlicedRun) -> int | None:
    """The number (from 1) of the first window without a solution, if any."""
    return next((i + 1 for i, w in enumerate(run.windows) if w.robot is None), None)


def _no_solution_problems(run: SlicedRun, expected: tuple[Status, ...], sliced: bool) -> list[str]:
    """What is wrong with a run that must end without a solution in one of ``expected``."""
    result, problems = run.result, []
    if result.status not in expected:
        status = getattr(result.status, "value", result.status)
        if result.status in (Status.OPTIMAL, Status.FEASIBLE):
            why = "a plan was made up"
        elif Status.ERROR in expected:
            why = ("a window ended error: report error (something broke), not no_solution (stopped with none "
                   "found), so that the user looks for the fault")
        else:
            why = "error says something broke, but nothing did: the scene has no solution to find"
        problems.append(f"reported {status}, not {' or '.join(s.value for s in expected)} ({why})")
    arrays = [n for n in ("robot", "controls", "obstacles") if getattr(result, n) is not None]
    if arrays:
        problems.append(f"returned {', '.join(arrays)} (a partial or made-up plan): with no solution the arrays are "
                        "absent (spec section 3)")
    message = result.message
    failed = _failed_window(run)
    if not isinstance(message, str) or not message.strip():
        problems.append(f"gave no message (message = {message!r}): say which window found none and how it ended")
    elif sliced and run.slices > 1 and failed is not None and not re.search(rf"\bwindow {failed}\b", message):
        problems.append(f"its message {message!r} does not name the window that found none, window {failed} "
                        f"(as 'window {failed} of ...', counted from 1)")
    return problems


def check_reports_no_solution(subject: Subject, cases: tuple[tuple[str, int], ...] = NO_SOLUTION_CASES,
                              error_case: tuple[str, int, int] = ERROR_CASE) -> str:
    """A window without a solution gives a result without one: ``no_solution``/``infeasible`` (``error`` if it failed).

    On a scene with no solution (its first window has none): ``no_solution``
    or ``infeasible``, no arrays, a message (naming the window, for a sliced
    strategy with ``m > 1``).  A sliced strategy whose window 2 ends ``error``
    (made so by the recorder): ``error``, no arrays, a message naming window 2.
    Never a crash, never a made-up plan.
    """
    notes, failures = [], []
    runs: list[tuple[str, int, int | None, tuple[Status, ...]]] = [
        (problem, m, None, NO_SOLUTION_STATUSES) for problem, m in cases]
    if not is_exact(subject):
        runs.append((error_case[0], error_case[1], error_case[2], (Status.ERROR,)))
    for problem, m, fail, expected in runs:
        run = _attempt(subject, problem, m, fail_window=fail)
        if isinstance(run, str):
            failures.append(f"{run}; a window without a solution must give a result without one, not a crash")
            continue
        label = run.label + ("" if fail is None else f" (window {fail} made to end error)")
        assert run.windows, f"{label}: the strategy solved no window (it must solve through solver.solve_window)"
        problems = _no_solution_problems(run, expected, not is_exact(subject))
        if problems:
            failures.append(f"{label}: " + "; ".join(problems))
            continue
        notes.append(f"{problem} m={m}{'' if fail is None else f' window {fail} error'}: {run.result.status.value}")
    assert not failures, "; ".join(failures)
    assert notes, "no case without a solution was checked"
    return "; ".join(notes)


def _description_problems(run: SlicedRun) -> list[str]:
    """What the result says wrongly of the solve: scene, backend, encoding, tau, robot model, message, dicts."""
    result, scene, problems = run.result, run.scene, []
    if result.scene != scene.name:
        problems.append(f"scene = {result.scene!r}, not the scene's name {scene.name!r}")
    if not isinstance(result.status, Status):
        problems.append(f"status = {result.status!r}, not a modcore.backend.Status")
    for key, configured in (("backend", REFERENCE_BACKEND), ("encoding", REFERENCE_ENCODING)):
        used = {getattr(w, key) for w in run.windows} | {configured}
        if getattr(result, key) not in used:
            problems.append(f"{key} = {getattr(result, key)!r}, but the windows were solved with "
                            f"{', '.join(sorted(map(str, used)))}")
    if not (_number(result.tau) and math.isclose(result.tau, scene.tau)):
        problems.append(f"tau = {result.tau!r}, not the scene's {scene.tau:g}")
    if result.robot_model != scene.robot.model:
        problems.append(f"robot_model = {result.robot_model!r}, not the scene's {scene.robot.model!r}")
    if not isinstance(result.message, str) or (not result.message.strip() and run.slices > 1):
        problems.append(f"message = {result.message!r}: say what was solved (e.g. '2 slices solved in turn')")
    for key in ("slicing", "extra"):
        if not isinstance(getattr(result, key), dict):
            problems.append(f"{key} = {getattr(result, key)!r}, not a dict")
    if not (_number(run.returned_seconds) and run.returned_seconds >= 0):
        problems.append(f"solve_seconds = {run.returned_seconds!r} as the strategy returned it (the planner put in "
                        "its own wall time): a Result's solve_seconds is a number of seconds, e.g. the windows' sum")
    return problems


def check_result_describes_the_solve(subject: Subject, cases: tuple[tuple[str, int], ...] = WINDOW_CASES,
                                     exact: tuple[str, ...] = EXACT_CASES,
                                     failing: tuple[tuple[str, int], ...] = NO_SOLUTION_CASES) -> str:
    """The result names the scene, the backend and encoding that solved it, ``tau``, the robot model, with a message.

    On every sliced, ``m = 1`` and no-solution case: ``scene`` is the
    scene's name, ``backend``/``encoding`` those of the windows (SCIP, big-M),
    ``tau`` and ``robot_model`` the scene's, ``message`` a string (not empty
    for ``m > 1``), ``slicing`` and ``extra`` dicts.  Stops at the first case
    that fails.
    """
    count = 0
    for problem, m in tuple(cases) + tuple((p, 1) for p in exact) + tuple(failing):
        run = _attempt(subject, problem, m)
        assert not isinstance(run, str), run
        problems = _description_problems(run)
        assert not problems, (f"{run.label} ({_describe(run.result)}): the result has " + "; ".join(problems)
                              + "; a strategy's result describes the solve (build it as "
                              "modcore.slicing.solve_in_windows does, from the scene and the windows' results)")
        count += 1
    assert count, "no result was checked"
    return f"{count} results name the scene, scip, bigm, tau and the robot model"


def _limit_case(subject: Subject, problem: str, m: int, limit: float) -> str:
    """One padded solve with an overall ``limit``: the note; AssertionError naming the first window given too much."""
    scene = reference_problem(problem).scene
    planner = planner_for(subject, m, time_limit=limit, pad=True)
    start = time.perf_counter()
    result = planner.solve(scene)
    wall = time.perf_counter() - start
    windows, slack = planner.windows, limit_slack(limit)
    assert windows, f"{problem}, m = {m}: the strategy solved no window (it must solve through solver.solve_window)"
    failures = []
    for i, w in enumerate(windows):
        if w.effective_limit is not None and w.left is not None and w.effective_limit > w.left + slack:
            given = ("no time_limit (so the overall one)" if w.time_limit is None
                     else f"time_limit = {w.time_limit:.3g} s")
            failures.append(f"{problem}, m = {m}: window {i + 1} of {len(windows)} solved was given {given} when "
                            f"{max(0.0, w.left):.3g} s of the overall {limit:g} s were left (after {w.began:.3g} s); "
                            "share the overall limit among the windows (e.g. time_limit / m each, or what is left)")
            break
    allowed = 1.1 * limit + 1.0
    if wall > allowed:
        failures.append(f"{problem}, m = {m}: with every window using its whole limit the solve took {wall:.3g} s, "
                        f"allowed {allowed:.3g} s for an overall limit of {limit:g} s")
    assert not failures, "; ".join(failures)
    shares = ", ".join(f"{w.effective_limit:.2g}" for w in windows)
    return (f"{problem} m={m}, limit {limit:g} s: {len(windows)} window{'' if len(windows) == 1 else 's'} given "
            f"{shares} s; {wall:.2f} s in all, {result.status.value}")


def check_shares_time_limit(subject: Subject, cases: tuple[tuple[str, int, float], ...] = TIME_LIMIT_CASES,
                            unlimited: tuple[str, int] = NO_LIMIT_CASE) -> str:
    """With an overall limit, no window gets more than is left of it, and the solve ends within it; none: it runs.

    First a solve with no limit at all (``solver.time_limit is None``) must
    return a solution.  Then, for ``m = 3`` and ``m = 1``, each window is
    padded to its whole limit (:class:`RecordingPlanner`), so the strategy is
    seen as on a problem whose every window needs all the time it gets; a
    window given no limit gets the overall one (the planner's default), so
    one solve could use it all.  Stops at the first case that fails.
    """
    problem, m = unlimited
    run = _attempt(subject, problem, m, time_limit=None)
    assert not isinstance(run, str), (f"{run} (with no time limit: solver.time_limit is None); a strategy must run "
                                      "without a limit, giving its windows none (time_limit=None) or limits of its own")
    assert run.result.has_solution, (f"{run.label} with no time limit: {_describe(run.result)}; every window of this "
                                     "small problem has a solution")
    notes = [f"{problem} m={m} with no limit: {run.result.status.value}"]
    for problem, m, limit in cases:
        notes.append(_limit_case(subject, problem, m, limit))
    return "; ".join(notes)
