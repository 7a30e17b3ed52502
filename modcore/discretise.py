"""Putting a neutral MIQP model on an integer grid, for integer-only solvers (CP-SAT); solver-free.

A public rewrite of the core for backend authors: it reads an
:class:`~modcore.model.MIQPModel` and gives the integer model of it, and
imports no solver (the ``cpsat`` backend writes what it gives into OR-Tools).
The way to use it::

    gmap = build_grid_map(model, grid=0.05)          # x = offset + grid * z, z in [lo, hi]
    rows = integer_rows(model, gmap)                  # every row in integers (inner)
    objective = integer_objective(model, gmap)        # the separable objective in z
    ...                                               # solve in integers, get z
    x = gmap.to_x(z)                                  # a solution of the model

Public API: :class:`GridMap`, :class:`IntegerRow`, :class:`IntegerObjective`,
:class:`GridError`, :class:`GridDeadline`, :func:`build_grid_map`, :func:`integer_rows`,
:func:`integer_row`, :func:`integer_objective`, :func:`implied_bounds`,
:func:`pair_bounds`, :func:`rational_unit`, :func:`variable_classes`,
:func:`row_indicator` and the constants below.

Every continuous variable becomes ``x_j = offset_j + grid_j * z_j`` with an
integer ``z_j``; binaries stay ``{0, 1}``; a fixed variable (``lb == ub``)
is the constant ``offset_j``.  The grid is an *inner* approximation: every
integer point that satisfies the integer rows, mapped back to ``x``,
satisfies the model's rows and bounds (to float rounding), so any solution
found on the grid is a feasible solution of the model and its objective an
upper bound on the model's optimum.

Grids.  Variables fall into classes, one per block, or per block and last-axis
column for a block of two or more axes (``robot_state[0]`` is the robot's x at
every step).  Seeds come first: ``block_grids`` (by block or class name) and
``velocity_grid`` for ``velocity_blocks`` (``robot_control``,
``obstacle_velocity``).  The equality rows then fix the other classes: in a
row whose known terms ``|a_j grid_j|`` are multiples of a unit ``g``, an
unknown class gets ``g / |a_j|``, so its term is one unit
(``x_{k+1} = x_k + tau u_k`` with a position grid ``h`` gives ``u`` the grid
``h / tau``); each round, a class that is the only unknown of several rows
takes the finest grid they give.  What is still unknown and appears in a row
with a binary (the collision rows: positions, in metres) is then seeded with
``grid``, and finally any class reached by nothing.

Bounds.  A grid needs finite domains: bounds are propagated over single rows
and over pairs of equality rows that cancel their shared variables (so
``d = p_{k+1} - p_k`` learns ``|d| <= tau u_max`` from the dynamics), and a
variable still unbounded raises :class:`GridError`.

Offsets.  So that zero motion stays on the grid wherever the start state
allows, the offsets are propagated through the equality rows from the fixed
variables: a row with one undetermined variable determines it (reduced to
``[-grid/2, grid/2)``); when none is left, a variable next to the determined
ones is set to 0: one in the fewest equality rows (an increment, not a
state), whose cost is least at 0 (a square without a linear term: a step, a
velocity) first.  The offsets so spread from the start along the dynamics
with zero motion, which stays on the grid.

Rows.  A row ``l <= sum a_j x_j <= u`` becomes ``L <= sum K_j z_j <= U``
with integer ``K_j``: dividing by the largest unit of which every term is a
rational multiple (denominators up to :data:`MAX_DENOMINATOR`) makes them
exact; a term that is no such multiple (a big M of ``173.2`` grid units) is
rounded, and the rounding error is charged to ``L`` and ``U`` over the
variable's domain, which keeps the row inner.  An equality row must be exact;
one that is not raises :class:`GridError` naming the row group and the
grids, since no integer point could satisfy it.  Indicator rows keep their
indicator (the solver enforces them); one that no grid point can satisfy
is marked ``holds = False``.

Outer rows.  ``integer_rows(..., outer=True)`` gives instead a *relaxation*:
each term widened by half a cell, sides rounded outwards, over domains
rounded outwards, so that the nearest grid point of every solution of the
model satisfies it.  If it has no integer solution, the model has none.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache
from typing import Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from modcore.errors import ModcoreError
from modcore.model import MIQPModel

MAX_DENOMINATOR = 1000
"""Largest denominator accepted when two terms of a row are matched as rational multiples."""

MAX_COEFFICIENT = 10**6
"""Largest integer coefficient a row may get from exact scaling before terms are rounded instead."""

RATIO_TOLERANCE = 1e-9
"""Relative tolerance of a rational match."""

ROUNDING_SLACK = 1e-7
"""Slack (in row units) when a right-hand side is rounded to an integer: float noise, not a violation."""

VELOCITY_BLOCKS = ("robot_control", "obstacle_velocity")
"""Blocks that ``velocity_grid`` seeds in :func:`build_grid_map`."""

__all__ = [
    "MAX_COEFFICIENT", "MAX_DENOMINATOR", "RATIO_TOLERANCE", "ROUNDING_SLACK", "VELOCITY_BLOCKS",
    "GridDeadline", "GridError", "GridMap", "IntegerObjective", "IntegerRow", "build_grid_map", "implied_bounds",
    "integer_objective", "integer_row", "integer_rows", "pair_bounds", "rational_unit", "row_indicator",
    "variable_classes",
]


def row_indicator(model: MIQPModel) -> np.ndarray:
    """Each row's indicator binary, -1 for a plain row (all -1 for a model without indicator rows)."""
    indicator = getattr(model, "row_indicator", None)
    return np.full(model.n_rows, -1, np.int64) if indicator is None else np.asarray(indicator, np.int64)


