"""Disjunctive-hull collision encoding that carries the cost (``hull``).

For a pair (obstacle ``i``, step ``k``) write the robot's position as
``p_k = f_k + d`` (``f_k``: where the cheapest path through ``p_k`` would
put it with no obstacle) and the obstacle's as ``o_k = o_0 + e``.  The side
``j`` (normal ``n_j``) holds when ``n_j . (d - e) >= g_j`` with
``g_j = R - n_j . (f_k - o_0)``.  The hull gives each side its own copy
``d_j, e_j`` of both, scaled by its binary ``z_j``:

    d = sum_j d_j,  e = sum_j e_j,  sum_j z_j = 1,
    n_j . (d_j - e_j) >= g_j z_j,   d_j in z_j [d_lo, d_hi],  e_j in z_j [e_lo, e_hi]

(an exact encoding of the disjunction on its own), and the cost of each
copy through its perspective, as cuts (:mod:`modcore.model`):

    |d_j|^2 <= rho_j z_j,   |e_j|^2 <= sigma_j z_j,
    robot cost     >= J_free + q_k sum_j rho_j
    obstacle i cost >= c_i / k   sum_j sigma_j

The robot bound is the cheapest path through ``p_k``, ``q_k |p_k - f_k|^2``
above the free path (start to ``p_k`` in ``k`` steps, then on to the goal
term; bounds dropped, so it is a valid lower bound); the obstacle bound is
Cauchy-Schwarz on its velocities, ``w_i alpha_o |o_k - o_0|^2 / (k tau)``.
In the relaxation a robot that crosses an obstacle with fractional ``z``
now pays ``sum_j z_j`` of each side's cheapest split of ``g_j`` between
deviating and pushing: for one pair (one obstacle at one step) alone the
relaxation is exact; over many pairs it pays the dearest, not the sum.
Tangent planes of each perspective along its side's normal are added as
plain rows, so the LP has them before any cone is separated.

The hull goes where the free path meets the obstacle at rest (every
``g_j > 0``; option ``pairs = "all"``: every pair that needs encoding);
other pairs get ``bigm-tight``'s rows.  Two more families (options):

- ``no_jump``: where one step cannot take the robot from one face of an
  obstacle to the opposite one, those two sides at consecutive steps
  exclude each other (a linear row on the hull's binaries);
- ``passage``: where the model's boxes (e.g. cut by an objective cap)
  put the robot on the near face at one step and off it later, with no jump
  possible, it must be beside the obstacle at some step between: a
  disjunction over (step, side) whose hull with perspective costs says the
  robot and that obstacle pay at least the cheapest way to be beside it.
  These carry the cost of every obstacle the robot must push (the corridor).

Only a backend with ``Capabilities.cuts`` (SCIP) reads the cost cuts; any
other solves the same problem on the linear rows alone.
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import (
    SIDE_AXIS,
    SIDE_SIGN,
    TOLERANCE,
    PathBound,
    SideReach,
    add_one_side_rows,
    add_tight_big_m,
    path_bound,
    side_distance,
    side_reach,
)
from modcore.errors import ConfigError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl

PAIRS = ("colliding", "all")
TANGENT_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
"""Tangent planes of each perspective cost at these fractions of the side's gap ``g`` (see add_tangents)."""


def add_tangents(model: MIQPModel, name: str, copy: np.ndarray, cost: np.ndarray, scale: np.ndarray,
                 direction: np.ndarray, gap: np.ndarray) -> None:
    """Linear rows ``cost >= 2 t u . copy - t^2 scale`` (``u`` a unit direction, ``t = f g``, f in TANGENT_FRACTIONS).

    Each is a tangent plane of the perspective ``|copy|^2 / scale``, valid
    everywhere (``|copy - t u scale|^2 >= 0``), placed where the side's cost
    is decided, along its normal up to its gap: the LP has them from the
    start instead of waiting for a solver to separate the cone (SCIP's root
    bound on the corridor capped at 10.1: 3.05 with the cones alone against
    5.98 for the exact conic relaxation).
    """
    positive = gap > 0
    if not positive.any():
        return
    copy, cost, scale = copy[positive], cost[positive], scale[positive]
    direction, gap = direction[positive], gap[positive]
    for fraction in TANGENT_FRACTIONS:
        t = fraction * gap
        model.add_rows(name, [(1.0, cost), (-2.0 * t * direction[:, 0], copy[:, 0]),
                              (-2.0 * t * direction[:, 1], copy[:, 1]), (t * t, scale)], lower=0.0)


