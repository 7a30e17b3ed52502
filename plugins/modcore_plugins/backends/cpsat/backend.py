"""CP-SAT backend via OR-Tools: the neutral MIQP on an integer grid, then the QP polish.

Needs the ``qpsolvers`` backend plugin (and its package) for the polish, the
relaxation bound and the proof of infeasibility; ``requires_modules`` says so.

The grid.  CP-SAT takes integers only, so the model is discretised
generically -- from the neutral :class:`~modcore.model.MIQPModel`, not from
the scene, so any encoding works (see :mod:`modcore.discretise`):
every continuous variable is ``x = offset + grid * z`` with an integer ``z``.
``grid`` (default 0.05 m) seeds the classes of the collision rows (the
positions), ``block_grids`` seeds named blocks first (default
``obstacle_velocity = 0.02`` m/s: obstacle motion is what ``alpha_o`` weighs
a hundredfold, and at 0.1 m/s the cheapest push of 0.1 m cost three times
the continuous one), and the dynamics equalities give every other class its
grid so that they hold *exactly* in integers: ``u`` gets ``grid / tau``, the
double integrator's velocity ``grid / tau`` and acceleration
``grid / tau^2``, an obstacle's position ``tau * 0.02``.  The offsets spread
from the start state with zero motion, so standing still stays on the grid
whatever the start.  Every other row is rounded *inwards* (the big-M term of
``M / grid`` cells is rounded and the error charged to the right-hand side),
so the grid is an inner approximation: every grid solution is a feasible
solution of the model, and the discretised objective an upper bound.

The CP-SAT model.  Binaries are Booleans.  A row with one binary (the big-M
separation rows) is kept as the same linear row in integers
(``binary_rows = "linear"``, default) or written with ``only_enforce_if``
(``"enforce"``; the side with the binary at 1 only when the domains do not
imply it); the model's own indicator rows always use ``only_enforce_if``, so
the ``indicator`` encoding is taken too.  Each ``w x^2`` is
``w g^2 z^2 + (2 w offset g + q g) z + ...`` with ``z^2`` an epigraph over the
chords between consecutive integers (``squares = "secants"``: exact
at every integer), an ``AddElement`` table (``"table"``) or
``AddMultiplicationEquality`` (``"multiplication"``).  Measured on the
conformance references (``benchmarks`` in the issue note): secants reached
the grid optimum fastest, linear rows were as fast as or faster than
``only_enforce_if`` with CP-SAT's full LP relaxation (``linearization_level
= 2``, set by default), and multiplication was slowest by far.  The default
``"auto"`` writes secants up to 100,000 chords in all and multiplication
beyond: the paper domains have 100 cells per obstacle velocity, ROBOT-74
738,880 chords (96 % of its CP-SAT model, seconds to write and to load).

Time (issue 16.2).  Everything counts against the time limit: the
relaxation gets at most a quarter of it, putting the rows on the grid and
writing the ``CpModel`` stop at the deadline, CP-SAT gets what is left less
an allowance for loading the model and stops at its first solution once only
the polish's reserve is left; it is not started with less than a quarter of a
second; the refinement and the outer model start only with time for them
(``no_solution`` says which phase ran out).

The polish.  The best grid solutions CP-SAT found (``solution_pool``, one per
side choice) are each polished by :func:`modcore.polish.polish` (binaries
fixed, the continuous QP solved exactly by qpsolvers, sides that merely hold
released first), and the best is kept; then ``refine_rounds`` searches on a
grid shifted to hold that solution try to improve it.  The returned ``x`` is
a continuous solution the planner verifies like any other backend's.

The warm start.  It is a hint on the grid (its NaN values completed by a short CP-SAT solve); a
start off the grid may be cut off by the rounding, so a complete start that satisfies the model
is returned itself when CP-SAT finds nothing better (:func:`_keep_start`).

What is reported, and why.  ``details``: ``grid`` (every class's grid),
``discretised_objective`` (the model's objective at the best grid solution:
what CP-SAT minimised), ``polished_objective``, ``cpsat_status``,
``cpsat_objective``, ``cpsat_bound``, ``relaxation_bound``.  CP-SAT's bound is
a bound of the grid problem, a *restriction* of the model, so it bounds
nothing of the model: ``best_bound`` is instead the optimum of the model's
continuous relaxation (binaries in [0, 1], one QP), valid if weak, and the
gap is taken against it (``details["bound_source"] = "continuous_relaxation"``,
so the result file's ``bound_source`` and ``gap_meaning`` say so: with the
big-M rows relaxed the bound is near the obstacle-free cost, and the gap
stays near 0.9 on Fig. 2 however close the answer is to the optimum; without
it the gap is null and ``details["bound_reason"]`` says why; it is also ``root_bound``; there is no
``incumbents`` trace: CP-SAT's incumbents are grid points, the model's
incumbent exists only once polished).  The status is at best ``feasible``: optimal on the
grid proves nothing about the continuous problem.  No grid solution is
``no_solution``, unless the relaxation is infeasible or CP-SAT proves the
*outer* grid model infeasible -- every row widened by half a cell per term,
so that the nearest grid point of any solution satisfies it -- which proves
the model infeasible: ``infeasible``.

Tolerance.  ``capabilities.tolerance`` (3 % at the default grid, scaled with
``grid``) is the relative objective error promised when CP-SAT finishes on
the grid.  The polish removes the continuous part of the grid error; what
remains is a side choice that ties on the grid with the right one but
polishes worse: measured 0 to 2.1 % on the references (most agree with SCIP
to 1e-7; ``one_obstacle`` ties at 2.1 % when the refinement does not break
the tie).  Under a time limit that stops the grid search early there is no
promise.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from modcore import interrupt
from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore.discretise import (
    GridDeadline,
    GridError,
    GridMap,
    build_grid_map,
    integer_objective,
    integer_rows,
    row_indicator,
)
from modcore.errors import ConfigError, ModcoreError
from modcore.model import MIQPModel
from modcore.options import COMMON_SOLVE_OPTIONS, Option
from modcore.plugin import hookimpl
from modcore.progress import ProgressReporter

from .pool_polish import polish_pool, until
from .writer import (
    BINARY_ROWS,
    CHECK_EVERY,
    HINT_COMPLETION_SECONDS,
    SQUARES,
    WriteStopped,
    add_hints,
    add_objective,
    add_row,
    add_rows,
    add_variables,
    grid_point,
    indicator_values,
    squares_for,
)

DEFAULT_GRID = 0.05
DEFAULT_OBSTACLE_VELOCITY_GRID = 0.02
"""Grid of the obstacles' velocities (m/s): their motion is what alpha_o weighs heavily, so it gets a finer one."""
DEFAULT_TOLERANCE = 0.03
"""Relative objective tolerance declared at the default grid; scaled with the grid."""

