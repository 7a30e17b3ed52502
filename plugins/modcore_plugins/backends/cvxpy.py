"""cvxpy backend: the neutral MIQP as a cvxpy problem, solved by any installed MIQP-capable cvxpy solver.

A continuous and a boolean vector variable (placed into the model's ``x`` by
sparse selection matrices); rows as ``A_eq x == b``, ``A x <= u`` and
``A x >= l`` (finite sides only); the objective, when ``P`` is diagonal (the
model's usual form), as one weighted ``sum_squares`` per model block
(``objective = "blocks"``), else ``0.5 quad_form(x, P)``.

Measured with SCIP here: one cone per squared term (``"separable"``) is what
the SCIP backend does natively, but through cvxpy it is both slow to build
(cvxpy's SCIP interface scans the whole matrix once per cone: 2.5 s of 3.5 s
on a 7-obstacle scene under a 1 s limit) and inaccurate (SCIP's tolerance on
each of hundreds of cones adds up: relative objective errors of 3e-4 on the
conformance references); one cone per block was accurate to 1e-7 and built
in a fraction of a second, and SCIP proved the references as fast.  The solver is ``SCIP`` by
default; ``GUROBI``, ``CPLEX``, ``MOSEK``, ``XPRESS``, ``COPT`` serve when the
user has them.  A solver that cannot take a mixed-integer QP (CLARABEL, OSQP,
HIGHS, ...) is refused when the backend is made, with the installed ones
that can listed.

The time limit, gap, threads and seed are mapped per solver
(:data:`SOLVER_PROFILES`); ``solver_options`` are passed through to
``problem.solve`` (nested tables such as ``scip_params`` are merged).  The
status is taken from the solver's own statistics where cvxpy's label is
ambiguous: cvxpy reports a SCIP solve stopped by the time limit as
``optimal_inaccurate``, which here becomes ``feasible``.
"""

from __future__ import annotations

import contextlib
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from modcore import interrupt
from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore.errors import CapabilityError, ConfigError
from modcore.model import MIQPModel
from modcore.options import COMMON_SOLVE_OPTIONS, Option
from modcore.plugin import hookimpl
from modcore.progress import fires_start_and_end
from modcore.solver_support import ipopt_option_file, scip_verdict


@dataclass(frozen=True)
class SolverProfile:
    """How one cvxpy solver takes the common options, and where its own status and bound are."""

    time_limit: Callable[[float], dict[str, Any]] = lambda t: {}
    mip_gap: Callable[[float], dict[str, Any]] = lambda g: {}
    threads: Callable[[int], dict[str, Any]] = lambda n: {}
    seed: Callable[[int], dict[str, Any]] = lambda s: {}
    defaults: Callable[[str | None], dict[str, Any]] = lambda ipopt_file: {}
    native: Callable[[Any], tuple[str | None, str, float | None, float | None]] = (
        lambda stats: (None, "", None, None)
    )
    """``stats.extra_stats -> (verdict, raw status, primal value, dual bound)``; verdict is
    ``optimal``, ``limit``, ``infeasible`` or None (unknown: trust cvxpy's label)."""


def _scip_defaults(ipopt_file: str | None) -> dict[str, Any]:
    """SCIP's Ipopt workaround, as the scip backend passes it (:func:`modcore.solver_support.ipopt_option_file`)."""
    return {"scip_params": {"nlpi/ipopt/optfile": ipopt_file}} if ipopt_file else {}


def _scip_native(extra: Any) -> tuple[str | None, str, float | None, float | None]:
    if not isinstance(extra, dict) or "scip_status" not in extra:
        return None, "", None, None
    raw = str(extra["scip_status"])
    model = extra.get("model")
    verdict = scip_verdict(raw)
    primal = bound = None
    if model is not None:
        try:
            primal = float(model.getPrimalbound()) if model.getNSols() else None
            bound = float(model.getDualbound())
        except Exception:  # noqa: BLE001 - statistics are optional
            pass
    return verdict, raw, primal, bound


_GUROBI_VERDICT = {2: "optimal", 3: "infeasible", 4: "infeasible", 7: "limit", 8: "limit", 9: "limit",
                   10: "limit", 11: "limit", 13: "limit", 16: "limit", 17: "limit"}


