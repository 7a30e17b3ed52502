"""Gurobi backend via gurobipy: the neutral MIQP solved natively (matrix API).

The model goes to Gurobi as it is: binaries as ``B`` columns, ``0.5 x'Px +
q'x + c`` as Gurobi's quadratic objective, rows as linear rows (a ranged row
as two), indicator rows as indicator general constraints, a warm start as
the variables' ``Start`` (NaN left to Gurobi).  Lazy rows go in up front;
cuts are not read.  A callback records the incumbent trace and the root bound.

The ``gurobipy`` package on the package index carries a *restricted* licence:
at most 2000 variables and 2000 rows (linear plus general constraints), and
only 200 variables once the objective is quadratic, which is every MOD model
but the smallest (``one_obstacle`` at T = 11 is exactly 200).
:meth:`GurobiBackend.size_refusal` says so before anything is built (the
limits as measured with gurobipy 14: 200 quadratic variables pass, 201 are
refused with error 10010); Gurobi's own licence errors, if they come all the
same, are raised as the same :class:`~modcore.errors.PluginError`.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore.errors import ConfigError, PluginError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.row_forms import EQUAL, GREATER_EQUAL, LESS_EQUAL, indicator_rows, plain_rows_by_sense
from modcore.progress import ProgressReporter

RESTRICTED_VARIABLES = 2000
"""Variables the restricted licence takes in a linear model."""
RESTRICTED_QUADRATIC_VARIABLES = 200
"""Variables the restricted licence takes once the objective is quadratic."""
RESTRICTED_ROWS = 2000
"""Linear rows plus general (indicator) constraints the restricted licence takes."""
LICENCE_ERRORS = {10009: "licence error", 10010: "model too large for a size-limited licence"}
"""Gurobi's error numbers for a licence that refuses the model."""
OPTIMAL_GAP = 1e-4
"""A stop Gurobi calls optimal is reported ``optimal`` only within this relative gap (the promised tolerance)."""
MAX_TRACE = 200
"""At most this many incumbents are kept in ``BackendResult.incumbents``."""


@dataclass(frozen=True)
class GurobiSize:
    """What a model becomes in Gurobi: variables, linear rows and indicator constraints."""

    variables: int
    linear: int
    indicator: int
    quadratic: bool

    @property
    def rows(self) -> int:
        """Rows the licence counts: linear ones and general constraints together."""
        return self.linear + self.indicator


def gurobi_size(model: MIQPModel) -> GurobiSize:
    """The size of ``model`` as the backend gives it to Gurobi (free rows dropped, ranged rows split in two)."""
    lower, upper, indicator = model.row_lower, model.row_upper, model.row_indicator
    sides = np.isfinite(lower).astype(int) + np.isfinite(upper).astype(int)
    sides = np.where(np.isfinite(lower) & (lower == upper), 1, sides)
    is_indicator = indicator >= 0
    return GurobiSize(model.n_variables, int(sides[~is_indicator].sum()), int(sides[is_indicator].sum()),
                      model.has_quadratic_objective)


