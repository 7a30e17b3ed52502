"""The paper's big-M collision encoding (eqs. linear_constraints1-5).

For every obstacle ``i`` and step ``k`` four binaries ``xi_j`` relax one side each:

    (x_k - o_x) + M xi_1 >= R_i      -(x_k - o_x) + M xi_2 >= R_i
    (y_k - o_y) + M xi_3 >= R_i      -(y_k - o_y) + M xi_4 >= R_i
    xi_1 + xi_2 + xi_3 + xi_4 <= 3

with ``R_i = r_robot + r_i``.  One ``M`` serves every row, derived from the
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
from modcore.encodings import SIDES, add_one_side_rows, add_side_rows
from modcore.errors import ModcoreError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl


def derived_big_m(model: MIQPModel, context: CollisionContext) -> float:
    """The single M of the module docstring, from the bounds of the position variables."""
    if context.n_obstacles == 0:
        return 0.0
    lb, ub = model.lb, model.ub
    robot, obstacle = context.robot_position, context.obstacle_position
    reach = []
    for axis in (0, 1):
        r_lo, r_hi = lb[robot[:, axis]].min(), ub[robot[:, axis]].max()
        o_lo, o_hi = lb[obstacle[:, :, axis]].min(), ub[obstacle[:, :, axis]].max()
        reach.append(max(r_hi - o_lo, o_hi - r_lo))
    m = float(context.separation.max() + max(reach))
    if not np.isfinite(m):
        raise ModcoreError("bigm: positions are unbounded, so no finite M exists; give robot.bounds in the scene")
    return m


class BigMEncoding(CollisionEncoding):
    """Four binaries per obstacle and step, at most three relaxed, one M (the paper's form)."""

    name = "bigm"
    description = "the paper's big-M form: 4 binaries per obstacle per step, one M from the bounds"
    option_spec = {
        "big_m": Option(float | None, None, above=0,
                        help="override the M derived from the bounds (too small cuts feasible points)"),
    }

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        n, steps = context.n_obstacles, context.steps
        if n == 0 or len(steps) == 0:
            return EncodingReport(0, 0, {"M": 0.0})
        big_m = self.options["big_m"]
        if big_m is None:
            big_m = derived_big_m(model, context)
        xi = model.add_variables("bigm_side", (n, len(steps), len(SIDES)), binary=True)
        rows_before = model.n_rows
        j, i, s = (index.reshape(-1) for index in np.indices((len(SIDES), n, len(steps))))  # side by side
        add_side_rows(model, "bigm_separation", context, steps, (i, s, j), xi[i, s, j], big_m)
        add_one_side_rows(model, "bigm_one_side", xi)
        return EncodingReport(int(xi.size), model.n_rows - rows_before, {"M": big_m})


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the big-M encoding."""
    registry.add_encoding(BigMEncoding)
