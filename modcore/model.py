"""The solver-neutral MIQP model that encodings write and backends read.

    minimise    0.5 x' P x + q' x + c
    subject to  l <= A x <= u,   lb <= x <= ub,   x_j integer in {0, 1} where binary[j]

A row may be an *indicator* row (it must hold only when a given binary takes
a given value; backends declare ``Capabilities.indicator`` to take them) and
may be *lazy* (a hint that few of its rows will bind: a backend may add them
on demand, e.g. from a constraint handler, or simply up front; the problem
is the same either way).

A model may also carry *cuts*: convex rows that every integer-feasible
point satisfies (with its auxiliary variables chosen well), so that they
change the relaxation, never the problem.  *Cone rows*
``sum w x_t^2 <= y z`` (``z`` optional) and *objective rows*
``sum_j c_j term_j(x) + a'x >= l``, where ``term_j(x) = 0.5 P_jj x_j^2 + q_j x_j``
is variable ``j``'s own share of the objective, let an encoding say "the
cost is at least this" (see the ``hull`` encoding).  A backend that declares
``Capabilities.cuts`` reads them; any other ignores them and solves the same
problem with a weaker relaxation.  They are not part of feasibility:
:meth:`MIQPModel.max_violation` does not read them.

Variables are added in named blocks (numpy index arrays of any shape), rows in
named groups, both vectorised: a row group is a list of ``(coefficient,
variable index)`` terms broadcast to the same length, so one call adds
thousands of rows.  ``P`` must be positive semidefinite (the model is convex
but for the binaries).

Builders change the model in place while an encoding writes it:
:meth:`MIQPModel.add_variables`, :meth:`~MIQPModel.add_rows`,
:meth:`~MIQPModel.add_quadratic`, :meth:`~MIQPModel.add_squares`,
:meth:`~MIQPModel.add_linear`, :meth:`~MIQPModel.add_constant`,
:meth:`~MIQPModel.add_cone_rows`, :meth:`~MIQPModel.add_objective_rows`,
:meth:`~MIQPModel.tighten_bounds` and :meth:`~MIQPModel.set_lazy`.

Transforms, for backends and strategies, return a NEW model and leave this
one untouched (same variables, blocks and row order, so a solution of the
new model is a solution vector of this one): :meth:`MIQPModel.copy`,
:meth:`~MIQPModel.fixed` (variables fixed at a vector's values),
:meth:`~MIQPModel.relaxed` (integrality dropped),
:meth:`~MIQPModel.with_bounds` (bounds tightened) and
:meth:`~MIQPModel.mark_lazy` (rows flagged lazy).  Nothing outside this
module writes the model's private fields.
"""

from __future__ import annotations

import dataclasses
from copy import deepcopy
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

if TYPE_CHECKING:  # imported where a matrix is built: a solve that never builds one does not pay for scipy
    import scipy.sparse as sp

ArrayLike = np.ndarray | float | int | Sequence[float]
RowSelection = str | Sequence[str] | np.ndarray | Sequence[int]
"""Rows named by a row-group name, a list of names, a boolean mask over the rows or row indices."""

__all__ = ["ArrayLike", "ConeRows", "MIQPModel", "ObjectiveRows", "RowGroup", "RowSelection"]


@dataclass(frozen=True)
class RowGroup:
    """A named, contiguous range of rows, ``start`` to ``start + count``."""

    name: str
    start: int
    count: int
    lazy: bool = False
    indicator: bool = False


def _stack_terms(terms: Iterable[tuple[ArrayLike, ArrayLike]], count: int) -> tuple[np.ndarray, np.ndarray]:
    """``(coefficient, index)`` terms broadcast to ``count`` rows: arrays ``(count, n_terms)`` of each."""
    coefs, indices = [], []
    for c, i in terms:
        c, i = np.asarray(c, float), np.asarray(i)
        coefs.append(np.broadcast_to(c.reshape(-1) if c.size > 1 else c.reshape(()), (count,)))
        indices.append(np.broadcast_to(i.reshape(-1) if i.size > 1 else i.reshape(()), (count,)).astype(np.int64))
    if not coefs:
        return np.zeros((count, 0)), np.zeros((count, 0), np.int64)
    return np.stack(coefs, axis=1), np.stack(indices, axis=1)