class HullEncoding(CollisionEncoding):
    """Per-side copies of robot and obstacle offsets with their perspective costs as cuts; bigm-tight elsewhere."""

    name = "hull"
    shapes = frozenset({"square", "rectangle"})  # the four axis sides; its cost cuts are the robot's, not contacts'
    description = ("disjunctive hull per obstacle and step with perspective cost cuts (a crossing robot pays for "
                   "deviating or pushing); bigm-tight where the free path is clear")
    option_spec = {
        "pairs": Option(str, "colliding", choices=PAIRS,
                        help="'colliding': hull where the free path meets the obstacle at rest, bigm-tight "
                             "elsewhere; 'all': hull for every pair that needs encoding"),
        "no_jump": Option(bool, True, help="forbid opposite sides at consecutive steps where neither can move "
                                            "far enough to swap them"),
        "passage": Option(bool, True, help="cost cuts for obstacles the robot must pass (it cannot jump them): "
                                            "it pays for one step beside them"),
        "cones": Option(bool, True, help="the perspective costs as cones (exact); false: only their tangent rows "
                                          "(linear, cheaper per node)"),
    }

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"pairs": 0})
        geometry = context.geometry
        if geometry.n_pairs != context.n_obstacles or not geometry.axis_aligned:
            raise ConfigError("encoding 'hull' takes squares and rectangles without obstacle_contacts; this scene has "
                              f"{geometry.n_pairs - context.n_obstacles} contact pairs and "
                              f"{geometry.n_sides} sides per pair (use bigm-tight)")
        costs = context.costs
        if costs is None or costs.displacement_weight is None:
            raise ConfigError("encoding 'hull' needs the objective's layout (CollisionContext.costs) with obstacles "
                              "that move by their velocities; this model's builder gives none")
        reach = side_reach(model, context)
        T = context.scene.horizon
        steps = reach.steps
        path = path_bound(costs.robot_start, costs.goal, costs.path_weight, costs.goal_weight, T, np.maximum(steps, 1))
        # g_j = R - n_j . (f_k - o_0) for every obstacle, step and side.
        g = reach.separation - side_distance(path.centre[None, :, :] - costs.obstacle_start[:, None, :])
        choices = reach.written & (reach.written_count[..., None] > 1)
        hull_pairs = choices.any(axis=2) & (steps[None, :] >= 1)
        if self.options["pairs"] == "colliding":
            hull_pairs &= np.all(g > 0, axis=2)
        rows_before = model.n_rows
        tight = add_tight_big_m(model, context, reach, "hull_tight", only=~hull_pairs)
        cones = self.options["cones"]
        binaries, side_binary = add_hull_rows(model, context, reach, hull_pairs, path, g, cones)
        jumps = add_no_jump_rows(model, context, reach, side_binary) if self.options["no_jump"] else 0
        passages = add_passage_cuts(model, context, reach, path, g, cones) if self.options["passage"] else 0
        return EncodingReport(
            tight.binaries + binaries,
            model.n_rows - rows_before,
            {
                **reach.pair_counts(),
                "pairs_hull": int(hull_pairs.sum()),
                "no_jump_rows": jumps,
                "passages": passages,
                "cone_rows": sum(len(r.epigraph) for r in model.cone_rows),
                "free_path_bound": path.free,
            },
        )


