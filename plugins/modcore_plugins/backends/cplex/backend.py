"""CPLEX backend via IBM's ``cplex`` package: the neutral MIQP solved natively (the paper's solver).

The model goes to CPLEX as it is: binaries as ``B`` columns, the objective
``0.5 x'Px + q'x + c`` as CPLEX's own quadratic objective (branch and bound
with QP relaxations), rows as ranged linear rows (lazy ones too, up front),
indicator rows as CPLEX indicator constraints, a warm start as a MIP start.
Cuts (cone and objective rows) are not read: CPLEX solves the same problem
without them.  CPLEX's lazy constraint pool was tried for the lazy rows and
left a solution violating them by 2.5 m on ``one_obstacle`` (the suite's
lazy probe; CPLEX 22.2 CE, with or without the callback), so the backend
does not declare ``lazy``.

The ``cplex`` package on the package index is the Community Edition: it
refuses a model of more than 1000 variables or 1000 rows (CPLEX error 1016).
:meth:`CplexBackend.size_refusal` says so before anything is built, naming
the model's size and the limit; the limit is found once per process by
offering CPLEX a 1001-column problem (a full licence takes it), or given by
the option ``size_limit``.  Error 1016 itself, if it comes all the same, is
raised as the same :class:`~modcore.errors.PluginError`.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore.errors import ConfigError, PluginError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.progress import ProgressReporter
from .callbacks import ProgressRecorder

COMMUNITY_EDITION_LIMIT = 1000
"""Variables, and rows (linear, indicator, lazy and quadratic ones together), the Community Edition takes."""

LICENCE_ERROR = 1016
"""CPLEX's error code for a model beyond the Community Edition's size limits."""

OPTIMAL_GAP = 1e-4
"""A stop CPLEX calls optimal is reported ``optimal`` only within this relative gap (the promised tolerance)."""

START_FEASIBILITY = 1e-6
"""Largest violation of the model at which a complete warm start is kept as the incumbent."""


class CplexBackend(Backend):
    """Exact MIQP through CPLEX (``cplex``); binaries, a convex quadratic objective, MIP starts, indicator rows."""

    name = "cplex"
    description = "IBM CPLEX through its Python API (exact; the PyPI package is the Community Edition, 1000 x 1000)"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=True, exact=True, indicator=True,
                                lazy=False, cuts=False, progress=True)
    requires_modules = ("cplex",)
    option_spec = {
        "size_limit": Option(int | None, None, low=1,
                             help="variables and rows the licence takes; None: found out once per process "
                                  "(1000 for the Community Edition, none for a full licence)"),
        "parameters": Option(dict, {}, help="raw CPLEX parameters by dotted name, e.g. "
                                            "{'mip.strategy.search' = 1, 'emphasis.mip' = 2}"),
    }

    # ---- the licence ---------------------------------------------------------------------
    def size_limit(self) -> int | None:
        """Variables and rows this CPLEX takes: the option, else what the installed edition allows (None: no limit)."""
        given = self.options["size_limit"]
        return int(given) if given is not None else installed_size_limit()

    def size_refusal(self, model: MIQPModel) -> str | None:
        """Why the licence refuses ``model`` (one line naming its size and the limit), or None when it fits.

        The conformance suite records a check whose model this refuses as
        skipped with this reason; :meth:`solve` raises it as a PluginError.
        """
        limit = self.size_limit()
        if limit is None:
            return None
        size = cplex_size(model)
        if size.variables <= limit and size.rows <= limit:
            return None
        return (f"the CPLEX Community Edition takes at most {limit} variables and {limit} rows; model "
                f"{model.name!r} would be {size.variables} variables and {size.rows} rows ({size.describe()}); "
                "use a full CPLEX licence (backend option size_limit) or another backend")

    # ---- solving ------------------------------------------------------------------------
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        import cplex
        from cplex.exceptions import CplexError

        start = time.perf_counter()
        refusal = self.size_refusal(model)
        if refusal is not None:
            raise PluginError(f"backend 'cplex': {refusal}")
        progress = ProgressReporter(options.on_progress, self.name, start)
        progress.start()
        warm_start, completion = self._completed_start(model, options)
        problem = cplex.Cplex()
        try:
            self._quiet(problem, options.verbose)
            self._set_parameters(problem, options)
            self._add_variables(problem, model)
            self._add_rows(problem, model)
            self._add_objective(problem, model)
            recorder = ProgressRecorder.install(problem, start, options.stop_at_objective, model.n_binaries > 0,
                                                progress if progress.active else None)
            start_objective = self._add_warm_start(problem, model, warm_start, recorder)
            if options.time_limit is not None:
                problem.parameters.timelimit.set(max(0.01, options.time_limit - (time.perf_counter() - start)))
            solve_at = time.perf_counter()
            problem.solve()
            solved_at = time.perf_counter()
            outcome = self._outcome(problem, model, start, warm_start if start_objective is not None else None)
            outcome.details["solve_seconds"] = round(solved_at - solve_at, 6)
        except CplexError as exc:
            problem.end()
            if _error_code(exc) == LICENCE_ERROR:
                size = cplex_size(model)
                raise PluginError(f"backend 'cplex': CPLEX refused model {model.name!r} ({size.variables} variables, "
                                  f"{size.rows} rows) under its licence: {_error_text(exc)}; the Community Edition "
                                  f"takes at most {COMMUNITY_EDITION_LIMIT} variables and rows") from None
            return progress.end(BackendResult(Status.ERROR, wall_seconds=time.perf_counter() - start,
                                              message=f"CPLEX error: {_error_text(exc)}"))
        outcome.root_bound = _root_bound(recorder.root_bound, outcome)
        outcome.incumbents = recorder.trace(outcome.objective, solved_at - start)
        outcome.details["stopped_at_objective"] = recorder.stopped_at_objective
        if completion is not None:
            outcome.details["warm_start_completion"] = completion
        problem.end()
        outcome.wall_seconds = time.perf_counter() - start
        return progress.end(outcome)

    def _completed_start(self, model: MIQPModel, options: SolveOptions) -> tuple[np.ndarray | None, str | None]:
        """The warm start, its NaN values first completed with the others fixed (as the planner does)."""
        x0 = options.warm_start
        if x0 is None:
            return None, None
        x0 = np.asarray(x0, float)
        if x0.shape != (model.n_variables,):
            raise ConfigError(f"backend 'cplex': warm start has {x0.size} values, the model {model.n_variables}")
        if not np.isnan(x0).any():
            return x0, None
        from modcore.warm_start import complete_warm_start

        return complete_warm_start(model, x0, self, options)

    # ---- building -----------------------------------------------------------------------
    @staticmethod
    def _quiet(problem: Any, verbose: bool) -> None:
        if not verbose:
            for stream in (problem.set_log_stream, problem.set_results_stream, problem.set_warning_stream,
                           problem.set_error_stream):
                stream(None)

    def _set_parameters(self, problem: Any, options: SolveOptions) -> None:
        params = problem.parameters
        if options.mip_gap is not None:
            params.mip.tolerances.mipgap.set(float(options.mip_gap))
        if options.threads is not None:
            params.threads.set(int(options.threads))
        if options.seed is not None:
            params.randomseed.set(int(options.seed) % 2_147_483_647)
        for key, value in dict(self.options["parameters"]).items():
            target: Any = params
            try:
                for part in str(key).split("."):
                    target = getattr(target, part)
                target.set(value)
            except Exception as exc:  # noqa: BLE001 -- an unknown name or a value CPLEX refuses: one clear line
                raise ConfigError(f"backend 'cplex': parameter {key!r} = {value!r} refused: "
                                  f"{_error_text(exc) or type(exc).__name__}") from None

    @staticmethod
    def _add_variables(problem: Any, model: MIQPModel) -> None:
        import cplex

        lb = np.where(np.isfinite(model.lb), model.lb, -cplex.infinity)
        ub = np.where(np.isfinite(model.ub), model.ub, cplex.infinity)
        columns: dict[str, Any] = {"obj": model.q.tolist(), "lb": lb.tolist(), "ub": ub.tolist()}
        if model.n_binaries:
            columns["types"] = "".join("B" if b else "C" for b in model.binary)
        problem.variables.add(**columns)

    def _add_rows(self, problem: Any, model: MIQPModel) -> None:
        a = _Rows(*model.row_arrays())  # A's CSR arrays, without scipy
        lower, upper = model.row_lower, model.row_upper
        indicator = model.row_indicator
        plain = [r for r in range(model.n_rows) if indicator[r] < 0 and not _free(lower[r], upper[r])]
        if plain:
            senses, rhs, ranges = zip(*(_ranged(lower[r], upper[r]) for r in plain))
            problem.linear_constraints.add(lin_expr=[_row(a, r) for r in plain], senses="".join(senses),
                                           rhs=list(rhs), range_values=list(ranges))
        self._add_indicator_rows(problem, model, a)

    @staticmethod
    def _add_indicator_rows(problem: Any, model: MIQPModel, a: Any) -> None:
        """``z = v -> lower <= a x <= upper`` as CPLEX indicator constraints (``complemented`` when v = 0)."""
        lower, upper = model.row_lower, model.row_upper
        indicator, value = model.row_indicator, model.row_indicator_value
        batch: list[tuple[list, str, float, int, int]] = []
        for r in np.flatnonzero(indicator >= 0):
            row, on_zero = _row(a, r), int(value[r] == 0)
            if not row[0]:  # a constant row: it always holds, or it forbids its binary's value
                if lower[r] > 0 or upper[r] < 0:  # the binary may not take the value that switches it on
                    if on_zero:
                        problem.variables.set_lower_bounds(int(indicator[r]), 1.0)
                    else:
                        problem.variables.set_upper_bounds(int(indicator[r]), 0.0)
                continue
            batch += [(row, sense, side, int(indicator[r]), on_zero) for sense, side in _one_sided(lower[r], upper[r])]
        if batch:
            rows, senses, sides, binaries, complemented = zip(*batch)
            problem.indicator_constraints.add_batch(lin_expr=list(rows), sense="".join(senses), rhs=list(sides),
                                                    indvar=list(binaries), complemented=list(complemented))

    @staticmethod
    def _add_objective(problem: Any, model: MIQPModel) -> None:
        """CPLEX's objective is ``q'x + 0.5 x'Qx`` (plus an offset): ``Q`` is ``P`` itself, column by column."""
        import cplex

        if model.has_quadratic_objective and model.is_separable:
            problem.objective.set_quadratic(model.p_diagonal().tolist())  # a list of floats: the diagonal
        elif model.has_quadratic_objective:
            p = ((model.P + model.P.T) * 0.5).tocsc()
            p.eliminate_zeros()
            problem.objective.set_quadratic([
                cplex.SparsePair(ind=p.indices[p.indptr[j]:p.indptr[j + 1]].tolist(),
                                 val=p.data[p.indptr[j]:p.indptr[j + 1]].tolist())
                for j in range(model.n_variables)])
        if model.constant:
            problem.objective.set_offset(float(model.constant))

    @staticmethod
    def _add_warm_start(problem: Any, model: MIQPModel, x0: np.ndarray | None,
                        recorder: ProgressRecorder) -> float | None:
        """The start as a MIP start; returns its objective when it is complete and feasible (kept as the incumbent)."""
        import cplex

        if x0 is None:
            return None
        values = np.where(model.binary, np.round(x0), x0)
        known = np.flatnonzero(np.isfinite(values))
        complete = known.size == model.n_variables and model.max_violation(values) <= START_FEASIBILITY
        effort = problem.MIP_starts.effort_level
        if model.n_binaries:
            problem.MIP_starts.add(cplex.SparsePair(ind=known.tolist(), val=values[known].tolist()),
                                   effort.repair if complete else effort.solve_MIP, "modcore_start")
        if not complete:
            return None
        objective = model.objective_value(values)
        recorder.record_start(objective)
        return objective

    # ---- reading back -------------------------------------------------------------------
    def _outcome(self, problem: Any, model: MIQPModel, start: float, kept_start: np.ndarray | None) -> BackendResult:
        solution = problem.solution
        code, text = int(solution.get_status()), str(solution.get_status_string())
        is_mip = bool(model.n_binaries)
        x = objective = None
        if solution.get_solution_type() != solution.type.none:
            x = np.asarray(solution.get_values(), float)
            x[model.binary] = np.round(x[model.binary])
            objective = model.objective_value(x)
        bound = _reported_bound(solution, code, is_mip)
        if kept_start is not None:
            start_values = np.where(model.binary, np.round(kept_start), kept_start)
            start_objective = model.objective_value(start_values)
            if objective is None or start_objective < objective:
                x, objective = start_values, start_objective
                bound = None if bound is None else min(bound, start_objective)
        status = _status(code, x is not None, is_mip, relative_gap(objective, bound), _bounded(model))
        gap = relative_gap(objective, bound)
        if status is Status.OPTIMAL and gap is None:
            gap = 0.0
        return BackendResult(
            status=status,
            x=x if status.has_solution else None,
            objective=objective if status.has_solution else None,
            best_bound=bound if status is not Status.INFEASIBLE else None,
            gap=gap if status.has_solution else None,
            wall_seconds=time.perf_counter() - start,
            message=f"CPLEX status {code} ({text})",
            nodes=int(solution.progress.get_num_nodes_processed()) if is_mip else None,
            details={"cplex_status": code, "cplex_status_text": text, "cplex_version": problem.get_version()},
        )


