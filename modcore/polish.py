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
from copy import deepcopy

import numpy as np

from modcore.backend import Backend, BackendResult, SolveOptions, check_capabilities
from modcore.errors import ModcoreError
from modcore.model import MIQPModel


def fix_binaries(model: MIQPModel, x: np.ndarray) -> MIQPModel:
    """A copy of ``model`` whose binaries are fixed at ``round(x)`` (``lb = ub``).

    The fixed binaries become continuous variables with equal bounds, so the
    copy has no binaries and a backend without them (``binary=False``) takes
    it; an indicator row becomes a plain row when its binary is fixed at the
    row's value and is dropped otherwise.  Blocks, row groups and the
    variable order are unchanged, so a solution of the copy is a solution
    vector of ``model``.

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
    lb, ub = model.lb.copy(), model.ub.copy()
    lb[binary] = ub[binary] = np.clip(values, 0.0, 1.0)
    fixed_x = np.where(binary, lb, 0.0)
    keep = _active_indicator_rows(model, fixed_x)
    return _continuous_copy(model, lb, ub, keep, f"{model.name}-fixed")


def relax_binaries(model: MIQPModel) -> MIQPModel:
    """A copy of ``model`` whose binaries are continuous in ``[0, 1]``: its continuous relaxation.

    Indicator rows are dropped (they hold only for some values of their
    binary).  If the relaxation is infeasible, so is the model; its optimum
    is a lower bound of the model's.
    """
    indicator = _row_indicator(model)
    return _continuous_copy(model, model.lb.copy(), model.ub.copy(), indicator < 0, f"{model.name}-relaxed")


def _row_indicator(model: MIQPModel) -> np.ndarray:
    """Each row's indicator binary (-1 for a plain row); all -1 for a model without indicator rows."""
    indicator = getattr(model, "row_indicator", None)
    return np.full(model.n_rows, -1, np.int64) if indicator is None else np.asarray(indicator, np.int64)


def _active_indicator_rows(model: MIQPModel, x: np.ndarray) -> np.ndarray:
    """Rows to keep when the binaries take ``x``'s values: plain rows and indicator rows that are on."""
    indicator = _row_indicator(model)
    keep = indicator < 0
    if not keep.all():
        values = np.asarray(getattr(model, "row_indicator_value"), float)
        on = np.round(x[np.maximum(indicator, 0)]) == values
        keep = keep | ((indicator >= 0) & on)
    return keep


def _continuous_copy(model: MIQPModel, lb: np.ndarray, ub: np.ndarray, keep_rows: np.ndarray, name: str) -> MIQPModel:
    """``model`` with new bounds, no binary flags, no indicator rows and the rows not kept made free.

    A row that is not kept stays in place (so row indices are unchanged) with
    both sides infinite.  The copy is made through the model's own fields,
    the way :meth:`MIQPModel.tighten_bounds` rewrites them.
    """
    copy = deepcopy(model)
    copy.name = name
    n, m = model.n_variables, model.n_rows
    copy._lb, copy._ub, copy._binary = [lb], [ub], [np.zeros(n, bool)]
    lower, upper = model.row_lower.copy(), model.row_upper.copy()
    lower[~keep_rows], upper[~keep_rows] = -np.inf, np.inf
    copy._row_l, copy._row_u = ([lower], [upper]) if m else ([], [])
    if hasattr(copy, "_row_ind_var") and m:
        copy._row_ind_var = [np.full(m, -1, np.int64)]
        copy._row_ind_val = [np.zeros(m)]
        copy.row_groups = {k: dataclasses.replace(g, indicator=False) if getattr(g, "indicator", False) else g
                           for k, g in copy.row_groups.items()}
    copy._cache.clear()
    return copy


