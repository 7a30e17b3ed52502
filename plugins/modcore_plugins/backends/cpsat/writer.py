"""The CP-SAT model writer of the ``cpsat`` backend: a grid model (:mod:`modcore.discretise`) as a ``CpModel``.

Variables (:func:`add_variables`), rows (:func:`add_rows`, :func:`add_row`,
:func:`add_enforced`), the objective with its squares (:func:`add_objective`,
:data:`SQUARES`, :func:`squares_for`) and the warm start's hints (:func:`add_hints`); what CP-SAT
returns comes back as a model vector by :func:`grid_point`.  OR-Tools is
imported only inside the functions that need it.  The writers take a
``deadline`` (``time.perf_counter()`` seconds) and raise :class:`WriteStopped`
past it: writing a big grid model takes seconds in Python (issue 16.2).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from modcore.discretise import GridMap, IntegerRow, integer_row, row_indicator
from modcore.errors import ConfigError
from modcore.model import MIQPModel

__all__ = [
    "BINARY_ROWS", "HINT_COMPLETION_SECONDS", "SECANT_CHORD_LIMIT", "SQUARES", "WriteStopped", "activity",
    "add_enforced", "add_hints", "add_objective", "add_row", "add_rows", "add_variables", "grid_point",
    "indicator_values", "squares_for", "weighted_sum",
]

SQUARES = ("auto", "multiplication", "table", "secants")
"""How ``z^2`` may be written: ``AddMultiplicationEquality``, an ``AddElement`` table, or secant epigraphs;
``auto``: secants up to :data:`SECANT_CHORD_LIMIT` chords in all, else multiplication (:func:`squares_for`)."""
SECANT_CHORD_LIMIT = 100_000
"""Most secant chords (one row per grid cell of each squared variable) ``auto`` writes.  ROBOT-74 has
738,880 (7,401 squares of 100 cells): 96 % of the CP-SAT model, 4-8 s to write in Python and 1-3 s of
CP-SAT's start before its time limit applies; one multiplication per square is 7,401 constraints."""
CHECK_EVERY = 256
"""The writers look at the clock every this many rows or squares."""


class WriteStopped(Exception):
    """The deadline passed while the CP-SAT model was being written; ``done`` says how far it got."""

    def __init__(self, done: str) -> None:
        super().__init__(done)
        self.done = done


def _check_clock(deadline: float | None, count: int, total: int, what: str) -> None:
    if deadline is not None and count % CHECK_EVERY == 0 and time.perf_counter() > deadline:
        raise WriteStopped(f"{count} of {total} {what}")


def squares_for(gmap: GridMap, objective: Any, squares: str) -> str:
    """The encoding of ``z^2`` to write: ``squares`` itself, or for ``auto`` secants unless they are too many."""
    if squares != "auto":
        return squares
    cells = gmap.hi[objective.square != 0] - gmap.lo[objective.square != 0]
    return "secants" if int(cells.sum()) <= SECANT_CHORD_LIMIT else "multiplication"
BINARY_ROWS = ("linear", "enforce")
"""How a row of one binary may be written: the same linear row in integers, or with ``only_enforce_if``."""
HINT_COMPLETION_SECONDS = 0.5
"""Time for completing a partial warm start on the grid."""


def add_variables(cp: Any, gmap: GridMap, lo: np.ndarray, hi: np.ndarray) -> list[Any]:
    """One CP-SAT variable per model variable: a Boolean per free binary, else an integer in ``[lo, hi]``."""
    return [
        cp.new_bool_var(f"b{j}") if gmap.binary[j] and not gmap.fixed[j] else cp.new_int_var(int(lo[j]), int(hi[j]), f"z{j}")
        for j in range(len(lo))
    ]