DEFAULT_PARAMETERS = {"linearization_level": 2}
"""CP-SAT parameters set unless ``parameters`` overrides them: the full LP relaxation of the secants and
big-M rows found the grid optima here 1.3-3x sooner than the default level 1 (and broke ties better)."""

GRID_BOUND_REASON = ("CP-SAT's own bound is of the grid problem, a restriction of the model, so it bounds nothing "
                     "of the model")
"""Why CP-SAT's bound is never reported as the model's (``details["bound_reason"]`` when no other bound is)."""

RELAXATION_SLACK = 1e-6
"""Relative amount taken off the relaxation's optimum (an interior-point value) before it is reported as a bound."""

POLISH_RESERVE = 0.1
"""Fraction of the time left kept back from CP-SAT for the polish (at least what the relaxation took, a QP
of the same size, but at most half of what is left) ..."""
POLISH_RESERVE_MAX = 5.0
"""... but never more than this many seconds."""
MAIN_SHARE = 0.8
"""Share of the time limit the first grid search gets when refinement rounds follow."""
MIN_REFINE_SECONDS = 0.5
"""A refinement round starts only with this much time left beyond what writing the first grid model took."""
RELAXATION_SHARE = 0.25
"""Most of the time limit the continuous relaxation (the bound) may take: the grid search comes first."""
MIN_CPSAT_SECONDS = 0.25
"""CP-SAT is started only with this much time left: it takes a while to load a model before its limit applies."""
MIN_SUBSOLVE_SECONDS = 0.1
"""Shortest time limit handed to a QP of the relaxation or the polish (it stops there with what it has)."""
CPSAT_START_SHARE = 0.5
"""CP-SAT loads and presolves a model before it looks at its time limit: that is allowed for, taken as this
share of the time writing the ``CpModel`` took in Python (ROBOT-74, loaded machine: a 0.05 s limit ran 0.47 s
after a 0.8 s write with one multiplication per square, 3.0 s after a 4.4 s write with secants)."""

