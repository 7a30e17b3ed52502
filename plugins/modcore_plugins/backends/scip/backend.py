"""SCIP backend via pyscipopt: solves the neutral MIQP exactly (branch and bound).

The quadratic objective is written as one epigraph variable per squared term
(``t_j >= 0.5 P_jj x_j^2``, objective ``sum t_j + q'x + c``), which gives SCIP
a much tighter relaxation than one constraint for all of ``0.5 x'Px``; a
non-diagonal remainder of ``P`` gets one epigraph of its own.

Ipopt (SCIP's NLP heuristic) was seen to corrupt the heap inside MUMPS on
some scenes here; an Ipopt option file with ``mumps_pivot_order 0`` passed as
``nlpi/ipopt/optfile`` avoided it, and is written by default.  That file and
SCIP's status names are shared with the cvxpy backend's SCIP route in
:mod:`modcore.solver_support`.
"""

from __future__ import annotations

import contextlib
import math
import time
from typing import Any

import numpy as np

from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore import interrupt
from modcore.errors import ConfigError
from modcore.model import MIQPModel
from modcore.options import COMMON_SOLVE_OPTIONS, Option
from modcore.plugin import hookimpl
from modcore.progress import ProgressReporter
from modcore.solver_support import ipopt_option_file, scip_verdict
from .build_clock import UNLIMITED, BuildClock, BuildStopped
from .events import BoundProgress, IncumbentTrace, InterruptCheck, RootBound
from .profiles import PROFILES, profile_parameters


def _bound(value: float) -> float | None:
    return None if not math.isfinite(value) else float(value)


