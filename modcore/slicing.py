"""The horizon-slicing interface and the pieces every strategy shares.

A :class:`SlicingStrategy` turns one scene into a sequence of window solves
(section "Horizon Slicing"): it asks a :class:`WindowSolver` (the planner) to
solve sub-scenes exactly and joins their trajectories.  The helpers here split
the transitions, cut a sub-scene that starts where the last one ended, and
join results.
"""

from __future__ import annotations

import abc
import dataclasses
import time
from typing import Any, ClassVar, Protocol, Sequence

import numpy as np

from modcore import interrupt
from modcore.costs import Costs, step_costs
from modcore.dynamics import RobotDynamics
from modcore.backend import Status
from modcore.options import Configurable
from modcore.progress import report_stage
from modcore.result import Result
from modcore.scene import AXES, Scene


class WindowSolver(Protocol):
    """What a strategy may call: an exact solve of one (sub-)scene."""

    def solve_window(
        self,
        scene: Scene,
        time_limit: float | None = None,
        warm_start: Result | None = None,
        objective_cap: float | None = None,
        stop_at_objective: float | None = None,
        backend: str | None = None,
        probe: bool | None = None,
        encoding: str | None = None,
    ) -> Result:
        """Solve ``scene`` unsliced with the configured backend and encoding; verified.

        ``time_limit``: seconds for this solve; None: the planner's overall
        limit (:attr:`time_limit`), which may itself be None (no limit).
        ``objective_cap``: the cost of a known solution (e.g. ``warm_start``'s);
        the model is cut to what can do at least as well (see
        :mod:`modcore.cost_bounds`).  ``stop_at_objective``: a hint to stop
        once an incumbent this good is found.  ``backend``: another backend
        plugin for this one solve (e.g. ``cpsat`` for a fast incumbent).
        ``probe``: with a cap, fix first the binaries the capped relaxation
        rules out (:mod:`modcore.probing`); None: as configured.
        ``encoding``: another encoding plugin for this one solve.
        """

    @property
    def time_limit(self) -> float | None:
        """The configured overall time limit, seconds (None: none)."""

    def robot_dynamics(self, scene: Scene) -> "RobotDynamics":
        """The robot dynamics plugin the scene names."""


class SlicingStrategy(Configurable, abc.ABC):
    """Base class of slicing plugins: :meth:`run` solves a scene in ``slices`` parts."""

    description: ClassVar[str] = ""
    requires_modules: ClassVar[tuple[str, ...]] = ()
    needs_warm_start: ClassVar[bool] = False
    exact: ClassVar[bool] = False
    """What ``m`` means, and so what the conformance suite checks.

    False (a *sliced* strategy, e.g. ``uniform``, ``receding``): for ``m > 1``
    the answer is the kept parts of ``m`` windows joined; ``slicing["lengths"]``
    lists their ``m`` kept transition counts (summing to ``T - 1``) and
    ``extra["slices"]`` holds one record per window (see :func:`solve_in_windows`);
    ``m = 1`` is one window, the exact solve (``check_joins_m_windows``,
    ``check_slice_records``).  True (an *exact* strategy, e.g. ``warmstart``):
    ``m`` only tunes how it gets there (the slices of an incumbent pass); given
    the time, the answer is the optimum ``J*`` for every ``m``
    (``check_exact_for_every_m``)."""
    epsilon_bounded: ClassVar[bool] = True
    """True: the strategy keeps the paper's observed bound ``epsilon = (J^s - J*) / J* < m``
    (section "Horizon Slicing": ``delta_max < J*``), which the conformance suite checks on
    its references (``check_epsilon_within_bound``).  A heuristic that does not promise it
    (e.g. windows that plan without looking at the goal) declares False, and the check is
    not run."""

    @classmethod
    def kind(cls) -> str:
        return "slicing"

    @abc.abstractmethod
    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        """Solve ``scene`` with ``slices`` sub-problems through ``solver``; return the joined result."""


