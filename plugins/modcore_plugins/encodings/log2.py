"""Logarithmic collision encoding (``log2``): two binaries per obstacle and step select the side that holds.

The paper's form spends four binaries on each (obstacle ``i``, step ``k``)
pair.  Here a code ``(b1, b2)`` in ``{00, 01, 10, 11}`` names *one* side that
must hold, and every side row is relaxed by its M times the number of code
bits that differ from the side's own code:

    side 00:   s_1 + M_1 (     b1  +      b2 ) >= R
    side 01:   s_2 + M_2 (     b1  + (1 - b2)) >= R
    side 10:   s_3 + M_3 ((1 - b1) +      b2 ) >= R
    side 11:   s_4 + M_4 ((1 - b1) + (1 - b2)) >= R

with ``s_j = ±(p_a - o_a)`` the signed distance of side ``j`` (right of,
left of, above, below the obstacle) and ``R = r_robot + r_i``.  For a binary
point exactly one side has no mismatch and is enforced; every other row is
relaxed by at least ``M_j``.  So the model is the disjunction
``max(|dx|, |dy|) >= R`` as in ``bigm`` (the optimum is the same), with half
the binaries and no "at most three relaxed" row.

M per row (as ``bigm-tight``, :func:`modcore.encodings.side_reach`):
on the model's per-step reachable boxes ``s_j`` ranges over
``[s_min, s_max]``, and a mismatch of 1 must free the row, so
``M_j = R - s_min`` (a mismatch of 2 gives ``2 M_j``, more than enough).

Pairs and sides the boxes rule out are removed first, as in ``bigm-tight``:
a pair with a side that always holds (``s_min >= R``) gets nothing; a side
that can never hold (``s_max < R``) is dropped.  With ``c`` possible sides
left the code uses only those sides:

- ``c = 4``: two bits, the table above;
- ``c = 3``: two bits, codes ``00`` and ``01`` both name the first side, so
  its row reads ``s + M b1 >= R`` (``b2`` is free for it); ``10`` and ``11``
  name the other two -- no code maps to an impossible side;
- ``c = 2``: one bit, ``s_A + M_A b >= R`` and ``s_B + M_B (1 - b) >= R``;
- ``c = 1``: the side's row is plain, no binary.

A pair where no side can hold keeps all four (the model is then infeasible,
as the scene is, and the solver proves it).
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_side_rows, side_reach
from modcore.errors import ConfigError
from modcore.model import MIQPModel
from modcore.plugin import hookimpl

DONT_CARE = -1
"""A code bit that a side's row does not read."""

CODES = np.full((5, 4, 2), DONT_CARE, dtype=np.int64)
"""``CODES[c, r]``: the code bits ``(bit 1, bit 2)`` of the ``r``-th possible side of a pair with ``c`` sides."""
CODES[2, :2] = [(0, DONT_CARE), (1, DONT_CARE)]
CODES[3, :3] = [(0, DONT_CARE), (1, 0), (1, 1)]
CODES[4, :4] = [(0, 0), (0, 1), (1, 0), (1, 1)]

BITS = np.array([0, 0, 1, 2, 2])
"""Code bits of a pair with ``c`` possible sides (``BITS[c]``)."""


def code_rows(
    big_m: np.ndarray, code: np.ndarray, bit_index: np.ndarray
) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """The binary terms and the right-hand-side shift of ``s + M * mismatch(b, code) >= R``.

    ``mismatch = sum_l (b_l if code_l = 0 else 1 - b_l)`` over the bits the
    row reads, so the row is ``s + sum_l (±M) b_l >= R - M * #{l: code_l = 1}``.

    Parameters
    ----------
    big_m
        M of every row, shape ``(N,)``.
    code
        Code bits of every row, ``(N, 2)``, :data:`DONT_CARE` where unread.
    bit_index
        Variable index of every row's two code bits, ``(N, 2)`` (any index where unread).

    Returns
    -------
    tuple
        The ``(coefficient, index)`` terms of the bits and the amount to take off ``R``.
    """
    terms = []
    shift = np.zeros(len(big_m))
    for bit in range(2):
        read = code[:, bit] != DONT_CARE
        coefficient = np.where(read, np.where(code[:, bit] == 0, big_m, -big_m), 0.0)
        terms.append((coefficient, np.maximum(bit_index[:, bit], 0)))
        shift += np.where(read & (code[:, bit] == 1), big_m, 0.0)
    return terms, shift


class Log2Encoding(CollisionEncoding):
    """Two binaries per obstacle and step whose code names the side that holds; tight M per row."""

    name = "log2"
    description = "logarithmic form: a 2-bit code per obstacle and step selects the side that holds; tight M per row"
    shapes = frozenset({"square", "rectangle"})  # codes of at most 4 sides: a polygon's sum has more
    contacts = True

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_pairs == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"pairs": 0})
        if context.geometry.n_sides > 4:
            raise ConfigError("encoding 'log2' codes at most 4 sides per pair; a polygon's pairs have "
                              f"{context.geometry.n_sides} (use bigm-tight or indicator)")
        reach = side_reach(model, context)
        needs = reach.pair_needs_encoding  # (n, S)
        keep = reach.written  # (n, S, 4)
        count = reach.written_count
        bits = BITS[count]  # (n, S)
        rows_before = model.n_rows

        # Code bits: bit 1 for pairs with >= 2 sides, bit 2 for pairs with >= 3.
        bit_index = np.full(count.shape + (2,), -1, dtype=np.int64)
        n_bits = int(bits.sum())
        b = model.add_variables("log2_code", n_bits, binary=True)
        first = np.nonzero(bits >= 1)
        second = np.nonzero(bits >= 2)
        bit_index[first + (0,)] = b[: len(first[0])]
        bit_index[second + (1,)] = b[len(first[0]):]

        # One row per kept side; its rank among the pair's kept sides picks its code.
        rank = np.cumsum(keep, axis=2) - 1
        i_all, s_all, j_all = np.nonzero(keep)
        code = CODES[count[i_all, s_all], rank[i_all, s_all, j_all]]  # (N, 2)
        big_m = np.where(bits[i_all, s_all] > 0, reach.big_m[i_all, s_all, j_all], 0.0)
        bit_terms, shift = code_rows(big_m, code, bit_index[i_all, s_all])
        add_side_rows(model, "log2_separation", context, reach.steps, (i_all, s_all, j_all), terms=bit_terms,
                      offset=shift)
        return EncodingReport(
            n_bits,
            model.n_rows - rows_before,
            {
                **reach.pair_counts(),
                "pairs_by_sides": {str(c): int((needs & (count == c)).sum()) for c in range(1, 5)},
                "M_max": float(big_m.max()) if big_m.size else 0.0,
            },
        )


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the logarithmic encoding."""
    registry.add_encoding(Log2Encoding)
