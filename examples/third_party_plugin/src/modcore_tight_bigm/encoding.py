"""The tight big-M encoding: the paper's disjunction, with each row's M from the bounds it can meet.

For obstacle ``i`` at step ``k`` the square separation is the disjunction of
four sides, ``d_j >= R_i`` with ``d_j = sign_j (p_k - o_{i,k})[axis_j]``.  The
model's variable bounds (the scene's boxes intersected with what the
dynamics can reach, which modcore writes on every position variable) give an
interval ``[dmin_j, dmax_j]`` for each ``d_j``.  From it:

* a side with ``dmin_j >= R_i`` always holds, so the pair can never collide:
  it gets no binary and no row;
* a side with ``dmax_j < R_i`` can never hold: it gets no binary (the
  disjunction is over the other sides);
* a pair with one possible side gets that side as a plain row, no binary;
* the rest get one binary per possible side, the row
  ``d_j + M_j xi_j >= R_i`` with its own ``M_j = R_i - dmin_j`` (the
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
from modcore.errors import ModcoreError
from modcore.model import MIQPModel

SIDES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))
"""(axis, sign) of the four sides: right, left, above, below the obstacle."""
_AXIS = np.array([axis for axis, _ in SIDES])
_SIGN = np.array([sign for _, sign in SIDES])


def side_ranges(model: MIQPModel, context: CollisionContext) -> tuple[np.ndarray, np.ndarray]:
    """``(dmin, dmax)`` of every side of every (obstacle, step) pair, shape ``(n, steps, 4)``."""
    lb, ub = model.lb, model.ub
    robot = context.robot_position[context.steps]  # (S, 2)
    obstacle = context.obstacle_position[:, context.steps]  # (n, S, 2)
    r_lo, r_hi = lb[robot][None], ub[robot][None]
    o_lo, o_hi = lb[obstacle], ub[obstacle]
    with np.errstate(invalid="ignore"):
        plus_min, plus_max = r_lo - o_hi, r_hi - o_lo  # d = p - o
        minus_min, minus_max = o_lo - r_hi, o_hi - r_lo  # d = o - p
    dmin = np.where(_SIGN > 0, plus_min[..., _AXIS], minus_min[..., _AXIS])
    dmax = np.where(_SIGN > 0, plus_max[..., _AXIS], minus_max[..., _AXIS])
    return dmin, dmax


class TightBigMEncoding(CollisionEncoding):
    """Big-M with one M per row from the reachable boxes; never-colliding pairs and impossible sides pruned."""

    name = "tight_bigm"
    description = "big-M with one M per row from the reachable boxes; unreachable pairs and sides pruned"
    requires = frozenset({"binary"})

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        n, steps = context.n_obstacles, len(context.steps)
        if n == 0 or steps == 0:
            return EncodingReport(0, 0, {"pairs": 0})
        dmin, dmax = side_ranges(model, context)
        R = np.broadcast_to(context.separation[:, None, None], dmin.shape)
        separated = np.any(dmin >= R, axis=-1)  # (n, S): never collide
        possible = (dmax >= R) & ~separated[..., None]
        count = possible.sum(axis=-1)
        keep_all = (count == 0) & ~separated  # cannot be separated: keep every side, the model is infeasible
        possible |= keep_all[..., None]
        count = possible.sum(axis=-1)
        big_m = R - dmin
        if not np.all(np.isfinite(big_m[possible])):
            raise ModcoreError("tight_bigm: positions are unbounded, so no finite M exists; give robot.bounds in the scene")
        rows_before = model.n_rows
        robot = context.robot_position[context.steps]
        obstacle = context.obstacle_position[:, context.steps]

        def side_terms(entries: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
            i, s, j = entries.T
            axis, sign = _AXIS[j], _SIGN[j]
            terms = [(sign, robot[s, axis]), (-sign, obstacle[i, s, axis])]
            return terms, context.separation[i]

        hard = np.argwhere(possible & (count == 1)[..., None])
        if len(hard):
            terms, lower = side_terms(hard)
            model.add_rows("tight_bigm_hard_side", terms, lower=lower)
        soft = np.argwhere(possible & (count >= 2)[..., None])
        binaries = len(soft)
        used_m = big_m[tuple(soft.T)]
        if binaries:
            xi = model.add_variables("tight_bigm_side", (binaries,), binary=True)
            terms, lower = side_terms(soft)
            model.add_rows("tight_bigm_separation", terms + [(used_m, xi)], lower=lower)
            self._one_side_rows(model, soft[:, 0] * steps + soft[:, 1], xi)
        return EncodingReport(binaries, model.n_rows - rows_before, {
            "pairs": int(n * steps),
            "pairs_never_colliding": int(separated.sum()),
            "pairs_one_side": int((count == 1).sum()),
            "pairs_disjunctive": int((count >= 2).sum()),
            "sides_impossible": int(((count >= 2)[..., None] & ~possible).sum()),
            "M_max": float(used_m.max()) if used_m.size else 0.0,
            "M_mean": float(used_m.mean()) if used_m.size else 0.0,
        })

    @staticmethod
    def _one_side_rows(model: MIQPModel, pair_keys: np.ndarray, xi: np.ndarray) -> None:
        """``sum_j xi_j <= sides - 1`` for every disjunctive pair; ``pair_keys`` (one per binary) ascend."""
        _, first, sizes = np.unique(pair_keys, return_index=True, return_counts=True)
        terms = []
        for slot in range(4):
            present = slot < sizes
            index = np.where(present, first + np.minimum(slot, sizes - 1), first)
            terms.append((present.astype(float), xi[index]))
        model.add_rows("tight_bigm_one_side", terms, upper=sizes - 1.0)
