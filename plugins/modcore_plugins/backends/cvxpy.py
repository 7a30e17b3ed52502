"""cvxpy backend: the neutral MIQP as a cvxpy problem, solved by any installed MIQP-capable cvxpy solver.

A continuous and a boolean vector variable (placed into the model's ``x`` by
sparse selection matrices), the bounds as the variables' own (cvxpy's
``bounds``: a solver that takes bounds gets no row for them); rows as
``A_eq x == b``, ``A x <= u`` and ``A x >= l`` (finite sides only); the
objective, when ``P`` is diagonal (the model's usual form), as one weighted
``sum_squares`` per model block (``objective = "blocks"``), else
``0.5 quad_form(x, P)``.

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
``optimal_inaccurate``, which here becomes ``feasible``, and CPLEX's
"optimal within the gap" (102) as ``optimal``, which here is ``optimal``
only within :data:`CPLEX_PROOF_GAP`.

The time limit covers the whole solve (issue 16.2): cvxpy's import (done in
:meth:`CvxpyBackend.solve`, not when the backend is made), its compile, the
solver's model and the solver, which is handed only what is left;
:func:`fast_scip_solver` builds SCIP's model against the deadline.  A limit
spent before the solver starts is ``no_solution`` saying where it went
(``details``: ``import_seconds``, ``compile_seconds``, ``build_seconds``,
``scip_seconds``).  On ``solver = "CPLEX"``, :meth:`CvxpyBackend.size_refusal`
holds models to the Community Edition's 1000 variables and 1000 rows, counted
as cvxpy writes them.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from modcore import interrupt
from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore.errors import CapabilityError, ConfigError, PluginError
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


CPLEX_PROOF_GAP = 1e-4
"""CPLEX's default ``mip.tolerances.mipgap``: a stop CPLEX calls optimal is reported ``optimal`` only within it.

cvxpy maps status 102 ("integer optimal, tolerance": stopped within the
gap asked) to ``optimal`` whatever the gap; here the gap CPLEX reached
(from its incumbent and best bound) decides: ``optimal`` when it is within
this tolerance and within a ``mip_gap`` asked, else ``feasible`` with that
gap and bound (a user's ``mip_gap`` is a tolerance, not a proof; the native
``cplex`` backend does the same)."""

_CPLEX_OPTIMAL, _CPLEX_WITHIN_GAP, _CPLEX_LP_OPTIMAL = 101, 102, 1
_CPLEX_INFEASIBLE = {3, 103}


def _cplex_native(model: Any, asked_gap: float | None = None) -> tuple[str | None, str, float | None, float | None]:
    """CPLEX's own verdict from its status code and gap (:data:`CPLEX_PROOF_GAP`), its status string and bounds."""
    try:
        code = int(model.solution.get_status())
        raw = str(model.solution.get_status_string())
    except Exception:  # noqa: BLE001
        return None, "", None, None
    primal = bound = None
    try:
        primal = float(model.solution.get_objective_value())
        bound = float(model.solution.MIP.get_best_objective())
    except Exception:  # noqa: BLE001 - no incumbent, or not a MIP
        pass
    low = raw.lower()
    if code in (_CPLEX_OPTIMAL, _CPLEX_LP_OPTIMAL):
        verdict: str | None = "optimal"
    elif code == _CPLEX_WITHIN_GAP:
        reached = relative_gap(primal, bound) if primal is not None and bound is not None else None
        proof = CPLEX_PROOF_GAP if asked_gap is None else min(CPLEX_PROOF_GAP, asked_gap)
        verdict = "optimal" if reached is not None and reached <= proof else "limit"
    elif code in _CPLEX_INFEASIBLE or "infeasible" in low:
        verdict = "infeasible"
    else:
        verdict = "limit" if "limit" in low or "abort" in low or "tolerance" in low else None
    return verdict, f"{raw} ({code})", primal, bound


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