def split_transitions(transitions: int, slices: int) -> list[int]:
    """Transitions per slice, as even as possible, the earlier slices taking the extra one.

    ``split_transitions(39, 2) == [20, 19]``, ``split_transitions(39, 4) == [10, 10, 10, 9]``.
    """
    if not 1 <= slices <= transitions:
        raise ValueError(f"slices must be between 1 and {transitions} (T - 1), got {slices}")
    base, extra = divmod(transitions, slices)
    return [base + 1 if i < extra else base for i in range(slices)]


def sub_scene(scene: Scene, horizon: int, robot_state: np.ndarray, obstacle_states: np.ndarray) -> Scene:
    """The scene of one window: ``horizon`` states starting from the given robot and obstacle states.

    Obstacle states are clipped into their bounds (a solver may stop a hair
    outside); the goal term stays, and is the paper's goal-tracking term
    ``alpha_r alpha_re |p_end - p_goal|^2`` for every slice but the last.
    """
    robot_state = np.asarray(robot_state, float)
    robot = dataclasses.replace(
        scene.robot, start=(float(robot_state[0]), float(robot_state[1])), start_state=tuple(map(float, robot_state))
    )
    if scene.robot.bounds:
        robot = dataclasses.replace(robot, start=_clip_xy(robot.start, scene.robot.bounds))
        robot = dataclasses.replace(robot, start_state=(*robot.start, *robot_state[2:]))
    obstacles = []
    for obstacle, state in zip(scene.obstacles, np.asarray(obstacle_states, float)):
        clipped = [
            float(np.clip(state[j], *obstacle.bounds.get(axis, (-np.inf, np.inf)))) for j, axis in enumerate(AXES)
        ]
        obstacles.append(dataclasses.replace(obstacle, position=(clipped[0], clipped[1]), theta=clipped[2]))
    return dataclasses.replace(scene, horizon=horizon, robot=robot, obstacles=tuple(obstacles))


def _clip_xy(point: Sequence[float], bounds: Any) -> tuple[float, float]:
    x = float(np.clip(point[0], *bounds.get("x", (-np.inf, np.inf))))
    y = float(np.clip(point[1], *bounds.get("y", (-np.inf, np.inf))))
    return (x, y)


def join_trajectories(parts: Sequence[Result]) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Join window results that share boundary states into one trajectory."""
    # every joined window has a plan (its arrays are not None)
    first: np.ndarray = parts[0].robot  # type: ignore[assignment]
    robot = np.concatenate([first] + [p.robot[1:] for p in parts[1:]])  # type: ignore[index]
    controls = np.concatenate([p.controls for p in parts])  # type: ignore[misc]
    names = list((parts[0].obstacles or {}).keys())
    obstacles = {
        n: np.concatenate([parts[0].obstacles[n]] + [p.obstacles[n][1:] for p in parts[1:]])  # type: ignore[index]
        for n in names
    }
    return robot, controls, obstacles


def _committed(part: Result, transitions: int) -> Result:
    """The first ``transitions`` transitions of a window's result (the part that is kept)."""
    return dataclasses.replace(
        part,
        robot=part.robot[: transitions + 1],  # type: ignore[index]
        controls=part.controls[:transitions],  # type: ignore[index]
        obstacles={n: v[: transitions + 1] for n, v in (part.obstacles or {}).items()},
    )


RESLICE_MIN_SECONDS = 0.5
"""A window that found no solution is re-sliced only while at least this much of the budget is left."""


