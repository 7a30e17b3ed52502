"""The tight big-M encoding: the paper's disjunction, with each row's M from the bounds it can meet.

For obstacle ``i`` at step ``k`` the square separation is the disjunction of
four sides, ``s_j >= R_i`` with ``s_j = sign_j (p_k - o_{i,k})[axis_j]``.  The
model's variable bounds (the scene's boxes intersected with what the
dynamics can reach, which modcore writes on every position variable) give an
interval ``[s_min, s_max]`` for each ``s_j``: the reach boxes of modcore's
toolkit for encoding authors, :mod:`modcore.encodings`.  From them:

* a side with ``s_min >= R_i`` always holds, so the pair can never collide:
  it gets no binary and no row;
* a side with ``s_max < R_i`` can never hold: it gets no binary (the
  disjunction is over the other sides);
* a pair with one possible side gets that side as a plain row, no binary;
* the rest get one binary per possible side, the row
  ``s_j + M_j xi_j >= R_i`` with its own ``M_j = R_i - s_min`` (the
  smallest M that never cuts a feasible point), and
  ``sum_j xi_j <= (number of possible sides) - 1``.

Every step only drops what the bounds prove impossible or implied, so the
feasible set is exactly the paper's: the same optimum, with fewer binaries
and rows and a relaxation at least as tight (each ``M_j`` is at most the
single M of ``bigm``).  A pair with no possible side keeps all four, so that
the model is infeasible as it should be.
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_one_side_rows, add_side_rows, side_reach
from modcore.model import MIQPModel


class TightBigMEncoding(CollisionEncoding):
    """Big-M with one M per row from the reachable boxes; never-colliding pairs and impossible sides pruned."""

    name = "tight_bigm"
    description = "big-M with one M per row from the reachable boxes; unreachable pairs and sides pruned"
    requires = frozenset({"binary"})

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"pairs": 0})
        reach = side_reach(model, context)
        possible = reach.written  # (n, S, 4): the sides left of the pairs that can collide
        count = reach.written_count  # (n, S): how many
        rows_before = model.n_rows
        hard = np.nonzero(possible & (count == 1)[..., None])
        if len(hard[0]):
            add_side_rows(model, "tight_bigm_hard_side", context, reach.steps, hard)  # the one side left: plain
        soft = np.nonzero(possible & (count >= 2)[..., None])
        binaries = len(soft[0])
        if binaries:
            xi = model.add_variables("tight_bigm_side", binaries, binary=True)
            m = reach.big_m[soft]  # R - s_min, the smallest M that frees the row
            add_side_rows(model, "tight_bigm_separation", context, reach.steps, soft, xi, m)
            side_binary = np.full(possible.shape, -1, dtype=np.int64)
            side_binary[soft] = xi
            add_one_side_rows(model, "tight_bigm_one_side", side_binary[np.nonzero(count >= 2)])
        used_m = reach.big_m[soft]
        return EncodingReport(binaries, model.n_rows - rows_before, {
            "pairs": int(count.size),
            "pairs_never_colliding": int((~reach.pair_needs_encoding).sum()),
            "pairs_one_side": int((count == 1).sum()),
            "pairs_disjunctive": int((count >= 2).sum()),
            "sides_impossible": int(((count >= 2)[..., None] & ~possible).sum()),
            "M_max": float(used_m.max()) if used_m.size else 0.0,
            "M_mean": float(used_m.mean()) if used_m.size else 0.0,
        })