class GurobiBackend(Backend):
    """Exact MIQP through Gurobi (gurobipy); binaries, a convex quadratic objective, MIP starts, indicator rows."""

    name = "gurobi"
    description = "Gurobi through gurobipy (exact; the PyPI licence is restricted: 200 variables when quadratic)"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=True, exact=True, indicator=True,
                                lazy=False, cuts=False, progress=True)
    requires_modules = ("gurobipy",)
    option_spec = {
        "restricted_licence": Option(bool, True, help="hold models to the restricted licence of the PyPI package "
                                                      "(2000 variables and rows, 200 variables when quadratic); "
                                                      "False with a full licence"),
        "parameters": Option(dict, {}, help="raw Gurobi parameters, e.g. {MIPFocus = 2, Presolve = 2}"),
    }

    # ---- the licence ---------------------------------------------------------------------
    def size_refusal(self, model: MIQPModel) -> str | None:
        """Why the restricted licence refuses ``model`` (one line naming its size and the limit), or None when it fits."""
        if not self.options["restricted_licence"]:
            return None
        size = gurobi_size(model)
        variables = RESTRICTED_QUADRATIC_VARIABLES if size.quadratic else RESTRICTED_VARIABLES
        if size.variables <= variables and size.rows <= RESTRICTED_ROWS:
            return None
        kind = "a quadratic" if size.quadratic else "a linear"
        return (f"Gurobi's restricted licence takes at most {variables} variables with {kind} objective and "
                f"{RESTRICTED_ROWS} rows; model {model.name!r} has {size.variables} variables and {size.rows} rows "
                f"({size.linear} linear, {size.indicator} indicator); use a full Gurobi licence (backend option "
                "restricted_licence = false) or another backend")

    # ---- solving ------------------------------------------------------------------------
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        import gurobipy as gp

        start = time.perf_counter()
        refusal = self.size_refusal(model)
        if refusal is not None:
            raise PluginError(f"backend 'gurobi': {refusal}")
        progress = ProgressReporter(options.on_progress, self.name, start)
        progress.start()
        env = None
        try:
            env = gp.Env(empty=True)
            env.setParam("OutputFlag", 1 if options.verbose else 0)
            env.start()
            grb = gp.Model(model.name, env=env)
            self._set_parameters(grb, options)
            x = self._add_variables(grb, model)
            self._add_rows(grb, model, x)
            self._add_objective(grb, model, x)
            self._add_warm_start(model, x, options.warm_start)
            trace = _Trace(start, progress if progress.active else None)
            if options.time_limit is not None:
                grb.Params.TimeLimit = max(0.01, options.time_limit - (time.perf_counter() - start))
            grb.optimize(trace if model.n_binaries else None)
            if grb.Status == gp.GRB.INF_OR_UNBD and grb.SolCount == 0:
                grb.Params.DualReductions = 0  # presolve could not tell: solve again to know which
                grb.optimize(trace if model.n_binaries else None)
            return progress.end(self._outcome(grb, model, x, start, trace, options.warm_start))
        except gp.GurobiError as exc:
            if exc.errno in LICENCE_ERRORS:
                size = gurobi_size(model)
                raise PluginError(f"backend 'gurobi': Gurobi refused model {model.name!r} ({size.variables} "
                                  f"variables, {size.rows} rows): {LICENCE_ERRORS[exc.errno]} (error {exc.errno}: "
                                  f"{exc}); a full Gurobi licence lifts it") from None
            return progress.end(BackendResult(Status.ERROR, wall_seconds=time.perf_counter() - start,
                                              message=f"Gurobi error {exc.errno}: {exc}"))
        finally:
            if env is not None:
                env.dispose()

    def _set_parameters(self, grb: Any, options: SolveOptions) -> None:
        if options.mip_gap is not None:
            grb.Params.MIPGap = float(options.mip_gap)
        if options.threads is not None:
            grb.Params.Threads = int(options.threads)
        if options.seed is not None:
            grb.Params.Seed = int(options.seed) % 2_000_000_000
        if options.stop_at_objective is not None:
            grb.Params.BestObjStop = float(options.stop_at_objective)
        for key, value in dict(self.options["parameters"]).items():
            try:
                grb.setParam(str(key), value)
            except Exception as exc:  # noqa: BLE001 -- an unknown name or a value Gurobi refuses: one clear line
                raise ConfigError(f"backend 'gurobi': parameter {key!r} = {value!r} refused: {exc}") from None

    @staticmethod
    def _add_variables(grb: Any, model: MIQPModel) -> Any:
        from gurobipy import GRB

        vtype = np.where(model.binary, GRB.BINARY, GRB.CONTINUOUS)
        lb = np.where(np.isfinite(model.lb), model.lb, -GRB.INFINITY)
        ub = np.where(np.isfinite(model.ub), model.ub, GRB.INFINITY)
        return grb.addMVar(model.n_variables, lb=lb, ub=ub, vtype=vtype)

    @staticmethod
    def _add_rows(grb: Any, model: MIQPModel, x: Any) -> None:
        import gurobipy as gp
        from gurobipy import GRB

        senses = {EQUAL: GRB.EQUAL, GREATER_EQUAL: GRB.GREATER_EQUAL, LESS_EQUAL: GRB.LESS_EQUAL}
        a = model.A.tocsr()
        for sense, rows, side in plain_rows_by_sense(model):
            grb.addMConstr(a[rows], x, senses[sense], side)
        for row in indicator_rows(model):
            binary = x[row.binary].item()
            if row.forbids:
                grb.addConstr(binary == (0.0 if row.active else 1.0))
                continue
            expr = gp.LinExpr(row.coefficients.tolist(), [x[int(j)].item() for j in row.columns])
            for sense, side in row.sides:
                grb.addGenConstrIndicator(binary, row.active, expr, senses[sense], side)

    @staticmethod
    def _add_objective(grb: Any, model: MIQPModel, x: Any) -> None:
        """Gurobi's objective is ``x'Qx + c'x + constant``: ``Q = P / 2``."""
        p = model.P
        grb.setMObjective(0.5 * p.tocsr() if model.has_quadratic_objective else None, model.q, float(model.constant),
                          xQ_L=x if model.has_quadratic_objective else None,
                          xQ_R=x if model.has_quadratic_objective else None, xc=x)

    @staticmethod
    def _add_warm_start(model: MIQPModel, x: Any, warm_start: np.ndarray | None) -> None:
        from gurobipy import GRB

        if warm_start is None:
            return
        x0 = np.asarray(warm_start, float)
        if x0.shape != (model.n_variables,):
            raise ConfigError(f"backend 'gurobi': warm start has {x0.size} values, the model {model.n_variables}")
        values = np.where(model.binary, np.round(x0), x0)
        x.Start = np.where(np.isfinite(values), values, GRB.UNDEFINED)

    # ---- reading back -------------------------------------------------------------------
    def _outcome(self, grb: Any, model: MIQPModel, x: Any, start: float, trace: "_Trace",
                 warm_start: np.ndarray | None) -> BackendResult:
        from gurobipy import GRB

        code, is_mip = int(grb.Status), bool(model.n_binaries)
        point = objective = None
        if grb.SolCount > 0:
            point = np.asarray(x.X, float)
            point[model.binary] = np.round(point[model.binary])
            objective = model.objective_value(point)
        point, objective = _keep_start(model, warm_start, point, objective)
        bound = _bound(grb, code, is_mip)
        if bound is not None and objective is not None:
            bound = min(bound, objective) if code != GRB.OPTIMAL else bound
        gap = relative_gap(objective, bound)
        if code == GRB.OPTIMAL and point is not None:
            status = Status.OPTIMAL if not is_mip or (gap is not None and gap <= OPTIMAL_GAP) else Status.FEASIBLE
        elif code == GRB.INFEASIBLE or (code == GRB.INF_OR_UNBD and point is None and _bounded(model)):
            status = Status.INFEASIBLE
        elif code in (GRB.UNBOUNDED, GRB.INF_OR_UNBD, GRB.NUMERIC, GRB.LOADED):
            status = Status.ERROR
        else:
            status = Status.FEASIBLE if point is not None else Status.NO_SOLUTION
        if status is Status.OPTIMAL and gap is None:
            gap = 0.0
        has = status.has_solution
        nodes = int(grb.NodeCount) if is_mip else None
        root = trace.root_bound if is_mip else bound
        if is_mip and nodes == 0 and bound is not None:
            root = bound if root is None else max(root, bound)
        return BackendResult(
            status=status,
            x=point if has else None,
            objective=objective if has else None,
            best_bound=bound if status is not Status.INFEASIBLE else None,
            gap=gap if has else None,
            wall_seconds=time.perf_counter() - start,
            message=f"Gurobi status {code}",
            nodes=nodes,
            incumbents=trace.finish(objective if has else None, time.perf_counter() - start),
            root_bound=root,
            details={"gurobi_status": code, "solve_seconds": float(grb.Runtime)},
        )