@dataclass(frozen=True)
class ConeRows:
    """Cut rows ``sum_t weight[r, t] * x[square[r, t]]^2 <= x[epigraph[r]] * x[scale[r]]`` (``scale`` -1: times 1)."""

    name: str
    square: np.ndarray  # (R, t) variable indices
    weight: np.ndarray  # (R, t) >= 0
    epigraph: np.ndarray  # (R,)
    scale: np.ndarray  # (R,), -1 where the row has no scale variable

    def violation(self, x: np.ndarray) -> float:
        """Largest ``lhs - rhs`` over the rows at ``x`` (0 when all hold)."""
        lhs = np.sum(self.weight * x[self.square] ** 2, axis=1)
        rhs = x[self.epigraph] * np.where(self.scale >= 0, x[np.maximum(self.scale, 0)], 1.0)
        return float(np.max(lhs - rhs, initial=0.0))


@dataclass(frozen=True)
class ObjectiveRows:
    """Cut rows ``sum_t coef[r, t] * term(x, part[r, t]) + (linear @ x)[r] >= lower[r]``.

    ``term(x, j) = 0.5 P_jj x_j^2 + q_j x_j``: the objective's own term of
    variable ``j`` (which must have no off-diagonal entry in ``P``).
    """

    name: str
    part: np.ndarray  # (R, t) variable indices
    coef: np.ndarray  # (R, t)
    linear: sp.csr_matrix  # (R, n_variables at the time of adding)
    lower: np.ndarray  # (R,)

    def violation(self, x: np.ndarray, model: "MIQPModel") -> float:
        """Largest ``lower - lhs`` over the rows at ``x`` (0 when all hold)."""
        terms = model.objective_terms(x)
        lhs = np.sum(self.coef * terms[self.part], axis=1) + self.linear @ x[: self.linear.shape[1]]
        return float(np.max(self.lower - lhs, initial=0.0))