class CpsatBackend(Backend):
    """MIQP on an integer grid through OR-Tools CP-SAT, polished by qpsolvers (not exact: see ``tolerance``)."""

    name = "cpsat"
    description = "OR-Tools CP-SAT on an integer grid (inner approximation), then the QP polish by qpsolvers"
    capabilities = Capabilities(
        binary=True, quadratic_objective=True, warm_start=True, exact=False, indicator=True, tolerance=DEFAULT_TOLERANCE,
        mip_gap=False, progress=True,
    )
    """``mip_gap`` is passed to CP-SAT as its relative gap on the grid, but the model's gap is taken against the
    continuous relaxation (CP-SAT's bound bounds the grid problem only), so it cannot promise to stop at it."""
    requires_modules = ("ortools", "qpsolvers")
    solve_option_spec = {
        **COMMON_SOLVE_OPTIONS,
        "threads": Option(int | None, None, low=1, high=256, help="CP-SAT search workers (num_workers), at most 256"),
    }
    option_spec = {
        "grid": Option(float, DEFAULT_GRID, above=0, help="grid of the position variables (model units: metres); "
                                                           "the dynamics give the others theirs"),
        "velocity_grid": Option(float | None, None, above=0,
                                help="grid of robot_control and obstacle_velocity (m/s, or m/s^2 for "
                                     "accelerations); default: implied by grid and the dynamics"),
        "block_grids": Option(dict, {"obstacle_velocity": DEFAULT_OBSTACLE_VELOCITY_GRID},
                              help="grids by block or class, seeded first, e.g. {obstacle_velocity = 0.02, "
                                   "'robot_state[2]' = 0.1}"),
        "num_workers": Option(int | None, None, low=1, high=256,
                              help="CP-SAT search workers (default: the solve's threads, else 2)"),
        "squares": Option(str, "auto", choices=SQUARES, help="how z^2 is written: multiplication, table, "
                                                              "secants, or auto (secants up to 100,000 chords, "
                                                              "else multiplication)"),
        "binary_rows": Option(str, "linear", choices=BINARY_ROWS,
                              help="rows with one binary: 'linear' (big-M rows in integers) or 'enforce' "
                                   "(only_enforce_if)"),
        "polish": Option(bool, True, help="polish CP-SAT's side choices with the qpsolvers backend (false: "
                                           "return the grid solution)"),
        "polish_options": Option(dict, {}, help="options of the qpsolvers backend, e.g. {solver = 'highs'}"),
        "solution_pool": Option(int, 10, low=1, high=10_000, help="polish up to this many of CP-SAT's best grid solutions "
                                                      "(distinct side choices), keep the best"),
        "refine_rounds": Option(int, 1, low=0, high=1_000, help="grid searches around the polished solution (on a grid "
                                                     "shifted to hold it) while they improve"),
        "parameters": Option(dict, {}, help="raw CP-SAT parameters, e.g. {linearization_level = 2}"),
    }

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self._progress: ProgressReporter | None = None
        grid = self.options["grid"]
        # The promise scales with the grid (instance data shadows the class's default).
        self.capabilities = dataclasses.replace(
            type(self).capabilities, tolerance=DEFAULT_TOLERANCE * max(1.0, grid / DEFAULT_GRID)
        )
        if self.registry is not None and self.options["polish"]:
            self._polish_class()  # made by a Planner: refuse a missing polish backend now, not mid-solve

    # ---- solve -----------------------------------------------------------------------------------
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        """The grid solve, polished; never worse than a complete feasible warm start (see :func:`_keep_start`).

        Progress (``options.on_progress``): each grid solution CP-SAT reports is mapped back to the model
        and fired with the model's objective at it (never CP-SAT's integer objective, which is on the
        grid's scale), the bound being the continuous relaxation's; the end carries the polished answer.
        """
        progress = ProgressReporter(options.on_progress, self.name)
        progress.start()
        self._progress = progress if progress.active else None
        try:
            quiet = dataclasses.replace(options, on_progress=None)  # the relaxation and polish fire none
            return progress.end(_keep_start(model, options.warm_start, self._solve(model, quiet)))
        finally:
            self._progress = None

    def _solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        start = time.perf_counter()
        deadline = None if options.time_limit is None else start + options.time_limit
        qp_backend = self._polish_backend() if self.options["polish"] else None
        gmap = self._grid_map(model)  # GridError (a ModcoreError): the grid does not fit the model; say so
        details: dict[str, Any] = {
            "grid": {k: float(v) for k, v in gmap.class_grids.items()},
            "squares": self.options["squares"],
            "binary_rows": self.options["binary_rows"],
        }
        bound = None
        details["bound_reason"] = (GRID_BOUND_REASON + ("; the continuous relaxation was not solved to optimality"
                                                        if qp_backend is not None else
                                                        "; without the polish (polish = false) no relaxation is solved"))
        if qp_backend is not None:
            relax_deadline = None if options.time_limit is None else start + RELAXATION_SHARE * options.time_limit
            relaxed = qp_backend.solve(model.relaxed(), until(options, relax_deadline, MIN_SUBSOLVE_SECONDS))
            details["relaxation_seconds"] = round(time.perf_counter() - start, 3)
            details["relaxation_status"] = relaxed.status.value
            if relaxed.status is Status.INFEASIBLE:
                return BackendResult(Status.INFEASIBLE, wall_seconds=time.perf_counter() - start, details=details,
                                     message="the continuous relaxation of the model is infeasible: no solution exists")
            if relaxed.status is Status.OPTIMAL and relaxed.objective is not None:
                bound = relaxed.objective - RELAXATION_SLACK * max(1.0, abs(relaxed.objective))
                details["relaxation_bound"] = bound
                details["bound_source"] = "continuous_relaxation"  # the result file's gap_meaning says what it is
                del details["bound_reason"]
                if self._progress is not None:
                    self._progress.bound(bound, "continuous relaxation")
        if gmap.empty.any():
            j = int(np.flatnonzero(gmap.empty)[0])
            return self._without_grid_solution(
                model, gmap, options, deadline, start, details, f"the box of variable {j} ({gmap.class_of[j]}) holds no grid point"
            )
        share = MAIN_SHARE if self.options["refine_rounds"] and qp_backend is not None else 1.0
        reserve = details.get("relaxation_seconds", 0.0) if qp_backend is not None else 0.0
        main = self._grid_solve(model, gmap, options, deadline, share, reserve, options.warm_start, complete_hint=True)
        details.update(cpsat_status=main.status, cpsat_wall_seconds=main.seconds, pool_size=len(main.pool),
                       inexact_rows=main.inexact_rows, enforced_rows=main.enforced_rows,
                       write_seconds=round(main.write_seconds, 3), squares_written=main.squares)
        if main.objective is not None:
            details["cpsat_objective"], details["cpsat_bound"] = main.objective, main.bound
        if main.from_warm_start:
            details["from_warm_start"] = True
        if not main.pool:
            if main.status == "INFEASIBLE":
                return self._without_grid_solution(model, gmap, options, deadline, start, details,
                                                   "CP-SAT proved the grid problem infeasible")
            stopped = main.status in ("UNKNOWN", NOT_STARTED)
            return BackendResult(
                Status.NO_SOLUTION if stopped else Status.ERROR,
                best_bound=bound,
                root_bound=bound,
                wall_seconds=time.perf_counter() - start,
                message="CP-SAT stopped (time limit) without a grid solution" if main.status == "UNKNOWN"
                else main.info if stopped else f"CP-SAT status {main.status}: {main.info}",
                details=details,
            )
        x = main.pool[0]
        objective = model.objective_value(x)
        details["discretised_objective"] = objective
        details["grid_violation"] = model.max_violation(x)
        message = "CP-SAT " + ("optimal on the grid" if main.status == "OPTIMAL" else "feasible on the grid (stopped)"
                               if main.status != NOT_STARTED else f"not started ({main.info}); the warm start, "
                               "completed on the grid, is the grid solution")
        if qp_backend is not None:
            best = polish_pool(model, main.pool, qp_backend, options, deadline, details)
            if best is not None and best.objective is not None and best.objective <= objective + 1e-9 * max(1.0, abs(objective)):
                x, objective = best.x, best.objective
                details["polished_objective"] = objective
                message += f"; polished by {best.details.get('polish_backend')} ({best.message})"
                x, objective, rounds = self._refine(model, x, objective, qp_backend, options, deadline, details,
                                                    main.write_seconds, reserve)
                if rounds:
                    message += f"; {rounds} grid search(es) around the polished solution improved it"
            else:
                message += f"; polish {details.get('polish_status')}: {details.get('polish_message')}; " \
                           "the grid solution is returned"
        return BackendResult(
            status=Status.FEASIBLE,
            x=x,
            objective=objective,
            # CP-SAT's own bound is on the grid problem, a restriction of the model: no bound of the model.
            # The bound given is the continuous relaxation's optimum, a valid (if weak) one.
            best_bound=bound,
            gap=relative_gap(objective, bound),
            root_bound=bound,  # the continuous relaxation is the root's bound; no incumbent trace (grid points)
            wall_seconds=time.perf_counter() - start,
            message=message + "; continuous optimality not proven",
            details=details,
        )

    def _grid_map(self, model: MIQPModel, center: np.ndarray | None = None) -> GridMap:
        return build_grid_map(model, self.options["grid"], self.options["velocity_grid"],
                              block_grids=self.options["block_grids"], center=center)

    def _grid_solve(
        self,
        model: MIQPModel,
        gmap: GridMap,
        options: SolveOptions,
        deadline: float | None,
        share: float,
        reserve: float,
        warm_start: np.ndarray | None,
        complete_hint: bool,
    ) -> GridSolve:
        """One CP-SAT solve of the grid model; its solutions come back as model vectors, best first.

        Writing the model counts against the time (issue 16.2): it stops at the deadline, and CP-SAT gets
        ``share`` of what is left after it less an allowance for its start (:data:`CPSAT_START_SHARE`),
        stopping at its first solution past the polish's reserve point (:func:`_budget`, :class:`_SearchWatch`),
        or does not start with less than :data:`MIN_CPSAT_SECONDS` (status :data:`NOT_STARTED`, why in ``info``).
        """
        from ortools.sat.python import cp_model

        building = time.perf_counter()
        objective = integer_objective(model, gmap)
        squares = squares_for(gmap, objective, self.options["squares"])
        try:
            rows = integer_rows(model, gmap, deadline=deadline)
        except GridDeadline as stop:
            written = time.perf_counter() - building
            return _not_started([], squares, written, f"time limit reached while putting the rows on the grid "
                                f"({stop} in {written:.2f} s): CP-SAT did not start")
        writing = time.perf_counter()
        cp = cp_model.CpModel()
        z = add_variables(cp, gmap, gmap.lo, gmap.hi)
        hinted = None
        try:
            enforced = add_rows(cp, model, gmap, rows, z, self.options["binary_rows"] == "enforce", deadline)
            if warm_start is not None:  # before the objective: the start's completion is a feasibility solve
                hinted = add_hints(cp, model, gmap, z, warm_start, complete_hint,
                                   _completion_seconds(deadline, time.perf_counter() - writing))
            add_objective(cp, gmap, objective, z, squares, deadline)
        except WriteStopped as stop:
            written = time.perf_counter() - building
            return _not_started(rows, squares, written, f"time limit reached while writing the CP-SAT model "
                                f"({stop.done} in {written:.2f} s): CP-SAT did not start", hinted)
        cp_written = time.perf_counter() - writing  # what CP-SAT's own start scales with (CPSAT_START_SHARE)
        written = time.perf_counter() - building
        if share < 1.0 and deadline is not None and \
                (1.0 - share) * (deadline - time.perf_counter()) < MIN_REFINE_SECONDS + 2.0 * written:
            share = 1.0  # no refinement round would fit after this search (see _refine): it gets all
        # CP-SAT may search until the deadline (less the allowance for its start); past the polish's reserve
        # point it stops at its first grid solution, so a search that finds one late still gets it polished
        seconds = stop_after = None
        if deadline is not None:
            allowance = CPSAT_START_SHARE * cp_written
            seconds = share * max(0.0, deadline - time.perf_counter()) - allowance
            stop_after = (_budget(deadline, share, reserve) or 0.0) - allowance
        if seconds is not None and seconds < MIN_CPSAT_SECONDS:
            return _not_started(rows, squares, written, f"time limit reached: {seconds:.2f} s left after writing "
                                f"the CP-SAT model in {written:.2f} s, too little to start CP-SAT", hinted)
        solver = cp_model.CpSolver()
        self._set_parameters(solver, options, seconds)
        search = _SearchWatch(solver, model, gmap, self._progress, stop_after)
        with interrupt.stoppable(solver.stop_search), search:  # SIGINT/SIGTERM: stop with the best found
            code = solver.solve(cp, search.callback)
        pool: list[np.ndarray] = []
        if code in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            response = solver.response_proto
            for values in [response.solution] + [extra.values for extra in response.additional_solutions]:
                pool.append(grid_point(gmap, values, model.n_variables))
            pool.sort(key=model.objective_value)
        from_warm_start = False
        if hinted is not None and (not pool or model.objective_value(hinted) < model.objective_value(pool[0])):
            pool.insert(0, hinted)
            from_warm_start = True
        has_objective = code in (cp_model.OPTIMAL, cp_model.FEASIBLE)
        return GridSolve(
            status=solver.status_name(code),
            pool=pool,
            seconds=solver.wall_time,
            objective=float(solver.objective_value) if has_objective else None,
            bound=float(solver.best_objective_bound) if has_objective else None,
            info=solver.solution_info(),
            inexact_rows=sum(not r.exact for r in rows),
            enforced_rows=enforced,
            from_warm_start=from_warm_start,
            write_seconds=written,
            squares=squares,
        )

    def _refine(
        self,
        model: MIQPModel,
        x: np.ndarray,
        objective: float,
        qp_backend: Backend,
        options: SolveOptions,
        deadline: float | None,
        details: dict[str, Any],
        write_seconds: float = 0.0,
        reserve: float = 0.0,
    ) -> tuple[np.ndarray, float, int]:
        """Search the grid again, shifted to hold the polished ``x`` (its point 0, hinted), while it improves.

        A round starts only with :data:`MIN_REFINE_SECONDS` left beyond twice ``write_seconds`` (what
        writing the first grid model took: the round writes one as big, and CP-SAT loads it).

        The first grid cannot tell apart side choices whose grid points cost
        the same; on a grid through the polished solution the search starts
        at that solution, so whatever it finds and polishes is better or is
        dropped.  Returns the best ``x``, its objective and the number of
        rounds that improved it.
        """
        rounds = self.options["refine_rounds"]
        improved = 0
        history = [objective]
        for done in range(rounds):
            needed = MIN_REFINE_SECONDS + 2.0 * write_seconds
            if interrupt.requested() or deadline is not None and deadline - time.perf_counter() < needed:
                break
            try:
                gmap = self._grid_map(model, center=x)
            except GridError:
                break
            found = self._grid_solve(model, gmap, options, deadline, 1.0 / (rounds - done), reserve, x,
                                     complete_hint=False)
            if not found.pool:
                break
            best = polish_pool(model, found.pool, qp_backend, options, deadline, {})
            if best is None or best.objective is None or best.objective >= objective - 1e-9 * max(1.0, abs(objective)):
                break
            x, objective = best.x, best.objective
            improved += 1
            history.append(objective)
        details["refine_objectives"] = history
        return x, objective, improved

    # ---- building --------------------------------------------------------------------------------
    def _set_parameters(self, solver: Any, options: SolveOptions, seconds: float | None) -> None:
        params = solver.parameters
        workers = self.options["num_workers"] or options.threads or 2
        params.num_workers = int(workers)
        if seconds is not None:
            params.max_time_in_seconds = max(0.05, seconds)
        if options.seed is not None:
            params.random_seed = int(options.seed)
        if options.mip_gap is not None:
            params.relative_gap_limit = float(options.mip_gap)
        params.log_search_progress = bool(options.verbose)
        if self.options["solution_pool"] > 1:
            params.solution_pool_size = int(self.options["solution_pool"])
            params.fill_additional_solutions_in_response = True
        for key, value in {**DEFAULT_PARAMETERS, **dict(self.options["parameters"])}.items():
            try:
                setattr(params, key, value)
            except (AttributeError, TypeError, ValueError) as exc:
                raise ConfigError(f"backend 'cpsat': parameter {key!r} = {value!r} refused by CP-SAT: {exc}") from None

    # ---- the polish and the outcome ---------------------------------------------------------------
    def _polish_class(self) -> type[Backend]:
        """The ``qpsolvers`` backend class from the bound registry; ConfigError when it has none."""
        try:
            return self.plugin_class("backend", "qpsolvers")
        except ModcoreError as exc:
            raise ConfigError(f"backend 'cpsat' needs the 'qpsolvers' backend plugin for its polish "
                              f"(or polish = false): {exc}") from None

    def _polish_backend(self) -> Backend:
        """The polish backend, made with ``polish_options``; its solver checked."""
        backend = self._polish_class()(registry=self.registry, **dict(self.options["polish_options"]))
        check = getattr(backend, "check_solver", None)
        if check is not None:
            check()
        return backend

    def _without_grid_solution(
        self,
        model: MIQPModel,
        gmap: GridMap,
        options: SolveOptions,
        deadline: float | None,
        start: float,
        details: dict[str, Any],
        why: str,
    ) -> BackendResult:
        """No grid solution: ``infeasible`` when the *outer* grid model has none either, else ``no_solution``.

        The outer model (:func:`modcore.discretise.integer_row` with
        ``outer=True``) holds the nearest grid point of every solution of the
        model, so when CP-SAT proves it infeasible the model is infeasible.
        """
        from ortools.sat.python import cp_model

        def no_time(when: str) -> BackendResult:
            return BackendResult(Status.NO_SOLUTION, wall_seconds=time.perf_counter() - start, details=details,
                                 message=f"{why}; time limit reached {when} the outer grid model (which could "
                                         "prove the model infeasible): no solution known")

        if deadline is not None and deadline - time.perf_counter() < MIN_CPSAT_SECONDS:
            return no_time("before")
        cp = cp_model.CpModel()
        assert gmap.outer_lo is not None and gmap.outer_hi is not None
        z = add_variables(cp, gmap, gmap.outer_lo, gmap.outer_hi)
        indicator, value = row_indicator(model), indicator_values(model)
        try:
            outer_rows = integer_rows(model, gmap, outer=True, deadline=deadline)
        except GridDeadline:
            return no_time("while writing")
        for count, row in enumerate(outer_rows):
            if deadline is not None and count % CHECK_EVERY == 0 and time.perf_counter() > deadline:
                return no_time("while writing")
            literal = None
            if indicator[row.row] >= 0:
                literal = z[indicator[row.row]] if value[row.row] == 1 else z[indicator[row.row]].Not()
            add_row(cp, z, row, literal)
        if deadline is not None and deadline - time.perf_counter() < MIN_CPSAT_SECONDS:
            return no_time("after writing")
        solver = cp_model.CpSolver()
        self._set_parameters(solver, options, _budget(deadline, 1.0))
        with interrupt.stoppable(solver.stop_search):
            outcome = solver.solve(cp)
        details["outer_status"] = solver.status_name(outcome)
        if outcome == cp_model.INFEASIBLE:
            return BackendResult(Status.INFEASIBLE, wall_seconds=time.perf_counter() - start, details=details,
                                 message=f"{why}, and so is the outer grid model that holds every solution: none exists")
        return BackendResult(
            Status.NO_SOLUTION,
            wall_seconds=time.perf_counter() - start,
            details=details,
            message=f"{why}; the continuous problem may still have solutions (outer grid model: "
            f"{solver.status_name(outcome)}); refine the grid",
        )