def _gurobi_native(model: Any) -> tuple[str | None, str, float | None, float | None]:
    try:
        code = int(model.Status)
    except Exception:  # noqa: BLE001
        return None, "", None, None
    primal = bound = None
    try:
        primal, bound = float(model.ObjVal), float(model.ObjBound)
    except Exception:  # noqa: BLE001 - no incumbent
        pass
    return _GUROBI_VERDICT.get(code), f"gurobi status {code}", primal, bound


def _cplex_native(model: Any) -> tuple[str | None, str, float | None, float | None]:
    try:
        raw = str(model.solution.get_status_string())
    except Exception:  # noqa: BLE001
        return None, "", None, None
    low = raw.lower()
    verdict = "infeasible" if "infeasible" in low else "optimal" if "optimal" in low and "tolerance" not in low else (
        "limit" if "limit" in low or "tolerance" in low else None)
    primal = bound = None
    try:
        primal = float(model.solution.get_objective_value())
        bound = float(model.solution.MIP.get_best_objective())
    except Exception:  # noqa: BLE001
        pass
    return verdict, raw, primal, bound


def _merge(*tables: dict[str, Any]) -> dict[str, Any]:
    """Merge keyword tables; nested dicts (``scip_params``, ``cplex_params``) are merged too."""
    out: dict[str, Any] = {}
    for table in tables:
        for key, value in table.items():
            if isinstance(value, dict) and isinstance(out.get(key), dict):
                out[key] = {**out[key], **value}
            else:
                out[key] = value
    return out


SOLVER_PROFILES: dict[str, SolverProfile] = {
    "SCIP": SolverProfile(
        time_limit=lambda t: {"scip_params": {"limits/time": t}},
        mip_gap=lambda g: {"scip_params": {"limits/gap": g}},
        threads=lambda n: {"scip_params": {"lp/threads": n}},
        seed=lambda s: {"scip_params": {"randomization/randomseedshift": s}},
        defaults=_scip_defaults,
        native=_scip_native,
    ),
    "GUROBI": SolverProfile(
        time_limit=lambda t: {"TimeLimit": t},
        mip_gap=lambda g: {"MIPGap": g},
        threads=lambda n: {"Threads": n},
        seed=lambda s: {"Seed": s},
        native=_gurobi_native,
    ),
    "CPLEX": SolverProfile(
        time_limit=lambda t: {"cplex_params": {"timelimit": t}},
        mip_gap=lambda g: {"cplex_params": {"mip.tolerances.mipgap": g}},
        threads=lambda n: {"cplex_params": {"threads": n}},
        seed=lambda s: {"cplex_params": {"randomseed": s}},
        native=_cplex_native,
    ),
    "MOSEK": SolverProfile(
        time_limit=lambda t: {"mosek_params": {"MSK_DPAR_OPTIMIZER_MAX_TIME": t}},
        mip_gap=lambda g: {"mosek_params": {"MSK_DPAR_MIO_TOL_REL_GAP": g}},
        threads=lambda n: {"mosek_params": {"MSK_IPAR_NUM_THREADS": n}},
    ),
    "XPRESS": SolverProfile(
        time_limit=lambda t: {"timelimit": t},
        mip_gap=lambda g: {"miprelstop": g},
        threads=lambda n: {"threads": n},
    ),
    "COPT": SolverProfile(
        time_limit=lambda t: {"TimeLimit": t},
        mip_gap=lambda g: {"RelGap": g},
        threads=lambda n: {"Threads": n},
    ),
}
"""Per-solver mapping of the common options.  GUROBI and CPLEX were run here on tiny models;
MOSEK, XPRESS and COPT follow their documentation and are untested on this machine."""


def miqp_capable_solvers() -> list[str]:
    """cvxpy's solvers that take a mixed-integer (convex) QP, installed or not, by cvxpy's own metadata."""
    from cvxpy.reductions.solvers import defines

    capable = set(defines.MI_SOCP_SOLVERS)
    capable |= {name for name, solver in defines.SOLVER_MAP_QP.items() if getattr(solver, "MIP_CAPABLE", False)}
    capable.discard("ECOS_BB")  # cvxpy itself warns that it is unreliable
    return sorted(capable)