@dataclass
class MIQPModel:
    """A mixed-binary convex QP in neutral form, built incrementally.

    Use :meth:`add_variables`, :meth:`add_rows`, :meth:`add_quadratic`,
    :meth:`add_linear` and :meth:`add_constant`; read with the properties
    ``A``, ``P``, ``q`` and the arrays ``lb``, ``ub``, ``binary``; derive new
    models with :meth:`copy`, :meth:`fixed`, :meth:`relaxed`,
    :meth:`with_bounds` and :meth:`mark_lazy` (see the module docstring).
    """

    name: str = "mod"
    blocks: dict[str, np.ndarray] = field(default_factory=dict)
    row_groups: dict[str, RowGroup] = field(default_factory=dict)
    constant: float = 0.0
    _lb: list[np.ndarray] = field(default_factory=list, repr=False)
    _ub: list[np.ndarray] = field(default_factory=list, repr=False)
    _binary: list[np.ndarray] = field(default_factory=list, repr=False)
    _n: int = 0
    _rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list, repr=False)
    _row_l: list[np.ndarray] = field(default_factory=list, repr=False)
    _row_u: list[np.ndarray] = field(default_factory=list, repr=False)
    _row_lazy: list[np.ndarray] = field(default_factory=list, repr=False)
    _row_ind_var: list[np.ndarray] = field(default_factory=list, repr=False)
    _row_ind_val: list[np.ndarray] = field(default_factory=list, repr=False)
    _m: int = 0
    _p_terms: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list, repr=False)
    _q_terms: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list, repr=False)
    cone_rows: list[ConeRows] = field(default_factory=list)
    objective_rows: list[ObjectiveRows] = field(default_factory=list)
    _cache: dict[str, object] = field(default_factory=dict, repr=False)

    # ---- variables -------------------------------------------------------------
    def add_variables(
        self,
        name: str,
        shape: int | tuple[int, ...],
        lower: ArrayLike = -np.inf,
        upper: ArrayLike = np.inf,
        binary: bool = False,
    ) -> np.ndarray:
        """Add a block of variables; returns their global indices with ``shape``."""
        if name in self.blocks:
            raise ValueError(f"variable block {name!r} exists already")
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        count = int(np.prod(shape, dtype=int))
        index = np.arange(self._n, self._n + count).reshape(shape)
        lower_arr = np.broadcast_to(np.asarray(lower, float), shape).reshape(-1).copy()
        upper_arr = np.broadcast_to(np.asarray(upper, float), shape).reshape(-1).copy()
        if binary:
            lower_arr = np.maximum(lower_arr, 0.0)
            upper_arr = np.minimum(upper_arr, 1.0)
        if np.any(lower_arr > upper_arr):
            raise ValueError(f"variable block {name!r} has a lower bound above its upper bound")
        self._lb.append(lower_arr)
        self._ub.append(upper_arr)
        self._binary.append(np.full(count, binary))
        self._n += count
        self.blocks[name] = index
        self._cache.clear()
        return index

    @property
    def n_variables(self) -> int:
        """Number of variables."""
        return self._n

    @property
    def lb(self) -> np.ndarray:
        """Lower bounds of all variables."""
        return self._cached("lb", lambda: np.concatenate(self._lb) if self._lb else np.zeros(0))

    @property
    def ub(self) -> np.ndarray:
        """Upper bounds of all variables."""
        return self._cached("ub", lambda: np.concatenate(self._ub) if self._ub else np.zeros(0))

    @property
    def binary(self) -> np.ndarray:
        """Boolean mask of the binary variables."""
        return self._cached("binary", lambda: np.concatenate(self._binary) if self._binary else np.zeros(0, bool))

    @property
    def n_binaries(self) -> int:
        """Number of binary variables."""
        return int(self.binary.sum())

    def tighten_bounds(self, index: np.ndarray, lower: ArrayLike | None = None, upper: ArrayLike | None = None) -> None:
        """Intersect the bounds of variables ``index`` with ``[lower, upper]``."""
        index = np.asarray(index).reshape(-1)
        lb, ub = self.lb.copy(), self.ub.copy()
        if lower is not None:
            lb[index] = np.maximum(lb[index], np.broadcast_to(np.asarray(lower, float), index.shape))
        if upper is not None:
            ub[index] = np.minimum(ub[index], np.broadcast_to(np.asarray(upper, float), index.shape))
        if np.any(lb[index] > ub[index] + 1e-12):
            raise ValueError("tightened bounds cross: the lower bound is above the upper bound")
        self._lb, self._ub = [lb], [ub]
        self._binary = [self.binary.copy()]
        self._cache.clear()

    # ---- rows ------------------------------------------------------------------
    def add_rows(
        self,
        name: str,
        terms: Iterable[tuple[ArrayLike, np.ndarray]],
        lower: ArrayLike = -np.inf,
        upper: ArrayLike = np.inf,
        *,
        lazy: bool = False,
        indicator: tuple[np.ndarray, ArrayLike] | None = None,
    ) -> RowGroup:
        """Add rows ``lower <= sum_t coef_t * x[index_t] <= upper``.

        Every term is ``(coefficient, variable index)``; both broadcast to the
        common row count, so row ``r`` reads
        ``sum_t coef_t[r] * x[index_t[r]]``.  Zero coefficients are dropped.
        ``indicator=(binary_index, value)`` makes row ``r`` hold only when
        ``x[binary_index[r]] == value[r]``; ``lazy`` marks the rows as lazy.
        """
        terms = [(np.asarray(c, float), np.asarray(i)) for c, i in terms]
        shapes = [np.broadcast(c, i).shape for c, i in terms] + [np.shape(lower), np.shape(upper)]
        if indicator is not None:
            shapes += [np.shape(indicator[0]), np.shape(indicator[1])]
        count = int(np.prod(np.broadcast_shapes(*shapes), dtype=int))
        if count == 0:
            group = RowGroup(name, self._m, 0, lazy, indicator is not None)
        else:
            full = np.broadcast_shapes(*shapes)
            rows_local = np.arange(count)
            all_r, all_c, all_v = [], [], []
            for coef, idx in terms:
                c = np.broadcast_to(coef, full).reshape(-1)
                i = np.broadcast_to(idx, full).reshape(-1)
                keep = c != 0
                all_r.append(rows_local[keep] + self._m)
                all_c.append(i[keep].astype(np.int64))
                all_v.append(c[keep])
            if all_r:
                self._rows.append((np.concatenate(all_r), np.concatenate(all_c), np.concatenate(all_v)))
            self._row_l.append(np.broadcast_to(np.asarray(lower, float), full).reshape(-1).copy())
            self._row_u.append(np.broadcast_to(np.asarray(upper, float), full).reshape(-1).copy())
            self._row_lazy.append(np.full(count, bool(lazy)))
            if indicator is None:
                self._row_ind_var.append(np.full(count, -1, dtype=np.int64))
                self._row_ind_val.append(np.zeros(count))
            else:
                binary_index = np.broadcast_to(np.asarray(indicator[0]), full).reshape(-1).astype(np.int64)
                if not np.all(self.binary[binary_index]):
                    raise ValueError(f"row group {name!r}: an indicator variable is not binary")
                self._row_ind_var.append(binary_index)
                self._row_ind_val.append(np.broadcast_to(np.asarray(indicator[1], float), full).reshape(-1).copy())
            group = RowGroup(name, self._m, count, lazy, indicator is not None)
            self._m += count
        if name in self.row_groups:
            previous = self.row_groups[name]
            if previous.start + previous.count != group.start or (previous.lazy, previous.indicator) != (
                group.lazy,
                group.indicator,
            ):
                raise ValueError(f"row group {name!r} exists already and is not contiguous or of the same kind")
            group = RowGroup(name, previous.start, previous.count + group.count, lazy, indicator is not None)
        self.row_groups[name] = group
        self._cache.clear()
        return group

    def set_lazy(self, rows: RowSelection, lazy: bool = True) -> None:
        """Flag ``rows`` lazy (or, with ``lazy=False``, eager) in place: a builder, for encodings.

        Parameters
        ----------
        rows
            A row-group name, a list of names, a boolean mask over the rows
            or an array of row indices.
        lazy
            The flag to set.

        Notes
        -----
        A row group's ``lazy`` becomes True when every row of it is lazy.
        :meth:`mark_lazy` does the same on a new model.
        """
        mask = self.row_mask(rows)
        flags = self.row_lazy.copy()
        flags[mask] = bool(lazy)
        self._row_lazy = [flags] if self._m else []
        self.row_groups = {
            name: dataclasses.replace(g, lazy=bool(flags[g.start:g.start + g.count].all())) if g.count else g
            for name, g in self.row_groups.items()
        }
        self._cache.clear()

    def row_mask(self, rows: RowSelection) -> np.ndarray:
        """Boolean mask over the rows of a selection (group names, a mask or row indices).

        Parameters
        ----------
        rows
            A row-group name, a list of names, a boolean mask of length
            ``n_rows`` or an array of row indices.

        Returns
        -------
        numpy.ndarray
            ``(n_rows,)`` booleans.

        Raises
        ------
        ValueError
            For an unknown group name, a mask of the wrong length or an index out of range.
        """
        mask = np.zeros(self._m, bool)
        names = [rows] if isinstance(rows, str) else rows
        if isinstance(names, (list, tuple)) and names and all(isinstance(n, str) for n in names):
            for name in names:
                group = self.row_groups.get(name)
                if group is None:
                    known = ", ".join(sorted(self.row_groups)) or "none"
                    raise ValueError(f"no row group {name!r} in model {self.name!r}; row groups: {known}")
                mask[group.start:group.start + group.count] = True
            return mask
        selection = np.asarray(rows)
        if selection.size == 0:
            return mask
        if selection.dtype == bool:
            if selection.shape != (self._m,):
                raise ValueError(f"a row mask must have one entry per row ({self._m}), got shape {selection.shape}")
            return selection.copy()
        index = selection.reshape(-1).astype(np.int64)
        if np.any((index < 0) | (index >= self._m)):
            raise ValueError(f"a row index is out of range: the model has {self._m} rows")
        mask[index] = True
        return mask

    @property
    def row_lazy(self) -> np.ndarray:
        """Boolean mask of the lazy rows."""
        return self._cached("lazy", lambda: np.concatenate(self._row_lazy) if self._row_lazy else np.zeros(0, bool))

    @property
    def row_indicator(self) -> np.ndarray:
        """For every row, the index of its indicator binary, or -1 for a plain row."""
        return self._cached(
            "ind", lambda: np.concatenate(self._row_ind_var) if self._row_ind_var else np.zeros(0, np.int64)
        )

    @property
    def row_indicator_value(self) -> np.ndarray:
        """For every indicator row, the binary value at which it must hold (0 or 1)."""
        return self._cached("indval", lambda: np.concatenate(self._row_ind_val) if self._row_ind_val else np.zeros(0))

    @property
    def has_indicators(self) -> bool:
        """True when some row is an indicator row."""
        return bool(np.any(self.row_indicator >= 0))

    def active_rows(self, x: np.ndarray) -> np.ndarray:
        """Mask of the rows that must hold at ``x``: plain rows and indicator rows whose binary is on."""
        ind = self.row_indicator
        active = ind < 0
        if not active.all():
            x = np.asarray(x, float)
            on = np.round(x[np.maximum(ind, 0)]) == self.row_indicator_value
            active = active | ((ind >= 0) & on)
        return active

    @property
    def n_rows(self) -> int:
        """Number of linear rows."""
        return self._m

    @property
    def A(self) -> sp.csr_matrix:
        """The row matrix, ``n_rows x n_variables``, CSR."""

        def build() -> sp.csr_matrix:
            import scipy.sparse as sp

            if not self._rows:
                return sp.csr_matrix((self._m, self._n))
            r = np.concatenate([t[0] for t in self._rows])
            c = np.concatenate([t[1] for t in self._rows])
            v = np.concatenate([t[2] for t in self._rows])
            return sp.csr_matrix((v, (r, c)), shape=(self._m, self._n))

        return self._cached("A", build)

    @property
    def row_lower(self) -> np.ndarray:
        """Lower side ``l`` of every row."""
        return self._cached("l", lambda: np.concatenate(self._row_l) if self._row_l else np.zeros(0))

    @property
    def row_upper(self) -> np.ndarray:
        """Upper side ``u`` of every row."""
        return self._cached("u", lambda: np.concatenate(self._row_u) if self._row_u else np.zeros(0))

    # ---- cuts ------------------------------------------------------------------
    def add_cone_rows(
        self,
        name: str,
        squares: Iterable[tuple[ArrayLike, np.ndarray]],
        epigraph: np.ndarray,
        scale: np.ndarray | None = None,
    ) -> ConeRows:
        """Add cut rows ``sum_t w_t x[i_t]^2 <= x[epigraph] * x[scale]`` (``* 1`` without ``scale``).

        ``squares`` is a list of ``(weight, variable index)`` broadcast to the
        row count like :meth:`add_rows`' terms; weights must be >= 0 and the
        epigraph and scale variables must have lower bound >= 0, so that every
        row is a (rotated) second-order cone: convex.
        """
        epigraph = np.asarray(epigraph).reshape(-1).astype(np.int64)
        count = epigraph.size
        weight, square = _stack_terms(squares, count)
        scale_index = np.full(count, -1, np.int64) if scale is None else np.asarray(scale).reshape(count).astype(np.int64)
        if np.any(weight < 0):
            raise ValueError(f"cone rows {name!r}: a weight is negative (the row would not be convex)")
        nonneg = np.concatenate([epigraph, scale_index[scale_index >= 0]])
        if nonneg.size and np.any(self.lb[nonneg] < 0):
            raise ValueError(f"cone rows {name!r}: an epigraph or scale variable may be negative")
        rows = ConeRows(name, square, weight, epigraph, scale_index)
        self.cone_rows.append(rows)
        return rows

    def add_objective_rows(
        self,
        name: str,
        parts: Iterable[tuple[ArrayLike, ArrayLike]],
        terms: Iterable[tuple[ArrayLike, ArrayLike]],
        lower: ArrayLike,
    ) -> ObjectiveRows:
        """Add cut rows ``sum_t c_t term(x, j_t) + sum_t a_t x[i_t] >= lower`` (see :class:`ObjectiveRows`).

        ``parts`` and ``terms`` are ``(coefficient, variable index)`` lists
        broadcast to the row count, ``parts`` naming variables whose
        objective term enters the row; the coefficients of ``parts`` must be
        >= 0 (the row is then convex).
        """
        lower = np.atleast_1d(np.asarray(lower, float)).reshape(-1)
        count = lower.size
        coef, part = _stack_terms(parts, count)
        if np.any(coef < 0):
            raise ValueError(f"objective rows {name!r}: a coefficient of an objective term is negative")
        values, columns = _stack_terms(terms, count)
        import scipy.sparse as sp

        linear = sp.csr_matrix(
            (values.reshape(-1), (np.repeat(np.arange(count), values.shape[1]), columns.reshape(-1))), shape=(count, self._n)
        )
        rows = ObjectiveRows(name, part, coef, linear, lower)
        self.objective_rows.append(rows)
        return rows

    @property
    def has_cuts(self) -> bool:
        """True when the model carries cone or objective rows."""
        return bool(self.cone_rows or self.objective_rows)

    def objective_terms(self, x: np.ndarray) -> np.ndarray:
        """``0.5 P_jj x_j^2 + q_j x_j`` for every variable ``j``: its own share of the objective."""
        x = np.asarray(x, float)
        return 0.5 * self.P.diagonal() * x**2 + self.q * x

    def cut_violation(self, x: np.ndarray) -> float:
        """Largest violation of any cut at ``x`` (0 when all hold); not part of feasibility."""
        x = np.asarray(x, float)
        worst = [rows.violation(x) for rows in self.cone_rows] + [rows.violation(x, self) for rows in self.objective_rows]
        return max(worst, default=0.0)

    # ---- objective -------------------------------------------------------------
    def add_quadratic(self, rows: np.ndarray, cols: np.ndarray, values: ArrayLike) -> None:
        """Add entries to ``P`` (the objective is ``0.5 x'Px``); give both triangles."""
        rows, cols = np.asarray(rows).reshape(-1), np.asarray(cols).reshape(-1)
        values = np.broadcast_to(np.asarray(values, float), rows.shape).reshape(-1)
        self._p_terms.append((rows, cols, values))
        self._cache.clear()

    def add_squares(self, index: np.ndarray, weight: ArrayLike) -> None:
        """Add ``weight * x_j^2`` for every ``j`` in ``index`` (a diagonal term of P)."""
        index = np.asarray(index)
        weight = np.broadcast_to(np.asarray(weight, float), index.shape).reshape(-1)
        index = index.reshape(-1)
        self.add_quadratic(index, index, 2.0 * weight)

    def add_linear(self, index: np.ndarray, coefficient: ArrayLike) -> None:
        """Add ``coefficient * x_j`` for every ``j`` in ``index``."""
        index = np.asarray(index)
        coefficient = np.broadcast_to(np.asarray(coefficient, float), index.shape).reshape(-1)
        self._q_terms.append((index.reshape(-1), coefficient))
        self._cache.clear()

    def add_constant(self, value: float) -> None:
        """Add a constant to the objective."""
        self.constant += float(value)

    @property
    def P(self) -> sp.csc_matrix:
        """The symmetric PSD objective matrix (objective ``0.5 x'Px``), CSC."""

        def build() -> sp.csc_matrix:
            import scipy.sparse as sp

            if not self._p_terms:
                return sp.csc_matrix((self._n, self._n))
            r = np.concatenate([t[0] for t in self._p_terms])
            c = np.concatenate([t[1] for t in self._p_terms])
            v = np.concatenate([t[2] for t in self._p_terms])
            return sp.csc_matrix((v, (r, c)), shape=(self._n, self._n))

        return self._cached("P", build)

    @property
    def q(self) -> np.ndarray:
        """The linear objective vector."""

        def build() -> np.ndarray:
            q = np.zeros(self._n)
            for idx, coef in self._q_terms:
                np.add.at(q, idx, coef)
            return q

        return self._cached("q", build)

    def _p_entries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``P``'s stored entries ``(row, column, value)``, repeats summed, column by column (``P`` without scipy)."""

        def build() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if not self._p_terms:
                return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
            n = max(self._n, 1)
            r = np.concatenate([t[0] for t in self._p_terms]).astype(np.int64)
            c = np.concatenate([t[1] for t in self._p_terms]).astype(np.int64)
            v = np.concatenate([t[2] for t in self._p_terms]).astype(float)
            keys, inverse = np.unique(c * n + r, return_inverse=True)
            return keys % n, keys // n, np.bincount(inverse.reshape(-1), weights=v, minlength=keys.size)

        return self._cached("P_entries", build)

    @property
    def has_quadratic_objective(self) -> bool:
        """True when ``P`` has a non-zero entry."""
        return bool(np.any(self._p_entries()[2] != 0))

    @property
    def is_separable(self) -> bool:
        """True when ``P`` is diagonal (every quadratic term is ``w x_j^2``)."""
        r, c, v = self._p_entries()
        return bool(np.all((r == c) | (v == 0)))

    def p_diagonal(self) -> np.ndarray:
        """The diagonal of ``P``, as ``P.diagonal()``, without building ``P`` (nor importing scipy)."""
        r, c, v = self._p_entries()
        on = r == c
        return np.bincount(r[on], weights=v[on], minlength=self._n).astype(float)

    def row_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``A`` as CSR arrays ``(indptr, indices, data)`` -- repeats summed, columns sorted -- without scipy.

        The same arrays as ``A.tocsr()``'s, for a backend that only reads the rows (cplex), so that its solve
        never imports scipy.
        """

        def build() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            indptr = np.zeros(self._m + 1, np.int64)
            if not self._rows:
                return indptr, np.zeros(0, np.int64), np.zeros(0)
            n = max(self._n, 1)
            r = np.concatenate([t[0] for t in self._rows]).astype(np.int64)
            c = np.concatenate([t[1] for t in self._rows]).astype(np.int64)
            v = np.concatenate([t[2] for t in self._rows]).astype(float)
            keys, inverse = np.unique(r * n + c, return_inverse=True)
            np.cumsum(np.bincount(keys // n, minlength=self._m), out=indptr[1:])
            return indptr, keys % n, np.bincount(inverse.reshape(-1), weights=v, minlength=keys.size)

        return self._cached("A_arrays", build)

    def objective_value(self, x: np.ndarray) -> float:
        """``0.5 x'Px + q'x + c`` at ``x``."""
        x = np.asarray(x, float)
        r, c, v = self._p_entries()
        return float(0.5 * np.sum(v * x[r] * x[c]) + self.q @ x + self.constant)

    # ---- reading a solution -------------------------------------------------------
    def value(self, x: np.ndarray, block: str) -> np.ndarray:
        """The values of block ``block`` in solution ``x``, in the block's shape."""
        return np.asarray(x, float)[self.blocks[block]]

    def max_violation(self, x: np.ndarray) -> float:
        """Largest violation of any row, bound or integrality at ``x`` (0 when feasible)."""
        x = np.asarray(x, float)
        worst = 0.0
        if self._m:
            ax = self.A @ x
            active = self.active_rows(x)
            below = np.where(active, self.row_lower - ax, 0.0)
            above = np.where(active, ax - self.row_upper, 0.0)
            worst = max(worst, float(np.max(below, initial=0.0)), float(np.max(above, initial=0.0)))
        worst = max(worst, float(np.max(self.lb - x, initial=0.0)), float(np.max(x - self.ub, initial=0.0)))
        b = self.binary
        if b.any():
            worst = max(worst, float(np.max(np.abs(x[b] - np.round(x[b])))))
        return worst

    def feasible_start(self, x: np.ndarray | None, tolerance: float = 1e-6) -> np.ndarray | None:
        """``x`` with its binaries rounded when it is a complete solution of the model; None otherwise.

        Complete: one finite value per variable; a solution: :meth:`max_violation`
        at most ``tolerance`` once rounded.  Backends use it to tell a warm start
        they may return as it is from one they can only hand on as a hint.
        """
        if x is None:
            return None
        values = np.asarray(x, float)
        if values.shape != (self.n_variables,) or not np.all(np.isfinite(values)):
            return None
        values = np.where(self.binary, np.round(values), values)
        return values if self.max_violation(values) <= tolerance else None

    def summary(self) -> dict[str, int]:
        """Counts: variables, binaries, rows, non-zeros of A and P."""
        return {
            "variables": self.n_variables,
            "binaries": self.n_binaries,
            "rows": self.n_rows,
            "nonzeros": int(self.row_arrays()[1].size),
            "quadratic_nonzeros": int(self._p_entries()[2].size),
            **({"cone_rows": sum(len(r.epigraph) for r in self.cone_rows),
                "objective_rows": sum(len(r.lower) for r in self.objective_rows)} if self.has_cuts else {}),
        }

    # ---- transforms: new models, this one untouched ----------------------------------
    def copy(self, name: str | None = None) -> "MIQPModel":
        """An independent (deep) copy of the model.

        Parameters
        ----------
        name
            The copy's name; None keeps this model's.

        Returns
        -------
        MIQPModel
            An equal model that shares no array with this one: building on
            either leaves the other untouched.
        """
        copy = deepcopy(self)
        if name is not None:
            copy.name = name
        return copy

    def with_bounds(self, lb: ArrayLike | None = None, ub: ArrayLike | None = None, *,
                    name: str | None = None) -> "MIQPModel":
        """A new model whose variable bounds are this model's intersected with ``[lb, ub]``.

        Parameters
        ----------
        lb, ub
            Lower and upper bounds, one per variable (or broadcast to
            ``n_variables``); None, NaN or an infinite bound leaves that bound as it is.
            Bounds are only tightened, never widened.
        name
            The new model's name; None keeps this model's.

        Returns
        -------
        MIQPModel
            The same model with tighter bounds (binaries stay binaries).

        Raises
        ------
        ValueError
            When a tightened lower bound is above its upper bound.
        """
        new_lb, new_ub = self.lb.copy(), self.ub.copy()
        if lb is not None:
            new_lb = np.fmax(new_lb, np.broadcast_to(np.asarray(lb, float), new_lb.shape))
        if ub is not None:
            new_ub = np.fmin(new_ub, np.broadcast_to(np.asarray(ub, float), new_ub.shape))
        if np.any(new_lb > new_ub + 1e-12):
            j = int(np.flatnonzero(new_lb > new_ub + 1e-12)[0])
            raise ValueError(f"with_bounds: the bounds of variable {j} cross ({new_lb[j]:g} > {new_ub[j]:g})")
        return self._derived(self.name if name is None else name, lb=new_lb, ub=new_ub)

    def fixed(self, x: np.ndarray, index: np.ndarray | None = None, *, name: str | None = None) -> "MIQPModel":
        """A new model with variables fixed (``lb = ub``) at the values of ``x``; NaN leaves a variable free.

        Parameters
        ----------
        x
            A vector of ``n_variables`` values; only the entries of ``index``
            are read, and a NaN (or infinite) entry leaves its variable free.
        index
            The variables to fix (indices of any shape, or a boolean mask);
            None fixes the binaries.
        name
            The new model's name; None gives ``"<name>-fixed"``.

        Returns
        -------
        MIQPModel
            The same model restricted: a binary's value is rounded, every value
            clipped into its variable's bounds, and binaries stay binaries (their
            indicator rows stay too; :meth:`relaxed` turns the model of fixed
            binaries into a continuous one).  A solution of it is a solution of
            this model.

        Raises
        ------
        ValueError
            When ``x`` does not have one value per variable.
        """
        x = np.asarray(x, float)
        if x.shape != (self._n,):
            raise ValueError(f"fixed: x has {x.size} values, the model {self._n}")
        binary = self.binary
        if index is None:
            chosen = np.flatnonzero(binary)
        else:
            selection = np.asarray(index)
            chosen = np.flatnonzero(selection) if selection.dtype == bool else selection.reshape(-1).astype(np.int64)
        chosen = chosen[np.isfinite(x[chosen])]
        values = np.where(binary[chosen], np.round(x[chosen]), x[chosen])
        lb, ub = self.lb.copy(), self.ub.copy()
        lb[chosen] = ub[chosen] = np.clip(values, lb[chosen], ub[chosen])
        return self._derived(f"{self.name}-fixed" if name is None else name, lb=lb, ub=ub)

    def relaxed(self, *, name: str | None = None) -> "MIQPModel":
        """A new model with integrality dropped: every binary a continuous variable in its bounds.

        Parameters
        ----------
        name
            The new model's name; None gives ``"<name>-relaxed"``.

        Returns
        -------
        MIQPModel
            The continuous relaxation; it has no binaries and no indicator
            rows.  An indicator row whose binary is fixed (``lb == ub``)
            becomes a plain row when the binary is fixed at the row's value,
            and is freed (both sides infinite, kept in place so that row
            indices do not change) otherwise; the indicator row of a free
            binary is freed.  Its optimum is a lower bound of this model's;
            with every binary fixed (``model.fixed(x).relaxed()``) it is the
            convex QP of those binaries.
        """
        lower, upper = self.row_lower.copy(), self.row_upper.copy()
        indicator = self.row_indicator
        rows = np.flatnonzero(indicator >= 0)
        if rows.size:
            binaries = indicator[rows]
            lb, ub = self.lb[binaries], self.ub[binaries]
            holds = (lb == ub) & (np.round(lb) == self.row_indicator_value[rows])
            lower[rows[~holds]], upper[rows[~holds]] = -np.inf, np.inf
        derived = self._derived(f"{self.name}-relaxed" if name is None else name)
        derived._binary = [np.zeros(self._n, bool)] if self._n else []
        if self._m:
            derived._row_l, derived._row_u = [lower], [upper]
            derived._row_ind_var, derived._row_ind_val = [np.full(self._m, -1, np.int64)], [np.zeros(self._m)]
        derived.row_groups = {
            k: dataclasses.replace(g, indicator=False) if g.indicator else g for k, g in self.row_groups.items()
        }
        return derived

    def mark_lazy(self, rows: RowSelection, *, name: str | None = None) -> "MIQPModel":
        """A new model with ``rows`` flagged lazy (:meth:`set_lazy` on a copy).

        Parameters
        ----------
        rows
            A row-group name, a list of names, a boolean mask over the rows or row indices.
        name
            The new model's name; None keeps this model's.

        Returns
        -------
        MIQPModel
            The same problem; a backend with ``Capabilities.lazy`` may add
            those rows on demand.
        """
        derived = self._derived(self.name if name is None else name)
        derived.set_lazy(rows)
        return derived

    def _derived(self, name: str, lb: np.ndarray | None = None, ub: np.ndarray | None = None) -> "MIQPModel":
        """A new model sharing this one's arrays (never written in place) in lists, dicts and a cache of its own."""
        return dataclasses.replace(
            self,
            name=name,
            blocks=dict(self.blocks),
            row_groups=dict(self.row_groups),
            _lb=list(self._lb) if lb is None else [lb],
            _ub=list(self._ub) if ub is None else [ub],
            _binary=list(self._binary) if lb is None and ub is None else [self.binary.copy()],
            _rows=list(self._rows),
            _row_l=list(self._row_l),
            _row_u=list(self._row_u),
            _row_lazy=list(self._row_lazy),
            _row_ind_var=list(self._row_ind_var),
            _row_ind_val=list(self._row_ind_val),
            _p_terms=list(self._p_terms),
            _q_terms=list(self._q_terms),
            cone_rows=list(self.cone_rows),
            objective_rows=list(self.objective_rows),
            _cache={},
        )

    def _cached(self, key: str, build):  # type: ignore[no-untyped-def]
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]
