"""The paper's big-M collision encoding (eqs. linear_constraints1-5).

For every obstacle ``i`` and step ``k`` four binaries ``xi_j`` relax one side each
(a polygon has one side per edge of its Minkowski sum with the robot's
square, and ``obstacle_contacts`` adds obstacle pairs the same way,
:class:`modcore.encoding.SeparationPairs`):

    (x_k - o_x) + M xi_1 >= R_i      -(x_k - o_x) + M xi_2 >= R_i
    (y_k - o_y) + M xi_3 >= R_i      -(y_k - o_y) + M xi_4 >= R_i
    xi_1 + xi_2 + xi_3 + xi_4 <= 3

with ``R_i = r_robot + r_i`` (``r_robot + hx`` on the x sides and
``r_robot + hy`` on the y sides of a rectangle).  One ``M`` serves every row, derived from the
model's bounds on the positions (the scene's boxes, tightened by what the
dynamics can reach):

    M = max_i R_i + max over x, y of max(robot_hi - obstacle_lo, obstacle_hi - robot_lo)

which is the largest value ``R_i - (±(p - o))`` can take, so a row with
``xi_j = 1`` never cuts a feasible point.  ``big_m`` overrides it (at the
user's risk: too small an M cuts feasible points).
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_one_side_rows, add_side_rows, global_big_m
from modcore.errors import ModcoreError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl


def derived_big_m(model: MIQPModel, context: CollisionContext) -> float:
    """The single M of the module docstring, from the bounds of the position variables (every pair and side)."""
    try:
        return global_big_m(model, context)
    except ModcoreError:
        raise ModcoreError("bigm: positions are unbounded, so no finite M exists; give robot.bounds in the scene") from None


class BigMEncoding(CollisionEncoding):
    """Four binaries per obstacle and step (one per side of its shape), at most all but one relaxed, one M."""

    name = "bigm"
    description = "the paper's big-M form: 4 binaries per obstacle per step, one M from the bounds"
    shapes = frozenset({"square", "rectangle", "polygon"})
    contacts = True
    option_spec = {
        "big_m": Option(float | None, None, above=0,
                        help="override the M derived from the bounds (too small cuts feasible points)"),
    }

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        geometry, steps = context.geometry, context.steps
        n, k = geometry.n_pairs, geometry.n_sides
        if n == 0 or len(steps) == 0:
            return EncodingReport(0, 0, {"M": 0.0})
        big_m = self.options["big_m"]
        if big_m is None:
            big_m = derived_big_m(model, context)
        present = np.broadcast_to(geometry.present[:, None, :], (n, len(steps), k))
        if present.all():
            xi = model.add_variables("bigm_side", (n, len(steps), k), binary=True)
        else:  # pairs with fewer sides than the widest: binaries for the sides they have
            where = np.nonzero(present)
            xi = np.full(present.shape, -1, dtype=np.int64)
            xi[where] = model.add_variables("bigm_side", len(where[0]), binary=True)
        rows_before = model.n_rows
        j, i, s = (index.reshape(-1) for index in np.indices((k, n, len(steps))))  # side by side
        keep = present[i, s, j]
        i, s, j = i[keep], s[keep], j[keep]
        add_side_rows(model, "bigm_separation", context, steps, (i, s, j), xi[i, s, j], big_m)
        add_one_side_rows(model, "bigm_one_side", xi)
        return EncodingReport(int((xi >= 0).sum()), model.n_rows - rows_before, {"M": big_m})


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the big-M encoding."""
    registry.add_encoding(BigMEncoding)