MIQP_SOLVERS = ("COPT", "CPLEX", "GUROBI", "KNITRO", "MOSEK", "SCIP", "XPRESS")
"""cvxpy 1.9's :func:`miqp_capable_solvers`, known without importing cvxpy.

``import cvxpy`` took 3.0-4.9 s here under load (``scipy.stats`` for its
quantum atoms, every installed solver's package for ``installed_solvers``:
``xpress`` alone 0.9 s, through pandas); a backend made with one of these
names imports it only in :meth:`CvxpyBackend.solve`, inside the time limit.
Another name is checked against cvxpy's own metadata when the backend is made."""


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
        "size_limit": Option(int | None, None, low=1,
                             help="variables and rows CPLEX's licence takes on solver = 'CPLEX'; None: found out once "
                                  "per process (1000 for the Community Edition, none for a full licence)"),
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
        # cvxpy is imported by solve(), inside the time limit (3-5 s on this machine under load), not here
        if solver not in MIQP_SOLVERS and solver not in miqp_capable_solvers():
            raise ConfigError(
                f"backend 'cvxpy': solver {solver!r} cannot take a mixed-integer QP; "
                f"installed solvers that can: {', '.join(installed_miqp_solvers()) or 'none'} "
                f"(all that can: {', '.join(miqp_capable_solvers())})"
            )

    # ---- the licence (solver CPLEX) -------------------------------------------------------------
    def size_refusal(self, model: MIQPModel) -> str | None:
        """Why CPLEX's licence refuses ``model`` as cvxpy writes it (one line: its size and the limit), or None.

        Only on ``solver = "CPLEX"``, whose Community Edition (the package
        index's) takes 1000 variables and 1000 rows.  The size is what cvxpy
        hands CPLEX (cvxpy's compile of the problem: the model's variables and
        rows, plus cvxpy's own for the objective's squares, e.g. ``fig2_small``
        570 x 438 becomes 738 x 606); the conformance suite records a check
        whose model this refuses as skipped with this reason, and
        :meth:`solve` raises it as a PluginError.
        """
        if self.options["solver"] != "CPLEX":
            return None
        limit = self._cplex_limit()
        if limit is None:
            return None
        if model.n_variables > limit:  # cvxpy adds variables, never removes one: no compile needed
            return _cplex_refusal(model, limit, f"at least {model.n_variables} variables")
        import cvxpy as cp

        problem, _ = self._problem(cp, model)
        data = problem.get_problem_data(cplex_with_statistics())[0]
        return _cplex_size_refusal(model, limit, data)

    def _cplex_limit(self) -> int | None:
        given = self.options["size_limit"]
        return int(given) if given is not None else installed_cplex_size_limit()

    @fires_start_and_end  # progress: start and end (modcore.progress)
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        start = time.perf_counter()  # before cvxpy's import: it counts against the time limit
        import cvxpy as cp

        imported = time.perf_counter()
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
        if solver == "CPLEX" and (limit := self._cplex_limit()) is not None and model.n_variables > limit:
            raise PluginError(f"backend 'cvxpy': {_cplex_refusal(model, limit, f'at least {model.n_variables} variables')}")
        problem, x = self._problem(cp, model)
        self._asked_gap = options.mip_gap
        seen: dict[str, Any] = {"import_seconds": imported - start}
        deadline = None if options.time_limit is None else start + options.time_limit
        try:
            # Ipopt's option file (SCIP's route) lives in a private folder of this solve only
            with ipopt_option_file() as ipopt_file, warnings.catch_warnings():
                # "Solution may be inaccurate": the status is read from the solver's own statistics below
                warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
                # SCIP's route: SIGINT/SIGTERM stop it by SCIP's own handler (modcore.interrupt), banner silenced
                with interrupt.native_sigint(silence_stdout=not options.verbose, seconds=options.time_limit) \
                        if solver == "SCIP" else contextlib.nullcontext():
                    self._compile_and_solve(model, problem, options, ipopt_file, start, deadline, seen)
        except StoppedBeforeSolver as stop:
            return BackendResult(Status.NO_SOLUTION, wall_seconds=time.perf_counter() - start,
                                 message=f"cvxpy/{solver}: {stop} (no solution)",
                                 details={"cvxpy_status": None, "solver_status": None, **_phase_seconds(seen)})
        except OutOfTime as late:
            return BackendResult(Status.NO_SOLUTION, wall_seconds=time.perf_counter() - start,
                                 message=f"cvxpy/{solver}: {late} (time limit reached without a solution)",
                                 details={"cvxpy_status": None, "solver_status": None, **_phase_seconds(seen)})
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
                message=f"cvxpy/{solver}: {str(exc).replace('MODCORE_', '')}"
                        + (" (time limit reached without a solution)" if stopped else ""),
                details={"cvxpy_status": "solver_error", "solver_status": seen.get("scip_status"),
                         **_phase_seconds(seen)},
            )
        outcome = self._outcome(model, problem, x, start)
        outcome.details.update(_phase_seconds(seen))
        if outcome.details.get("solver_status") == "userinterrupt" and interrupt.overran():
            outcome.message += "; ran past the time limit and was stopped"
        elif outcome.details.get("solver_status") == "userinterrupt" and interrupt.handling() \
                and not interrupt.requested():
            interrupt.request()  # SCIP's own handler caught the SIGINT: the strategy stops too
        return outcome

    def _compile_and_solve(self, model: MIQPModel, problem: Any, options: SolveOptions, ipopt_file: str | None,
                           start: float, deadline: float | None, seen: dict[str, Any]) -> None:
        """cvxpy's compile, then the solver with only the time left of ``options.time_limit`` (:class:`OutOfTime` if none).

        ``problem.solve`` in its two public halves (``get_problem_data``, then
        the chain's ``solve_via_data`` and ``unpack_results``), so that the
        limit the solver is handed is what the compile left.  SCIP's route
        goes through :func:`fast_scip_solver`, which builds SCIP's model
        against the same deadline and sets SCIP's limit just before it starts.
        """
        solver = self.options["solver"]
        target = fast_scip_solver(deadline, seen) if solver == "SCIP" else (
            cplex_with_statistics() if solver == "CPLEX" else solver)
        data, chain, inverse = problem.get_problem_data(target)
        seen["compile_seconds"] = time.perf_counter() - start
        if _stop_requested():
            raise StoppedBeforeSolver(f"stopped by {interrupt.signal_name()} during cvxpy's compile; "
                                      f"{solver} did not start")
        if solver == "CPLEX" and (limit := self._cplex_limit()) is not None:
            refusal = _cplex_size_refusal(model, limit, data)
            if refusal is not None:
                raise PluginError(f"backend 'cvxpy': {refusal}")
        if deadline is not None:
            left = deadline - time.perf_counter()
            if left <= 0:
                raise OutOfTime(f"cvxpy's import ({seen['import_seconds']:.2f} s) and compile took "
                                f"{seen['compile_seconds']:.2f} s of the {options.time_limit:g} s limit; "
                                f"{solver} did not start")
            options = dataclasses.replace(options, time_limit=left)
        kwargs = self._solve_kwargs(options, ipopt_file)
        solution = chain.solve_via_data(problem, data, False, options.verbose, kwargs)
        problem.unpack_results(solution, chain, inverse)

    # ---- building -------------------------------------------------------------------------------
    def _problem(self, cp: Any, model: MIQPModel) -> tuple[Any, Any]:
        import scipy.sparse as sp

        n = model.n_variables
        binary = np.flatnonzero(model.binary)
        continuous = np.flatnonzero(~model.binary)
        # x = S_c xc + S_b xb: one continuous and one boolean vector (an index list for ``boolean=`` is
        # read differently across cvxpy versions; a whole boolean variable is not)
        # The bounds are the variables' own (cvxpy's ``bounds``): a solver that takes bounds (SCIP, CPLEX,
        # GUROBI, ...) gets them as bounds, not rows (ROBOT-74: 74,150 of the 114,856 rows SCIP was handed,
        # each built in Python by cvxpy's interface; and rows count against CPLEX's Community Edition)
        lb, ub = model.lb, model.ub
        parts = []
        constraints = []
        if continuous.size:
            xc = cp.Variable(continuous.size, name="x_continuous", bounds=_bounds(lb[continuous], ub[continuous]))
            parts.append(sp.csc_matrix((np.ones(continuous.size), (continuous, np.arange(continuous.size))),
                                       shape=(n, continuous.size)) @ xc)
        if binary.size:
            xb = cp.Variable(binary.size, boolean=True, name="x_binary")
            parts.append(sp.csc_matrix((np.ones(binary.size), (binary, np.arange(binary.size))),
                                       shape=(n, binary.size)) @ xb)
            # a binary's [0, 1] is its type; only a tighter bound (a fixed side) is a row (cvxpy's SCIP
            # interface gives every boolean variable [0, 1] whatever its bounds say)
            raised, lowered = np.flatnonzero(lb[binary] > 0), np.flatnonzero(ub[binary] < 1)
            if raised.size:
                constraints.append(xb[raised] >= lb[binary][raised])
            if lowered.size:
                constraints.append(xb[lowered] <= ub[binary][lowered])
        x = parts[0] if len(parts) == 1 else parts[0] + parts[1]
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
            one = cp.Variable(name="model_constant_one", bounds=[1.0, 1.0])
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
        extra = getattr(stats, "extra_stats", None)
        verdict, raw, primal, bound = (_cplex_native(extra, self._asked_gap) if self.options["solver"] == "CPLEX"
                                       else profile.native(extra))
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


