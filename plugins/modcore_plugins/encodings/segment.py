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
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_one_side_rows, add_side_rows, add_tight_big_m, side_reach
from modcore.model import MIQPModel
from modcore.plugin import hookimpl


def transitions(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The transitions ``k -> k+1`` with both ends in ``steps``, and the steps in none of them.

    Returns
    -------
    tuple
        Start steps ``k``, end steps ``k + 1`` and the isolated steps.
    """
    steps = np.unique(np.asarray(steps, dtype=np.int64))
    consecutive = np.diff(steps) == 1
    start, end = steps[:-1][consecutive], steps[1:][consecutive]
    isolated = np.setdiff1d(steps, np.concatenate([start, end]))
    return start, end, isolated


class SegmentEncoding(CollisionEncoding):
    """Segment-safe separation: the same side at both ends of every step, tight M per row."""

    name = "segment"
    description = "segment-safe: one side holds at both ends of a step, so straight motion cuts no corner (stricter)"
    exact = False  # a stricter problem than the paper's: its optimum is >= bigm's

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"transitions": 0})
        k_start, k_end, isolated = transitions(context.steps)
        rows_before = model.n_rows
        start, end = side_reach(model, context, k_start), side_reach(model, context, k_end)
        joint = start.both(end)  # the side must hold at both ends
        keep, count = joint.written, joint.written_count
        with_binary = keep & (count[..., None] > 1)
        xi = model.add_variables("segment_side", int(with_binary.sum()), binary=True)
        binary_of = np.full(keep.shape, -1, dtype=np.int64)
        binary_of[np.nonzero(with_binary)] = xi
        for reach in (start, end):
            write = np.nonzero(keep & ~reach.always)  # a side that always holds at this end needs no row there
            binary, big_m = binary_of[write], reach.big_m[write]
            add_side_rows(model, "segment_separation", context, reach.steps, write, binary, big_m)
        add_one_side_rows(model, "segment_one_side", binary_of[np.nonzero(count > 1)])
        binaries = int(xi.size)
        details: dict[str, object] = {key.replace("pairs", "transitions"): v for key, v in joint.pair_counts().items()}
        details["M_max"] = float(max(start.big_m[keep].max(), end.big_m[keep].max())) if keep.any() else 0.0
        details["isolated_steps"] = int(len(isolated))
        if len(isolated):
            point = add_tight_big_m(model, context, side_reach(model, context, isolated), "segment_point")
            binaries += point.binaries
        return EncodingReport(binaries, model.n_rows - rows_before, details)


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the segment-safe encoding."""
    registry.add_encoding(SegmentEncoding)
