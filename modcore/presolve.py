"""Presolve of our own on side binaries: implications across steps, clique rows, fixings, sent as ordinary rows.

Written for big-M forms, whose binary ``xi`` relaxes its side (``xi = 0``:
the side is enforced, so it holds).  With ``h = 1 - xi`` ("enforced"), two
sides that cannot hold together cannot both be enforced: ``h_a + h_b <= 1``,
i.e. ``xi_a + xi_b >= 1``.  That is valid at every feasible point, so the
rows change the relaxation, never the problem.  Pairs that cannot hold
together (:func:`add_presolve_rows`):

- *opposite sides at one step* (right and left of one obstacle, above and
  below): ``s_right + s_left = 0 < 2 R``;
- *no jump across a step*: the robot left of obstacle ``i`` at step ``k``
  cannot be right of it at ``k + 1`` when the robot's and the obstacle's
  largest steps along x add up to less than ``2 R`` (``CostView``'s step
  bounds): it is left, above or below at ``k + 1``;
- *two obstacles, one step*: "above ``i``" and "below ``j``" need
  ``o_j,y - o_i,y >= R_i + R_j``; where the reach boxes rule that out, the
  robot cannot be both (likewise along x).

Only scenes whose obstacles are all squares get rows (the reasoning uses
the square's half-width ``R``).  Fixings: propagating "a side at ``k + 1`` needs some side other than its
opposite possible at ``k``" (and back) over the reach boxes' possible sides
finds sides that can never hold; their binaries are fixed at 1 (bounds).

:func:`side_binaries_from_rows` finds the side binaries of any encoding
that writes the toolkit's rows ``s_j + M xi >= R``
(:func:`modcore.encodings.add_side_rows`), so the rows compose with
``bigm``, ``bigm-tight`` and ``lazy`` without knowing them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modcore.encoding import CollisionContext
from modcore.encodings import SIDE_AXIS, SIDE_SIGN, TOLERANCE, side_reach
from modcore.model import MIQPModel

__all__ = ["PresolveReport", "side_binaries_from_rows", "add_presolve_rows", "OPPOSITE_SIDE"]

OPPOSITE_SIDE = np.array([1, 0, 3, 2])
"""The side on the opposite face of every side (right/left, above/below)."""


@dataclass
class PresolveReport:
    """Rows and fixings added by :func:`add_presolve_rows`."""

    opposite_rows: int = 0
    no_jump_rows: int = 0
    pair_rows: int = 0
    fixed: int = 0

    def as_dict(self) -> dict[str, int]:
        """The figures, for an encoding's report."""
        return {"opposite_rows": self.opposite_rows, "no_jump_rows": self.no_jump_rows,
                "pair_rows": self.pair_rows, "fixed": self.fixed}


def side_binaries_from_rows(model: MIQPModel, context: CollisionContext, first_row: int = 0,
                            first_variable: int = 0) -> np.ndarray:
    """``(n, T, 4)``: the binary that relaxes each side's row ``s_j + M xi >= R``, -1 where none is found.

    Reads plain (non-indicator) rows from ``first_row`` on with exactly one
    robot position, one obstacle position of the same step and axis with the
    opposite coefficient, and one binary (index >= ``first_variable``) with a
    positive coefficient: the toolkit's side row.  A binary that relaxes
    more than one side (a code, as ``log2``'s) is left out.
    """
    n, T = context.n_obstacles, context.scene.horizon
    out = np.full((n, T, 4), -1, np.int64)
    if n == 0 or model.n_rows <= first_row:
        return out
    robot_of = {int(v): (k, a) for (k, a), v in np.ndenumerate(context.robot_position)}
    obstacle_of = {int(v): (i, k, a) for (i, k, a), v in np.ndenumerate(context.obstacle_position)}
    binary = model.binary
    indicator = model.row_indicator if hasattr(model, "row_indicator") else None
    A = model.A.tocsr()
    seen: dict[int, int] = {}
    for r in range(first_row, model.n_rows):
        if indicator is not None and indicator[r] >= 0:
            continue
        cols = A.indices[A.indptr[r]:A.indptr[r + 1]]
        vals = A.data[A.indptr[r]:A.indptr[r + 1]]
        robot = [(c, v) for c, v in zip(cols, vals) if int(c) in robot_of]
        obstacle = [(c, v) for c, v in zip(cols, vals) if int(c) in obstacle_of]
        binaries = [(c, v) for c, v in zip(cols, vals) if binary[c] and c >= first_variable]
        if len(robot) != 1 or len(obstacle) != 1 or len(binaries) != 1 or len(cols) != 3 or binaries[0][1] <= 0:
            continue
        (rc, rv), (oc, ov), (bc, _) = robot[0], obstacle[0], binaries[0]
        k, axis = robot_of[int(rc)]
        i, k_o, axis_o = obstacle_of[int(oc)]
        if k != k_o or axis != axis_o or not np.isclose(rv, -ov) or abs(abs(rv) - 1.0) > 1e-12:
            continue
        side = int(np.flatnonzero((SIDE_AXIS == axis) & (SIDE_SIGN == np.sign(rv)))[0])
        seen[int(bc)] = seen.get(int(bc), 0) + 1
        out[i, k, side] = int(bc)
    shared = [b for b, count in seen.items() if count > 1]
    if shared:
        out[np.isin(out, shared)] = -1
    return out


