"""The clearance encoding: the square separation with a safety margin, ``max(|dx|, |dy|) >= R + margin``.

A planned trajectory is only as safe as the controller that tracks it: a
robot that plans to pass an obstacle at exactly ``R = r_robot + r_i``
touches it at the first tracking error.  This encoding keeps ``margin``
metres free beyond ``R`` from every obstacle at every step, without editing
the scene (the radii stay what they are, and so does what ``modcore verify``
checks).

It is honest about what it changes.  ``margin = 0`` (the default) is exactly
the paper's problem: the optimum ``J*``, which the conformance suite checks.
A margin ``d > 0`` solves the paper's problem with every obstacle's radius
grown by ``d``: its optimum is at least ``J*`` and a scene may have no
solution left (a corridor narrower than the margins); the result's
``model.encoding.margin`` records it.

The rows are the toolkit's tight big-M form on the widened separation
(:func:`modcore.encodings.add_tight_big_m`): per row the smallest valid M
from the reach boxes, nothing for pairs that are always ``R + d`` apart.
"""

from __future__ import annotations

import dataclasses

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_tight_big_m, side_reach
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
        wider = dataclasses.replace(context, separation=context.separation + margin)  # R + margin, per obstacle
        report = add_tight_big_m(model, wider, side_reach(model, wider), "clearance")
        report.details["margin"] = margin
        return report