class OutOfTime(Exception):
    """The time limit ran out before the solver started (cvxpy's compile or SCIP's model took it); says which."""


class StoppedBeforeSolver(Exception):
    """SIGINT or SIGTERM came (:mod:`modcore.interrupt`) while cvxpy compiled or SCIP's model was built."""


def _stop_requested() -> bool:
    """A signal asked the running command to stop: a solver not yet started must not start (it would run its limit)."""
    return interrupt.handling() and interrupt.requested()


DEADLINE_CHECK_ROWS = 2000
"""SCIP's model is built against the deadline: the clock is read once per this many rows or variables."""


def _phase_seconds(seen: dict[str, Any]) -> dict[str, float]:
    """Where the solve's time went, seconds from the solve's start: cvxpy's import and compile (both counted from
    the start), building SCIP's model, SCIP itself; rounded, for ``details``."""
    return {key: round(float(seen[key]), 3) for key in ("import_seconds", "compile_seconds", "build_seconds", "scip_seconds")
            if key in seen}


def fast_scip_solver(deadline: float | None, seen: dict[str, Any]) -> Any:
    """cvxpy's SCIP interface with SCIP's model built in one pass over the sparse rows, against ``deadline``.

    Measured on ROBOT-74 (37,222 variables, 29,672 rows; cvxpy 1.9.3, before
    the bounds became the variables' own): cvxpy's compile 0.4-0.7 s, but its
    SCIP interface then built SCIP's model in Python for 7.6 s (under
    cProfile: a ``dok_array`` of the whole matrix, read in full once per row
    block and once per cone, one row per bound), longer than a 5 s limit, with
    SCIP's own limit only starting after.  This subclass reads the matrix once
    (CSR), adds the same variables, rows and cones in the same order, checks
    the clock every :data:`DEADLINE_CHECK_ROWS` rows (:class:`OutOfTime` when
    it runs out), and sets ``limits/time`` to what is left just before SCIP
    starts.  SCIP's status goes to ``seen``; a SIGINT/SIGTERM stop
    (``userinterrupt``, which cvxpy maps to a solver error and drops the
    incumbent, :mod:`modcore.interrupt`) is read as a limit stop with its
    incumbent.  A problem with neither integers nor cones (where cvxpy reads
    duals back from the rows) takes cvxpy's own builder.
    """
    return _fast_scip_class()(deadline, seen)