def installed_miqp_solvers() -> list[str]:
    """The installed cvxpy solvers that take a mixed-integer QP."""
    import cvxpy

    return sorted(set(cvxpy.installed_solvers()) & set(miqp_capable_solvers()))


OBJECTIVE_FORMS = ("auto", "blocks", "separable", "sum_squares", "quad_form")

SCIP_CONIC_PROOF_GAP = 1e-6
"""SCIP's ``limits/gap`` on cvxpy's route when no ``mip_gap`` is asked (issue 16.2).

cvxpy hands SCIP its conic form: each sum of squares becomes a second-order
cone ``||(2v, 1 - t)|| <= 1 + t``, non-smooth where the cone's apex is, and
SCIP's outer approximation of it leaves the dual bound a hair under the
incumbent (relative 4e-8 to 5e-8 on random 1-obstacle, 8-step scenes, with
"Cannot set feasibility tolerance to small value 1.6e-12 without GMP" as it
tightens its LP tolerance again and again): with SCIP's default gap 0 the
solve never stops (it ran to every time limit while the native SCIP backend,
which writes ``t >= w x^2``, proved the same scenes in under a second).  A
stop at this gap is reported ``optimal`` (the native backend's proven optima
sit at gaps up to 7e-6 by the model's own objective; the verifier's slack is
1e-4); the gap reported is SCIP's own primal and dual bound, shifted by the
difference between the model's objective at ``x`` and SCIP's."""


