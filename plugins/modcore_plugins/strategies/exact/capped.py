"""The ``capped`` strategy (exact): an incumbent first, then exact solves capped at its cost.

Registered as ``capped``, its module ``strategies/exact/capped.py``; the old
name ``warmstart`` is an alias (configs, commands and benchmark matrices that
name it keep working).  "Warm start" means only the MIP start an exact solve
is handed (``SolveOptions.warm_start``); this strategy makes one from its
incumbent, and its name says what it adds: the cost cap.

Uniform slicing (``m`` slices, ``--slices`` or the option ``slices``; ``2m``
on half the share again if a window finds nothing) runs first on a share of
the time limit; its joined, verified trajectory is handed
to the full unsliced solve as a MIP start (its encoding variables completed
first, see ``modcore.warm_start``), and its cost cuts the exact model to what
can do at least as well (``modcore.cost_bounds``: smaller boxes, smaller M,
far pairs dropped; option ``cap``).  The exact solve so starts with an
incumbent: stopped at any time it returns a feasible answer at least as good
as the sliced one, with its gap; given the time, it proves the optimum.  When
its incumbent has cut the obstacles' budget ``J - J_free`` enough (option
``recap``), it restarts capped at the new cost, on a smaller model.
``incumbent = "windows"`` is the fast first plan (:func:`first_plan_windows`:
two-transition windows on the obstacles in reach, re-sliced or held still
when one finds nothing), which the default command uses on big scenes with
a time limit (``uniform``'s option ``first_plan``); the exact solve after it is
skipped when too little time is left to read its model (:func:`exact_phase_seconds`).
Needs a backend that declares warm start.  An exact strategy (``exact =
True``): ``m`` is a tuning knob of the incumbent pass, not a promise of ``m``
windows, and the conformance suite checks that every ``m`` gives ``J*``.
The plugins it uses -- the ``uniform`` strategy, the ``cpsat`` backend, the
``incumbent_encoding`` -- come from the Planner's registry (looked up in
:meth:`~modcore.options.Configurable.plugin_class`; a missing one is refused
when the Planner makes the strategy), never imported from their modules.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from modcore import interrupt
from modcore.backend import Status, relative_gap
from modcore.cost_bounds import free_path_cost
from modcore.errors import ConfigError, ModcoreError
from modcore.input_limits import estimate_model_size
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.progress import report_stage
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, WindowSolver, join_trajectories, sub_scene
from modcore.verify import verify


INCUMBENT_SOURCES = ("uniform", "cpsat", "both", "windows")
CPSAT_DEFAULT_SECONDS = 30.0
"""CP-SAT's time for an incumbent when the solve has no time limit."""