@functools.lru_cache(maxsize=1)
def _fast_scip_class() -> type:
    import scipy.sparse as sp
    from cvxpy import settings
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import dims_to_solver_dict
    from cvxpy.reductions.solvers.conic_solvers.scip_conif import SCIP

    class FastScip(SCIP):  # type: ignore[misc, valid-type]
        """cvxpy's SCIP with a one-pass model build against a deadline (:func:`fast_scip_solver`)."""

        def __init__(self, deadline: float | None, seen: dict[str, Any]) -> None:
            super().__init__()
            self.deadline, self.seen = deadline, seen

        def name(self) -> str:  # cvxpy refuses a custom solver named like one of its own
            return "MODCORE_SCIP"

        def _check_clock(self, what: str) -> None:
            if _stop_requested():
                raise StoppedBeforeSolver(f"stopped by {interrupt.signal_name()} while {what}; SCIP did not start")
            if self.deadline is not None and time.perf_counter() >= self.deadline:
                raise OutOfTime(f"the limit ran out while {what} (cvxpy's import and compile took "
                                f"{self.seen.get('compile_seconds', 0.0):.2f} s); SCIP did not start")

        def solve_via_data(self, data: dict[str, Any], warm_start: bool, verbose: bool,
                           solver_opts: dict[str, Any], solver_cache: dict | None = None) -> Any:
            from pyscipopt.scip import Model

            dims = dims_to_solver_dict(data[settings.DIMS])
            if not (data[settings.BOOL_IDX] or data[settings.INT_IDX] or dims[settings.SOC_DIM]):
                return super().solve_via_data(data, warm_start, verbose, solver_opts, solver_cache)
            began = time.perf_counter()
            model = Model()
            model.redirectOutput()
            a = sp.csr_matrix(data[settings.A])
            a.sum_duplicates()
            variables = self._variables(model, data)
            constraints = self._rows(model, variables, a, np.asarray(data[settings.B], float), dims)
            self.seen["build_seconds"] = time.perf_counter() - began
            self._set_params(model, verbose, solver_opts, data, dims)
            return self._solve(model, variables, constraints, data, dims)

        def _variables(self, model: Any, data: dict[str, Any]) -> list:
            """As cvxpy's ``_create_variables`` (same names, types, order), a binary's bounds kept within [0, 1]."""
            c = np.asarray(data[settings.C], float)
            n = c.size
            lower = data.get(settings.LOWER_BOUNDS)
            upper = data.get(settings.UPPER_BOUNDS)
            lower = np.full(n, -np.inf) if lower is None else np.asarray(lower, float)
            upper = np.full(n, np.inf) if upper is None else np.asarray(upper, float)
            kind = np.full(n, "C", dtype="<U1")
            kind[list(data[settings.INT_IDX])] = "I"
            binary = list(data[settings.BOOL_IDX])
            kind[binary] = "B"
            lower[binary], upper[binary] = np.maximum(lower[binary], 0.0), np.minimum(upper[binary], 1.0)
            lows = [None if not np.isfinite(v) else float(v) for v in lower]
            ups = [None if not np.isfinite(v) else float(v) for v in upper]
            costs, kinds = c.tolist(), kind.tolist()
            variables = []
            for j in range(n):
                if j % DEADLINE_CHECK_ROWS == 0:
                    self._check_clock("SCIP's variables were added")
                variables.append(model.addVar(obj=costs[j], name=f"x_{j}", vtype=kinds[j], lb=lows[j], ub=ups[j]))
            return variables

        def _rows(self, model: Any, variables: list, a: Any, b: np.ndarray, dims: dict[str, Any]) -> list:
            """As cvxpy's ``_add_constraints``: equalities, inequalities, then each cone (its rows as new variables)."""
            from pyscipopt.scip import quicksum

            pointer, columns, values, rhs = a.indptr.tolist(), a.indices.tolist(), a.data.tolist(), b.tolist()

            def expression(i: int) -> Any:
                begin, end = pointer[i], pointer[i + 1]
                return quicksum(value * variables[j] for j, value in zip(columns[begin:end], values[begin:end]))

            constraints: list = []
            n_eq, n_leq = int(dims[settings.EQ_DIM]), int(dims[settings.LEQ_DIM])
            for i in range(n_eq + n_leq):
                if i % DEADLINE_CHECK_ROWS == 0:
                    self._check_clock("SCIP's rows were added")
                if pointer[i] == pointer[i + 1]:
                    constraints.append(None)  # an empty row, as cvxpy leaves it out
                    continue
                row = expression(i)
                constraints.append(model.addCons(row == rhs[i] if i < n_eq else row <= rhs[i]))
            cone_rows, cones, cone_variables = [], [], []
            first = n_eq + n_leq
            for size in dims[settings.SOC_DIM]:
                self._check_clock("SCIP's cones were added")
                rows = range(first, first + int(size))
                terms = [model.addVar(obj=0, name=f"soc_t_{i}", vtype="C", lb=0 if k == 0 else None, ub=None)
                         for k, i in enumerate(rows)]
                cone_rows += [model.addCons(term == rhs[i] - expression(i)) for term, i in zip(terms, rows)]
                cones.append(model.addCons(quicksum(t * t for t in terms[1:]) <= terms[0] * terms[0]))
                cone_variables += terms
                first += int(size)
            variables += cone_variables
            return constraints + cone_rows + cones

        def _solve(self, model: Any, variables: list, constraints: list, data: dict[str, Any],
                   dims: dict[str, Any]) -> dict[str, Any]:
            self._check_clock("SCIP's model was built")
            if self.deadline is not None:
                with contextlib.suppress(Exception):
                    left = self.deadline - time.perf_counter()
                    model.setParam("limits/time", max(0.01, min(left, float(model.getParam("limits/time")))))
            began = time.perf_counter()
            solution = super()._solve(model, variables, constraints, data, dims)
            self.seen["scip_seconds"] = time.perf_counter() - began
            self.seen["scip_status"] = solution.get("scip_status")
            if solution.get("scip_status") == "userinterrupt" and "primal" in solution:
                solution["status"] = settings.OPTIMAL_INACCURATE
                solution["value"] = np.nan
            return solution

    return FastScip