def add_rows(cp: Any, model: MIQPModel, gmap: GridMap, rows: list[IntegerRow], z: list[Any], enforce: bool,
             deadline: float | None = None) -> int:
    """Add every integer row; with ``enforce`` a row of one binary uses only_enforce_if.  Returns how many did."""
    indicator, value = row_indicator(model), indicator_values(model)
    enforced = 0
    for count, row in enumerate(rows):
        _check_clock(deadline, count, len(rows), "rows written")
        if indicator[row.row] >= 0:  # the model's own indicator rows: CP-SAT's enforcement literal
            literal = z[indicator[row.row]] if value[row.row] == 1 else z[indicator[row.row]].Not()
            add_row(cp, z, row, literal)
            continue
        binaries = gmap.binary[row.cols]
        if enforce and row.holds and binaries.sum() == 1 and (~binaries).any():
            add_enforced(cp, model, gmap, row, z)
            enforced += 1
            continue
        add_row(cp, z, row)
    return enforced


def add_enforced(cp: Any, model: MIQPModel, gmap: GridMap, row: IntegerRow, z: list[Any]) -> None:
    """``row`` with its single binary ``b``: the rest enforced under ``b = 0``, and under ``b = 1`` unless implied."""
    a = model.A.tocsr()
    begin, end = a.indptr[row.row], a.indptr[row.row + 1]
    cols, coefs = a.indices[begin:end], a.data[begin:end]
    is_binary = gmap.binary[cols] & ~gmap.fixed[cols]
    b = int(cols[is_binary][0])
    m = float(coefs[is_binary][0])
    rest_cols, rest_coefs = cols[~is_binary], coefs[~is_binary]
    lower, upper = model.row_lower[row.row], model.row_upper[row.row]
    for value, literal in ((0.0, z[b].Not()), (1.0, z[b])):
        branch = integer_row(gmap, row.row, rest_cols, rest_coefs, lower - m * value, upper - m * value)
        expr = weighted_sum(z, branch)
        lo_act, hi_act = activity(gmap, branch)
        lower_side = branch.lower if branch.lower is not None and branch.lower > lo_act else None
        upper_side = branch.upper if branch.upper is not None and branch.upper < hi_act else None
        if lower_side is not None:
            cp.add(expr >= lower_side).only_enforce_if(literal)
        if upper_side is not None:
            cp.add(expr <= upper_side).only_enforce_if(literal)


def add_objective(cp: Any, gmap: GridMap, objective: Any, z: list[Any], squares: str,
                  deadline: float | None = None) -> None:
    """Minimise the grid objective, each ``z^2`` written as ``squares`` says (see :data:`SQUARES`)."""
    squares = squares_for(gmap, objective, squares)
    terms = []
    squared = np.flatnonzero(objective.square)
    for count, j in enumerate(squared):
        _check_clock(deadline, count, len(squared), f"squares written ({squares})")
        lo, hi = int(gmap.lo[j]), int(gmap.hi[j])
        top = max(lo * lo, hi * hi)
        bottom = 0 if lo <= 0 <= hi else min(lo * lo, hi * hi)
        square = cp.new_int_var(bottom, top, f"sq{j}")
        if squares == "multiplication":
            cp.add_multiplication_equality(square, [z[j], z[j]])
        elif squares == "table":
            index = cp.new_int_var(0, hi - lo, f"ix{j}")
            cp.add(index == z[j] - lo)
            cp.add_element(index, [k * k for k in range(lo, hi + 1)], square)
        else:  # secants: z^2 = max over k of the chord through k and k+1, exact at integers
            for k in range(lo, hi):
                cp.add(square >= (2 * k + 1) * z[j] - k * (k + 1))
        terms.append((float(objective.square[j]), square))
    for j in np.flatnonzero(objective.linear):
        terms.append((float(objective.linear[j]), z[j]))
    from ortools.sat.python import cp_model

    cp.minimize(cp_model.LinearExpr.weighted_sum([v for _, v in terms], [c for c, _ in terms]) + objective.constant)


