"""COPT backend via coptpy (Cardinal Optimizer): the neutral MIQP solved natively (matrix API).

The model goes to COPT as it is: binaries as ``B`` columns, ``0.5 x'Px +
q'x + c`` as COPT's quadratic objective (``x'Qx`` with ``Q = P / 2``), rows
as linear rows (a ranged row as two), indicator rows as indicator
constraints, a warm start as a MIP start (NaN left to COPT).  Lazy rows go
in up front; cuts are not read.  A callback records each new incumbent.

Without a licence file coptpy runs "with size limitations for non-commercial
use": at most 2000 variables and 2000 rows (measured with coptpy 8.0.7:
2000 pass, 2001 are refused with "(LICENSE) Fail to solve problem"), which
every reference problem and the suite's time-limit scene fit.
:meth:`CoptBackend.size_refusal` says so before anything is built; COPT's own
licence refusal is raised as the same :class:`~modcore.errors.PluginError`.
COPT takes no random seed: ``SolveOptions.seed`` is ignored (its solves are
deterministic).
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import threading
import time
from typing import Any, Iterator

import numpy as np

from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore.errors import ConfigError, PluginError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.row_forms import EQUAL, GREATER_EQUAL, LESS_EQUAL, indicator_rows, plain_rows_by_sense
from modcore.progress import fires_start_and_end

SIZE_LIMITED_VARIABLES = 2000
"""Variables COPT takes without a licence file."""
SIZE_LIMITED_ROWS = 2000
"""Rows (linear and indicator constraints) COPT takes without a licence file."""
OPTIMAL_GAP = 1e-4
"""A stop COPT calls optimal is reported ``optimal`` only within this relative gap (the promised tolerance)."""
DEFAULT_GAP = 1e-5
"""COPT's relative gap when none is asked for (a tenth of the promised tolerance)."""
TOLERANCES = {"FeasTol": 1e-8, "IntTol": 1e-8}
"""COPT's feasibility and integrality tolerances (defaults 1e-6 and 1e-6): at its defaults COPT's "optimal" on
``fig2_small`` was 1.1e-4 above its own bound by the model's objective at its point (whatever the gap
parameters), at these 8.5e-7; the options' ``parameters`` may set them back."""
MAX_TRACE = 200
"""At most this many incumbents are kept in ``BackendResult.incumbents``."""


def copt_rows(model: MIQPModel) -> int:
    """Rows the model becomes in COPT: free rows dropped, ranged rows (plain or indicator) split in two."""
    lower, upper = model.row_lower, model.row_upper
    sides = np.isfinite(lower).astype(int) + np.isfinite(upper).astype(int)
    return int(np.where(np.isfinite(lower) & (lower == upper), 1, sides).sum())