def solve_in_windows(
    scene: Scene,
    windows: Sequence[tuple[int, int, float | None]],
    solver: WindowSolver,
    message: str,
) -> Result:
    """Solve consecutive windows ``(solved transitions, kept transitions, time limit)`` and join them.

    Each window starts where the kept part of the previous one ended and has
    the goal(-tracking) term on its last position; the kept parts must cover
    the ``T - 1`` transitions.  The joined result is ``feasible`` (never
    ``optimal``), ``slicing["lengths"]`` the kept transitions of each window.

    ``extra["slices"]`` has one record per window solved, in order (the
    contract of a sliced strategy; ``modcore solve`` prints them):
    ``transitions`` (kept), ``window`` (solved), ``status``, ``solve_seconds``,
    ``J_window`` and ``mip_gap`` of the window's own solve, and, when the
    joined result has a solution, ``J``, ``J_r``, ``J_o``: the slice's share
    of the full objective (:func:`slice_costs`; tracking terms excluded).
    Each window is announced to the solver's progress events
    (:func:`modcore.progress.report_stage`: ``window``, ``n_windows``).
    When a window finds none, the result has no arrays, is ``error`` if that
    window ended ``error`` and ``no_solution`` otherwise, its message names
    the window (``window k of m``), and the records end with that window's.

    Time (issue 16.2): with a limit on every window their sum is the budget,
    and each window gets at least an equal share of what is left of it (a
    window that ends early leaves its time to the next).  A window that finds
    no solution in its time is re-sliced while time is left
    (:data:`RESLICE_MIN_SECONDS`): its kept transitions are solved as two
    shorter windows (no look-ahead) instead of giving up; each attempt that
    failed so is listed in ``extra["resliced"]``.
    """
    if sum(kept for _, kept, _ in windows) != scene.horizon - 1:
        raise ValueError("the kept parts of the windows must cover the T - 1 transitions")
    dynamics = solver.robot_dynamics(scene)
    robot_state = dynamics.initial_state(scene.robot)
    obstacle_states = np.array([o.start_state for o in scene.obstacles], float).reshape(len(scene.obstacles), 3)
    parts: list[Result] = []
    lengths: list[int] = []
    records: list[dict[str, Any]] = []
    resliced: list[dict[str, Any]] = []
    limits = [limit for _, _, limit in windows]
    deadline = None if any(limit is None for limit in limits) else time.perf_counter() + sum(limits)  # type: ignore[arg-type]
    todo = list(windows)
    index = -1
    while todo:
        solved, kept, time_limit = todo.pop(0)
        index += 1
        if deadline is not None:  # an equal share of what is left, at least the window's own
            time_limit = max(time_limit or 0.0, (deadline - time.perf_counter()) / (len(todo) + 1))
        window = sub_scene(scene, solved + 1, robot_state, obstacle_states)
        n_windows = index + 1 + len(todo)
        report_stage(solver, window=index + 1, n_windows=n_windows)  # the progress events say which window
        try:
            part = solver.solve_window(window, time_limit=time_limit)
        finally:
            report_stage(solver, window=None, n_windows=None)
        if (not part.has_solution and part.status is Status.NO_SOLUTION and kept >= 2 and deadline is not None
                and deadline - time.perf_counter() >= RESLICE_MIN_SECONDS and not interrupt.requested()):
            halves = split_transitions(kept, 2)
            resliced.append({"window": index + 1, "transitions": kept, "solved": solved, "status": part.status.value,
                             "solve_seconds": part.solve_seconds, "into": halves})
            todo[0:0] = [(half, half, 0.0) for half in halves]
            index -= 1
            continue
        records.append(
            {
                "transitions": kept,
                "window": solved,
                "status": part.status.value,
                "J_window": part.objective,
                "solve_seconds": part.solve_seconds,
                "mip_gap": part.mip_gap,
            }
        )
        if not part.has_solution:
            status = Status.ERROR if part.status is Status.ERROR else Status.NO_SOLUTION
            return Result(
                scene=scene.name,
                status=status,
                backend=part.backend,
                encoding=part.encoding,
                slicing={"lengths": [k for _, k, _ in windows]},
                tau=scene.tau,
                solve_seconds=sum(r["solve_seconds"] for r in records),
                robot_model=scene.robot.model,
                message=f"window {index + 1} of {n_windows} ended {part.status.value}: {part.message}",
                extra={"slices": records, **({"resliced": resliced} if resliced else {})},
            )
        kept_part = _committed(part, kept)
        parts.append(kept_part)
        lengths.append(kept)
        robot_state = kept_part.robot[-1]  # type: ignore[index]
        obstacle_states = kept_part.obstacle_array(window)[:, -1]
    robot, controls, obstacles = join_trajectories(parts)
    result = Result(
        scene=scene.name,
        status=Status.FEASIBLE,
        backend=parts[0].backend,
        encoding=parts[0].encoding,
        slicing={"lengths": lengths},
        tau=scene.tau,
        solve_seconds=sum(r["solve_seconds"] for r in records),
        robot=robot,
        controls=controls,
        obstacles=obstacles,
        robot_model=scene.robot.model,
        message=message + (f"; {len(resliced)} window(s) re-sliced after finding no solution" if resliced else ""),
        extra={"slices": records, **({"resliced": resliced} if resliced else {})},
    )
    result.recompute_costs(scene, dynamics)
    for record, share in zip(records, slice_costs(scene, result, result.slicing["lengths"], dynamics)):
        record.update({"J": share.objective, "J_r": share.J_r, "J_o": share.J_o})
    return result