def _keep_start(model: MIQPModel, warm_start: np.ndarray | None, point: np.ndarray | None,
                objective: float | None) -> tuple[np.ndarray | None, float | None]:
    """The returned point, or the complete warm start when it is feasible and better (a start is never lost)."""
    if warm_start is None:
        return point, objective
    values = np.where(model.binary, np.round(np.asarray(warm_start, float)), np.asarray(warm_start, float))
    if not np.all(np.isfinite(values)) or model.max_violation(values) > 1e-6:
        return point, objective
    start_objective = model.objective_value(values)
    if objective is None or start_objective < objective:
        return values, start_objective
    return point, objective


def _bound(grb: Any, code: int, is_mip: bool) -> float | None:
    """Gurobi's proven lower bound (with the constant); a continuous model's only when it is optimal."""
    from gurobipy import GRB

    try:
        value = float(grb.ObjBound) if is_mip else (float(grb.ObjVal) if code == GRB.OPTIMAL else math.nan)
    except Exception:  # noqa: BLE001 -- not available for this status
        return None
    return value if math.isfinite(value) and abs(value) < 1e20 else None


def _bounded(model: MIQPModel) -> bool:
    return bool(np.all(np.isfinite(model.lb)) and np.all(np.isfinite(model.ub)))


class _Trace:
    """Gurobi's callback: each new incumbent with its time, the best bound while at the root node, both as progress."""

    def __init__(self, start: float, progress: Any = None) -> None:
        self.start = start
        self.progress = progress
        self.points: list[tuple[float, float]] = []
        self.root_bound: float | None = None
        self._lock = threading.Lock()

    def __call__(self, grb: Any, where: int) -> None:
        try:
            self._record(grb, where)
        except Exception:  # noqa: BLE001 -- the trace must never break the solve
            pass

    def _record(self, grb: Any, where: int) -> None:
        from gurobipy import GRB

        if where == GRB.Callback.MIPSOL:
            objective = float(grb.cbGet(GRB.Callback.MIPSOL_OBJ))
            with self._lock:
                if math.isfinite(objective) and (not self.points or objective < self.points[-1][1]):
                    self.points.append((time.perf_counter() - self.start, objective))
                    if self.progress is not None:
                        self.progress.incumbent(objective, float(grb.cbGet(GRB.Callback.MIPSOL_OBJBND)))
        elif where == GRB.Callback.MIP and self.progress is not None:
            with self._lock:
                self.progress.bound(float(grb.cbGet(GRB.Callback.MIP_OBJBND)))
        elif where == GRB.Callback.MIPNODE and grb.cbGet(GRB.Callback.MIPNODE_NODCNT) == 0:
            bound = float(grb.cbGet(GRB.Callback.MIPNODE_OBJBND))
            with self._lock:
                if math.isfinite(bound) and abs(bound) < 1e20 and (self.root_bound is None or bound > self.root_bound):
                    self.root_bound = bound

    def finish(self, objective: float | None, seconds: float) -> list[tuple[float, float]]:
        """The trace for ``BackendResult.incumbents``, ending at the returned ``objective``."""
        if objective is None:
            return []
        points = [p for p in self.points if p[1] >= objective - 1e-9 * max(1.0, abs(objective))]
        if points and abs(points[-1][1] - objective) <= 1e-6 * max(1.0, abs(objective)):
            points[-1] = (points[-1][0], float(objective))
        else:
            points.append((max(seconds, points[-1][0]) if points else seconds, float(objective)))
        if len(points) > MAX_TRACE:
            keep = sorted({round(i * (len(points) - 1) / (MAX_TRACE - 1)) for i in range(MAX_TRACE)})
            points = [points[i] for i in keep]
        return [(round(t, 6), v) for t, v in points]


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the Gurobi backend."""
    registry.add_backend(GurobiBackend)