class CvxpyBackend(Backend):
    """Exact MIQP through cvxpy and an MIQP-capable solver (SCIP by default)."""

    name = "cvxpy"
    description = "cvxpy with an MIQP-capable solver (SCIP by default; GUROBI, CPLEX, MOSEK, XPRESS when installed)"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=False, exact=True, indicator=False,
                                progress=True)
    requires_modules = ("cvxpy",)
    solve_option_spec = {  # the default route's (SCIP's) domains
        **COMMON_SOLVE_OPTIONS,
        "threads": Option(int | None, None, low=1, high=64, help="SCIP's lp/threads (the default route) accepts "
                                                                  "at most 64"),
    }
    option_spec = {
        "solver": Option(str, "SCIP", help="cvxpy solver name taking MIQP (SCIP, GUROBI, CPLEX, MOSEK, XPRESS, "
                                            "COPT)"),
        "solver_options": Option(dict, {}, help="keyword options passed to problem.solve, e.g. "
                                                 "{scip_params = {'limits/nodes' = 1000}}"),
        "objective": Option(str, "auto", choices=OBJECTIVE_FORMS,
                            help="how the squares are written: 'blocks' (one sum of squares per model block; "
                                 "'auto' when P is diagonal), 'separable' (one cone per term), "
                                 "'sum_squares' (one for all) or 'quad_form'"),
    }

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self._asked_gap: float | None = None
        self.options["solver"] = str(self.options["solver"]).upper()
        solver = self.options["solver"]
        if solver not in miqp_capable_solvers():
            raise ConfigError(
                f"backend 'cvxpy': solver {solver!r} cannot take a mixed-integer QP; "
                f"installed solvers that can: {', '.join(installed_miqp_solvers()) or 'none'} "
                f"(all that can: {', '.join(miqp_capable_solvers())})"
            )

    @fires_start_and_end  # progress: start and end (modcore.progress)
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        import cvxpy as cp

        start = time.perf_counter()
        solver = self.options["solver"]
        if solver not in cp.installed_solvers():
            raise ConfigError(
                f"backend 'cvxpy': solver {solver!r} is not installed; installed solvers that take MIQP: "
                f"{', '.join(installed_miqp_solvers()) or 'none'}"
            )
        if getattr(model, "has_indicators", False):
            raise CapabilityError(
                "backend 'cvxpy' cannot take indicator constraints (cvxpy has none; written as plain rows they would "
                "always hold); choose a backend that declares indicator, or an encoding without them"
            )
        problem, x = self._problem(cp, model)
        self._asked_gap = options.mip_gap
        seen: dict[str, Any] = {}
        deadline = None if options.time_limit is None else start + options.time_limit
        try:
            # Ipopt's option file (SCIP's route) lives in a private folder of this solve only
            with ipopt_option_file() as ipopt_file, warnings.catch_warnings():
                kwargs = self._solve_kwargs(options, ipopt_file)
                # "Solution may be inaccurate": the status is read from the solver's own statistics below
                warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
                # SCIP's route: SIGINT/SIGTERM stop it by SCIP's own handler (modcore.interrupt), banner silenced
                with interrupt.native_sigint(silence_stdout=not options.verbose, seconds=options.time_limit) \
                        if solver == "SCIP" \
                        else contextlib.nullcontext(), _scip_hooks(seen, deadline) if solver == "SCIP" \
                        else contextlib.nullcontext():
                    problem.solve(solver=solver, verbose=options.verbose, **kwargs)
        except cp.error.SolverError as exc:
            elapsed = time.perf_counter() - start
            if seen.get("scip_status") == "userinterrupt" and interrupt.overran():
                return BackendResult(Status.NO_SOLUTION, wall_seconds=elapsed,
                                     message=f"cvxpy/{solver}: ran past the time limit without a solution; stopped",
                                     details={"cvxpy_status": "solver_error", "solver_status": "userinterrupt"})
            if seen.get("scip_status") == "userinterrupt":
                if interrupt.handling() and not interrupt.requested():
                    interrupt.request()  # SCIP's own handler caught the SIGINT: the strategy stops too
                return BackendResult(Status.NO_SOLUTION, wall_seconds=elapsed,
                                     message=f"cvxpy/{solver}: stopped by a signal before a solution was found",
                                     details={"cvxpy_status": "solver_error", "solver_status": "userinterrupt"})
            stopped = options.time_limit is not None and elapsed >= 0.9 * options.time_limit
            return BackendResult(
                Status.NO_SOLUTION if stopped else Status.ERROR,
                wall_seconds=elapsed,
                message=f"cvxpy/{solver}: {exc}" + (" (time limit reached without a solution)" if stopped else ""),
                details={"cvxpy_status": "solver_error", "solver_status": seen.get("scip_status")},
            )
        outcome = self._outcome(model, problem, x, start)
        if outcome.details.get("solver_status") == "userinterrupt" and interrupt.overran():
            outcome.message += "; ran past the time limit and was stopped"
        elif outcome.details.get("solver_status") == "userinterrupt" and interrupt.handling() \
                and not interrupt.requested():
            interrupt.request()  # SCIP's own handler caught the SIGINT: the strategy stops too
        return outcome

    # ---- building -------------------------------------------------------------------------------
    def _problem(self, cp: Any, model: MIQPModel) -> tuple[Any, Any]:
        import scipy.sparse as sp

        n = model.n_variables
        binary = np.flatnonzero(model.binary)
        continuous = np.flatnonzero(~model.binary)
        # x = S_c xc + S_b xb: one continuous and one boolean vector (an index list for ``boolean=`` is
        # read differently across cvxpy versions; a whole boolean variable is not)
        parts = []
        if continuous.size:
            xc = cp.Variable(continuous.size, name="x_continuous")
            parts.append(sp.csc_matrix((np.ones(continuous.size), (continuous, np.arange(continuous.size))),
                                       shape=(n, continuous.size)) @ xc)
        if binary.size:
            xb = cp.Variable(binary.size, boolean=True, name="x_binary")
            parts.append(sp.csc_matrix((np.ones(binary.size), (binary, np.arange(binary.size))),
                                       shape=(n, binary.size)) @ xb)
        x = parts[0] if len(parts) == 1 else parts[0] + parts[1]
        constraints = []
        lb, ub = model.lb, model.ub
        has_lb, has_ub = np.isfinite(lb), np.isfinite(ub)
        if has_lb.any():
            constraints.append(x[np.flatnonzero(has_lb)] >= lb[has_lb])
        if has_ub.any():
            constraints.append(x[np.flatnonzero(has_ub)] <= ub[has_ub])
        a, lower, upper = model.A.tocsr(), model.row_lower, model.row_upper
        equal = np.isfinite(lower) & (lower == upper)
        if equal.any():
            constraints.append(a[equal] @ x == lower[equal])
        only_upper = np.isfinite(upper) & ~equal
        only_lower = np.isfinite(lower) & ~equal
        if only_upper.any():
            constraints.append(a[only_upper] @ x <= upper[only_upper])
        if only_lower.any():
            constraints.append(a[only_lower] @ x >= lower[only_lower])
        objective = model.q @ x
        if model.constant:
            # cvxpy hands the solver its objective without constants, so the solver's relative gap (mip_gap)
            # would be measured on J - c: far too early for the MOD models (c is the goal term's |g|^2, J - c < 0)
            # or never.  A variable fixed at 1 carries c into the solver's objective.
            one = cp.Variable(name="model_constant_one")
            constraints.append(one == 1.0)
            objective = objective + model.constant * one
        mode = self.options["objective"]
        if model.has_quadratic_objective:
            if mode in ("separable", "blocks", "sum_squares") or (mode == "auto" and model.is_separable):
                if not model.is_separable:
                    raise ConfigError(f"backend 'cvxpy': objective {mode!r} needs a diagonal P; use 'quad_form'")
                weights = 0.5 * model.P.diagonal()
                for used in _square_groups(model, weights, "blocks" if mode == "auto" else mode):
                    if mode == "separable":
                        objective = objective + cp.sum(cp.multiply(weights[used], cp.square(x[used])))
                    else:
                        objective = objective + cp.sum_squares(cp.multiply(np.sqrt(weights[used]), x[used]))
            else:
                objective = objective + 0.5 * cp.quad_form(x, cp.psd_wrap(model.P))
        return cp.Problem(cp.Minimize(objective), constraints), x

    def _solve_kwargs(self, options: SolveOptions, ipopt_file: str | None = None) -> dict[str, Any]:
        profile = SOLVER_PROFILES.get(self.options["solver"], SolverProfile())
        tables = [profile.defaults(ipopt_file)]
        if options.time_limit is not None:
            tables.append(profile.time_limit(float(options.time_limit)))
        if options.mip_gap is not None:
            tables.append(profile.mip_gap(float(options.mip_gap)))
        elif self.options["solver"] == "SCIP":
            tables.append(profile.mip_gap(SCIP_CONIC_PROOF_GAP))  # see SCIP_CONIC_PROOF_GAP: gap 0 never closes
        if options.threads is not None:
            tables.append(profile.threads(int(options.threads)))
        if options.seed is not None:
            tables.append(profile.seed(int(options.seed)))
        tables.append(dict(self.options["solver_options"]))
        return _merge(*tables)

    # ---- reading back ----------------------------------------------------------------------------
    def _outcome(self, model: MIQPModel, problem: Any, x: Any, start: float) -> BackendResult:
        import cvxpy as cp

        label = str(problem.status)
        stats = problem.solver_stats
        profile = SOLVER_PROFILES.get(self.options["solver"], SolverProfile())
        verdict, raw, primal, bound = profile.native(getattr(stats, "extra_stats", None))
        values = None if x.value is None else np.asarray(x.value, float).reshape(-1)
        if values is not None and not np.all(np.isfinite(values)):
            values = None
        if values is not None:
            values = values.copy()
            values[model.binary] = np.round(values[model.binary])
        objective = None if values is None else model.objective_value(values)
        status = self._status(cp, label, verdict, values is not None)
        if (status is Status.FEASIBLE and raw == "gaplimit" and self._proof_gap_is_ours()
                and values is not None and bound is not None and primal is not None
                and (relative_gap(primal, bound) or 0.0) <= SCIP_CONIC_PROOF_GAP):
            status = Status.OPTIMAL  # proven to the conic form's tolerance, not to a gap the user asked for
        if not status.has_solution:
            values = objective = None
        best_bound = None
        if bound is not None and np.isfinite(bound) and abs(bound) < 1e19 and primal is not None and objective is not None:
            best_bound = bound + (objective - primal)  # the solver's objective is cvxpy's, shifted by a constant
        gap = relative_gap(objective, best_bound)
        if gap is None and status is Status.OPTIMAL:
            gap = 0.0
        return BackendResult(
            status=status,
            x=values,
            objective=objective,
            best_bound=best_bound,
            gap=gap,
            wall_seconds=time.perf_counter() - start,
            message=f"cvxpy/{self.options['solver']} status {label}" + (f" (solver: {raw})" if raw else ""),
            details={"cvxpy_status": label, "solver_status": raw, "solver_seconds": getattr(stats, "solve_time", None)},
        )

    def _proof_gap_is_ours(self) -> bool:
        """True when SCIP's gap limit is :data:`SCIP_CONIC_PROOF_GAP` (no mip_gap asked, none in solver_options)."""
        raw = dict(self.options["solver_options"]).get("scip_params", {})
        return self.options["solver"] == "SCIP" and "limits/gap" not in raw and self._asked_gap is None

    @staticmethod
    def _status(cp: Any, label: str, verdict: str | None, has_x: bool) -> Status:
        """Status from the solver's own verdict when known, else from cvxpy's label."""
        if verdict == "optimal":
            return Status.OPTIMAL if has_x else Status.ERROR
        if verdict == "limit":
            return Status.FEASIBLE if has_x else Status.NO_SOLUTION
        if verdict == "infeasible":
            return Status.INFEASIBLE
        if label == cp.OPTIMAL:
            return Status.OPTIMAL if has_x else Status.ERROR
        if label in (cp.OPTIMAL_INACCURATE, cp.USER_LIMIT):
            return Status.FEASIBLE if has_x else Status.NO_SOLUTION
        if label in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return Status.INFEASIBLE
        return Status.ERROR