@dataclass(frozen=True)
class CplexSize:
    """What a model becomes in CPLEX: columns, and rows of each kind (the Community Edition counts them together)."""

    variables: int
    linear: int
    indicator: int

    @property
    def rows(self) -> int:
        """Every row CPLEX counts against its limit (linear and indicator constraints; lazy ones would count too)."""
        return self.linear + self.indicator

    def describe(self) -> str:
        """The rows by kind, e.g. ``685 linear, 0 indicator``."""
        return f"{self.linear} linear, {self.indicator} indicator rows"


def cplex_size(model: MIQPModel) -> CplexSize:
    """The size of ``model`` as the backend gives it to CPLEX (free rows dropped, ranged indicator rows split)."""
    lower, upper, indicator = model.row_lower, model.row_upper, model.row_indicator
    sides = np.isfinite(lower).astype(int) + np.isfinite(upper).astype(int)
    sides = np.where(np.isfinite(lower) & (lower == upper), 1, sides)
    is_indicator = indicator >= 0
    linear = int(np.count_nonzero(~is_indicator & (sides > 0)))
    return CplexSize(model.n_variables, linear, int(sides[is_indicator].sum()))


@functools.lru_cache(maxsize=1)
def installed_size_limit() -> int | None:
    """The size limit of the installed CPLEX: 1000 when a 1001-column problem is refused (error 1016), else None."""
    import cplex
    from cplex.exceptions import CplexError

    probe = cplex.Cplex()
    try:
        CplexBackend._quiet(probe, False)
        n = COMMUNITY_EDITION_LIMIT + 1
        probe.variables.add(obj=[1.0] * n, lb=[0.0] * n, ub=[1.0] * n)
        probe.solve()
        return None
    except CplexError as exc:
        if _error_code(exc) == LICENCE_ERROR:
            return COMMUNITY_EDITION_LIMIT
        raise
    finally:
        probe.end()


