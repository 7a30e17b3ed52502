"""Indicator-constraint collision encoding (``indicator``): no big-M at all.

For every obstacle ``i``, step ``k`` and side ``j`` a binary ``z_j`` switches
the side's row on:

    z_j = 1  ->  s_j >= R          (an indicator row, ``model.add_rows(..., indicator=(z, 1))``)
    z_1 + z_2 + z_3 + z_4 >= 1     (at least one side holds)

with ``s_j = ±(p_a - o_a)`` the signed distance of side ``j`` (right of,
left of, above, below the obstacle) and ``R = r_robot + r_i``.  With
``z_j = 0`` the row is simply absent, so there is no M to choose: the solver
(SCIP's indicator handler) works the implication out itself, from the
variables' bounds, by branching and propagation, or with its own
linearisation.  The feasible set is the disjunction
``max(|dx|, |dy|) >= R`` exactly as in ``bigm``, so the optimum is the same.

Pairs and sides the model's per-step reachable boxes rule out are removed
first (:func:`modcore.encodings.side_reach`): a pair with a side
that always holds gets nothing; a side that can never hold is dropped; a
pair with one possible side gets that side as a plain row without a binary;
a pair where no side can hold keeps all four (the model is then infeasible,
as the scene is).

The rows are indicator rows, so the encoding ``requires`` the backend
feature ``"indicator"``: the planner refuses a backend that does not
declare it (``Capabilities.indicator``), before anything is solved.
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_one_side_rows, add_side_rows, side_reach
from modcore.model import MIQPModel
from modcore.plugin import hookimpl


class IndicatorEncoding(CollisionEncoding):
    """One binary per obstacle, step and side, ``z = 1 -> side holds``, at least one side on; no big-M."""

    name = "indicator"
    description = "indicator constraints z = 1 -> side holds, at least one side per pair; no big-M (needs a backend with indicators)"
    requires = frozenset({"binary", "indicator"})
    shapes = frozenset({"square", "rectangle", "polygon"})
    contacts = True

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_pairs == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"pairs": 0})
        reach = side_reach(model, context)
        keep = reach.written  # (n, S, 4)
        count = reach.written_count
        switched = keep & (count[..., None] > 1)  # sides with their own binary
        plain = keep & (count[..., None] == 1)  # the only possible side of a pair: a plain row
        rows_before = model.n_rows

        switched_sides = np.nonzero(switched)
        z = model.add_variables("indicator_side", len(switched_sides[0]), binary=True)
        add_side_rows(model, "indicator_separation", context, reach.steps, switched_sides, indicator=z)
        add_side_rows(model, "indicator_only_side", context, reach.steps, np.nonzero(plain))

        # At least one side on: sum of the pair's z >= 1.
        z_of = np.full(keep.shape, -1, dtype=np.int64)
        z_of[switched_sides] = z
        add_one_side_rows(model, "indicator_one_side", z_of[np.nonzero(count > 1)], relaxes=False)
        return EncodingReport(
            int(z.size),
            model.n_rows - rows_before,
            {
                **reach.pair_counts(),
                "indicator_rows": int(z.size),
            },
        )


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the indicator encoding."""
    registry.add_encoding(IndicatorEncoding)
