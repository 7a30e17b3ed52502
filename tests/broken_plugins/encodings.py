"""A broken encoding: the paper's big-M with the side "below" forgotten."""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.model import MIQPModel
from modcore_plugins.bigm import SIDES, derived_big_m


class ForgetsSideEncoding(CollisionEncoding):
    """Big-M with three sides (right, left, above): the robot may never pass below an obstacle.

    Sound (every solution is separated) but it cuts off feasible points, so it
    must fail ``check_loses_no_feasible_point`` (on ``fixed_obstacle``, whose
    optimum passes below) and pass ``check_separation_on_random_scenes``.
    """

    name = "broken_forgets_side"
    description = "broken on purpose: big-M without the side below"

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        n, steps = context.n_obstacles, context.steps
        if n == 0:
            return EncodingReport(0, 0)
        big_m = derived_big_m(model, context)
        sides = SIDES[:3]
        xi = model.add_variables("forgets_side", (n, len(steps), len(sides)), binary=True)
        robot, obstacle = context.robot_position[steps], context.obstacle_position[:, steps]
        separation = np.broadcast_to(context.separation[:, None], (n, len(steps)))
        before = model.n_rows
        for j, (axis, sign) in enumerate(sides):
            model.add_rows("forgets_side", [(sign, np.broadcast_to(robot[None, :, axis], (n, len(steps)))),
                                            (-sign, obstacle[:, :, axis]), (big_m, xi[:, :, j])], lower=separation)
        model.add_rows("forgets_side_one", [(1.0, xi[:, :, j]) for j in range(len(sides))], upper=len(sides) - 1)
        return EncodingReport(int(xi.size), model.n_rows - before, {"M": big_m})