class GridError(ModcoreError):
    """The model cannot be put on the requested grid (an equality row has no integer form, a box is unbounded)."""


class GridDeadline(Exception):
    """:func:`integer_rows` passed its ``deadline``; ``done`` rows of ``total`` were rewritten (not an input error)."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(f"{done} of {total} rows put on the grid")
        self.done, self.total = done, total


@dataclass
class GridMap:
    """How each variable maps to an integer: ``x = offset + grid * z``, ``z`` in ``[lo, hi]``."""

    grid: np.ndarray
    offset: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    binary: np.ndarray
    fixed: np.ndarray
    class_of: list[str]
    class_grids: dict[str, float] = field(default_factory=dict)
    outer_lo: np.ndarray | None = None
    outer_hi: np.ndarray | None = None

    def to_x(self, z: np.ndarray) -> np.ndarray:
        """The model's solution vector of the integer point ``z``."""
        return self.offset + self.grid * np.asarray(z, float)

    def to_z(self, x: np.ndarray) -> np.ndarray:
        """The nearest grid point of ``x`` inside the domains (NaN where ``x`` is NaN)."""
        x = np.asarray(x, float)
        z = np.round((x - self.offset) / self.grid)
        return np.where(np.isfinite(z), np.clip(z, self.lo, self.hi), np.nan)

    @property
    def empty(self) -> np.ndarray:
        """Variables whose box holds no grid point."""
        return self.lo > self.hi


@dataclass
class IntegerRow:
    """``lower <= sum coefs * z[cols] <= upper`` in integers (None: no such side); ``exact`` when nothing was rounded."""

    row: int
    cols: np.ndarray
    coefs: np.ndarray
    lower: int | None
    upper: int | None
    exact: bool
    unit: float
    holds: bool = True
    """False when no grid point satisfies the row (an indicator row whose equality misses the grid)."""