CPLEX_COMMUNITY_LIMIT = 1000
"""Variables, and rows, CPLEX's Community Edition takes (CPLEX error 1016 beyond)."""

_CPLEX_LICENCE_ERROR = 1016


@functools.lru_cache(maxsize=1)
def installed_cplex_size_limit() -> int | None:
    """The installed CPLEX's size limit: 1000 when it refuses a 1001-column problem (error 1016), else None."""
    import cplex
    from cplex.exceptions import CplexError

    probe = cplex.Cplex()
    try:
        for stream in (probe.set_log_stream, probe.set_results_stream, probe.set_warning_stream,
                       probe.set_error_stream):
            stream(None)
        n = CPLEX_COMMUNITY_LIMIT + 1
        probe.variables.add(obj=[1.0] * n, lb=[0.0] * n, ub=[1.0] * n)
        probe.solve()
        return None
    except CplexError as exc:
        if getattr(exc, "args", (None, None, None))[2:3] == (_CPLEX_LICENCE_ERROR,):
            return CPLEX_COMMUNITY_LIMIT
        raise
    finally:
        probe.end()


def _cplex_refusal(model: MIQPModel, limit: int, size: str) -> str:
    return (f"the CPLEX Community Edition takes at most {limit} variables and {limit} rows; model {model.name!r} "
            f"would be {size} as cvxpy writes it; use a full CPLEX licence (backend option size_limit), "
            "solver SCIP, or another backend")