# ---- rows ---------------------------------------------------------------------------------
class _Rows:
    """The row matrix as CSR arrays (``MIQPModel.row_arrays``): all that :func:`_row` reads."""

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, data: np.ndarray) -> None:
        self.indptr, self.indices, self.data = indptr, indices, data


def _row(a: Any, r: int) -> list[list]:
    begin, end = a.indptr[r], a.indptr[r + 1]
    return [a.indices[begin:end].tolist(), a.data[begin:end].tolist()]


def _free(lower: float, upper: float) -> bool:
    return not math.isfinite(lower) and not math.isfinite(upper)


def _ranged(lower: float, upper: float) -> tuple[str, float, float]:
    """CPLEX's ``(sense, rhs, range)`` of ``lower <= a x <= upper`` (``R``: ``rhs <= a x <= rhs + range``)."""
    if math.isfinite(lower) and math.isfinite(upper):
        return ("E", float(lower), 0.0) if lower == upper else ("R", float(lower), float(upper - lower))
    return ("G", float(lower), 0.0) if math.isfinite(lower) else ("L", float(upper), 0.0)


def _one_sided(lower: float, upper: float) -> list[tuple[str, float]]:
    """The row as one-sided rows (indicator constraints take no range)."""
    if math.isfinite(lower) and lower == upper:
        return [("E", float(lower))]
    return ([("G", float(lower))] if math.isfinite(lower) else []) + ([("L", float(upper))] if math.isfinite(upper) else [])