class _SearchWatch:
    """What watches one CP-SAT search: each grid solution fired as an incumbent (progress), and the search
    stopped at its first solution once ``stop_after`` seconds have passed (the polish's reserve point).

    ``callback`` is CP-SAT's solution callback (None when neither is wanted); used as a context manager it
    runs the timer that stops a search holding a solution at ``stop_after``.
    """

    def __init__(self, solver: Any, model: MIQPModel, gmap: GridMap, progress: ProgressReporter | None,
                 stop_after: float | None) -> None:
        from ortools.sat.python import cp_model

        self.solver, self.found = solver, False
        self.stop_at = None if stop_after is None else time.perf_counter() + max(0.0, stop_after)
        self._timer: threading.Timer | None = None
        watch = self

        class Solutions(cp_model.CpSolverSolutionCallback):  # type: ignore[misc]
            def on_solution_callback(self) -> None:
                watch.found = True
                if progress is not None:
                    try:  # the model's objective at the grid point, not CP-SAT's (integer-scaled) objective
                        x = grid_point(gmap, self.response_proto.solution, model.n_variables)
                        progress.incumbent(model.objective_value(x), message="grid solution")
                    except Exception:  # noqa: BLE001 -- progress must never break the search
                        pass
                if watch.stop_at is not None and time.perf_counter() >= watch.stop_at:
                    self.stop_search()

        self.callback = Solutions() if progress is not None or self.stop_at is not None else None

    def _stop_if_found(self) -> None:
        if self.found:
            self.solver.stop_search()

    def __enter__(self) -> _SearchWatch:
        if self.stop_at is not None:
            self._timer = threading.Timer(max(0.0, self.stop_at - time.perf_counter()), self._stop_if_found)
            self._timer.daemon = True
            self._timer.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._timer is not None:
            self._timer.cancel()