class CoptBackend(Backend):
    """Exact MIQP through COPT (coptpy); binaries, a convex quadratic objective, MIP starts, indicator rows."""

    name = "copt"
    description = "COPT (Cardinal Optimizer) through coptpy (exact; without a licence file 2000 variables and rows)"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=True, exact=True, indicator=True,
                                lazy=False, cuts=False, progress=True)
    requires_modules = ("coptpy",)
    option_spec = {
        "size_limited": Option(bool, True, help="hold models to COPT's limits without a licence file (2000 variables "
                                                "and 2000 rows); False with a licence"),
        "parameters": Option(dict, {}, help="raw COPT parameters, e.g. {HeurLevel = 3, CutLevel = 3}"),
    }

    def size_refusal(self, model: MIQPModel) -> str | None:
        """Why COPT's size-limited mode refuses ``model`` (one line naming its size and the limit), or None."""
        if not self.options["size_limited"]:
            return None
        rows = copt_rows(model)
        if model.n_variables <= SIZE_LIMITED_VARIABLES and rows <= SIZE_LIMITED_ROWS:
            return None
        return (f"COPT without a licence file takes at most {SIZE_LIMITED_VARIABLES} variables and "
                f"{SIZE_LIMITED_ROWS} rows; model {model.name!r} has {model.n_variables} variables and {rows} rows; "
                "install a COPT licence (backend option size_limited = false) or use another backend")

    @fires_start_and_end  # progress: start and end (modcore.progress)
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        import coptpy as cp
        from coptpy import COPT

        start = time.perf_counter()
        refusal = self.size_refusal(model)
        if refusal is not None:
            raise PluginError(f"backend 'copt': {refusal}")
        copt = None
        try:
            copt = environment().createModel(model.name)
            self._set_parameters(copt, options)
            x = self._add_variables(copt, model)
            self._add_rows(copt, model, x)
            self._add_objective(copt, model, x)
            warm_start = self._completed_start(model, options)
            if warm_start is not None:
                self._add_warm_start(copt, model, x, warm_start)
            trace = make_trace(start)
            if model.n_binaries:
                copt.setCallback(trace, COPT.CBCONTEXT_MIPSOL)
            if options.time_limit is not None:
                copt.setParam(COPT.Param.TimeLimit, max(0.01, options.time_limit - (time.perf_counter() - start)))
            copt.solve()
            return self._outcome(copt, model, x, start, trace, warm_start)
        except cp.CoptError as exc:
            if "LICENSE" in str(exc).upper():
                raise PluginError(f"backend 'copt': COPT refused model {model.name!r} ({model.n_variables} variables, "
                                  f"{copt_rows(model)} rows) under its licence: {exc}") from None
            return BackendResult(Status.ERROR, wall_seconds=time.perf_counter() - start, message=f"COPT error: {exc}")
        finally:
            if copt is not None:
                copt.clear()

    def _completed_start(self, model: MIQPModel, options: SolveOptions) -> np.ndarray | None:
        """The warm start, its NaN values first completed with the others fixed (COPT's own completion of a
        partial start found nothing in 2 s on the suite's time-limit scene)."""
        x0 = options.warm_start
        if x0 is None:
            return None
        x0 = np.asarray(x0, float)
        if x0.shape != (model.n_variables,):
            raise ConfigError(f"backend 'copt': warm start has {x0.size} values, the model {model.n_variables}")
        if not np.isnan(x0).any():
            return x0
        from modcore.warm_start import complete_warm_start

        return complete_warm_start(model, x0, self, options)[0]

    def _set_parameters(self, copt: Any, options: SolveOptions) -> None:
        from coptpy import COPT

        copt.setParam(COPT.Param.Logging, 1 if options.verbose else 0)
        copt.setParam(COPT.Param.RelGap, float(options.mip_gap) if options.mip_gap is not None else DEFAULT_GAP)
        for key, value in TOLERANCES.items():
            copt.setParam(key, value)
        if options.threads is not None:
            copt.setParam(COPT.Param.Threads, int(options.threads))
            copt.setParam(COPT.Param.MipTasks, int(options.threads))
        for key, value in dict(self.options["parameters"]).items():
            try:
                copt.setParam(str(key), value)
            except Exception as exc:  # noqa: BLE001 -- an unknown name or a value COPT refuses: one clear line
                raise ConfigError(f"backend 'copt': parameter {key!r} = {value!r} refused: {exc}") from None

    @staticmethod
    def _add_variables(copt: Any, model: MIQPModel) -> Any:
        from coptpy import COPT

        lb = np.where(np.isfinite(model.lb), model.lb, -COPT.INFINITY)
        ub = np.where(np.isfinite(model.ub), model.ub, COPT.INFINITY)
        x = copt.addMVar(model.n_variables, lb=lb, ub=ub)
        for j in np.flatnonzero(model.binary):
            x[int(j)].item().vtype = COPT.BINARY
        return x

    @staticmethod
    def _add_rows(copt: Any, model: MIQPModel, x: Any) -> None:
        import coptpy as cp
        from coptpy import COPT

        senses = {EQUAL: COPT.EQUAL, GREATER_EQUAL: COPT.GREATER_EQUAL, LESS_EQUAL: COPT.LESS_EQUAL}
        a = model.A.tocsr()
        for sense, rows, side in plain_rows_by_sense(model):
            copt.addMConstr(a[rows], x, senses[sense], side)
        for row in indicator_rows(model):
            binary = x[row.binary].item()
            if row.forbids:
                copt.addConstr(binary == (0.0 if row.active else 1.0))
                continue
            expr = cp.LinExpr()
            expr.addTerms([x[int(j)].item() for j in row.columns], row.coefficients.tolist())
            for sense, side in row.sides:
                copt.addGenConstrIndicator(binary, int(row.active), expr, senses[sense], side)

    @staticmethod
    def _add_objective(copt: Any, model: MIQPModel, x: Any) -> None:
        """COPT's objective is ``x'Qx + c'x + constant``: ``Q = P / 2``."""
        p = (0.5 * model.P).tocsr()
        copt.setMObjective(p, model.q, float(model.constant), xQ_L=x, xQ_R=x, xc=x)

    @staticmethod
    def _add_warm_start(copt: Any, model: MIQPModel, x: Any, warm_start: np.ndarray) -> None:
        x0 = np.asarray(warm_start, float)
        if x0.shape != (model.n_variables,):
            raise ConfigError(f"backend 'copt': warm start has {x0.size} values, the model {model.n_variables}")
        values = np.where(model.binary, np.round(x0), x0)
        known = np.flatnonzero(np.isfinite(values))
        if known.size:
            copt.setMipStart([x[int(j)].item() for j in known], values[known].tolist())
            copt.loadMipStart()

    def _outcome(self, copt: Any, model: MIQPModel, x: Any, start: float, trace: Any,
                 warm_start: np.ndarray | None) -> BackendResult:
        from coptpy import COPT

        code, is_mip = int(copt.status), bool(model.n_binaries)
        has_point = bool(copt.hasmipsol) if is_mip else code == COPT.OPTIMAL
        point = objective = None
        if has_point:
            point = np.asarray(copt.getValues(), float).reshape(-1)[: model.n_variables]
            point[model.binary] = np.round(point[model.binary])
            objective = model.objective_value(point)
        point, objective = _keep_start(model, warm_start, point, objective)
        bound = _bound(copt, code, is_mip)
        if bound is not None and objective is not None and code != COPT.OPTIMAL:
            bound = min(bound, objective)
        gap = relative_gap(objective, bound)
        if code == COPT.OPTIMAL and point is not None:
            status = Status.OPTIMAL if not is_mip or (gap is not None and gap <= OPTIMAL_GAP) else Status.FEASIBLE
        elif code == COPT.INFEASIBLE or (code == COPT.INF_OR_UNB and point is None and _bounded(model)):
            status = Status.INFEASIBLE
        elif code in (COPT.UNBOUNDED, COPT.INF_OR_UNB, COPT.NUMERICAL, COPT.UNSTARTED):
            status = Status.ERROR
        else:
            status = Status.FEASIBLE if point is not None else Status.NO_SOLUTION
        if status is Status.OPTIMAL and gap is None:
            gap = 0.0
        has = status.has_solution
        nodes = int(copt.nodecnt) if is_mip else None
        return BackendResult(
            status=status,
            x=point if has else None,
            objective=objective if has else None,
            best_bound=bound if status is not Status.INFEASIBLE else None,
            gap=gap if has else None,
            wall_seconds=time.perf_counter() - start,
            message=f"COPT status {code}",
            nodes=nodes,
            incumbents=trace.finish(objective if has else None, time.perf_counter() - start),
            root_bound=bound if (not is_mip or nodes == 0) and status is not Status.INFEASIBLE else None,
            details={"copt_status": code, "solve_seconds": float(copt.solvingtime)},
        )