# ---- the answer ---------------------------------------------------------------------------
_MIP_OPTIMAL = {101, 102}  # optimal; optimal within the gap tolerance
_MIP_INFEASIBLE = {103}
_INFEASIBLE_OR_UNBOUNDED = {119, 4}
_LP_OPTIMAL = {1}
_LP_INFEASIBLE = {3}
_UNBOUNDED = {2, 118}
_LIMIT_NO_SOLUTION = {106, 108, 110, 112, 114, 132, 10, 11, 12, 13, 25}
"""Stops by a limit (nodes, time, memory, an abort, deterministic time) with nothing found."""


def _status(code: int, has_point: bool, is_mip: bool, gap: float | None, bounded: bool) -> Status:
    """The modcore status of a CPLEX status code: ``optimal`` only with a proof within :data:`OPTIMAL_GAP`."""
    if code in (_MIP_OPTIMAL if is_mip else _LP_OPTIMAL) and has_point:
        return Status.OPTIMAL if (gap is not None and gap <= OPTIMAL_GAP) or code in _LP_OPTIMAL else Status.FEASIBLE
    if code in _MIP_INFEASIBLE | _LP_INFEASIBLE:
        return Status.INFEASIBLE
    if code in _INFEASIBLE_OR_UNBOUNDED and not has_point:
        return Status.INFEASIBLE if bounded else Status.ERROR  # a bounded convex model cannot be unbounded
    if code in _UNBOUNDED:
        return Status.ERROR
    if has_point:
        return Status.FEASIBLE
    return Status.NO_SOLUTION if code in _LIMIT_NO_SOLUTION else Status.ERROR