class CappedExact(SlicingStrategy):
    """An incumbent (uniform slicing or CP-SAT), then exact solves warm-started from it, capped at its cost."""

    name = "capped"
    aliases = ("warmstart",)
    """The old name, still accepted wherever a strategy is named (``--slicing warmstart``)."""
    description = "exact solves capped at an incumbent's cost (uniform slicing or CP-SAT), re-capped as it improves"
    needs_warm_start = True
    exact = True
    """``m`` only sets the incumbent pass; the answer is the optimum for every ``m`` (given the time)."""
    option_spec = {
        "slices": Option(int, 2, low=1, help="slices of the uniform pass when --slices is 1"),
        "warm_share": Option(float, 0.25, above=0, below=1, help="share of the time limit given to the uniform pass"),
        "cap": Option(bool, True, help="cut the exact model to what can beat the sliced answer "
                                        "(modcore.cost_bounds; same optimum)"),
        "recap": Option(float, 0.3, low=0, below=1, help="restart, re-capped, once the incumbent cuts the "
                                                          "obstacles' budget J - J_free by this share (0: never)"),
        "max_rounds": Option(int, 8, low=1, help="at most this many capped exact solves"),
        "incumbent": Option(str, "uniform", choices=INCUMBENT_SOURCES,
                            help="where the first incumbent comes from: uniform, cpsat (the whole scene), "
                                 "both (the better) or windows (the fast first plan: short windows, each "
                                 "on the obstacles it can reach, re-sliced when one finds nothing)"),
        "windows_fallback": Option(bool, True, help="when the uniform pass finds nothing, try the first plan's "
                                                     "short windows before the exact solve goes cold"),
        "window": Option(int, 2, low=1, help="with incumbent = windows: transitions per window"),
        "window_seconds": Option(float, 2.0, above=0, help="with incumbent = windows: at most this many "
                                                            "seconds per window"),
        "window_share": Option(float, 0.75, above=0, below=1, help="with incumbent = windows: share of the "
                                                                   "time limit the window pass may take"),
        "cpsat_share": Option(float, 0.25, above=0, below=1,
                              help="share of the time limit given to CP-SAT when incumbent is cpsat or both"),
        "probe": Option(bool, False, help="before each capped solve, fix the binaries the capped relaxation "
                                           "rules out (modcore.probing)"),
        "incumbent_encoding": Option(str, "", help="encoding of the uniform pass and of the capped rounds that "
                                                    "improve the incumbent (e.g. bigm-tight, quick to incumbents, "
                                                    "when the configured one is hull, strong bounds); the last "
                                                    "round, with the rest of the time, uses the configured one; "
                                                    "empty: the configured one throughout"),
        "incumbent_share": Option(float, 0.5, above=0, below=1,
                                  help="with incumbent_encoding: share of the time limit for the pass and the "
                                       "improving rounds"),
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        if self.registry is not None:
            self._check_plugins()

    def _check_plugins(self) -> None:
        """Look up now, in the Planner's registry, the plugins the incumbent pass uses (``uniform``, ``cpsat``)."""
        if self.options["incumbent"] in ("uniform", "both"):
            self._uniform()
        if self.options["incumbent"] in ("cpsat", "both"):
            self._needs("backend", "cpsat")
        if self.options["incumbent_encoding"]:
            self._needs("encoding", self.options["incumbent_encoding"])

    def _needs(self, kind: str, name: str) -> type:
        """The class of the ``kind`` plugin ``name`` this strategy uses; ConfigError naming the option when missing."""
        try:
            return self.plugin_class(kind, name)
        except ModcoreError as exc:
            option = "incumbent_encoding" if kind == "encoding" else "incumbent"
            raise ConfigError(f"slicing {self.name!r}: option {option!r} = {self.options[option]!r} needs "
                              f"{kind} {name!r}: {exc}") from None

    def _uniform(self) -> SlicingStrategy:
        """The ``uniform`` strategy of the bound registry, which the incumbent pass runs."""
        return self._needs("slicing", "uniform")(registry=self.registry)  # type: ignore[no-any-return]

    def _window_encoding(self, solver: WindowSolver) -> str | None:
        """The encoding of the first-plan windows: ``incumbent_encoding``, else ``bigm-tight`` for ``bigm``.

        ``bigm-tight`` is the same problem as ``bigm`` with each pair's own M
        and the pairs that cannot meet dropped (188 binaries for a 5-transition
        ROBOT window, against 1,776); any other encoding is kept, so a window
        never solves a looser problem than the one configured.
        """
        if self.options["incumbent_encoding"]:
            return str(self.options["incumbent_encoding"])
        configured = getattr(getattr(solver, "encoding", None), "name", None)
        if configured == "bigm" and self.registry is not None and self.registry.find("encoding", "bigm-tight") is not None:
            return "bigm-tight"
        return None

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        m = slices if slices > 1 else min(self.options["slices"], scene.horizon - 1)
        start = time.perf_counter()
        warm, record = self._incumbent(scene, m, solver)
        if not warm.has_solution:
            report_stage(solver, round=None, phase="exact solve (no incumbent)")
            exact = solver.solve_window(scene, time_limit=_remaining(solver.time_limit, start))
            rounds: list[dict[str, object]] = []
        elif "windows" in (record.get("source"), record.get("fallback")) \
                and not _exact_phase_fits(scene, solver.time_limit, start):
            exact, rounds = warm, []
            left = _remaining(solver.time_limit, start)
            if not interrupt.requested():
                exact.message = (f"{warm.message}; no exact solve: {left:.1f} s left, it needs about "
                                 f"{exact_phase_seconds(scene):.1f} s to start (its model read twice, the start "
                                 f"completed); J >= {free_path_cost(scene):.6g}, the robot's cost alone")
            record["exact"] = "skipped: " + ("stopped by a signal" if interrupt.requested() else "not enough time left")
        elif self.options["incumbent_encoding"]:
            exact, rounds = self._two_phase_rounds(scene, solver, warm, start)
        else:
            exact, rounds = self._capped_rounds(scene, solver, warm, start)
        if warm.has_solution:  # skipped, or ended with no bound (RANDOM-100 at 20 s) or a weaker one
            exact = with_path_bound(exact, scene, solver.robot_dynamics(scene))
        exact.slicing = {"warm_start": record, "rounds": rounds}
        exact.solve_seconds = time.perf_counter() - start
        return exact

    def _incumbent(self, scene: Scene, m: int, solver: WindowSolver) -> tuple[Result, dict[str, object]]:
        """The first incumbent: uniform slicing, CP-SAT on the whole scene, or the better of both."""
        limit, source = solver.time_limit, self.options["incumbent"]
        if self.options["incumbent_encoding"]:
            solver = _WithEncoding(solver, self.options["incumbent_encoding"])
        start = time.perf_counter()
        record: dict[str, object] = {"source": source}
        warm: Result | None = None
        if source == "windows":
            budget = None if limit is None else limit * self.options["window_share"]
            report_stage(solver, round=None, phase="first plan: short windows")
            warm, passed = self._short_windows(scene, solver, budget)
            record.update(passed)
        if source in ("uniform", "both"):
            share = None if limit is None else limit * self.options["warm_share"]
            uniform = self._uniform()
            report_stage(solver, round=None, phase=f"incumbent pass: uniform m={m}")
            warm = uniform.run(scene, m, _WithEncoding(solver, None, time_limit=share))
            used = m
            if not warm.has_solution and 2 * m <= scene.horizon - 1:
                # A window found nothing in its time: shorter windows are easier (half the share again).
                used = 2 * m
                report_stage(solver, phase=f"incumbent pass: uniform m={used}")
                warm = uniform.run(scene, used, _WithEncoding(solver, None, None if share is None else share / 2))
            record.update(slices=used, uniform_status=warm.status.value, uniform_objective=warm.objective,
                          uniform_seconds=round(time.perf_counter() - start, 3))
            if not warm.has_solution and self.options["windows_fallback"] and not interrupt.requested():
                warm = self._windows_fallback(scene, solver, start, record, warm)
        if source in ("cpsat", "both"):
            began = time.perf_counter()
            share = limit * self.options["cpsat_share"] if limit is not None else CPSAT_DEFAULT_SECONDS
            hint = warm if warm is not None and warm.has_solution else None
            report_stage(solver, phase="incumbent pass: cpsat")
            cp = solver.solve_window(scene, time_limit=share, warm_start=hint, backend="cpsat")
            record.update(cpsat_status=cp.status.value, cpsat_objective=cp.objective,
                          cpsat_seconds=round(time.perf_counter() - began, 3))
            if cp.has_solution and (warm is None or not warm.has_solution or cp.objective < warm.objective):
                warm = cp
        assert warm is not None
        record.update(status=warm.status.value, objective=warm.objective, seconds=time.perf_counter() - start)
        return warm, record

    def _short_windows(self, scene: Scene, solver: WindowSolver, budget: float | None) -> tuple[Result, dict[str, Any]]:
        """The first plan's short windows (:func:`first_plan_windows`) with this strategy's window options."""
        return first_plan_windows(scene, solver, budget, self.options["window"], self.options["window_seconds"],
                                  self._window_encoding(solver))

    def _windows_fallback(self, scene: Scene, solver: WindowSolver, start: float, record: dict[str, object],
                          warm: Result) -> Result:
        """The first plan's short windows when the uniform pass found nothing (ROBOT-74: no window of m = 2 or 4
        finishes in 5-20 s), given ``window_share`` of the time left; ``warm`` when they find nothing either.

        Recorded as ``fallback = "windows"``; the exact phase is then skipped, like after ``incumbent = windows``,
        when the time left cannot start it.
        """
        left = _remaining(solver.time_limit, start)
        if left is not None and left < 2 * MIN_WINDOW_SECONDS:
            return warm
        budget = None if left is None else left * self.options["window_share"]
        report_stage(solver, round=None, phase="incumbent pass: short windows (uniform found none)")
        plan, passed = self._short_windows(scene, solver, budget)
        record.update(fallback="windows", fallback_status=plan.status.value, fallback_objective=plan.objective,
                      fallback_windows=len(passed.get("windows", [])))
        return plan if plan.has_solution else warm

    def _two_phase_rounds(
        self, scene: Scene, solver: WindowSolver, incumbent: Result, start: float
    ) -> tuple[Result, list[dict[str, object]]]:
        """Capped rounds with ``incumbent_encoding`` up to ``incumbent_share`` of the limit, then the configured one.

        The first phase improves the incumbent where its encoding is quickest
        at it; the last round, capped at the best cost found, proves with the
        configured encoding's stronger bound.  Without a time limit the first
        phase runs its rounds to the end.
        """
        limit = solver.time_limit
        phase_limit = None if limit is None else limit * self.options["incumbent_share"]
        first = _WithEncoding(solver, self.options["incumbent_encoding"], time_limit=phase_limit)
        exact, rounds = self._capped_rounds(scene, first, incumbent, start)
        for entry in rounds:
            entry["encoding"] = self.options["incumbent_encoding"]
        out_of_time = limit is not None and _remaining(limit, start) <= 0.5
        if exact.status is Status.OPTIMAL or out_of_time or not exact.has_solution:
            return exact, rounds
        final, last = self._capped_rounds(scene, solver, exact, start, done=len(rounds))
        return final, rounds + last

    def _capped_rounds(
        self, scene: Scene, solver: WindowSolver, incumbent: Result, start: float, done: int = 0
    ) -> tuple[Result, list[dict[str, object]]]:
        """Exact solves from the incumbent, each capped at its cost; re-capped when it improves enough.

        A round stops early (``stop_at_objective``) once its incumbent has cut
        the obstacles' budget ``J - J_free`` by the share ``recap``: the next
        round's model, capped at that cost, is smaller.  The last round runs
        to the proof or the time limit.  ``done`` rounds came before (their
        number continues in the progress events).
        """
        rounds: list[dict[str, object]] = []
        free = free_path_cost(scene)
        while True:
            cap = incumbent.objective if self.options["cap"] else None
            stop = None
            if cap is not None and self.options["recap"] > 0 and len(rounds) + 1 < self.options["max_rounds"]:
                stop = free + (1.0 - self.options["recap"]) * (cap - free)
            began = time.perf_counter()
            report_stage(solver, round=done + len(rounds) + 1, phase="exact solve" + (
                "" if cap is None else f" capped at J = {cap:.6g}") + ("" if stop is None else f", re-cap at {stop:.6g}"))
            exact = solver.solve_window(
                scene, time_limit=_remaining(solver.time_limit, start), warm_start=incumbent,
                objective_cap=cap, stop_at_objective=stop, **({"probe": True} if self.options["probe"] else {}),
            )
            exact = _no_worse_than(exact, incumbent)
            rounds.append({
                "cap": cap, "stop_at": stop, "status": exact.status.value, "objective": exact.objective,
                "probe": exact.extra.get("probe"),
                "best_bound": exact.best_bound, "binaries": exact.model.get("binaries"),
                "seconds": round(time.perf_counter() - began, 3),
            })
            stopped_early = stop is not None and exact.objective is not None and exact.objective <= stop + 1e-9
            incumbent = exact
            out_of_time = solver.time_limit is not None and _remaining(solver.time_limit, start) <= 0.5
            if exact.status is Status.OPTIMAL or not stopped_early or out_of_time:
                return exact, rounds


class _WithEncoding:
    """A window solver that solves every window with the named encoding (None: as configured),
    optionally under a shorter overall limit."""

    def __init__(self, solver: WindowSolver, encoding: str | None, time_limit: float | None = None) -> None:
        self._solver, self._encoding, self._limit = solver, encoding, time_limit

    @property
    def time_limit(self) -> float | None:
        return self._solver.time_limit if self._limit is None else self._limit

    def solve_window(self, scene: Scene, **kwargs: object) -> Result:
        if self._encoding is not None:
            kwargs = {"encoding": self._encoding, **kwargs}
        return self._solver.solve_window(scene, **kwargs)  # type: ignore[arg-type]

    def __getattr__(self, name: str) -> object:
        return getattr(self._solver, name)


def _remaining(limit: float | None, start: float) -> float | None:
    """Seconds left of ``limit`` since ``start`` (at least 0.1; None without a limit)."""
    return None if limit is None else max(0.1, limit - (time.perf_counter() - start))


def _no_worse_than(exact: Result, warm: Result) -> Result:
    """The exact solve's answer, or the warm one where the backend lost or did not keep the start.

    A backend may drop a partial MIP start it cannot complete in time (SCIP
    did on SQUARE-36), or prove an optimum a hair above the start (CP-SAT's
    polished answer, within the gap); the answer is then the start, with the
    exact solve's bound (so its gap stays valid) and, if proven, its status.
    """
    if exact.has_solution and exact.objective is not None and exact.objective <= warm.objective + 1e-9:
        return exact
    # The warm answer is no worse than the exact one: if that one is proven optimal, so is the warm one.
    status = Status.OPTIMAL if exact.status is Status.OPTIMAL else Status.FEASIBLE
    kept = dataclasses.replace(warm, status=status, best_bound=exact.best_bound, model=exact.model)
    kept.mip_gap = relative_gap(warm.objective, exact.best_bound)
    outcome = "ended " + exact.status.value if not exact.has_solution else f"found J = {exact.objective:.6g} only"
    kept.message = f"exact solve {outcome} ({exact.message}); the warm start is kept"
    kept.extra = {**warm.extra, "exact_status": exact.status.value, "exact_objective": exact.objective}
    return kept

# ---- the fast first plan (incumbent = "windows") ------------------------------------------------

EXACT_SECONDS_PER_VARIABLE = 2e-4
"""Seconds a backend takes to read one variable of the full model, with room: pyscipopt took about 3 s for
ROBOT-74's 37,222 on the loaded machine, and the exact round with 10 s left ran 2-4 s over (issue 16.4)."""


def exact_phase_seconds(scene: Scene) -> float:
    """About what the capped exact solve needs before it can improve anything: its model read twice (the start's
    completion and the solve) and a second to search."""
    return 2.0 * EXACT_SECONDS_PER_VARIABLE * estimate_model_size(scene).variables + 1.0


def _exact_phase_fits(scene: Scene, limit: float | None, start: float) -> bool:
    """Whether the time left after the first plan lets the exact solve start (always without a limit)."""
    left = _remaining(limit, start)
    return not interrupt.requested() and (left is None or left >= exact_phase_seconds(scene))


def with_path_bound(result: Result, scene: Scene, dynamics: Any) -> Result:
    """``result`` with the robot's cost alone as its ``best_bound`` (and the gap) when no better bound is known.

    ``J = alpha_r J_r + alpha_o J_o >= alpha_r J_r`` (``J_o >= 0``), and
    ``J_r`` is at least the cost of the straight path with no obstacle in the
    way, ``alpha_re D^2 / (1 + alpha_re (T - 1))`` (:func:`modcore.cost_bounds.free_path_cost`):
    a proven lower bound on the optimum when the path term holds the position
    (the spec's models), stated as ``bound_source = "free_path"``.  A solver's
    bound at least as high is kept.
    """
    if not result.has_solution or result.objective is None:
        return result
    if not set(dynamics.position_indices) <= set(dynamics.pose_indices):  # J_r would not see the position
        return result
    bound = free_path_cost(scene)
    if not math.isfinite(bound) or (result.best_bound is not None and result.best_bound >= bound):
        return result
    bound = min(bound, result.objective)  # a plan's recomputed cost may sit a rounding error under the bound
    return dataclasses.replace(result, best_bound=bound, mip_gap=relative_gap(result.objective, bound),
                               bound_source="free_path")


MAX_WIDENINGS = 8
"""At most this many windows are solved again together with the next (a robot that cannot stop)."""

MIN_WINDOW_SECONDS = 0.3
"""A window is never given less (SCIP needs about this to read a small model and find its first incumbent)."""


def first_plan_windows(
    scene: Scene, solver: WindowSolver, budget: float | None, window: int, window_seconds: float,
    encoding: str | None = None,
) -> tuple[Result, dict[str, Any]]:
    """A verified plan of the whole horizon, fast: short windows solved in turn, each on the obstacles it can reach.

    Each window solves ``window`` transitions from where the last one ended
    (the goal term on its last position, as in uniform slicing) on a sub-scene
    holding only the obstacles the robot can reach in it (:func:`near_obstacles`;
    the others keep still, as they do in any optimum of the window), with at
    most ``window_seconds`` and a fair share of ``budget``.  A window that finds
    nothing is re-sliced in half; a one-transition window that finds nothing,
    and every window once ``budget`` is spent, keeps the robot and the
    obstacles still (:func:`standing_still`) when the robot can stop there,
    and otherwise (a double integrator too fast to brake) is solved again
    together with the window before it (widened, at most ``MAX_WIDENINGS`` times).
    The joined plan is checked with :func:`modcore.verify.verify` before it is
    handed on.  Returns the result (``feasible``, or ``no_solution`` with the
    reason) and a record for ``slicing["warm_start"]``.
    """
    begin = time.perf_counter()
    deadline = None if budget is None else begin + budget
    dynamics = solver.robot_dynamics(scene)
    transitions = scene.horizon - 1
    robot_state = dynamics.initial_state(scene.robot)
    obstacle_states = np.array([o.start_state for o in scene.obstacles], float).reshape(len(scene.obstacles), 3)
    parts: list[Result] = []
    lengths: list[int] = []
    starts: list[tuple[np.ndarray, np.ndarray]] = []
    how = {"solved": 0, "resliced": 0, "still": 0, "widened": 0}
    position, length = 0, min(window, transitions)
    while position < transitions:
        length = min(length, transitions - position)
        sub = sub_scene(scene, length + 1, robot_state, obstacle_states)
        left = None if deadline is None else deadline - time.perf_counter()
        part: Result | None = None
        if (left is not None and left <= 0) or interrupt.requested():  # spent, or SIGINT/SIGTERM: no new solve
            rest = sub_scene(scene, transitions - position + 1, robot_state, obstacle_states)
            part = standing_still(rest, dynamics)  # the whole rest at once: a long horizon is not walked through
            if part is not None:
                sub, length = rest, transitions - position
                how["still"] += 1
            elif interrupt.requested() or _overall_left(solver) <= 0:
                return _no_plan(scene, f"no time left at step {position + 1} and the robot cannot stop there"), \
                    {**how, "seconds": round(time.perf_counter() - begin, 3)}
        if part is None and not interrupt.requested():
            windows_left = math.ceil((transitions - position) / length)
            limit = window_seconds if left is None else max(MIN_WINDOW_SECONDS, min(window_seconds, left / windows_left))
            near, kept = near_obstacles(sub, dynamics)
            report_stage(solver, phase=f"first plan: steps {position + 1}-{position + length + 1} of {scene.horizon}")
            solved = solver.solve_window(near, time_limit=limit, encoding=encoding)
            if solved.status is Status.INFEASIBLE and encoding is not None:
                # A start a hair inside a square (within the solver's tolerance) leaves bigm-tight no side at
                # the first step; the configured encoding's M absorbs it.
                solved = solver.solve_window(near, time_limit=limit)
                how["configured_encoding"] = how.get("configured_encoding", 0) + 1
            if solved.has_solution:
                part = with_still_obstacles(solved, sub, kept)
                how["solved"] += 1
            elif length > 1:
                length = max(1, length // 2)  # shorter windows are easier
                how["resliced"] += 1
                continue
            else:
                part = standing_still(sub, dynamics)
                how["still"] += part is not None
        if part is None and parts and how["widened"] < MAX_WIDENINGS and not interrupt.requested():
            # The robot cannot stop here (a double integrator too fast to brake): solve the window before and
            # this one together, from where that one began, so that it sees what is ahead (widen).
            how["widened"] += 1
            previous = lengths.pop()
            parts.pop()
            robot_state, obstacle_states = starts.pop()
            position -= previous
            length = min(previous + window, transitions - position)
            continue
        if part is None:
            return _no_plan(scene, f"the window from step {position + 1} found no plan and the robot cannot "
                                   f"stop there"), {**how, "seconds": round(time.perf_counter() - begin, 3)}
        parts.append(part)
        lengths.append(length)
        starts.append((robot_state, obstacle_states))
        position += length
        robot_state = np.asarray(part.robot, float)[-1]  # type: ignore[index]
        obstacle_states = part.obstacle_array(sub)[:, -1]
        length = min(window, transitions)
    robot, controls, obstacles = join_trajectories(parts)
    solved_part = next((part for part in parts if part.backend), parts[0])
    configured = getattr(getattr(solver, "encoding", None), "name", None) or solved_part.encoding
    plan = Result(scene=scene.name, status=Status.FEASIBLE, backend=solved_part.backend, encoding=configured,
                  slicing={}, tau=scene.tau, solve_seconds=time.perf_counter() - begin, robot=robot,
                  controls=controls, obstacles=obstacles, robot_model=scene.robot.model,
                  message=f"first plan: {len(parts)} windows of {lengths} transitions")
    if not plan.backend:  # every window stood still
        plan.backend = str(getattr(getattr(solver, "backend", None), "name", ""))
        plan.encoding = str(getattr(getattr(solver, "encoding", None), "name", ""))
    plan.recompute_costs(scene, dynamics)
    still = standing_still(scene, dynamics)
    if still is not None and still.objective is not None and plan.objective is not None \
            and still.objective < plan.objective:  # greedy windows can push more than the whole goal term costs
        plan = dataclasses.replace(plan, robot=still.robot, controls=still.controls, obstacles=still.obstacles,
                                   message=f"first plan: standing still (J = {still.objective:.6g}) beats the "
                                           f"windows' plan (J = {plan.objective:.6g})")
        plan.recompute_costs(scene, dynamics)
        how["kept_still"] = 1
    report = verify(scene, plan, dynamics)
    record = {**how, "windows": lengths, "window_encoding": encoding or configured,
              "seconds": round(time.perf_counter() - begin, 3), "first_plan_objective": plan.objective,
              "free_path_cost": free_path_cost(scene)}  # a lower bound on J: the robot alone, no obstacle
    if not report.ok:
        return _no_plan(scene, "the joined first plan failed verification: " + "; ".join(report.failures)), record
    return plan, record


def _overall_left(solver: WindowSolver) -> float:
    """Seconds left of the whole solve's limit (the Planner's ``remaining_seconds``; infinite when unknown)."""
    remaining = getattr(solver, "remaining_seconds", None)
    left = remaining() if callable(remaining) else None
    return float("inf") if left is None else float(left)


def _no_plan(scene: Scene, why: str) -> Result:
    return Result(scene=scene.name, status=Status.NO_SOLUTION, backend="", encoding="", slicing={}, tau=scene.tau,
                  solve_seconds=0.0, robot_model=scene.robot.model, message=why)


def step_reach(scene: Scene, dynamics: Any) -> float | None:
    """An upper bound on how far the robot's position moves in one step (metres); None if the model gives none.

    From the step ``x' = A x + B u``: the position rows of ``(A - I) x + B u``
    over the state and control bounds (the position itself must not enter;
    single integrator ``sqrt(2) tau u_max``, double integrator
    ``sqrt(2) (tau v_max + tau^2 u_max / 2)``, none without ``v_max``).
    """
    a, b = dynamics.matrices(scene.tau)
    a = np.asarray(a, float) - np.eye(len(a))
    state_lo, state_hi = (np.asarray(v, float) for v in dynamics.state_bounds(scene.robot))
    control_lo, control_hi = (np.asarray(v, float) for v in dynamics.control_bounds(scene.robot))
    rows = list(dynamics.position_indices)
    if np.any(a[np.ix_(rows, rows)] != 0):
        return None
    others = [j for j in range(a.shape[1]) if j not in rows and np.any(a[rows, j] != 0)]  # the states that move it
    state_size = np.maximum(np.abs(state_lo[others]), np.abs(state_hi[others])) if others else np.zeros(0)
    control_size = np.maximum(np.abs(control_lo), np.abs(control_hi))
    if not (np.all(np.isfinite(state_size)) and np.all(np.isfinite(control_size))):
        return None  # e.g. a double integrator without v_max
    reach = np.abs(a[np.ix_(rows, others)]) @ state_size + np.abs(np.asarray(b, float)[rows]) @ control_size
    if not np.all(np.isfinite(reach)):
        return None
    return float(np.hypot(*reach))


def near_obstacles(scene: Scene, dynamics: Any) -> tuple[Scene, list[int]]:
    """``scene`` with only the obstacles the robot can touch within its horizon, and their indices.

    An obstacle whose square at its start the robot cannot reach (at its top
    speed for every step, both sizes with the corners of their squares) can
    keep still in any solution, and keeping still costs nothing, so it keeps
    still in the window's optimum; dropping it changes nothing but the model's
    size.  Nothing is dropped when obstacles interact (``obstacle_contacts``,
    groups: moving one may move another) or the robot's reach is unbounded.
    """
    everything = (scene, list(range(len(scene.obstacles))))
    reach = step_reach(scene, dynamics)
    if reach is None or scene.obstacle_contacts or any(o.group for o in scene.obstacles):
        return everything
    steps = scene.horizon - 1
    start = np.asarray(scene.robot.start, float)
    kept = []
    for index, obstacle in enumerate(scene.obstacles):
        size = math.sqrt(2) * (scene.robot.radius + float(np.hypot(*obstacle.extents)))
        distance = float(np.hypot(*(np.asarray(obstacle.position, float) - start)))
        if distance <= steps * reach + size + 0.1:
            kept.append(index)
    if len(kept) == len(scene.obstacles):
        return everything
    return dataclasses.replace(scene, obstacles=tuple(scene.obstacles[i] for i in kept)), kept


def with_still_obstacles(part: Result, scene: Scene, kept: list[int]) -> Result:
    """A window result on :func:`near_obstacles`' sub-scene with every dropped obstacle of ``scene`` held still."""
    assert part.obstacles is not None and part.robot is not None
    states = len(part.robot)
    obstacles = {}
    for index, obstacle in enumerate(scene.obstacles):
        if obstacle.name in part.obstacles and index in kept:
            obstacles[obstacle.name] = np.asarray(part.obstacles[obstacle.name], float)
        else:
            obstacles[obstacle.name] = np.tile(np.array(obstacle.start_state, float), (states, 1))
    return dataclasses.replace(part, obstacles=obstacles)


def standing_still(scene: Scene, dynamics: Any) -> Result | None:
    """The plan that moves nothing: the robot at its start, zero controls, every obstacle still.

    Feasible whenever the start is (as a window's start is: the previous
    window's end); None when the robot cannot hold still there (a double
    integrator still moving, or zero control outside its bounds).
    """
    state = dynamics.initial_state(scene.robot)
    control_lo, control_hi = (np.asarray(v, float) for v in dynamics.control_bounds(scene.robot))
    zero = np.zeros(dynamics.control_dim)
    if np.any(zero < control_lo) or np.any(zero > control_hi):
        return None
    if not np.allclose(dynamics.step(state, zero, scene.tau), state, atol=1e-12):
        return None
    plan = Result(scene=scene.name, status=Status.FEASIBLE, backend="", encoding="", slicing={}, tau=scene.tau,
                  solve_seconds=0.0, robot=np.tile(state, (scene.horizon, 1)),
                  controls=np.zeros((scene.horizon - 1, dynamics.control_dim)),
                  obstacles={o.name: np.tile(np.array(o.start_state, float), (scene.horizon, 1))
                             for o in scene.obstacles},
                  robot_model=scene.robot.model, message="standing still")
    plan.recompute_costs(scene, dynamics)
    return plan


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the warm-started exact strategy."""
    registry.add_slicing(CappedExact)