@contextlib.contextmanager
def _scip_hooks(seen: dict[str, Any], deadline: float | None) -> Any:
    """During one solve: SCIP's time limit is what is left; its status goes to ``seen``; an interrupt keeps the incumbent.

    cvxpy builds the SCIP model in Python first (seconds to minutes on the
    large domains: ROBOT-74 took 110.6 s for a 20 s limit with the whole
    limit handed to SCIP afterwards); here ``limits/time`` is set, just before
    SCIP starts, to what is left until ``deadline``.

    cvxpy's SCIP interface maps SCIP's ``userinterrupt`` to a solver error and
    drops the incumbent (a SIGINT or SIGTERM, :mod:`modcore.interrupt`); here
    it is read as cvxpy reads a time limit with a solution (``optimal_inaccurate``).
    cvxpy's ``SCIP._solve`` is wrapped for the call only, and restored.
    """
    try:
        from cvxpy import settings
        from cvxpy.reductions.solvers.conic_solvers.scip_conif import SCIP
    except ImportError:  # another cvxpy layout: its own behaviour stays
        yield
        return
    original = SCIP.__dict__.get("_solve")
    if original is None:
        yield
        return

    def solve(self: Any, model: Any, *args: Any, **kwargs: Any) -> Any:
        if deadline is not None:
            with contextlib.suppress(Exception):
                model.setParam("limits/time", max(0.01, deadline - time.perf_counter()))
        solution = original(self, model, *args, **kwargs)
        seen["scip_status"] = solution.get("scip_status")
        if solution.get("scip_status") == "userinterrupt" and "primal" in solution:
            solution["status"] = settings.OPTIMAL_INACCURATE
            solution["value"] = np.nan
        return solution

    SCIP._solve = solve
    try:
        yield
    finally:
        SCIP._solve = original


def _square_groups(model: MIQPModel, weights: np.ndarray, mode: str) -> list[np.ndarray]:
    """Indices of the squared terms, grouped: one group per model block (``blocks``), else one group of all.

    ``separable`` and ``sum_squares`` take the one group; they differ in how the caller writes it
    (one square per term, or one sum of squares).
    """
    used = np.flatnonzero(weights)
    if mode in ("separable", "sum_squares"):
        return [used]
    groups = []
    taken = np.zeros(model.n_variables, bool)
    for index in model.blocks.values():
        members = np.intersect1d(np.asarray(index).reshape(-1), used)
        if members.size:
            groups.append(members)
            taken[members] = True
    rest = used[~taken[used]]
    return groups + ([rest] if rest.size else [])


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the cvxpy backend."""
    registry.add_backend(CvxpyBackend)