def _bounded(model: MIQPModel) -> bool:
    """Every variable has finite bounds: the model (convex objective) cannot be unbounded."""
    return bool(np.all(np.isfinite(model.lb)) and np.all(np.isfinite(model.ub)))


def _reported_bound(solution: Any, code: int, is_mip: bool) -> float | None:
    """CPLEX's proven lower bound (with the objective's offset); a QP's only when it is proven optimal."""
    try:
        value = float(solution.MIP.get_best_objective()) if is_mip else (
            float(solution.get_objective_value()) if code in _LP_OPTIMAL else math.nan)
    except Exception:  # noqa: BLE001 -- no bound known at this stage
        return None
    return value if math.isfinite(value) and abs(value) < 1e20 else None


def _root_bound(seen: float | None, outcome: BackendResult) -> float | None:
    """The bound at the root: the best the callback saw at node 0, or the final one when nothing was branched on."""
    if outcome.nodes == 0 and outcome.best_bound is not None:
        return outcome.best_bound if seen is None else max(seen, outcome.best_bound)
    if seen is None or outcome.best_bound is None:
        return seen
    return min(seen, outcome.best_bound)


def _error_code(exc: BaseException) -> int | None:
    args = getattr(exc, "args", ())
    return int(args[2]) if len(args) >= 3 and isinstance(args[2], int) else None


def _error_text(exc: BaseException) -> str:
    args = getattr(exc, "args", ())
    text = args[0] if args else str(exc)
    return " ".join(str(text).split())


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the CPLEX backend."""
    registry.add_backend(CplexBackend)