def _cplex_size_refusal(model: MIQPModel, limit: int, data: dict[str, Any]) -> str | None:
    """The refusal of cvxpy's compiled CPLEX problem ``data`` (QP route: ``n_var``, ``n_eq``, ``n_ineq``), or None."""
    variables, rows = int(data["n_var"]), int(data["n_eq"]) + int(data["n_ineq"])
    if variables <= limit and rows <= limit:
        return None
    return _cplex_refusal(model, limit, f"{variables} variables and {rows} rows ({data['n_eq']} equalities, "
                                        f"{data['n_ineq']} inequalities; bounds are CPLEX's bounds)")


def cplex_with_statistics() -> Any:
    """cvxpy's CPLEX (QP route) that hands back CPLEX's own model as ``solver_stats.extra_stats``.

    cvxpy 1.9's CPLEX interface keeps none of CPLEX's statistics (no status
    code, no bound, no gap), so its label alone would decide; with the model
    at hand :func:`_cplex_native` reads CPLEX's status, incumbent and bound.
    """
    return _cplex_class()()


@functools.lru_cache(maxsize=1)
def _cplex_class() -> type:
    from cvxpy import settings
    from cvxpy.reductions.solvers.qp_solvers.cplex_qpif import CPLEX

    class StatisticsCplex(CPLEX):  # type: ignore[misc, valid-type]
        """cvxpy's CPLEX with CPLEX's model kept as the solution's extra statistics."""

        def name(self) -> str:  # cvxpy refuses a custom solver named like one of its own
            return "MODCORE_CPLEX"

        def invert(self, results: dict[str, Any], inverse_data: Any) -> Any:
            solution = super().invert(results, inverse_data)
            solution.attr[settings.EXTRA_STATS] = results.get("model")
            return solution

    return StatisticsCplex


