"""Big-M with the smallest valid M per obstacle, step and side (``bigm-tight``).

The model's bounds on the positions are per-step reachable boxes (the
scene's boxes intersected with what the dynamics can reach, see
``modcore.formulation.reachable_boxes``).  For side ``j`` of obstacle ``i`` at
step ``k``, ``s = ±(p_a - o_a)`` ranges over ``[s_min, s_max]`` on those
boxes, so

- the side's row ``s + M xi >= R`` needs only ``M = R - s_min``;
- if ``s_min >= R`` the side always holds: the pair is always separated and
  gets no binary and no row at all;
- if ``s_max < R`` the side can never hold and is dropped;
- of the ``c`` sides left, at least one holds: ``sum xi <= c - 1`` (with
  ``c = 1`` the side's row is plain, without a binary).

It encodes the same problem as ``bigm`` (it only removes what no feasible
point can use) with fewer binaries and tighter rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.model import MIQPModel
from modcore.plugin import hookimpl

SIDES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))
"""(axis, sign) of the four sides: right of, left of, above, below the obstacle."""

TOLERANCE = 1e-9


@dataclass(frozen=True)
class SideReach:
    """Per obstacle, step and side (shape ``(n, S, 4)``): range of ``s`` and what follows."""

    s_min: np.ndarray
    s_max: np.ndarray
    separation: np.ndarray  # (n, S, 4), R broadcast
    steps: np.ndarray  # (S,) the steps these refer to

    @property
    def always(self) -> np.ndarray:
        """Sides that hold at every point of the boxes."""
        return self.s_min >= self.separation - TOLERANCE

    @property
    def pair_needs_encoding(self) -> np.ndarray:
        """``(n, S)``: pairs for which no side always holds."""
        return ~self.always.any(axis=2)

    @property
    def possible(self) -> np.ndarray:
        """Sides that can hold somewhere in the boxes (all four where none can: infeasible pair)."""
        can = self.s_max >= self.separation - TOLERANCE
        hopeless = ~can.any(axis=2, keepdims=True)
        return can | hopeless

    @property
    def written(self) -> np.ndarray:
        """``(n, S, 4)``: the sides an encoding must write (possible sides of pairs that need encoding)."""
        return self.possible & self.pair_needs_encoding[..., None]

    @property
    def written_count(self) -> np.ndarray:
        """``(n, S)``: how many sides each pair has to choose from (0 for a pair never close)."""
        return self.written.sum(axis=2)

    def pair_counts(self) -> dict[str, int]:
        """Figures every encoding built on these boxes reports: pairs, encoded, never close, sides dropped."""
        needs = self.pair_needs_encoding
        return {
            "pairs": int(needs.size),
            "pairs_encoded": int(needs.sum()),
            "pairs_never_close": int(needs.size - needs.sum()),
            "sides_dropped": int((needs[..., None] & ~self.possible).sum()),
        }

    @property
    def big_m(self) -> np.ndarray:
        """The smallest valid M of every side row, ``R - s_min`` (>= 0)."""
        return np.maximum(self.separation - self.s_min, 0.0)


def side_reach(model: MIQPModel, context: CollisionContext, steps: np.ndarray | None = None) -> SideReach:
    """The range of every side's ``s = ±(p_a - o_a)`` on the model's position bounds."""
    steps = context.steps if steps is None else steps
    lb, ub = model.lb, model.ub
    robot = context.robot_position[steps]  # (S, 2)
    obstacle = context.obstacle_position[:, steps]  # (n, S, 2)
    d_min = lb[robot][None] - ub[obstacle]  # (n, S, 2): min of p - o
    d_max = ub[robot][None] - lb[obstacle]
    s_min = np.stack([d_min[..., 0], -d_max[..., 0], d_min[..., 1], -d_max[..., 1]], axis=-1)
    s_max = np.stack([d_max[..., 0], -d_min[..., 0], d_max[..., 1], -d_min[..., 1]], axis=-1)
    separation = np.broadcast_to(context.separation[:, None, None], s_min.shape)
    return SideReach(s_min, s_max, separation, np.asarray(steps))


def add_side_rows(
    model: MIQPModel,
    context: CollisionContext,
    reach: SideReach,
    prefix: str,
    only: np.ndarray | None = None,
) -> EncodingReport:
    """Binaries and rows of the tight big-M form for the pairs and sides ``reach`` allows.

    ``only`` (``(n, S)`` bool) restricts the rows to those pairs (another
    form encodes the rest).
    """
    keep = reach.written  # (n, S, 4) sides to write
    if only is not None:
        keep = keep & only[..., None]
    count = keep.sum(axis=2)  # sides per pair
    with_binary = keep & (count[..., None] > 1)
    rows_before = model.n_rows
    i_idx, s_idx, j_idx = np.nonzero(with_binary)
    xi = model.add_variables(f"{prefix}_side", len(i_idx), binary=True)
    binary_of = np.full(keep.shape, -1, dtype=np.int64)
    binary_of[i_idx, s_idx, j_idx] = xi
    robot = context.robot_position[reach.steps]
    obstacle = context.obstacle_position[:, reach.steps]
    i_all, s_all, j_all = np.nonzero(keep)
    axis = np.array([a for a, _ in SIDES])[j_all]
    sign = np.array([g for _, g in SIDES])[j_all]
    m = np.where(binary_of[i_all, s_all, j_all] >= 0, reach.big_m[i_all, s_all, j_all], 0.0)
    model.add_rows(
        f"{prefix}_separation",
        [
            (sign, robot[s_all, axis]),
            (-sign, obstacle[i_all, s_all, axis]),
            (m, np.maximum(binary_of[i_all, s_all, j_all], 0)),
        ],
        lower=reach.separation[i_all, s_all, j_all],
    )
    pairs_i, pairs_s = np.nonzero(count > 1)
    if len(pairs_i):
        sides = binary_of[pairs_i, pairs_s]  # (P, 4), -1 where no binary
        model.add_rows(
            f"{prefix}_one_side",
            [((sides[:, j] >= 0).astype(float), np.maximum(sides[:, j], 0)) for j in range(4)],
            upper=count[pairs_i, pairs_s] - 1.0,
        )
    return EncodingReport(
        int(xi.size),
        model.n_rows - rows_before,
        {
            **reach.pair_counts(),
            "M_max": float(reach.big_m[keep].max()) if keep.any() else 0.0,
            "M_mean": float(reach.big_m[with_binary].mean()) if with_binary.any() else 0.0,
        },
    )


class TightBigMEncoding(CollisionEncoding):
    """The paper's big-M form with per-row M from the reachable boxes and impossible pairs/sides removed."""

    name = "bigm-tight"
    description = "big-M with the smallest valid M per obstacle, step and side; never-close pairs dropped"

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"pairs": 0})
        return add_side_rows(model, context, side_reach(model, context), "tight")


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the tight big-M encoding."""
    registry.add_encoding(TightBigMEncoding)