def add_hints(
    cp: Any, model: MIQPModel, gmap: GridMap, z: list[Any], warm_start: np.ndarray, complete: bool = True,
    seconds: float | None = HINT_COMPLETION_SECONDS,
) -> np.ndarray | None:
    """Hint CP-SAT with the warm start on the grid; returns it as a grid solution when it is one.

    Values the start leaves open (NaN: the encoding's binaries) are
    completed by a short CP-SAT solve (``seconds``; None: not completed) with
    the given ones fixed, so that CP-SAT gets a complete hint; the completed
    point is returned so that the answer is never worse than the start.
    """
    from ortools.sat.python import cp_model

    x0 = np.asarray(warm_start, float)
    if x0.shape != (model.n_variables,):
        raise ConfigError(f"backend 'cpsat': warm start has {x0.size} values, the model {model.n_variables}")
    hint = gmap.to_z(x0)
    given = np.isfinite(hint) & ~gmap.fixed
    if not complete or seconds is None:
        for j in np.flatnonzero(given):
            cp.add_hint(z[j], int(hint[j]))
        return None
    completion = cp.clone()
    fixed_vars = [completion.get_int_var_from_proto_index(z[j].index) for j in np.flatnonzero(given)]
    for var, value in zip(fixed_vars, hint[given]):
        completion.add(var == int(value))
    completion.clear_objective()
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(seconds)
    solver.parameters.num_workers = 1
    if solver.solve(completion) in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        values = np.array(list(solver.response_proto.solution), float)[: model.n_variables]
        for j in np.flatnonzero(~gmap.fixed):
            cp.add_hint(z[j], int(values[j]))
        return grid_point(gmap, values, model.n_variables)
    for j in np.flatnonzero(given):
        cp.add_hint(z[j], int(hint[j]))
    return None


def grid_point(gmap: GridMap, values: Any, n: int) -> np.ndarray:
    """The model vector of CP-SAT's values (the first ``n`` are the model's variables)."""
    x = gmap.to_x(np.array(list(values), float)[:n])
    x[gmap.fixed] = gmap.offset[gmap.fixed]
    return x


def add_row(cp: Any, z: list[Any], row: IntegerRow, literal: Any = None) -> None:
    """Add ``row`` (enforced by ``literal`` when given); a row that cannot hold forbids ``literal``."""
    constant_fails = row.cols.size == 0 and (
        (row.lower is not None and row.lower > 0) or (row.upper is not None and row.upper < 0)
    )
    if not row.holds or constant_fails:
        cp.add_bool_or([] if literal is None else [literal.Not()])
        return
    if row.cols.size == 0:
        return
    expr = weighted_sum(z, row)
    sides = []
    if row.lower is not None and row.upper is not None and row.lower == row.upper:
        sides.append(expr == row.lower)
    else:
        if row.lower is not None:
            sides.append(expr >= row.lower)
        if row.upper is not None:
            sides.append(expr <= row.upper)
    for side in sides:
        constraint = cp.add(side)
        if literal is not None:
            constraint.only_enforce_if(literal)


def indicator_values(model: MIQPModel) -> np.ndarray:
    """Each row's indicator value (0 or 1; 0 for a row without an indicator)."""
    values = getattr(model, "row_indicator_value", None)
    return np.zeros(model.n_rows) if values is None else np.round(np.asarray(values, float))


def weighted_sum(z: list[Any], row: IntegerRow) -> Any:
    """The row's integer expression over the CP-SAT variables ``z``."""
    from ortools.sat.python import cp_model

    return cp_model.LinearExpr.weighted_sum([z[int(j)] for j in row.cols], [int(c) for c in row.coefs])


def activity(gmap: GridMap, row: IntegerRow) -> tuple[float, float]:
    """Smallest and largest value of the row's expression over the variables' domains."""
    lo, hi = gmap.lo[row.cols].astype(float), gmap.hi[row.cols].astype(float)
    c = row.coefs.astype(float)
    return float(np.minimum(c * lo, c * hi).sum()), float(np.maximum(c * lo, c * hi).sum())