def add_side_copies(
    model: MIQPModel,
    context: CollisionContext,
    reach: SideReach,
    prefix: str,
    entries: tuple[np.ndarray, np.ndarray, np.ndarray],
    scale: np.ndarray,
    group: np.ndarray,
    path: PathBound,
    gaps: np.ndarray,
    cones: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Per entry (obstacle, step position, side) a robot and an obstacle copy scaled by ``scale``, and their costs.

    For entry ``t`` with scale ``s_t`` (a binary or a weight): the side's
    row ``sign (d_t - e_t)[axis] >= g_t s_t`` (``g`` from ``gaps``, ``(n, S, 4)``,
    ``R - n_j . (f_k - o_0)`` as :meth:`HullEncoding.encode` computes it), the boxes ``lo s_t <= copy <=
    hi s_t`` (offsets from ``f_k`` and ``o_0``), the perspective cuts
    ``|d_t|^2 <= rho_t s_t``, ``|e_t|^2 <= sigma_t s_t`` with their tangent
    rows, and per ``group`` (entries of one obstacle) the objective rows
    "robot cost >= J_free + sum q_k rho" and "obstacle cost >= sum c_i / k sigma".
    Returns the copies ``d, e`` (``(E, 2)`` each).
    """
    costs = context.costs
    assert costs is not None and costs.displacement_weight is not None
    q, f, free = path.weight, path.centre, path.free
    ei, es, ej = entries
    count = ei.size
    lb, ub = model.lb, model.ub
    robot = context.robot_position[reach.steps[es]]  # (E, 2)
    obstacle = context.obstacle_position[ei, reach.steps[es]]
    centre, rest = f[es], costs.obstacle_start[ei]
    d_lo, d_hi = lb[robot] - centre, ub[robot] - centre
    e_lo, e_hi = lb[obstacle] - rest, ub[obstacle] - rest
    d = model.add_variables(f"{prefix}_robot_copy", (count, 2), np.minimum(d_lo, 0), np.maximum(d_hi, 0))
    e = model.add_variables(f"{prefix}_obstacle_copy", (count, 2), np.minimum(e_lo, 0), np.maximum(e_hi, 0))
    e_reach = np.sum(np.maximum(e_lo**2, e_hi**2), axis=1)
    rho = model.add_variables(f"{prefix}_robot_cost", count, 0.0, np.sum(np.maximum(d_lo**2, d_hi**2), axis=1))
    sigma = model.add_variables(f"{prefix}_obstacle_cost", count, 0.0, e_reach)

    axis, sign = SIDE_AXIS[ej], SIDE_SIGN[ej]
    rows = np.arange(count)
    gap = gaps[ei, es, ej]
    model.add_rows(f"{prefix}_separation", [(sign, d[rows, axis]), (-sign, e[rows, axis]), (-gap, scale)], lower=0.0)
    for label, copy, lo, hi in (("robot", d, d_lo, d_hi), ("obstacle", e, e_lo, e_hi)):
        model.add_rows(f"{prefix}_{label}_copy_low", [(1.0, copy), (-lo, scale[:, None])], lower=0.0)
        model.add_rows(f"{prefix}_{label}_copy_high", [(1.0, copy), (-hi, scale[:, None])], upper=0.0)

    normal = np.zeros((count, 2))
    normal[rows, axis] = sign
    if cones:
        model.add_cone_rows(f"{prefix}_robot_perspective", [(1.0, d[:, 0]), (1.0, d[:, 1])], rho, scale)
    add_tangents(model, f"{prefix}_robot_tangent", d, rho, scale, normal, gap)
    movable = e_reach > 0
    if movable.any() and cones:
        model.add_cone_rows(f"{prefix}_obstacle_perspective", [(1.0, e[movable, 0]), (1.0, e[movable, 1])],
                            sigma[movable], scale[movable])
    if movable.any():
        add_tangents(model, f"{prefix}_obstacle_tangent", e[movable], sigma[movable], scale[movable],
                     -normal[movable], gap[movable])

    # Per group: the robot pays at least J_free + sum q rho, its obstacle at least sum c / k sigma.
    present, pick = group_slots(group)
    width, groups = pick.shape[1], pick.shape[0]
    owner = ei[pick[:, 0]]
    rate = costs.displacement_weight[ei] / np.maximum(reach.steps[es], 1).astype(float)
    robot_parts, obstacle_parts = costs.robot_parts, costs.obstacle_parts[owner]
    model.add_objective_rows(
        f"{prefix}_robot_cost",
        [(1.0, robot_parts[t]) for t in range(robot_parts.size)],
        [(-q[es[pick[:, t]]] * present[:, t], rho[pick[:, t]]) for t in range(width)],
        lower=np.full(groups, free - costs.robot_constant),
    )
    model.add_objective_rows(
        f"{prefix}_obstacle_cost",
        [(1.0, obstacle_parts[:, t]) for t in range(obstacle_parts.shape[1])],
        [(-rate[pick[:, t]] * present[:, t], sigma[pick[:, t]]) for t in range(width)],
        lower=np.zeros(groups),
    )
    return d, e


def group_slots(group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For groups ``0..G-1`` of entries: ``(present, pick)``, ``(G, width)``, each row one group's entries.

    ``pick`` holds entry indices (0 where the group has fewer), ``present``
    1.0 where ``pick`` is a real member: ready for ``add_rows`` terms.
    """
    sizes = np.bincount(group)
    slot = np.full((sizes.size, int(sizes.max())), -1, np.int64)
    for k in range(sizes.size):
        members = np.flatnonzero(group == k)
        slot[k, : members.size] = members
    return (slot >= 0).astype(float), np.maximum(slot, 0)


def add_hull_rows(
    model: MIQPModel,
    context: CollisionContext,
    reach: SideReach,
    pairs: np.ndarray,
    path: PathBound,
    gaps: np.ndarray,
    cones: bool = True,
) -> tuple[int, np.ndarray]:
    """The hull's binaries, copies, rows and cuts for the ``(n, S)`` mask ``pairs``.

    Returns the binaries added and, shape ``(n, S, 4)``, each side's binary
    (``z = 1``: the side holds) or -1.
    """
    costs = context.costs
    assert costs is not None
    pi, ps = np.nonzero(pairs)
    side_binary = np.full(reach.s_min.shape, -1, np.int64)
    if pi.size == 0:
        return 0, side_binary
    ep, ej = np.nonzero(reach.written[pi, ps])  # entries: pair ep, side ej
    z = model.add_variables("hull_side", ep.size, binary=True)
    side_binary[pi[ep], ps[ep], ej] = z
    d, e = add_side_copies(model, context, reach, "hull", (pi[ep], ps[ep], ej), z, ep, path, gaps, cones)

    # Exactly one side per pair; the copies sum to the offsets p_k - f_k and o_k - o_0.
    slot = np.full((pi.size, 4), -1, np.int64)
    slot[ep, ej] = np.arange(ep.size)
    present, pick = (slot >= 0).astype(float), np.maximum(slot, 0)
    add_one_side_rows(model, "hull_one_side", side_binary[pi, ps], relaxes=False, exactly_one=True)
    robot = context.robot_position[reach.steps[ps]]
    obstacle = context.obstacle_position[pi, reach.steps[ps]]
    centre, rest = path.centre[ps], costs.obstacle_start[pi]
    for axis in (0, 1):
        model.add_rows(f"hull_robot_sum_{'xy'[axis]}", [(1.0, robot[:, axis])]
                       + [(-present[:, j], d[pick[:, j], axis]) for j in range(4)], centre[:, axis], centre[:, axis])
        model.add_rows(f"hull_obstacle_sum_{'xy'[axis]}", [(1.0, obstacle[:, axis])]
                       + [(-present[:, j], e[pick[:, j], axis]) for j in range(4)], rest[:, axis], rest[:, axis])
    return int(z.size), side_binary


OPPOSITE = ((0, 1), (1, 0), (2, 3), (3, 2))
"""(side at step k, side at step k+1) pairs on opposite faces: right/left, left/right, above/below, below/above."""


def add_no_jump_rows(model: MIQPModel, context: CollisionContext, reach: SideReach, side_binary: np.ndarray) -> int:
    """``z_a(k) + z_b(k+1) <= 1`` for opposite sides ``a, b`` that one step cannot swap; returns the rows added.

    Going from one face of obstacle ``i`` to the opposite one between two
    steps moves the robot, relative to the obstacle, by at least ``2 R``
    along that axis; where the robot's and the obstacle's largest steps along
    it add up to less, no solution does it.  With the hull's ``z = 1 -> side
    holds`` the row is valid; in the relaxation it makes the weight that
    ends on the far face pass through the two others, which cost.
    """
    blocked = _jump_blocked(context)  # (n, 2)
    steps = reach.steps
    consecutive = np.flatnonzero(np.diff(steps) == 1)  # positions s with steps[s+1] = steps[s] + 1
    if blocked is None or consecutive.size == 0:
        return 0
    total = 0
    for a, b in OPPOSITE:
        axis = SIDE_AXIS[a]
        first = side_binary[:, consecutive, a]
        second = side_binary[:, consecutive + 1, b]
        i, s = np.nonzero((first >= 0) & (second >= 0) & blocked[:, axis, None])
        if i.size:
            model.add_rows(f"hull_no_jump_{a}{b}", [(1.0, first[i, s]), (1.0, second[i, s])], upper=1.0)
            total += int(i.size)
    return total


def _jump_blocked(context: CollisionContext) -> np.ndarray | None:
    """``(n, 2)``: along x / y, one step cannot take the robot from one face of the obstacle to the opposite one."""
    costs = context.costs
    if costs is None or costs.robot_step_bound is None or costs.obstacle_step_bound is None:
        return None
    reach_per_axis = costs.robot_step_bound[None, :] + costs.obstacle_step_bound
    offsets = context.geometry.offsets[: context.n_obstacles]  # (n, 4): c of right, left, above, below
    return reach_per_axis < offsets[:, [0, 2]] + offsets[:, [1, 3]] - TOLERANCE


PASSAGES = ((0, 1, 0, (2, 3)), (0, 0, 1, (2, 3)), (1, 3, 2, (0, 1)), (1, 2, 3, (0, 1)))
"""(axis, side impossible at the window's start, side impossible at its end, the sides beside the obstacle).

Sides: 0 right of, 1 left of, 2 above, 3 below.  E.g. the first: the robot
cannot be right of the obstacle at step ``k_a`` nor left of it at ``k_b``,
so (no jumps along x) it is above or below it at some step in between.
"""


def passage_windows(context: CollisionContext, reach: SideReach) -> list[tuple[int, int, int, tuple[int, int]]]:
    """``(obstacle, first, last, beside sides)`` windows (positions in ``reach.steps``) the robot must pass beside.

    For each obstacle and direction the window is the shortest run of
    consecutive steps from one where the robot cannot be on the far face
    to one where it cannot be on the near face: some step in it has the
    robot beside the obstacle, since no step can jump it.
    """
    blocked = _jump_blocked(context)
    if blocked is None:
        return []
    can = reach.can_hold  # (n, S, 4)
    steps = reach.steps
    windows = []
    for i in range(context.n_obstacles):
        for axis, far, near, beside in PASSAGES:
            if not blocked[i, axis]:
                continue
            start = None
            for s in range(len(steps)):
                if s and steps[s] != steps[s - 1] + 1:
                    start = None  # the run of consecutive steps breaks
                if not can[i, s, far]:
                    start = s
                elif start is not None and not can[i, s, near]:
                    windows.append((i, start, s, beside))
                    break
    return windows


def add_passage_cuts(model: MIQPModel, context: CollisionContext, reach: SideReach,
                     path: PathBound, gaps: np.ndarray, cones: bool = True) -> int:
    """Cost cuts for every passage window (:func:`passage_windows`); returns how many windows got them.

    The robot is beside obstacle ``i`` at some step ``k`` of the window, on
    side ``j``: a disjunction over ``(k, j)``.  Its hull with a weight
    ``lam`` and a witness ``(d, e)`` per choice (no link to the real
    offsets: any solution has one real witness) and the perspective costs
    says the robot plus the obstacle pay at least the cheapest choice, and
    more as branching removes choices:

        sum lam = 1,  n_j . (d - e) >= g lam,  d in lam [d_lo, d_hi],  e in lam [e_lo, e_hi],
        |d|^2 <= rho lam,  |e|^2 <= sigma lam,
        robot cost >= J_free + sum q_k rho,  obstacle i's cost >= sum c_i / k sigma
    """
    costs = context.costs
    assert costs is not None
    windows = passage_windows(context, reach)
    can = reach.can_hold
    entries = []  # (obstacle, position in steps, side)
    owner = []
    for w, (i, first, last, beside) in enumerate(windows):
        for s in range(first, last + 1):
            for j in beside:
                if can[i, s, j] and reach.steps[s] >= 1:
                    entries.append((i, s, j))
                    owner.append(w)
    if not entries:
        return 0
    ei, es, ej = (np.array(v) for v in zip(*entries))
    lam = model.add_variables("passage_weight", ei.size, 0.0, 1.0)
    group = np.unique(np.array(owner), return_inverse=True)[1]
    add_side_copies(model, context, reach, "passage", (ei, es, ej), lam, group, path, gaps, cones)
    present, pick = group_slots(group)
    model.add_rows("passage_one", [(present[:, t], lam[pick[:, t]]) for t in range(pick.shape[1])], 1.0, 1.0)
    return int(pick.shape[0])


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the hull encoding."""
    registry.add_encoding(HullEncoding)
