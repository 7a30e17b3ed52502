"""QP polish: fix a solution's binaries and re-solve the remaining convex QP exactly.

With every binary fixed, the MIQP is a convex QP whose optimum is the best
continuous solution for those side choices.  :func:`polish` runs any backend
that takes such a model (the ``qpsolvers`` plugin by default) and returns its
answer; it can only lower the objective of a solution with the same binaries,
because that solution is a feasible point of the QP.  It is used after a
discretised backend (CP-SAT), by slicing, and as the optional final step
``polish = true`` of the planner.

This module imports no solver: the QP backend is handed in.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from modcore.backend import Backend, BackendResult, SolveOptions, check_capabilities
from modcore.errors import ModcoreError
from modcore.model import MIQPModel


def fix_binaries(model: MIQPModel, x: np.ndarray) -> MIQPModel:
    """A copy of ``model`` whose binaries are fixed at ``round(x)`` (``lb = ub``).

    The fixed binaries become continuous variables with equal bounds, so the
    copy has no binaries and a backend without them (``binary=False``) takes
    it; blocks, row groups and the variable order are unchanged, so a
    solution of the copy is a solution vector of ``model``.

    Raises
    ------
    ModcoreError
        When ``x`` has the wrong length or a binary entry is not finite.
    """
    x = np.asarray(x, float)
    if x.shape != (model.n_variables,):
        raise ModcoreError(f"fix_binaries: x has {x.size} values, the model {model.n_variables}")
    binary = model.binary
    values = np.round(x[binary])
    if not np.all(np.isfinite(values)):
        raise ModcoreError("fix_binaries: a binary value in x is not finite")
    values = np.clip(values, 0.0, 1.0)
    lb, ub = model.lb.copy(), model.ub.copy()
    lb[binary] = ub[binary] = values
    return _continuous_copy(model, lb, ub, f"{model.name}-fixed")


def relax_binaries(model: MIQPModel) -> MIQPModel:
    """A copy of ``model`` whose binaries are continuous in ``[0, 1]``: its continuous relaxation.

    If the relaxation is infeasible, so is the model; its optimum is a lower
    bound of the model's.
    """
    return _continuous_copy(model, model.lb.copy(), model.ub.copy(), f"{model.name}-relaxed")


def _continuous_copy(model: MIQPModel, lb: np.ndarray, ub: np.ndarray, name: str) -> MIQPModel:
    """``model`` with new variable bounds and no binary flags; blocks, rows and objective shared by value."""
    a = model.A.tocoo()
    p = model.P.tocoo()
    n = model.n_variables
    return MIQPModel(
        name=name,
        blocks=dict(model.blocks),
        row_groups=dict(model.row_groups),
        constant=model.constant,
        _lb=[lb],
        _ub=[ub],
        _binary=[np.zeros(n, bool)],
        _n=n,
        _rows=[(a.row.astype(np.int64), a.col.astype(np.int64), a.data.copy())],
        _row_l=[model.row_lower.copy()],
        _row_u=[model.row_upper.copy()],
        _m=model.n_rows,
        _p_terms=[(p.row.astype(np.int64), p.col.astype(np.int64), p.data.copy())],
        _q_terms=[(np.arange(n), model.q.copy())],
    )


def polish(model: MIQPModel, x: np.ndarray, qp_backend: Backend, options: SolveOptions | None = None) -> BackendResult:
    """Solve ``model`` with its binaries fixed at ``x``'s values; the QP's own status is reported.

    Parameters
    ----------
    model
        The neutral MIQP model the solution ``x`` belongs to.
    x
        A solution vector (only its binary entries are read).
    qp_backend
        A backend that takes a model without binaries, e.g. the ``qpsolvers`` plugin.
    options
        Time limit, verbosity, threads; a warm start is dropped (a QP needs none).

    Returns
    -------
    BackendResult
        The QP backend's result, its ``objective`` recomputed on ``model``;
        ``details`` adds ``polish_backend``, ``fixed_binaries`` and
        ``objective_before`` (``model``'s objective at ``x``, when ``x`` is
        complete).  An infeasible QP comes back as ``infeasible`` (the side
        choices of ``x`` admit no solution), never as a success.
    """
    options = dataclasses.replace(options or SolveOptions(), warm_start=None)
    start = time.perf_counter()
    fixed = fix_binaries(model, x)
    check_capabilities(qp_backend, fixed, options)
    outcome = qp_backend.solve(fixed, options)
    x_in = np.asarray(x, float)
    details = {
        "polish_backend": qp_backend.name,
        "fixed_binaries": model.n_binaries,
        "qp_status": outcome.status.value,
        **outcome.details,
    }
    if np.all(np.isfinite(x_in)):
        details["objective_before"] = model.objective_value(x_in)
    objective = outcome.objective
    if outcome.x is not None:
        polished = np.asarray(outcome.x, float).copy()
        polished[model.binary] = np.round(polished[model.binary])
        outcome.x = polished
        objective = model.objective_value(polished)
    return BackendResult(
        status=outcome.status,
        x=outcome.x,
        objective=objective,
        best_bound=None,  # the QP's bound holds for these side choices only, not for the MIQP
        gap=None,
        wall_seconds=time.perf_counter() - start,
        message=outcome.message,
        nodes=outcome.nodes,
        details=details,
    )


def keep_better(model: MIQPModel, x: np.ndarray, polished: BackendResult, tolerance: float = 1e-9) -> bool:
    """True when ``polished`` has a solution that is feasible in ``model`` and no worse than ``x``."""
    if not polished.status.has_solution or polished.x is None:
        return False
    before = model.objective_value(np.asarray(x, float))
    after = model.objective_value(polished.x)
    return after <= before + tolerance * max(1.0, abs(before))


__all__ = ["fix_binaries", "keep_better", "polish", "relax_binaries"]