# ---- rational units -------------------------------------------------------------------------
@lru_cache(maxsize=4096)
def _rational_unit(values: tuple[float, ...]) -> tuple[float, tuple[int, ...]] | None:
    base = min(values)
    ratios = [Fraction(v / base).limit_denominator(MAX_DENOMINATOR) for v in values]
    if any(abs(float(f) - v / base) > RATIO_TOLERANCE * (v / base) for f, v in zip(ratios, values)):
        return None
    denominator = math.lcm(*(f.denominator for f in ratios))
    numerators = [int(f * denominator) for f in ratios]
    common = math.gcd(*numerators)
    integers = tuple(n // common for n in numerators)
    if max(integers) > MAX_COEFFICIENT:
        return None
    return base * common / denominator, integers


def rational_unit(values: Sequence[float]) -> tuple[float, list[int]] | None:
    """The largest ``g`` with every ``|value| = n_i g`` for integers ``n_i`` (and the ``n_i``), or None."""
    magnitudes = tuple(float(f"{abs(v):.14g}") for v in values)
    if not magnitudes or min(magnitudes) <= 0:
        return None
    found = _rational_unit(magnitudes)
    if found is None:
        return None
    unit, integers = found
    return unit, list(integers)


# ---- bounds -------------------------------------------------------------------------------------
def implied_bounds(model: MIQPModel, passes: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds tightened by interval propagation over the rows (infinite ones made finite where implied)."""
    lb, ub = model.lb.copy(), model.ub.copy()
    a = model.A.tocsr()
    lower, upper = model.row_lower, model.row_upper
    plain = row_indicator(model) < 0  # an indicator row holds only sometimes: it implies nothing
    for _ in range(passes):
        changed = False
        open_vars = ~(np.isfinite(lb) & np.isfinite(ub))
        if not open_vars.any():
            break
        rows = np.unique(a.tocsc()[:, np.flatnonzero(open_vars)].tocoo().row)
        for r in rows[plain[rows]]:
            begin, end = a.indptr[r], a.indptr[r + 1]
            cols, coefs = a.indices[begin:end], a.data[begin:end]
            lo_terms = np.where(coefs > 0, coefs * lb[cols], coefs * ub[cols])
            hi_terms = np.where(coefs > 0, coefs * ub[cols], coefs * lb[cols])
            for k, j in enumerate(cols):
                if np.isfinite(lb[j]) and np.isfinite(ub[j]):
                    continue
                rest_lo = _sum_without(lo_terms, k)
                rest_hi = _sum_without(hi_terms, k)
                c = coefs[k]
                # c x_j in [lower - rest_hi, upper - rest_lo]
                with np.errstate(invalid="ignore"):
                    span = (lower[r] - rest_hi, upper[r] - rest_lo)
                new_lo, new_hi = (span[0] / c, span[1] / c) if c > 0 else (span[1] / c, span[0] / c)
                if np.isfinite(new_lo) and new_lo > lb[j]:
                    lb[j], changed = new_lo, True
                if np.isfinite(new_hi) and new_hi < ub[j]:
                    ub[j], changed = new_hi, True
                lo_terms[k] = c * lb[j] if c > 0 else c * ub[j]
                hi_terms[k] = c * ub[j] if c > 0 else c * lb[j]
        if not changed:
            break
    return lb, ub


def pair_bounds(model: MIQPModel, lb: np.ndarray, ub: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tighten the bounds of ``targets`` with sums of two equality rows that cancel their shared variables.

    Single-row propagation cannot see that ``d = p_{k+1} - p_k`` and
    ``p_{k+1} = p_k + tau u_k`` give ``d = tau u``; the sum of the two rows,
    scaled so that the shared ``p`` cancel, does.  Cheap (rows have a few
    terms) and valid: the combined row is implied by the model.
    """
    lb, ub = lb.copy(), ub.copy()
    plain = row_indicator(model) < 0
    equal = plain & np.isfinite(model.row_lower) & (model.row_lower == model.row_upper)
    a = model.A.tocsr()
    a_eq = (sp.diags(equal.astype(float)) @ a).tocsr()
    a_eq.eliminate_zeros()
    csc = a_eq.tocsc()
    for j in np.asarray(targets).reshape(-1):
        rows_j = csc.indices[csc.indptr[j]:csc.indptr[j + 1]]
        for r1 in rows_j:
            c1, v1 = _row_terms(a_eq, int(r1))
            row1 = dict(zip(c1.tolist(), v1.tolist()))
            neighbours = set()
            for k in c1:
                if k != j:
                    neighbours.update(csc.indices[csc.indptr[k]:csc.indptr[k + 1]].tolist())
            for r2 in neighbours - set(rows_j.tolist()):
                c2, v2 = _row_terms(a_eq, int(r2))
                row2 = dict(zip(c2.tolist(), v2.tolist()))
                shared = [k for k in row2 if k in row1]
                factor = -row1[shared[0]] / row2[shared[0]]
                combined = dict(row1)
                for k, v in row2.items():
                    combined[k] = combined.get(k, 0.0) + factor * v
                if any(abs(combined[k]) > 1e-12 * max(1.0, abs(row1[k])) for k in shared):
                    continue
                rhs = model.row_lower[r1] + factor * model.row_lower[r2]
                cj = combined.pop(j)
                rest_lo = sum(min(v * lb[k], v * ub[k]) for k, v in combined.items() if abs(v) > 1e-12)
                rest_hi = sum(max(v * lb[k], v * ub[k]) for k, v in combined.items() if abs(v) > 1e-12)
                lo, hi = (rhs - rest_hi) / cj, (rhs - rest_lo) / cj
                lo, hi = (lo, hi) if cj > 0 else (hi, lo)
                if np.isfinite(lo) and lo > lb[j]:
                    lb[j] = lo
                if np.isfinite(hi) and hi < ub[j]:
                    ub[j] = hi
    return lb, ub


def _sum_without(values: np.ndarray, k: int) -> float:
    """``sum(values) - values[k]`` with infinite entries handled (an infinite other term makes it infinite)."""
    rest = np.delete(values, k)
    if np.any(np.isinf(rest)):
        return float(rest[np.isinf(rest)][0])
    return float(rest.sum())


# ---- grids ----------------------------------------------------------------------------------------
def variable_classes(model: MIQPModel) -> list[str]:
    """Class name of every variable: its block, and the last-axis column for a block of 2+ axes."""
    names = [""] * model.n_variables
    for block, index in model.blocks.items():
        index = np.asarray(index)
        if index.ndim >= 2:
            for column in range(index.shape[-1]):
                for j in index[..., column].reshape(-1):
                    names[int(j)] = f"{block}[{column}]"
        else:
            for j in index.reshape(-1):
                names[int(j)] = block
    return names


def build_grid_map(
    model: MIQPModel,
    grid: float,
    velocity_grid: float | None = None,
    velocity_blocks: Sequence[str] = VELOCITY_BLOCKS,
    block_grids: Mapping[str, float] | None = None,
    center: np.ndarray | None = None,
) -> GridMap:
    """Grids, offsets and integer domains of every variable (see the module docstring).

    ``center``, a solution of the model, replaces the propagated offsets: the
    grid is then shifted so that ``center`` is its point ``z = 0`` (used to
    search again around a polished solution).
    """
    if not grid > 0:
        raise GridError(f"grid must be > 0, got {grid!r}")
    lb, ub = implied_bounds(model)
    open_before = ~(np.isfinite(model.lb) & np.isfinite(model.ub)) & ~model.binary
    if open_before.any():
        lb, ub = pair_bounds(model, lb, ub, np.flatnonzero(open_before))
    binary = model.binary
    fixed = lb == ub
    class_of = variable_classes(model)
    continuous = ~binary & ~fixed
    unbounded = continuous & ~(np.isfinite(lb) & np.isfinite(ub))
    if unbounded.any():
        j = int(np.flatnonzero(unbounded)[0])
        raise GridError(
            f"variable {j} ({class_of[j]}) has no finite bounds, implied or given, so it has no integer domain; "
            "bound it in the scene (e.g. robot.bounds)"
        )
    a = model.A.tocsr()
    seeds = {name: float(velocity_grid) for name in velocity_blocks} if velocity_grid is not None else {}
    seeds.update({k: float(v) for k, v in (block_grids or {}).items()})
    class_grids = _class_grids(model, a, class_of, continuous, grid, seeds)
    grids = np.ones(model.n_variables)
    for col in np.flatnonzero(continuous):
        grids[col] = class_grids[class_of[col]]
    if center is None:
        offset = _offsets(model, a, grids, continuous, lb)
    else:
        offset = np.where(continuous, np.asarray(center, float), np.where(np.isfinite(lb), lb, 0.0))
    offset[binary & ~fixed] = 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(continuous, np.ceil((lb - offset) / grids - ROUNDING_SLACK), 0.0)
        hi = np.where(continuous, np.floor((ub - offset) / grids + ROUNDING_SLACK), 0.0)
        outer_lo = np.where(continuous, np.floor((lb - offset) / grids), 0.0)
        outer_hi = np.where(continuous, np.ceil((ub - offset) / grids), 0.0)
    lo = np.where(binary & ~fixed, 0.0, lo)
    hi = np.where(binary & ~fixed, 1.0, hi)
    outer_lo = np.where(binary & ~fixed, 0.0, outer_lo)
    outer_hi = np.where(binary & ~fixed, 1.0, outer_hi)
    return GridMap(grids, offset, lo.astype(np.int64), hi.astype(np.int64), binary.copy(), fixed, class_of, class_grids,
                   outer_lo.astype(np.int64), outer_hi.astype(np.int64))


def _row_terms(a: sp.csr_matrix, r: int) -> tuple[np.ndarray, np.ndarray]:
    begin, end = a.indptr[r], a.indptr[r + 1]
    return a.indices[begin:end], a.data[begin:end]


def _class_grids(
    model: MIQPModel,
    a: sp.csr_matrix,
    class_of: list[str],
    continuous: np.ndarray,
    grid: float,
    seeds: Mapping[str, float],
) -> dict[str, float]:
    binary = model.binary
    equal = np.isfinite(model.row_lower) & (model.row_lower == model.row_upper)
    patterns: dict[tuple[tuple[str, float], ...], None] = {}  # insertion-ordered set: deterministic
    order: list[str] = []
    # classes, not variables: a fixed variable (the start state) shares its class's grid and rows
    continuous = ~binary
    for j in np.flatnonzero(continuous):
        if class_of[j] not in order:
            order.append(class_of[j])
    collision: list[str] = []
    indicator = row_indicator(model)
    for r in range(model.n_rows):
        cols, coefs = _row_terms(a, r)
        terms = tuple(sorted({(class_of[j], float(c)) for j, c in zip(cols, coefs) if continuous[j]}))
        if binary[cols].any() or indicator[r] >= 0:
            collision += [name for name, _ in terms if name not in collision]
        if equal[r] and terms:
            patterns[terms] = None
    # explicit seeds first (a block name seeds all its columns), then the collision rows' classes, then the rest
    known = {name: g for name in order for key, g in seeds.items() if name == key or name.split("[")[0] == key}
    for stage in (collision, order):
        while True:
            _propagate(known, patterns)
            missing = [n for n in stage if n not in known]
            if not missing:
                break
            known[missing[0]] = float(grid)
    return known


def _propagate(known: dict[str, float], patterns: Mapping[tuple[tuple[str, float], ...], None]) -> None:
    """Give unknown classes grids from the equality rows (module docstring).

    Each round, every class that is the only unknown of some row gets the
    finest grid such a row gives it (its term one unit of that row).  When
    no row has a single unknown, the unknown with the largest coefficient in
    a row with fewest unknowns gets one, and the others are then fixed by
    rows of their own; this gives the double integrator's acceleration
    ``grid / tau^2`` rather than ``2 grid / tau^2``.
    """

    def unit_of(terms: tuple[tuple[str, float], ...]) -> float:
        magnitudes = [abs(c) * known[n] for n, c in terms if n in known]
        found = rational_unit(magnitudes)
        return found[0] if found else min(magnitudes)

    while True:
        open_rows = [(sum(n not in known for n, _ in t), t) for t in patterns]
        open_rows = [(u, t) for u, t in open_rows if 0 < u < len(t)]
        if not open_rows:
            return
        candidates: dict[str, float] = {}
        for _, terms in (row for row in open_rows if row[0] == 1):
            name, coef = next((n, c) for n, c in terms if n not in known)
            candidates[name] = min(candidates.get(name, np.inf), unit_of(terms) / abs(coef))
        if not candidates:
            _, terms = min(open_rows, key=lambda row: row[0])
            name, coef = max(((n, c) for n, c in terms if n not in known), key=lambda t: abs(t[1]))
            candidates[name] = unit_of(terms) / abs(coef)
        known.update(candidates)


def _offsets(model: MIQPModel, a: sp.csr_matrix, grids: np.ndarray, continuous: np.ndarray, lb: np.ndarray) -> np.ndarray:
    """Offsets propagated through the equality rows (module docstring)."""
    n = model.n_variables
    offset = np.zeros(n)
    determined = ~continuous
    offset[~continuous] = np.where(np.isfinite(lb[~continuous]), lb[~continuous], 0.0)
    offset[model.binary & (model.lb != model.ub)] = 0.0
    plain = row_indicator(model) < 0
    equal = np.flatnonzero(np.isfinite(model.row_lower) & (model.row_lower == model.row_upper) & plain)
    if equal.size == 0:
        return offset
    a_eq = a[equal].tocsr()
    a_csc = a_eq.tocsc()
    undetermined = np.array([int((~determined[_row_terms(a_eq, i)[0]]).sum()) for i in range(len(equal))])
    # zero first where zero is the cheapest value (a step, a velocity: a square without a linear term),
    # and first next to what is determined already: the offsets spread from the start along the dynamics
    # (an increment -- a step, a control -- sits in fewer equality rows than the states it links)
    squared, linear = model.P.diagonal() != 0, model.q != 0
    rows_per_var = np.diff(a_csc.indptr)
    cost_rank = np.where(squared & ~linear, 0, np.where(squared | linear, 1, 2))
    rank = (rows_per_var * 3 + cost_rank) * n + np.arange(n)
    rank = np.where(continuous, rank, np.iinfo(np.int64).max)
    pattern = abs(a_eq).tocsr()
    pattern.sum_duplicates()
    pattern.data[:] = 1.0
    queue = [i for i in range(len(equal)) if undetermined[i] == 1]
    # The frontier (rows touching a determined variable, >= 2 undetermined) kept up to date by settle, with
    # how many frontier rows each variable is in, and heaps by rank of the candidates (lazily cleaned): the
    # picks of a full recount of the frontier, without one per pick (7,400 picks on ROBOT-74).
    in_frontier = ((pattern @ determined.astype(float)) > 0) & (undetermined >= 2)
    frontier_count = pattern.T.tocsr() @ in_frontier.astype(float)
    candidates = [(int(rank[j]), int(j)) for j in np.flatnonzero(continuous & ~determined & (frontier_count > 0))]
    everyone = [(int(rank[j]), int(j)) for j in np.flatnonzero(continuous & ~determined)]
    heapq.heapify(candidates)
    heapq.heapify(everyone)

    def settle(j: int, value: float) -> None:
        determined[j] = True
        offset[j] = value - grids[j] * np.round(value / grids[j])
        begin, end = a_csc.indptr[j], a_csc.indptr[j + 1]
        for i in a_csc.indices[begin:end]:
            undetermined[i] -= 1
            if undetermined[i] == 1:
                queue.append(int(i))
            now = undetermined[i] >= 2  # row i touches j, determined now
            if now != in_frontier[i]:
                in_frontier[i] = now
                cols = pattern.indices[pattern.indptr[i]:pattern.indptr[i + 1]]
                frontier_count[cols] += 1.0 if now else -1.0
                if now:
                    for k in cols[(frontier_count[cols] == 1.0) & continuous[cols] & ~determined[cols]]:
                        heapq.heappush(candidates, (int(rank[k]), int(k)))

    def next_pick() -> int | None:
        while candidates and (determined[candidates[0][1]] or frontier_count[candidates[0][1]] <= 0):
            heapq.heappop(candidates)
        if candidates:
            return candidates[0][1]
        while everyone and determined[everyone[0][1]]:
            heapq.heappop(everyone)
        return everyone[0][1] if everyone else None

    while True:
        while queue:
            i = queue.pop()
            if undetermined[i] != 1:
                continue
            cols, coefs = _row_terms(a_eq, i)
            free = cols[~determined[cols]]
            j = int(free[0])
            c = coefs[cols == j].sum()
            rest = float(coefs[cols != j] @ offset[cols[cols != j]])
            settle(j, (model.row_lower[equal[i]] - rest) / c)
        pick = next_pick()
        if pick is None:
            return offset
        settle(pick, 0.0)


# ---- rows and objective ------------------------------------------------------------------------------
def integer_row(
    gmap: GridMap,
    row: int,
    cols: np.ndarray,
    coefs: np.ndarray,
    lower: float,
    upper: float,
    group: str = "",
    outer: bool = False,
) -> IntegerRow:
    """The inner integer form of ``lower <= sum coefs * x[cols] <= upper`` (module docstring).

    With ``outer=True`` the *outer* form instead: a row that every nearest
    grid point ``z = round((x - offset) / grid)`` of a point ``x`` satisfying
    the row satisfies too (each term widened by half a cell, rounding
    outwards, over the outer domains).  If the outer rows have no integer
    solution, the model has no solution at all.
    """
    if outer:
        return _outer_row(gmap, row, np.asarray(cols), np.asarray(coefs, float), lower, upper)
    cols = np.asarray(cols)
    coefs = np.asarray(coefs, float)
    const = gmap.fixed[cols]
    shift = float(coefs[const] @ gmap.offset[cols[const]])
    cols, coefs = cols[~const], coefs[~const]
    shift += float(coefs @ gmap.offset[cols])
    scaled = coefs * gmap.grid[cols]
    equality = math.isfinite(lower) and lower == upper
    if cols.size == 0:
        return IntegerRow(row, cols, np.zeros(0, np.int64), _side(lower - shift, True, equality, row, group),
                          _side(upper - shift, False, equality, row, group), True, 1.0)
    continuous = ~gmap.binary[cols]
    exact_set = scaled if equality or not continuous.any() else scaled[continuous]
    found = rational_unit(exact_set)
    if found is None and equality:
        raise GridError(
            f"row {row} ({group or 'no group'}) is an equality whose terms {list(np.round(scaled, 12))} are no "
            f"integer multiples of one unit on this grid ({_grids_text(gmap, cols)}); choose grids with rational "
            "ratios, e.g. velocity_grid = grid / tau, or leave velocity_grid unset"
        )
    unit = found[0] if found is not None else float(np.min(np.abs(exact_set)))
    ratio = scaled / unit
    integers = np.round(ratio)
    error = ratio - integers
    error[np.abs(error) <= RATIO_TOLERANCE * np.maximum(1.0, np.abs(ratio))] = 0.0
    exact = not error.any()
    if not exact and equality:
        raise GridError(f"row {row} ({group or 'no group'}) is an equality with no exact integer form on this grid")
    lo_z, hi_z = gmap.lo[cols].astype(float), gmap.hi[cols].astype(float)
    err_min = float(np.minimum(error * lo_z, error * hi_z).sum())
    err_max = float(np.maximum(error * lo_z, error * hi_z).sum())
    return IntegerRow(
        row,
        cols,
        integers.astype(np.int64),
        _side((lower - shift) / unit - err_min, True, equality, row, group),
        _side((upper - shift) / unit - err_max, False, equality, row, group),
        exact,
        unit,
    )


def _outer_row(gmap: GridMap, row: int, cols: np.ndarray, coefs: np.ndarray, lower: float, upper: float) -> IntegerRow:
    assert gmap.outer_lo is not None and gmap.outer_hi is not None
    const = gmap.fixed[cols]
    shift = float(coefs[const] @ gmap.offset[cols[const]])
    cols, coefs = cols[~const], coefs[~const]
    shift += float(coefs @ gmap.offset[cols])
    scaled = coefs * gmap.grid[cols]
    if cols.size == 0:
        return IntegerRow(row, cols, np.zeros(0, np.int64), _outward(lower - shift, True),
                          _outward(upper - shift, False), False, 1.0)
    continuous = ~gmap.binary[cols]
    found = rational_unit(scaled[continuous] if continuous.any() else scaled)
    unit = found[0] if found is not None else float(np.min(np.abs(scaled)))
    ratio = scaled / unit
    integers = np.round(ratio)
    error = ratio - integers
    lo_z, hi_z = gmap.outer_lo[cols].astype(float), gmap.outer_hi[cols].astype(float)
    err_min = float(np.minimum(error * lo_z, error * hi_z).sum())
    err_max = float(np.maximum(error * lo_z, error * hi_z).sum())
    half_cells = float(np.abs(ratio[continuous]).sum()) / 2.0
    lo_side = _outward((lower - shift) / unit - half_cells - err_max, True)
    hi_side = _outward((upper - shift) / unit + half_cells - err_min, False)
    return IntegerRow(row, cols, integers.astype(np.int64), lo_side, hi_side, False, unit)


def _outward(value: float, is_lower: bool) -> int | None:
    """One side of an outer row: an integer within float noise of ``value`` as is, else rounded outwards."""
    if not math.isfinite(value):
        return None
    nearest = round(value)
    if abs(value - nearest) <= ROUNDING_SLACK * max(1.0, abs(value)):
        return int(nearest)
    return int(math.floor(value)) if is_lower else int(math.ceil(value))


def _side(value: float, is_lower: bool, equality: bool, row: int, group: str) -> int | None:
    """One side of an integer row: the exact integer for an equality, else rounded inwards."""
    if not math.isfinite(value):
        return None
    nearest = round(value)
    if equality:
        if abs(value - nearest) > 1e-6 * max(1.0, abs(value)):
            raise GridError(
                f"row {row} ({group or 'no group'}): the equality's right-hand side is {value:.6g} grid units, "
                "not an integer; the offsets cannot put it on the grid"
            )
        return int(nearest)
    if abs(value - nearest) <= ROUNDING_SLACK * max(1.0, abs(value)):
        return int(nearest)
    return int(math.ceil(value)) if is_lower else int(math.floor(value))


def _grids_text(gmap: GridMap, cols: np.ndarray) -> str:
    seen = {gmap.class_of[j]: gmap.grid[j] for j in cols}
    return ", ".join(f"{name} {g:g}" for name, g in seen.items())


def integer_rows(model: MIQPModel, gmap: GridMap, outer: bool = False, deadline: float | None = None) -> list[IntegerRow]:
    """Every row of ``model`` in inner (or, with ``outer``, outer) integer form.

    ``deadline`` (a ``time.perf_counter()`` value): raise :class:`GridDeadline` once it has passed, looked
    at every 256 rows (a solver's time limit; ROBOT-74's 29,672 rows take 1-3 s in Python).
    """
    a = model.A.tocsr()
    groups = sorted(model.row_groups.values(), key=lambda g: g.start)
    names = np.empty(model.n_rows, dtype=object)
    for g in groups:
        names[g.start:g.start + g.count] = g.name
    indicator = row_indicator(model)
    rows = []
    for r in range(model.n_rows):
        if deadline is not None and r % 256 == 0 and time.perf_counter() > deadline:
            raise GridDeadline(r, model.n_rows)
        cols, coefs = _row_terms(a, r)
        try:
            rows.append(integer_row(gmap, r, cols, coefs, model.row_lower[r], model.row_upper[r], names[r] or "", outer))
        except GridError:
            if indicator[r] < 0:
                raise
            # an indicator row that no grid point satisfies: its binary can never take the row's value
            rows.append(IntegerRow(r, np.zeros(0, np.int64), np.zeros(0, np.int64), None, None, False, 1.0, holds=False))
    return rows


@dataclass
class IntegerObjective:
    """``sum square * z^2 + linear * z + constant`` in the integers, equal to the model's objective."""

    square: np.ndarray
    linear: np.ndarray
    constant: float


def integer_objective(model: MIQPModel, gmap: GridMap) -> IntegerObjective:
    """The separable objective in ``z``; refuses a non-diagonal ``P``."""
    if not model.is_separable:
        raise GridError("the objective has cross terms (P is not diagonal); an integer grid needs a separable one")
    w = 0.5 * model.P.diagonal()
    q = model.q
    g, o = gmap.grid, gmap.offset
    free = ~gmap.fixed
    square = np.where(free, w * g * g, 0.0)
    linear = np.where(free, (2.0 * w * o + q) * g, 0.0)
    constant = float(model.constant + np.sum(w * o * o + q * o))
    return IntegerObjective(square, linear, constant)