@dataclass
class GridSolve:
    """What one CP-SAT solve of a grid model gave: its status, and its solutions as model vectors, best first."""

    status: str
    pool: list[np.ndarray]
    seconds: float
    objective: float | None
    bound: float | None
    info: str
    inexact_rows: int
    enforced_rows: int
    from_warm_start: bool
    write_seconds: float = 0.0
    squares: str = ""


NOT_STARTED = "NOT_STARTED"
"""The :class:`GridSolve` status when CP-SAT was not started (no time left): not one of CP-SAT's own."""


def _not_started(rows: list[Any], squares: str, written: float, why: str, hinted: np.ndarray | None = None) -> GridSolve:
    """The outcome of a grid solve CP-SAT did not run for; the completed warm start is its only solution."""
    return GridSolve(status=NOT_STARTED, pool=[] if hinted is None else [hinted], seconds=0.0, objective=None,
                     bound=None, info=why, inexact_rows=sum(not r.exact for r in rows), enforced_rows=0,
                     from_warm_start=hinted is not None, write_seconds=written, squares=squares)


START_FEASIBILITY = 1e-6
"""Largest violation of the model at which a complete warm start counts as a solution to keep."""


def _keep_start(model: MIQPModel, warm_start: np.ndarray | None, outcome: BackendResult) -> BackendResult:
    """``outcome``, or the warm start when it is complete, feasible and better than what CP-SAT returned.

    A start off the grid is rounded onto it for the hint, which may cut it
    off (its separation rows are often tight), so CP-SAT alone can return
    worse than the start or nothing; the start itself is a solution of the
    model and is kept then.
    """
    x0 = model.feasible_start(warm_start, START_FEASIBILITY)
    if x0 is None:
        return outcome
    j0 = model.objective_value(x0)
    if outcome.x is not None and outcome.objective is not None and outcome.objective <= j0 + 1e-9 * max(1.0, abs(j0)):
        return outcome
    bound = outcome.best_bound if outcome.best_bound is not None and outcome.best_bound <= j0 else None
    return dataclasses.replace(
        outcome, status=Status.FEASIBLE, x=x0, objective=j0, best_bound=bound, gap=relative_gap(j0, bound),
        message=f"{outcome.message}; the warm start (J = {j0:.8g}) is returned: CP-SAT found nothing better",
        details={**outcome.details, "from_warm_start": True},
    )