def _bounds(lower: np.ndarray, upper: np.ndarray) -> list[np.ndarray] | None:
    """cvxpy's ``bounds`` for a variable (infinite entries are free), or None when every entry is free."""
    if not (np.isfinite(lower).any() or np.isfinite(upper).any()):
        return None
    return [np.asarray(lower, float), np.asarray(upper, float)]


CONE_TERMS = 256
"""At most this many squares in one sum of squares (one cone) of the ``blocks`` form; a larger block is split.

SCIP checks the curvature of each nonlinear row when it starts solving
(``consInitsolNonlinear``: a dense eigenvalue decomposition of the row's
quadratic, cubic in its terms, not interrupted by the time limit or a
signal).  ROBOT-74's obstacle block is one cone of 10,878 squares: with 20 s,
SCIP reached that stage and sat in LAPACK's ``dsyev`` for 284 s (gdb
backtrace); one row of 4,000 squares took 42 s, of 1,500 2.2 s.  Cones of
at most 256 squares cost ROBOT-74 about 0.4 s in all; the blocks of the
conformance references (at most 132 squares) are unchanged."""


def _square_groups(model: MIQPModel, weights: np.ndarray, mode: str) -> list[np.ndarray]:
    """Indices of the squared terms, grouped: one group per model block (``blocks``) of at most
    :data:`CONE_TERMS`, else one group of all.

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
            groups.extend(np.array_split(members, -(-members.size // CONE_TERMS)))
            taken[members] = True
    rest = used[~taken[used]]
    return groups + (np.array_split(rest, -(-rest.size // CONE_TERMS)) if rest.size else [])


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the cvxpy backend."""
    registry.add_backend(CvxpyBackend)
