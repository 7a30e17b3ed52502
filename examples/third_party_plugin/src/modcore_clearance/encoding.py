"""The clearance encoding: the square separation with a safety margin, ``max(|dx|, |dy|) >= R + margin``.

A robot that plans to pass an obstacle at exactly ``R = r_robot + r_i``
touches it at its controller's first tracking error.  This encoding keeps
``margin`` metres free beyond ``R`` from every obstacle at every step,
without editing the scene (the radii, and what ``modcore verify`` checks,
stay the scene's).  ``margin = 0`` (the default) is the paper's problem, with
its optimum ``J*``; a margin ``d > 0`` is the paper's problem with the robot
``d`` larger: its optimum is at least ``J*``, a scene may have no solution
left, and the result's ``model.encoding.margin`` records it.  The rows are
the tight big-M form, per row the smallest valid M from the reach boxes of
:mod:`modcore.encodings`, on sides that must reach ``R + margin``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_one_side_rows, add_side_rows, side_reach
from modcore.model import MIQPModel
from modcore.options import Option


class ClearanceEncoding(CollisionEncoding):
    """Keep ``margin`` metres beyond ``r_robot + r_i`` from every obstacle at every step (0: the paper's problem)."""

    name = "clearance"
    description = "square separation with a safety margin beyond r_robot + r_i (margin 0: the paper's problem)"
    option_spec = {
        "margin": Option(float, 0.0, low=0.0,
                         help="metres kept free beyond r_robot + r_i at every step (0: the paper's optimum)"),
    }

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        margin = self.options["margin"]
        reach = side_reach(model, context)  # the interval of every side's s_j on the model's bounds
        reach = dataclasses.replace(reach, separation=reach.separation + margin)  # each side must reach R + margin
        write = reach.written  # (n, S, 4): the sides that can hold, of pairs that can come closer than that
        count = write.sum(axis=2)  # (n, S): how many sides each pair has left
        relaxed = write & (count > 1)[..., None]  # a binary frees each of them; a pair's only side is a plain row
        binary = np.full(write.shape, -1)
        binary[relaxed] = model.add_variables("clearance_side", int(relaxed.sum()), binary=True)
        rows_before, entries = model.n_rows, np.nonzero(write)
        add_side_rows(model, "clearance_separation", context, reach.steps, entries, binary[entries],
                      reach.big_m[entries], offset=-margin)  # s_j + M xi >= R + margin, M = R + margin - s_min
        if (count > 1).any():
            add_one_side_rows(model, "clearance_one_side", binary[count > 1])  # at least one side holds
        details = {**reach.pair_counts(), "margin": margin}
        return EncodingReport(int(relaxed.sum()), model.n_rows - rows_before, details)
