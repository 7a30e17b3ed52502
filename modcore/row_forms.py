"""The model's rows in the forms a solver's matrix API takes: plain rows by sense, indicator rows one by one.

Backends that write a :class:`~modcore.model.MIQPModel` through a matrix API
(``addMConstr`` and ``addGenConstrIndicator`` style) all need the same
split; this module does it once, solver-free, so each backend maps only the
senses to its own constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from modcore.model import MIQPModel

__all__ = ["EQUAL", "GREATER_EQUAL", "LESS_EQUAL", "IndicatorRow", "indicator_rows", "plain_rows_by_sense"]

EQUAL, GREATER_EQUAL, LESS_EQUAL = "==", ">=", "<="
"""Row senses, mapped by each backend to its solver's constants."""


def plain_rows_by_sense(model: MIQPModel) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(sense, rows, right-hand sides)`` of the plain (non-indicator) rows: equalities, then ``>=``, then ``<=``.

    A ranged row appears under both ``>=`` and ``<=``; a group without rows is left out.
    """
    lower, upper = model.row_lower, model.row_upper
    plain = model.row_indicator < 0
    equal = plain & np.isfinite(lower) & (lower == upper)
    groups = ((EQUAL, equal, lower), (GREATER_EQUAL, plain & ~equal & np.isfinite(lower), lower),
              (LESS_EQUAL, plain & ~equal & np.isfinite(upper), upper))
    out = []
    for sense, mask, side in groups:
        rows = np.flatnonzero(mask)
        if rows.size:
            out.append((sense, rows, side[rows]))
    return out


@dataclass(frozen=True)
class IndicatorRow:
    """One indicator row: ``z_binary = active -> lower <= a x <= upper``, as the senses a solver writes.

    ``forbids`` is set for a row without terms that cannot hold: it then forbids ``z = active``
    (and ``sides`` is empty); a row without terms that always holds is not listed at all.
    """

    binary: int
    active: bool
    columns: np.ndarray
    coefficients: np.ndarray
    sides: tuple[tuple[str, float], ...]
    forbids: bool = False


def indicator_rows(model: MIQPModel) -> Iterator[IndicatorRow]:
    """Every indicator row of ``model`` in row order (see :class:`IndicatorRow`)."""
    a = model.A.tocsr()
    lower, upper = model.row_lower, model.row_upper
    for r in np.flatnonzero(model.row_indicator >= 0):
        begin, end = a.indptr[r], a.indptr[r + 1]
        binary, active = int(model.row_indicator[r]), bool(model.row_indicator_value[r] == 1)
        if begin == end:  # a constant row: it always holds, or it forbids its binary's value
            if lower[r] > 0 or upper[r] < 0:
                yield IndicatorRow(binary, active, a.indices[begin:end], a.data[begin:end], (), forbids=True)
            continue
        if math.isfinite(lower[r]) and lower[r] == upper[r]:
            sides: tuple[tuple[str, float], ...] = ((EQUAL, float(lower[r])),)
        else:
            sides = tuple((s, float(v)) for s, v in ((GREATER_EQUAL, lower[r]), (LESS_EQUAL, upper[r])) if math.isfinite(v))
        yield IndicatorRow(binary, active, a.indices[begin:end], a.data[begin:end], sides)