def slice_costs(scene: Scene, result: Result, lengths: Sequence[int], dynamics: RobotDynamics) -> list[Costs]:
    """Each slice's share of the full objective ``J`` (goal term in the last; tracking terms excluded).

    The shares of a trajectory over the same ``lengths`` add up to its ``J``;
    for the exact optimum they are the paper's ``J*_{(i-1)T'+1 -> iT'}``.
    """
    steps = step_costs(scene, result.robot,  # type: ignore[arg-type]  # the costs of a result with a plan
                       result.obstacle_array(scene), dynamics.pose_indices, dynamics.position_indices)
    shares, begin = [], 0
    for index, length in enumerate(lengths):
        shares.append(steps.totals(scene, slice(begin, begin + length), with_goal=index == len(lengths) - 1))
        begin += length
    return shares


def epsilon_report(
    scene: Scene,
    sliced: Result,
    lengths: Sequence[int],
    dynamics: RobotDynamics,
    exact: Result | None = None,
    reference_objective: float | None = None,
) -> dict[str, Any]:
    """The paper's quality figures of a sliced result against the unsliced optimum ``J*``.

    ``epsilon = (J^s - J*) / J*``; with the exact trajectory also the per-slice
    deviations ``delta_i = J^s_i - J*_i`` and the bound ``m delta_max / J*``
    (``epsilon <= bound``).  ``J*`` comes from ``exact`` (its status says
    whether it is proven) or from ``reference_objective``.
    """
    report: dict[str, Any] = {"J_s": sliced.objective}
    shares = slice_costs(scene, sliced, lengths, dynamics)
    report["slice_costs"] = [{"J": c.objective, "J_r": c.J_r, "J_o": c.J_o} for c in shares]
    j_star = reference_objective
    if exact is not None and exact.has_solution:
        j_star = exact.objective
        report["J_star_status"] = exact.status.value
        report["J_star_moved"] = exact.moved_obstacles()
        optimum = slice_costs(scene, exact, lengths, dynamics)
        deltas = [s.objective - o.objective for s, o in zip(shares, optimum)]
        report["J_star_slices"] = [o.objective for o in optimum]
        report["deltas"] = deltas
        if j_star:
            report["epsilon_bound"] = len(lengths) * max(deltas) / j_star
    elif reference_objective is not None:
        report["J_star_status"] = "given"
    if j_star is not None and sliced.objective is not None and j_star > 0:
        report["J_star"] = j_star
        report["epsilon"] = (sliced.objective - j_star) / j_star
    return report
