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
    """A copy of ``model`` whose binaries are fixed at ``round(x)``: ``model.fixed(x).relaxed()``.

    The fixed binaries become continuous variables with equal bounds, so the
    copy has no binaries and a backend without them (``binary=False``) takes
    it; an indicator row becomes a plain row when its binary is fixed at the
    row's value and is freed otherwise.  Blocks, row groups and the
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
    if not np.all(np.isfinite(x[model.binary])):
        raise ModcoreError("fix_binaries: a binary value in x is not finite")
    return model.fixed(x).relaxed(name=f"{model.name}-fixed")


def relax_binaries(model: MIQPModel) -> MIQPModel:
    """The continuous relaxation of ``model`` (binaries continuous in their bounds): ``model.relaxed()``.

    Indicator rows are freed, but for those whose binary the model fixes
    (see :meth:`MIQPModel.relaxed`).  If the relaxation is infeasible, so
    is the model; its optimum is a lower bound of the model's.
    """
    return model.relaxed()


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
    indicator = model.row_indicator
    free_cost = (model.q == 0) & (model.P.diagonal() == 0)
    continuous_rows = np.asarray((abs(model.A) @ (~model.binary).astype(float)) > 0).reshape(-1)
    activity = model.A @ x
    scale = 1.0 + np.abs(activity)
    candidates: list[tuple[float, int]] = []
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
    ind_values = model.row_indicator_value
    for _, flip in sorted(candidates):
        rows, coefs = a.indices[a.indptr[flip]:a.indptr[flip + 1]], a.data[a.indptr[flip]:a.indptr[flip + 1]]
        new_value = 1.0 - x[flip]
        new_activity = activity[rows] + coefs * (new_value - x[flip])
        ok = np.all(new_activity >= lower[rows] - tolerance * scale[rows]) and np.all(
            new_activity <= upper[rows] + tolerance * scale[rows]
        )
        switched_on = ind_rows[(indicator[ind_rows] == flip) & (ind_values[ind_rows] == new_value)]
        if ok and switched_on.size == 0:
            activity[rows] = new_activity
            x[flip] = new_value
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
    options = dataclasses.replace(options or SolveOptions(), warm_start=None, on_progress=None)  # a sub-solve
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