class ScipBackend(Backend):
    """Exact MIQP through SCIP (pyscipopt); takes binaries, a convex quadratic objective, MIP starts."""

    name = "scip"
    description = "SCIP branch-and-bound through pyscipopt (exact)"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=True, exact=True, indicator=True,
                                lazy=True, cuts=True, progress=True)
    requires_modules = ("pyscipopt",)
    solve_option_spec = {
        **COMMON_SOLVE_OPTIONS,
        "threads": Option(int | None, None, low=1, high=64, help="SCIP's lp/threads accepts at most 64"),
        "time_limit": Option(float | None, None, above=0, high=1e9, help="SCIP's limits/time accepts up to 1e20; "
                                                                         "the core's limit is 1e9 s"),
    }
    option_spec = {
        "parameters": Option(dict, {}, help="raw SCIP parameters, e.g. {'limits/nodes' = 1000}; set after the "
                                            "profile, so they override it"),
        "profile": Option(str, "default", choices=tuple(PROFILES), help="a table of SCIP parameters: 'default' "
                          "(SCIP's own), 'mod' (chosen by measurement on MOD models, profiles.MOD_PROFILE)"),
        "ipopt_workaround": Option(bool, True, help="pass 'mumps_pivot_order 0' to Ipopt (avoids a MUMPS heap "
                                                     "corruption seen here)"),
        "separable_objective": Option(bool, True, help="one epigraph variable per squared term (tighter "
                                                        "relaxation)"),
        "lazy_rows": Option(bool, True, help="give lazy rows to a constraint handler that adds them where "
                                              "violated (else up front)"),
    }

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        # Ipopt's option file lives in a private folder of this solve only (modcore.solver_support).
        with ipopt_option_file() if self.options["ipopt_workaround"] else contextlib.nullcontext() as optfile:
            return self._solve(model, options, optfile)

    def _solve(self, model: MIQPModel, options: SolveOptions, optfile: str | None) -> BackendResult:
        import pyscipopt

        start = time.perf_counter()
        progress = ProgressReporter(options.on_progress, self.name, start)
        progress.start()
        warm_start, completion = self._completed_start(model, options)
        scip = pyscipopt.Model(model.name)
        if not options.verbose:
            scip.hideOutput()
        self._set_parameters(scip, options, start, optfile)
        root = RootBound.install(scip)
        InterruptCheck.install(scip)  # SIGINT/SIGTERM (modcore.interrupt) stop the solve with its incumbent
        trace = IncumbentTrace.install(scip, start, progress if progress.active else None)
        if progress.active:
            BoundProgress.install(scip, progress)
        # the build checks the deadline and SIGINT/SIGTERM every few hundred items (GRID-25 at T = 1000 took
        # 15 s to write, for a 2 s limit): a stopped build returns no_solution without starting SCIP
        self._build_clock = BuildClock(None if options.time_limit is None else start + options.time_limit, start)
        try:
            variables = self._add_variables(scip, model)
            self._add_rows(scip, model, variables)
            epigraphs = self._add_objective(scip, model, variables)
            self._add_cuts(scip, model, variables, epigraphs)
            self._build_clock.check("the build")
        except BuildStopped as stop:
            return progress.end(self._build_stopped(stop, model, start, completion, warm_start))
        finally:
            self._build_clock = UNLIMITED
        lazy = self._install_lazy_rows(scip, model, variables)
        if warm_start is not None:
            if self._add_warm_start(scip, model, variables, warm_start, epigraphs):
                trace.record_start(model.objective_value(np.where(model.binary, np.round(warm_start), warm_start)))
        if options.time_limit is not None:
            remaining = max(0.01, options.time_limit - (time.perf_counter() - start))
            scip.setParam("limits/time", remaining)
        optimize_at = time.perf_counter()
        # under modcore.interrupt SIGINT and SIGTERM stop SCIP by its own handler (misc/catchctrlc), which also
        # stops sub-SCIPs and long LPs where no event reaches Python (the event handler alone took up to 27 s
        # on SQUARE-36); SIGTERM is relayed as SIGINT, SCIP's "pressed CTRL-C" line silenced
        remaining = None if options.time_limit is None else options.time_limit - (time.perf_counter() - start)
        with interrupt.native_sigint(silence_stdout=not options.verbose, seconds=remaining):
            scip.optimize()  # past its limit by interrupt.OVERRUN_GRACE_SECONDS, the relay stops it too
        outcome = self._outcome(scip, model, variables, start)
        if outcome.details.get("scip_status") == "userinterrupt" and interrupt.overran():
            outcome.message = "SCIP ran past its time limit and was stopped (status userinterrupt)"
        elif outcome.details.get("scip_status") == "userinterrupt" and interrupt.handling() and not interrupt.requested():
            interrupt.request()  # SCIP's own handler caught the SIGINT: the strategy stops too
        outcome.root_bound = root.value(scip)
        outcome.incumbents, from_start = trace.finish(scip, outcome.objective, optimize_at - start,
                                                      options.warm_start is not None)
        outcome.details["first_incumbent_from_start"] = from_start
        if lazy is not None:
            outcome.details["lazy"] = lazy.stats.as_dict()
        if completion is not None:
            outcome.details["warm_start_completion"] = completion
        return progress.end(outcome)

    def _completed_start(self, model: MIQPModel, options: SolveOptions) -> tuple[np.ndarray | None, str | None]:
        """The warm start, its NaN values first completed by a quick SCIP solve with the others fixed.

        SCIP's own completion of a partial start (heuristic ``completesol``)
        ran to the time limit on the time-limit scene and found its solution
        only then, so under load it found none; with the start's values fixed,
        what is left (the encoding's binaries) is settled in presolve.  The
        planner does the same before calling (:func:`modcore.warm_start.complete_warm_start`);
        this makes a direct call as good.  A start that cannot be completed
        is handed over as it is.
        """
        x0 = options.warm_start
        if x0 is None:
            return None, None
        x0 = np.asarray(x0, float)
        if x0.shape != (model.n_variables,) or not np.isnan(x0).any():
            return x0, None
        from modcore.warm_start import complete_warm_start

        return complete_warm_start(model, x0, self, options)

    @staticmethod
    def _build_stopped(stop: BuildStopped, model: MIQPModel, start: float, completion: str | None,
                       warm_start: np.ndarray | None = None) -> BackendResult:
        """A build stopped by the time limit or a signal: SCIP was not started.

        ``no_solution``, unless the warm start is complete and satisfies the
        model: then it is the solution there is, returned ``feasible`` with no
        bound (the planner verifies it like any other).
        """
        size = f"{model.n_variables:,} variables, {model.n_rows:,} rows"
        if stop.reason == "time_limit":
            message = f"time limit reached while writing SCIP's model ({size}; stopped in {stop.where} " \
                      f"after {stop.seconds:.2f} s): SCIP not started"
        else:
            message = f"SCIP's model build stopped by {interrupt.signal_name() or 'a stop request'} " \
                      f"(in {stop.where} after {stop.seconds:.2f} s): SCIP not started"
        details: dict[str, Any] = {"build_stopped": stop.reason, "build_stopped_in": stop.where,
                                   "build_seconds": round(stop.seconds, 6)}
        if completion is not None:
            details["warm_start_completion"] = completion
        start_x = model.feasible_start(warm_start, START_FEASIBILITY)
        if start_x is not None:
            details["from_warm_start"] = True
            return BackendResult(Status.FEASIBLE, x=start_x, objective=model.objective_value(start_x),
                                 wall_seconds=time.perf_counter() - start, details=details,
                                 message=f"{message}; the warm start is returned")
        return BackendResult(Status.NO_SOLUTION, wall_seconds=time.perf_counter() - start, message=message,
                             details=details)

    # ---- building ------------------------------------------------------------------
    _build_clock: BuildClock = UNLIMITED
    """Checked by the build loops: the running solve's deadline and stop flag (:mod:`.build_clock`)."""

    def _set_parameters(self, scip: Any, options: SolveOptions, start: float, optfile: str | None = None) -> None:
        if optfile is not None:
            scip.setParam("nlpi/ipopt/optfile", optfile)
        if options.mip_gap is not None:
            scip.setParam("limits/gap", options.mip_gap)
        if options.seed is not None:
            scip.setParam("randomization/randomseedshift", int(options.seed))
        if options.threads is not None:
            scip.setParam("lp/threads", int(options.threads))
        if options.stop_at_objective is not None:
            scip.setParam("limits/primal", float(options.stop_at_objective))
        for key, value in profile_parameters(self.options["profile"]).items():
            scip.setParam(key, value)  # the profile first: the raw parameters below override it
        for key, value in dict(self.options["parameters"]).items():
            try:
                scip.setParam(key, value)
            except (KeyError, LookupError, TypeError, ValueError, OverflowError) as exc:
                raise ConfigError(f"backend 'scip': parameter {key!r} = {value!r} refused by SCIP: {exc}") from None

    def _add_variables(self, scip: Any, model: MIQPModel) -> list[Any]:
        lb, ub, binary, q = model.lb, model.ub, model.binary, model.q
        return [
            scip.addVar(name=f"x{j}", vtype="B" if binary[j] else "C", lb=_bound(lb[j]), ub=_bound(ub[j]), obj=float(q[j]))
            for j in self._build_clock.counted(range(model.n_variables), "the variables")
        ]

    def _add_rows(self, scip: Any, model: MIQPModel, variables: list[Any]) -> None:
        from pyscipopt.scip import Expr, ExprCons, Term

        a = model.A.tocsr()
        lower, upper = model.row_lower, model.row_upper
        indicator, indicator_value = model.row_indicator, model.row_indicator_value
        for r in self._build_clock.counted(np.flatnonzero(~self._lazy_row_mask(model)), "the rows"):
            begin, end = a.indptr[r], a.indptr[r + 1]
            terms = {Term(variables[c]): float(v) for c, v in zip(a.indices[begin:end], a.data[begin:end])}
            if indicator[r] >= 0:
                self._add_indicator_row(scip, terms, lower[r], upper[r], variables[indicator[r]],
                                        indicator_value[r] == 1, f"r{r}")
                continue
            scip.addCons(ExprCons(Expr(terms), lhs=_bound(lower[r]), rhs=_bound(upper[r])), name=f"r{r}")

    @staticmethod
    def _add_indicator_row(scip: Any, terms: dict, lower: float, upper: float, binary: Any, active_one: bool,
                           name: str) -> None:
        """``binary = (1 if active_one else 0) -> lower <= sum terms <= upper``: one indicator constraint per finite side."""
        from pyscipopt.scip import Expr, ExprCons

        if not terms:  # a constant row: it either always holds or forbids its binary's value
            if lower > 0 or upper < 0:
                scip.addCons(binary == (0.0 if active_one else 1.0), name=f"{name}_off")
            return
        if math.isfinite(lower):
            scip.addConsIndicator(ExprCons(Expr(terms), lhs=float(lower)), binvar=binary, activeone=active_one,
                                  name=f"{name}_lo")
        if math.isfinite(upper):
            scip.addConsIndicator(ExprCons(Expr(terms), rhs=float(upper)), binvar=binary, activeone=active_one,
                                  name=f"{name}_up")

    def _add_objective(self, scip: Any, model: MIQPModel, variables: list[Any]) -> dict[int, Any]:
        """The objective as epigraphs; returns the epigraph variable of each separable squared term."""
        p = model.P.tocoo()
        diagonal = p.row == p.col
        off_diagonal = ~diagonal & (p.data != 0)
        if not self.options["separable_objective"]:
            # Variables whose term an objective row reads keep their own epigraph.
            named = {int(j) for rows in model.objective_rows for j in np.unique(rows.part)}
            diagonal = diagonal & np.isin(p.row, list(named))
            off_diagonal = (p.data != 0) & ~diagonal
        weights: dict[int, float] = {}
        for j, v in zip(p.row[diagonal], p.data[diagonal]):
            weights[int(j)] = weights.get(int(j), 0.0) + 0.5 * float(v)
        epigraphs: dict[int, Any] = {}
        for j, w in self._build_clock.counted(weights.items(), "the objective's squares"):
            if w > 0:
                t = scip.addVar(name=f"sq{j}", lb=0.0, ub=None, obj=1.0)
                scip.addCons(t >= w * variables[j] * variables[j], name=f"sq{j}")
                epigraphs[j] = t
        if off_diagonal.any():
            z = scip.addVar(name="quad", lb=0.0, ub=None, obj=1.0)
            expr = pyscipopt_quicksum(
                0.5 * float(v) * variables[int(i)] * variables[int(j)]
                for i, j, v in self._build_clock.counted(
                    zip(p.row[off_diagonal], p.col[off_diagonal], p.data[off_diagonal]), "the objective's products")
            )
            scip.addCons(z >= expr, name="quad")
        if model.constant:
            scip.addObjoffset(model.constant)
        return epigraphs

    def _add_cuts(self, scip: Any, model: MIQPModel, variables: list[Any], epigraphs: dict[int, Any]) -> None:
        """Cone rows as nonlinear constraints, objective rows as linear rows on the epigraph variables."""
        from pyscipopt import quicksum

        for rows in model.cone_rows:
            for r in self._build_clock.counted(range(len(rows.epigraph)), f"the cone rows {rows.name!r}"):
                lhs = quicksum(float(w) * variables[int(j)] * variables[int(j)]
                               for w, j in zip(rows.weight[r], rows.square[r]) if w > 0)
                rhs = variables[int(rows.epigraph[r])]
                if rows.scale[r] >= 0:
                    rhs = rhs * variables[int(rows.scale[r])]
                scip.addCons(lhs <= rhs, name=f"{rows.name}_{r}")
        q = model.q
        for rows in model.objective_rows:
            linear = rows.linear.tocsr()
            for r in self._build_clock.counted(range(len(rows.lower)), f"the objective rows {rows.name!r}"):
                expr = quicksum(float(v) * variables[int(c)]
                                for c, v in zip(linear.indices[linear.indptr[r]:linear.indptr[r + 1]],
                                                linear.data[linear.indptr[r]:linear.indptr[r + 1]]))
                for c, j in zip(rows.coef[r], rows.part[r]):
                    if c == 0:
                        continue
                    j = int(j)
                    term = (epigraphs[j] if j in epigraphs else 0.0) + float(q[j]) * variables[j]
                    expr = expr + float(c) * term
                scip.addCons(expr >= float(rows.lower[r]), name=f"{rows.name}_{r}")

    def _add_warm_start(self, scip: Any, model: MIQPModel, variables: list[Any], x0: np.ndarray,
                        epigraphs: dict[int, Any] | None = None) -> bool:
        """The start as a MIP start: a complete one as a solution SCIP checks and keeps, else a partial one.

        A partial solution (NaN where the start leaves a value to SCIP) goes
        through SCIP's ``completesol`` heuristic, which re-solves the
        continuous part too: from a complete start it returned a slightly
        worse point than the start itself.  So a complete start that
        satisfies the model to :data:`START_FEASIBILITY` is also given as a
        full solution, epigraph variables included, which SCIP keeps as it
        is; the partial one stays (``completesol`` may still improve on it,
        or repair a start that is not feasible).  Returns True when the
        start went in as a complete solution (SCIP's event handlers do not
        see a solution added before the solve, so the trace records it
        itself).
        """
        x0 = np.asarray(x0, float)
        if x0.shape != (model.n_variables,):
            raise ConfigError(f"backend 'scip': warm start has {x0.size} values, the model {model.n_variables}")
        values = np.where(model.binary, np.round(x0), x0)
        solution = model.feasible_start(x0, START_FEASIBILITY)
        complete = solution is not None and self._try_complete_start(scip, model, variables, solution, epigraphs or {})
        sol = scip.createPartialSol()
        for j in np.flatnonzero(np.isfinite(values)):
            scip.setSolVal(sol, variables[j], float(values[j]))
        scip.addSol(sol)
        return bool(complete)

    @staticmethod
    def _try_complete_start(scip: Any, model: MIQPModel, variables: list[Any], x: np.ndarray,
                            epigraphs: dict[int, Any]) -> bool:
        """Give SCIP the complete start ``x`` (with its epigraph values) as a checked solution; True if it took it."""
        weight = 0.5 * model.P.diagonal()
        rest = 0.5 * float(x @ (model.P @ x))
        sol = scip.createSol()
        for j, var in enumerate(variables):
            scip.setSolVal(sol, var, float(x[j]))
        for j, t in epigraphs.items():
            square = float(weight[j] * x[j] * x[j])
            scip.setSolVal(sol, t, square)
            rest -= square
        quad = [v for v in scip.getVars() if v.name == "quad"]
        if quad:
            scip.setSolVal(sol, quad[0], max(0.0, rest))
        try:
            return bool(scip.addSol(sol, free=True))  # before solving, SCIP checks it when the problem is transformed
        except Exception:  # noqa: BLE001 -- refused: the partial start serves
            return False

    def _lazy_row_mask(self, model: MIQPModel) -> np.ndarray:
        """Rows left to the lazy-row constraint handler (none with option ``lazy_rows`` off)."""
        if not self.options["lazy_rows"]:
            return np.zeros(model.n_rows, bool)
        from .lazy_rows import lazy_row_mask

        return lazy_row_mask(model)

    def _install_lazy_rows(self, scip: Any, model: MIQPModel, variables: list[Any]) -> Any:
        """The constraint handler of the lazy rows (:mod:`.lazy_rows`), or None without any."""
        rows = np.flatnonzero(self._lazy_row_mask(model))
        if rows.size == 0:
            return None
        from .lazy_rows import install

        return install(scip, model, variables, rows)

    # ---- reading back ----------------------------------------------------------------
    @staticmethod
    def _best_solution(scip: Any, model: MIQPModel, variables: list[Any]) -> tuple[np.ndarray, float]:
        """The best of SCIP's best solutions by the model's own objective, and that objective.

        SCIP's objective of a solution sums the epigraph variables, each of
        which may sit below its square by the feasibility tolerance; over
        hundreds of squares its value was 2e-4 below the model's at the same
        point, and a start kept as the incumbent lost to a point that only
        looked better.  So the objective is recomputed from ``x``
        (``0.5 x'Px + q'x + c``) and the best of the first
        :data:`SOLUTIONS_COMPARED` solutions by that value is returned.
        """
        best: tuple[np.ndarray, float] | None = None
        for sol in scip.getSols()[:SOLUTIONS_COMPARED]:
            x = np.array([scip.getSolVal(sol, v) for v in variables])
            x[model.binary] = np.round(x[model.binary])
            objective = model.objective_value(x)
            if best is None or objective < best[1]:
                best = (x, objective)
        assert best is not None
        return best

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        raw = scip.getStatus()
        n_solutions = scip.getNSols()
        x = objective = None
        if n_solutions > 0:
            x, objective = self._best_solution(scip, model, variables)
        bound = float(scip.getDualbound())
        verdict = scip_verdict(raw)
        if verdict == "optimal":
            status = Status.OPTIMAL
        elif verdict == "infeasible":
            status = Status.INFEASIBLE
        elif verdict == "limit":
            status = Status.FEASIBLE if n_solutions else Status.NO_SOLUTION
        else:
            status = Status.ERROR
        if status is Status.OPTIMAL and x is None:
            status = Status.ERROR
        return BackendResult(
            status=status,
            x=x,
            objective=objective,
            best_bound=bound if math.isfinite(bound) and abs(bound) < 1e19 else None,
            gap=_gap(status, objective, bound),
            wall_seconds=time.perf_counter() - start,
            message=f"SCIP status {raw}",
            nodes=int(scip.getNNodes()),
            details={"scip_status": raw, "solutions": n_solutions, "solving_seconds": scip.getSolvingTime()},
        )


START_FEASIBILITY = 1e-6
"""Largest violation of the model at which a complete warm start is given to SCIP as a solution."""


SOLUTIONS_COMPARED = 10
"""SCIP's best solutions (by its own objective) among which the best by the model's objective is returned."""


def _gap(status: Status, objective: float | None, bound: float) -> float | None:
    """Relative gap of the incumbent; 0 for a proven optimum whose bound is unreadable."""
    gap = relative_gap(objective, bound if abs(bound) < 1e19 else None)
    if gap is None and status is Status.OPTIMAL:
        return 0.0
    return gap


def pyscipopt_quicksum(terms: Any) -> Any:
    """``pyscipopt.quicksum`` (imported late so that this module imports without SCIP)."""
    import pyscipopt

    return pyscipopt.quicksum(terms)


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the SCIP backend."""
    registry.add_backend(ScipBackend)