def release_binaries(model: MIQPModel, x: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """``x`` with every binary flipped whose flip only relaxes what the continuous part must satisfy.

    A binary that costs nothing is flipped when, at ``x``'s binaries,

    - each row holding it and a continuous variable gets more slack from the
      flip (a ``>=`` row whose binary term grows, a ``<=`` row whose term
      shrinks; a two-sided row is never touched);
    - every row of binaries alone still holds after it (e.g. "at most three
      sides relaxed");
    - no indicator row is switched on by it (one may be switched off);
    - ``x`` itself still satisfies every row.

    So the QP of the returned binaries has a feasible region that contains
    the one of ``x``'s, and its optimum can only be lower.  This undoes the
    arbitrary choices a solver makes for binaries that do not matter at its
    own point (a side of an obstacle that happens to hold as well), which
    would otherwise bind in the polish.  Flips are tried in order of
    increasing slack of the row they relax: the side that is closest to
    binding is released first.
    """
    x = np.asarray(x, float).copy()
    binary = model.binary & (model.lb != model.ub)
    if not binary.any() or not np.all(np.isfinite(x)):
        return x
    x[model.binary] = np.round(x[model.binary])
    a = model.A.tocsc()
    lower, upper = model.row_lower, model.row_upper
    indicator = _row_indicator(model)
    free_cost = (model.q == 0) & (model.P.diagonal() == 0)
    continuous_rows = np.asarray((abs(model.A) @ (~model.binary).astype(float)) > 0).reshape(-1)
    activity = model.A @ x
    scale = 1.0 + np.abs(activity)
    candidates = []
    for j in np.flatnonzero(binary & free_cost):
        rows, coefs = a.indices[a.indptr[j]:a.indptr[j + 1]], a.data[a.indptr[j]:a.indptr[j + 1]]
        delta = 1.0 - 2.0 * x[j]  # +1 for 0 -> 1, -1 for 1 -> 0
        mixed = continuous_rows[rows] & (indicator[rows] < 0)
        change = coefs * delta
        has_lower, has_upper = np.isfinite(lower[rows]), np.isfinite(upper[rows])
        relaxes = np.where(has_lower & has_upper, change == 0, np.where(has_lower, change >= 0, change <= 0))
        if not np.all(relaxes[mixed]):
            continue
        slack = np.where(has_lower, activity[rows] - lower[rows], upper[rows] - activity[rows])[mixed & (change != 0)]
        candidates.append((float(slack.min()) if slack.size else np.inf, int(j)))
    ind_rows = np.flatnonzero(indicator >= 0)
    ind_values = np.asarray(getattr(model, "row_indicator_value", np.zeros(model.n_rows)), float)
    for _, j in sorted(candidates):
        rows, coefs = a.indices[a.indptr[j]:a.indptr[j + 1]], a.data[a.indptr[j]:a.indptr[j + 1]]
        new_value = 1.0 - x[j]
        new_activity = activity[rows] + coefs * (new_value - x[j])
        ok = np.all(new_activity >= lower[rows] - tolerance * scale[rows]) and np.all(
            new_activity <= upper[rows] + tolerance * scale[rows]
        )
        switched_on = ind_rows[(indicator[ind_rows] == j) & (ind_values[ind_rows] == new_value)]
        if ok and switched_on.size == 0:
            activity[rows] = new_activity
            x[j] = new_value
    return x


def polish(
    model: MIQPModel, x: np.ndarray, qp_backend: Backend, options: SolveOptions | None = None, release: bool = True
) -> BackendResult:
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
    release
        First flip the binaries whose flip only relaxes the QP (:func:`release_binaries`);
        the objective can then only be lower still.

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
    x_in = np.asarray(x, float)
    choice = release_binaries(model, x_in) if release else x_in
    fixed = fix_binaries(model, choice)
    check_capabilities(qp_backend, fixed, options)
    outcome = qp_backend.solve(fixed, options)
    details = {
        "polish_backend": qp_backend.name,
        "fixed_binaries": model.n_binaries,
        "released_binaries": int(np.sum(np.round(choice[model.binary]) != np.round(x_in[model.binary])))
        if np.all(np.isfinite(x_in[model.binary])) else 0,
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


__all__ = ["fix_binaries", "keep_better", "polish", "relax_binaries", "release_binaries"]

