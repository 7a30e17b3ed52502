"""QP backend via qpsolvers: solves a neutral model without free binaries.

It is the backend the polish (:mod:`modcore.polish`: a solution's binaries
fixed, the continuous QP re-solved), relaxation bounds and probing run; it
polishes nothing itself.

The model's two-sided rows ``l <= Ax <= u`` become qpsolvers' ``A x = b``
(rows with ``l == u``) and ``G x <= h`` (each finite side of the others);
finite variable bounds become rows of ``G`` too, so that no solver sees an
infinite right-hand side.  Fixed variables (``lb == ub``: the binaries fixed
by :func:`modcore.polish.fix_binaries`, the start state) are substituted out
first, which leaves interior-point solvers a problem with a strict interior.

Any solver qpsolvers has can be chosen with the option ``solver`` (default
``clarabel``); the solver's own status is reported, and an infeasible QP is
reported as ``infeasible``.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp

from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status
from modcore.errors import ConfigError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.progress import fires_start_and_end

TIME_LIMIT_OPTION = {
    "clarabel": "time_limit",
    "highs": "time_limit",
    "osqp": "time_limit",
    "piqp": None,
    "proxqp": None,
    "scs": "time_limit_secs",
    "gurobi": "TimeLimit",
    "mosek": None,
}
"""The keyword each qpsolvers solver takes for a time limit (None: not mapped)."""

QUIET_OPTIONS = {"highs": {"output_flag": False}}
"""Options that keep a solver's banner off the terminal unless the solve is verbose."""

FEASIBILITY_TOLERANCE = 1e-6
"""Largest row or bound violation accepted from a solver that did not report success."""


class QpsolversBackend(Backend):
    """Convex QP through any qpsolvers solver; needs every binary fixed (``lb == ub``)."""

    name = "qpsolvers"
    description = "convex QP (every binary fixed) through qpsolvers, run by the polish (clarabel, highs, osqp, ...)"
    capabilities = Capabilities(binary=False, quadratic_objective=True, warm_start=False, exact=True, progress=True)
    requires_modules = ("qpsolvers",)
    option_spec = {
        "solver": Option(str, "clarabel", help="a solver qpsolvers has here (qpsolvers.available_solvers)"),
        "solver_options": Option(dict, {}, help="keyword options passed to that solver, e.g. "
                                                 "{tol_gap_rel = 1e-10} for clarabel"),
    }

    def check_solver(self) -> None:
        """Refuse a solver qpsolvers does not have here, listing those it has."""
        import qpsolvers

        solver = self.options["solver"]
        if solver not in qpsolvers.available_solvers:
            raise ConfigError(
                f"backend 'qpsolvers': solver {solver!r} is not available; "
                f"available here: {', '.join(sorted(qpsolvers.available_solvers))}; "
                f"install it (e.g. pip install qpsolvers[{solver}]) or choose one of those"
            )

    @fires_start_and_end  # progress: start and end (modcore.progress)
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        import qpsolvers

        self.check_solver()
        start = time.perf_counter()
        lb, ub = model.lb, model.ub
        free_binaries = model.binary & (lb != ub)
        if free_binaries.any():
            return BackendResult(
                Status.ERROR,
                wall_seconds=time.perf_counter() - start,
                message=f"backend 'qpsolvers' takes no free binaries ({int(free_binaries.sum())} here); "
                "fix them first (modcore.polish.fix_binaries) or choose an MIQP backend",
            )
        if getattr(model, "has_indicators", False):
            return BackendResult(
                Status.ERROR,
                wall_seconds=time.perf_counter() - start,
                message="backend 'qpsolvers' takes no indicator rows; fix the binaries first (modcore.polish.fix_binaries "
                "turns each into a plain row or drops it)",
            )
        if np.any(lb > ub):
            return BackendResult(Status.INFEASIBLE, wall_seconds=time.perf_counter() - start,
                                 message="a variable's lower bound is above its upper bound")
        reduced = reduce_fixed(model)
        if reduced.infeasible_row is not None:
            return BackendResult(
                Status.INFEASIBLE,
                wall_seconds=time.perf_counter() - start,
                message=f"row {reduced.infeasible_row} ({_group_of(model, reduced.infeasible_row)}) "
                "cannot hold with the fixed variables",
                details={"qp_solver": self.options["solver"], "qp_status": "presolve_infeasible"},
            )
        x = reduced.x_fixed.copy()
        raw_status = "no free variables"
        extras: dict[str, Any] = {}
        if reduced.free.size:
            problem = qpsolvers.Problem(*reduced.qpsolvers_arrays())
            kwargs = self._solver_kwargs(options)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    solution = qpsolvers.solve_problem(problem, solver=self.options["solver"], verbose=options.verbose, **kwargs)
            except (qpsolvers.SolverError, qpsolvers.ProblemError, ValueError, TypeError) as exc:
                return BackendResult(
                    Status.ERROR,
                    wall_seconds=time.perf_counter() - start,
                    message=f"qpsolvers solver {self.options['solver']!r} failed: {type(exc).__name__}: {exc}",
                    details={"qp_solver": self.options["solver"]},
                )
            raw_status = str(solution.extras.get("status", "found" if solution.found else "not found"))
            extras = {"primal_residual": _safe(solution.primal_residual), "duality_gap": _safe(solution.duality_gap)}
            if solution.x is not None and np.all(np.isfinite(solution.x)):
                x[reduced.free] = solution.x
            else:
                x = None  # type: ignore[assignment]
            status = self._status(model, x, solution.found, raw_status)
            if solution.found and status is not Status.OPTIMAL and x is not None:
                raw_status += (f" (but its point violates the model by {model.max_violation(x):.1e} > "
                               f"{FEASIBILITY_TOLERANCE:g}: tighten the solver's tolerances in solver_options)")
        else:
            status = Status.OPTIMAL if model.max_violation(x) <= FEASIBILITY_TOLERANCE else Status.INFEASIBLE
        if not status.has_solution:
            x = None  # type: ignore[assignment]
        objective = None if x is None else model.objective_value(x)
        return BackendResult(
            status=status,
            x=x,
            objective=objective,
            best_bound=objective if status is Status.OPTIMAL and model.n_binaries == 0 else None,
            gap=0.0 if status is Status.OPTIMAL else None,
            wall_seconds=time.perf_counter() - start,
            message=f"qpsolvers/{self.options['solver']} status {raw_status}",
            details={"qp_solver": self.options["solver"], "qp_status": raw_status,
                     "free_variables": int(reduced.free.size), **extras},
        )

    def _solver_kwargs(self, options: SolveOptions) -> dict[str, Any]:
        kwargs: dict[str, Any] = {} if options.verbose else dict(QUIET_OPTIONS.get(self.options["solver"], {}))
        key = TIME_LIMIT_OPTION.get(self.options["solver"])
        if options.time_limit is not None and key is not None:
            kwargs[key] = float(options.time_limit)
        kwargs.update(dict(self.options["solver_options"]))
        return kwargs

    @staticmethod
    def _status(model: MIQPModel, x: np.ndarray | None, found: bool, raw: str) -> Status:
        """The solver's verdict, checked: a reported success must also be feasible in the model."""
        violation = np.inf if x is None else model.max_violation(x)
        if found and violation <= FEASIBILITY_TOLERANCE:
            return Status.OPTIMAL
        if "infeasible" in raw.lower() and "dual" not in raw.lower():
            return Status.INFEASIBLE
        if violation <= FEASIBILITY_TOLERANCE:
            return Status.FEASIBLE  # e.g. clarabel AlmostSolved, a time limit: usable, optimality not proven
        return Status.NO_SOLUTION