def _completion_seconds(deadline: float | None, rows_seconds: float) -> float | None:
    """Time for completing a partial warm start on the grid (None: no time for it).

    At most :data:`HINT_COMPLETION_SECONDS`, at least 0.1 s, so it may end a little past the deadline on a
    small model (the start is often the only solution there is); on a big one CP-SAT's own start (about
    :data:`CPSAT_START_SHARE` of the time writing its rows took) has to fit before the deadline first.
    """
    if deadline is None:
        return HINT_COMPLETION_SECONDS
    left = deadline - time.perf_counter() - CPSAT_START_SHARE * rows_seconds
    if left < -MIN_CPSAT_SECONDS:
        return None
    return min(HINT_COMPLETION_SECONDS, max(MIN_SUBSOLVE_SECONDS, left))


def _budget(deadline: float | None, share: float, polish_seconds: float = 0.0) -> float | None:
    """Seconds for the next CP-SAT solve: ``share`` of what is left, less a reserve for the polish.

    The reserve is :data:`POLISH_RESERVE` of what is left, or ``polish_seconds`` (what one QP of this size
    took) when more, at most half of what is left and :data:`POLISH_RESERVE_MAX`; never below 0 s (the caller
    decides whether so little is worth starting CP-SAT for).
    """
    if deadline is None:
        return None
    left = max(deadline - time.perf_counter(), 0.0)
    reserve = min(POLISH_RESERVE_MAX, 0.5 * left, max(POLISH_RESERVE * left, polish_seconds))
    return max(0.0, share * (left - reserve))


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the CP-SAT backend."""
    registry.add_backend(CpsatBackend)