def _jump_blocked(context: CollisionContext) -> np.ndarray | None:
    """``(n, 2)``: along x / y, one step cannot carry the robot from one face of obstacle ``i`` to the opposite one."""
    costs = context.costs
    if costs is None or costs.robot_step_bound is None or costs.obstacle_step_bound is None:
        return None
    return costs.robot_step_bound[None, :] + costs.obstacle_step_bound < 2.0 * context.separation[:, None] - TOLERANCE


def _possible_after_propagation(possible: np.ndarray, blocked: np.ndarray | None) -> np.ndarray:
    """``possible`` (n, T, 4) narrowed by "side b at k+1 needs a side other than b's opposite at k" and back."""
    if blocked is None:
        return possible
    can = possible.copy()
    no_jump = blocked[:, SIDE_AXIS]  # (n, 4): side j cannot be reached from its opposite in one step
    for _ in range(can.shape[1]):
        before = can.copy()
        for k in range(can.shape[1] - 1):
            for j in range(4):
                others = np.delete(np.arange(4), OPPOSITE_SIDE[j])
                forward = can[:, k, others].any(axis=1) | ~no_jump[:, j]
                backward = can[:, k + 1, others].any(axis=1) | ~no_jump[:, j]
                can[:, k + 1, j] &= forward
                can[:, k, j] &= backward
        if np.array_equal(before, can):
            break
    return can


def add_presolve_rows(model: MIQPModel, context: CollisionContext, side_binary: np.ndarray,
                      name: str = "presolve", opposite: bool = False) -> PresolveReport:
    """Clique rows ``xi_a + xi_b >= 1`` for sides that cannot hold together, and fixings; see the module docstring.

    Parameters
    ----------
    model
        The model, with the encoding's side rows already written.
    context
        The encoding's context.
    side_binary
        ``(n, T, 4)``: the binary relaxing each side's row (``xi = 1``
        relaxes), -1 where none (:func:`side_binaries_from_rows`).
    name
        Prefix of the row groups.
    opposite
        Also the opposite-sides rows of one obstacle at one step (off by
        default: on GRID-16 these 368 rows alone kept SCIP 10 from finishing
        the root node in 90 s, root bound 6.93 against 19.07 without them).

    Returns
    -------
    PresolveReport
        What was added.
    """
    report = PresolveReport()
    n, T = side_binary.shape[:2] if side_binary.ndim == 3 else (0, 0)
    if n == 0 or not (side_binary >= 0).any():
        return report
    if any(getattr(o, "shape", "square") != "square" for o in context.scene.obstacles):
        return report  # the rows below reason on squares of half-width R; other shapes get none
    has = side_binary >= 0
    # Opposite sides at one step.
    for a in ((0, 2) if opposite else ()):
        b = OPPOSITE_SIDE[a]
        i, k = np.nonzero(has[:, :, a] & has[:, :, b])
        if i.size:
            model.add_rows(f"{name}_opposite", [(1.0, side_binary[i, k, a]), (1.0, side_binary[i, k, b])], lower=1.0)
            report.opposite_rows += int(i.size)
    # No jump across a step.
    blocked = _jump_blocked(context)
    if blocked is not None:
        for a in range(4):
            b = OPPOSITE_SIDE[a]
            i, k = np.nonzero(has[:, :-1, a] & has[:, 1:, b] & blocked[:, SIDE_AXIS[a], None])
            if i.size:
                model.add_rows(f"{name}_no_jump", [(1.0, side_binary[i, k, a]), (1.0, side_binary[i, k + 1, b])],
                               lower=1.0)
                report.no_jump_rows += int(i.size)
    # Two obstacles at one step: side a of i and the opposite-facing side of j on the same axis.
    lb, ub = model.lb, model.ub
    position = context.obstacle_position  # (n, T, 2)
    R = np.asarray(context.separation, float)
    for first in range(n):
        for j in range(first + 1, n):
            for a in range(4):
                axis, sign, b = SIDE_AXIS[a], SIDE_SIGN[a], OPPOSITE_SIDE[a]
                # side a of i (first) and side b of j both hold => sign (o_j - o_i)[axis] >= R_i + R_j.
                diff_max = np.where(sign > 0, ub[position[j, :, axis]] - lb[position[first, :, axis]],
                                    ub[position[first, :, axis]] - lb[position[j, :, axis]])
                steps = np.flatnonzero(has[first, :, a] & has[j, :, b] & (diff_max < R[first] + R[j] - TOLERANCE))
                if steps.size:
                    model.add_rows(f"{name}_pair",
                                   [(1.0, side_binary[first, steps, a]), (1.0, side_binary[j, steps, b])], lower=1.0)
                    report.pair_rows += int(steps.size)
    # Fixings by propagation over the possible sides.
    reach = side_reach(model, context, np.arange(T))
    narrowed = _possible_after_propagation(reach.possible, blocked)
    fix = has & reach.possible & ~narrowed
    if fix.any():
        model.tighten_bounds(side_binary[fix], lower=1.0)
        report.fixed = int(fix.sum())
    return report
