"""Segment-safe collision encoding (``segment``): one side holds over a whole step, not only at its ends.

The paper's separation (eqs. linear_constraints1-5) is checked at the steps
only; between two steps the straight motion can cut an obstacle's corner
(the verifier reports it as ``min_clearance_between_steps``).  Within the
step ``k -> k+1`` the robot and the obstacle both move on straight lines at
constant speed (``p(t) = (1 - t) p_k + t p_{k+1}``, ``o(t)`` likewise, with
``t`` in ``[0, 1]``), so their relative position ``d(t) = p(t) - o(t)`` is
affine in ``t``.  A side's condition ``s_j(t) = ±d_a(t) >= R`` is a half-plane
in ``d``, which is convex: if it holds at both ends of the step it holds all
along it.  Hence, for every obstacle ``i`` and transition ``k -> k+1``, four
binaries ``xi_j``, one per side, each relaxing the side at *both* ends:

    s_j(k)   + M_j(k)   xi_j >= R
    s_j(k+1) + M_j(k+1) xi_j >= R          (j = right, left, above, below)
    xi_1 + xi_2 + xi_3 + xi_4 <= 3

with ``R = r_robot + r_i``.  Every step lies in a transition, so the steps'
own separation follows.  (For the double integrator the robot's true path
within a step is a parabola; the encoding, like the verifier, takes the
chord between the steps.)

This is a *different, stricter* problem than the paper's: a solution must
keep one side through each step, so its optimum is ``>=`` the ``bigm``
optimum, and equal when the paper's optimum happens to cut no corner.

M per row (tight, as ``bigm-tight``): on the model's per-step reachable
boxes ``s_j(k)`` ranges over ``[s_min(k), s_max(k)]``, and
``M_j(k) = R - s_min(k)`` frees the row.  From the boxes of both ends:

- a side that always holds at both ends (``s_min >= R`` at ``k`` and
  ``k+1``) makes the transition safe: no binary, no row;
- a side that cannot hold at one of the ends (``s_max < R``) is dropped;
- a row at an end where the side always holds is implied and left out;
- of the ``c`` sides left, at least one holds: ``sum xi <= c - 1`` (with
  ``c = 1`` the side's rows are plain, without a binary);
- a transition where no side can hold at both ends keeps all four (the
  model is then infeasible, and the solver proves it).

Steps that need separation (``context.steps``) but have no neighbouring
step in it are separated pointwise, by the tight big-M rows of
``bigm-tight`` (:func:`modcore.encodings.add_tight_big_m`).

The rows are the toolkit's :func:`modcore.encodings.add_segment_rows`, the
same function the planner adds beside any other encoding's rows when a
scene asks for ``continuous_safety``; rectangles, polygons (one side per
edge of the Minkowski sum) and obstacle contacts are separated the same way.
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_segment_rows
from modcore.model import MIQPModel
from modcore.plugin import hookimpl


class SegmentEncoding(CollisionEncoding):
    """Segment-safe separation: the same side at both ends of every step, tight M per row."""

    name = "segment"
    description = "segment-safe: one side holds at both ends of a step, so straight motion cuts no corner (stricter)"
    exact = False  # a stricter problem than the paper's: its optimum is >= bigm's
    shapes = frozenset({"square", "rectangle", "polygon"})
    contacts = True
    segment_safe = True

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        return add_segment_rows(model, context, "segment")


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the segment-safe encoding."""
    registry.add_encoding(SegmentEncoding)
