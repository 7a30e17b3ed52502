"""Warm starts: a solution vector from a result's trajectory, completed with the encoding's variables.

A trajectory fixes every robot and obstacle variable, not the encoding's own
(side binaries, copies): :func:`warm_start_vector` leaves those NaN.  A
backend handed a partial start must complete it itself, and may give up (SCIP
dropped one on SQUARE-36); :func:`complete_warm_start` completes it first, by
solving the model with every known variable fixed, which leaves only the
encoding's variables to choose: a feasibility problem any MIQP backend
settles in presolve.  It works for every encoding, built-in or not.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from modcore.backend import Backend, SolveOptions
from modcore.formulation import BuiltModel
from modcore.model import MIQPModel
from modcore.result import Result

COMPLETION_TIME_LIMIT = 10.0
"""Seconds at most for completing a start; it is a presolve-sized problem."""


def warm_start_vector(built: BuiltModel, start: Result) -> np.ndarray:
    """A (partial) solution vector from a result's trajectory; NaN where unknown (encoding variables).

    The same as :meth:`modcore.formulation.BuiltModel.vector`, kept under this name.
    """
    return built.vector(start)


def fix_known_variables(model: MIQPModel, x: np.ndarray, suffix: str = "completion") -> MIQPModel:
    """A copy of ``model`` (named ``name-suffix``) with every finite entry of ``x`` fixed, clipped into its bounds.

    ``x``'s values are taken as they are (a binary's too, unrounded): the
    bounds are intersected with them (:meth:`MIQPModel.with_bounds`); NaN
    entries stay free.
    """
    x = np.asarray(x, float)
    value = np.where(np.isfinite(x), np.clip(x, model.lb, model.ub), np.nan)
    return model.with_bounds(value, value, name=f"{model.name}-{suffix}")


def complete_warm_start(
    model: MIQPModel, x: np.ndarray, backend: Backend, options: SolveOptions
) -> tuple[np.ndarray, str]:
    """``x`` with its NaN entries filled by ``backend`` on the fixed model; ``x`` itself if that fails.

    Returns the vector and one line saying what happened (for the result's
    record).  The completed vector is the same trajectory, so its objective is
    the start's.
    """
    x = np.asarray(x, float)
    missing = int(np.isnan(x).sum())
    if missing == 0:
        return x, "complete"
    limit = COMPLETION_TIME_LIMIT if options.time_limit is None else min(COMPLETION_TIME_LIMIT, 0.1 * options.time_limit)
    fixed = fix_known_variables(model, x)
    sub_options = dataclasses.replace(options, time_limit=max(limit, 0.5), warm_start=None, mip_gap=None,
                                      stop_at_objective=None, on_progress=None)  # a sub-solve: no progress of its own
    try:
        outcome = backend.solve(fixed, sub_options)
    except Exception as exc:  # noqa: BLE001 - a failed completion leaves the partial start, it is not an error
        return x, f"partial ({missing} unknown): completion failed: {type(exc).__name__}: {exc}"
    if not outcome.status.has_solution or outcome.x is None or np.shape(outcome.x) != x.shape:
        return x, f"partial ({missing} unknown): completion ended {outcome.status.value}"
    completed = np.where(np.isnan(x), np.asarray(outcome.x, float), x)
    if model.max_violation(completed) > 1e-6:
        return x, f"partial ({missing} unknown): completion violates the model by {model.max_violation(completed):.2g}"
    return completed, f"completed {missing} encoding variables in {outcome.wall_seconds:.2f} s"