@contextlib.contextmanager
def _quiet_descriptors() -> Iterator[None]:
    """Standard output and error of the process sent to /dev/null (COPT prints its licence search from C)."""
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


@functools.lru_cache(maxsize=1)
def environment() -> Any:
    """One COPT environment per process, made without its banner and licence-search lines on the terminal."""
    import coptpy as cp

    config = cp.EnvrConfig()
    config.set("nobanner", "1")
    with _quiet_descriptors():
        return cp.Envr(config)


def _keep_start(model: MIQPModel, warm_start: np.ndarray | None, point: np.ndarray | None,
                objective: float | None) -> tuple[np.ndarray | None, float | None]:
    """The returned point, or the complete warm start when it is feasible and better (a start is never lost)."""
    if warm_start is None:
        return point, objective
    values = np.asarray(warm_start, float)
    values = np.where(model.binary, np.round(values), values)
    if not np.all(np.isfinite(values)) or model.max_violation(values) > 1e-6:
        return point, objective
    start_objective = model.objective_value(values)
    if objective is None or start_objective < objective:
        return values, start_objective
    return point, objective


def _bound(copt: Any, code: int, is_mip: bool) -> float | None:
    """COPT's proven lower bound (with the constant); a continuous model's only when it is optimal."""
    from coptpy import COPT

    try:
        value = float(copt.bestbnd) if is_mip else (float(copt.objval) if code == COPT.OPTIMAL else math.nan)
    except Exception:  # noqa: BLE001 -- not available for this status
        return None
    if code == COPT.INFEASIBLE:
        return None
    return value if math.isfinite(value) and abs(value) < 1e20 else None


def _bounded(model: MIQPModel) -> bool:
    return bool(np.all(np.isfinite(model.lb)) and np.all(np.isfinite(model.ub)))


def make_trace(start: float) -> Any:
    """COPT's callback (a ``coptpy.CallbackBase``, so defined when coptpy is imported): each new incumbent with its time."""
    import coptpy as cp
    from coptpy import COPT

    class Trace(cp.CallbackBase):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__()
            self.points: list[tuple[float, float]] = []
            self.lock = threading.Lock()

        def callback(self) -> None:
            try:
                if self.where() == COPT.CBCONTEXT_MIPSOL:
                    objective = float(self.getInfo(COPT.CbInfo.MipCandObj))
                    with self.lock:
                        if math.isfinite(objective) and (not self.points or objective < self.points[-1][1]):
                            self.points.append((time.perf_counter() - start, objective))
            except Exception:  # noqa: BLE001 -- the trace must never break the solve
                pass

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

    return Trace()


@hookimpl
def modcore_register_backends(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the COPT backend."""
    registry.add_backend(CoptBackend)