class ReducedQP:
    """A neutral model without its fixed variables, in qpsolvers' form.

    ``free`` are the indices of the remaining variables, ``x_fixed`` a full
    vector holding the fixed values (0 at the free ones);
    ``infeasible_row`` is a row left without variables that the fixed
    values violate (None when there is none).
    """

    def __init__(self, P: sp.csc_matrix, q: np.ndarray, A: sp.csr_matrix, l: np.ndarray, u: np.ndarray,
                 lb: np.ndarray, ub: np.ndarray, free: np.ndarray, x_fixed: np.ndarray,
                 infeasible_row: int | None) -> None:
        self.P, self.q, self.A, self.l, self.u = P, q, A, l, u
        self.lb, self.ub, self.free, self.x_fixed = lb, ub, free, x_fixed
        self.infeasible_row = infeasible_row

    def qpsolvers_arrays(self) -> tuple[Any, ...]:
        """``(P, q, G, h, A, b, None, None)``: equalities where ``l == u``, every finite side in ``G x <= h``."""
        equal = np.isfinite(self.l) & (self.l == self.u)
        upper = np.isfinite(self.u) & ~equal
        lower = np.isfinite(self.l) & ~equal
        n = self.free.size
        eye = sp.identity(n, format="csr")
        has_ub, has_lb = np.isfinite(self.ub), np.isfinite(self.lb)
        g_blocks = [self.A[upper], -self.A[lower], eye[has_ub], -eye[has_lb]]
        h = np.concatenate([self.u[upper], -self.l[lower], self.ub[has_ub], -self.lb[has_lb]])
        G = sp.vstack(g_blocks, format="csc") if h.size else None
        a_eq = sp.csc_matrix(self.A[equal]) if equal.any() else None
        b_eq = self.l[equal] if equal.any() else None
        return (self.P, self.q, G, h if h.size else None, a_eq, b_eq, None, None)


def reduce_fixed(model: MIQPModel, tolerance: float = 1e-9) -> ReducedQP:
    """Substitute the variables with ``lb == ub`` into rows and objective (see :class:`ReducedQP`)."""
    lb, ub = model.lb, model.ub
    fixed = lb == ub
    free = np.flatnonzero(~fixed)
    x_fixed = np.where(fixed, lb, 0.0)
    a = model.A.tocsc()
    a_free = a[:, free].tocsr()
    shift = a @ x_fixed
    l = model.row_lower - shift
    u = model.row_upper - shift
    empty = np.diff(a_free.indptr) == 0
    scale = 1.0 + np.abs(shift)
    broken = empty & ((l > tolerance * scale) | (u < -tolerance * scale))
    infeasible_row = int(np.flatnonzero(broken)[0]) if broken.any() else None
    keep = ~empty
    p = model.P.tocsc()
    p_free = p[free][:, free].tocsc()
    q_free = model.q[free] + (p[free] @ x_fixed)
    return ReducedQP(p_free, q_free, a_free[keep], l[keep], u[keep], lb[free], ub[free], free, x_fixed, infeasible_row)


def _group_of(model: MIQPModel, row: int) -> str:
    for group in model.row_groups.values():
        if group.start <= row < group.start + group.count:
            return f"row group {group.name!r}"
    return "no row group"


def _safe(measure: Any) -> float | None:
    try:
        value = float(measure())
    except Exception:  # noqa: BLE001 - a residual the solver cannot give is just not reported
        return None
    return value if np.isfinite(value) else None


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the qpsolvers QP backend."""
    registry.add_backend(QpsolversBackend)
