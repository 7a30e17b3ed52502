"""The toolkit of collision encodings: the side geometry of the separation disjunction.

The paper's square separation of a robot and obstacle ``i`` at a step is the
disjunction of four *sides*: the robot is right of, left of, above or below
the obstacle, by at least ``R = r_robot + r_i``.  Side ``j`` reads
``s_j >= c_j`` with the signed distance ``s_j = n_j . (p - o)``.  A
rectangle has the same four sides with ``c = r_robot + hx`` or
``r_robot + hy``; a polygon one side per edge of its Minkowski sum with the
robot's square; with ``obstacle_contacts`` obstacle pairs are separated
alike (the pairs and their sides: :class:`modcore.encoding.SeparationPairs`,
``context.geometry``; the first ``n`` pairs are the robot against each
obstacle).  Every encoding writes rows of that form; this module holds what
they share, so that an encoding is only its own idea (how the binaries
choose a side):

- :data:`SIDES`, :data:`SIDE_AXIS`, :data:`SIDE_SIGN` and
  :func:`side_distance`: the four axis sides, once;
- :func:`side_reach` and :class:`SideReach`: the *reach boxes*, the interval
  each side's ``s_j`` can take inside the model's (valid) variable bounds,
  and what follows from them -- the pairs that are always apart, the sides
  that can never hold, the smallest valid M of every row;
- :func:`global_big_m`: one M valid for every row (``bigm``'s);
- :func:`side_terms`, :func:`add_side_rows` (``s_j + M xi >= c_j``, one M per
  row) and :func:`add_one_side_rows` (at least one side holds);
- :func:`add_tight_big_m`: the whole tight big-M form, for the pairs an
  encoding leaves to it (``bigm-tight`` is this function alone);
- :func:`transitions` and :func:`add_segment_rows`: the segment-safe rows
  (one side at both ends of every step), the ``segment`` encoding and what
  ``continuous_safety`` adds beside any encoding;
- :data:`TOLERANCE`: how close to ``c_j`` a reach counts as reaching it;
- :func:`path_bound` and :class:`PathBound`: the lower bound of the robot's
  cost through a position at a step, shared by ``modcore.cost_bounds`` (the
  boxes an objective cap implies) and cost cuts (``hull``).

Every function takes numpy index arrays and adds vectorised rows; none
knows a solver.  :data:`Entries` ``(i, s, j)`` name a pair (an obstacle, for
the first ``n``), a position in ``reach.steps`` (not the step itself) and a
side of every row; :data:`Terms` are rows' ``(coefficient, variable index)``
terms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from modcore.encoding import CollisionContext, EncodingReport
from modcore.errors import ModcoreError
from modcore.model import MIQPModel, RowGroup
from modcore.scene import SCENE_TOLERANCE

__all__ = [
    "SIDES",
    "SIDE_AXIS",
    "SIDE_SIGN",
    "TOLERANCE",
    "Entries",
    "Terms",
    "SideReach",
    "side_distance",
    "side_reach",
    "side_terms",
    "add_side_rows",
    "add_one_side_rows",
    "add_tight_big_m",
    "transitions",
    "add_segment_rows",
    "global_big_m",
    "PathBound",
    "path_bound",
]

SIDES: tuple[tuple[int, float], ...] = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))
"""``(axis, sign)`` of the four sides, in this order: right of, left of, above, below the obstacle."""

SIDE_AXIS: np.ndarray = np.array([axis for axis, _ in SIDES])
"""The axis (0: x, 1: y) of every side, shape ``(4,)``."""

SIDE_SIGN: np.ndarray = np.array([sign for _, sign in SIDES])
"""The sign of every side, shape ``(4,)``: ``s_j = SIDE_SIGN[j] * (p - o)[SIDE_AXIS[j]]``."""

TOLERANCE = 1e-9
"""A side's reach within this of ``R`` counts as reaching it (decisions on exact ties keep the side)."""

Entries = tuple[np.ndarray, np.ndarray, np.ndarray]
"""``(i, s, j)``: obstacle, position in ``reach.steps`` and side of every row, three ``(N,)`` integer arrays."""

Terms = list[tuple[np.ndarray, np.ndarray]]
"""``(coefficient, variable index)`` terms of rows, as :meth:`MIQPModel.add_rows` takes them."""


def side_distance(offset: np.ndarray) -> np.ndarray:
    """The four signed distances ``s_j = sign_j offset[axis_j]`` of offsets ``p - o``.

    Parameters
    ----------
    offset
        Robot minus obstacle positions, shape ``(..., 2)``.

    Returns
    -------
    numpy.ndarray
        ``s_j`` for the sides of :data:`SIDES`, shape ``(..., 4)``.
    """
    return SIDE_SIGN * np.asarray(offset)[..., SIDE_AXIS]


@dataclass(frozen=True)
class SideReach:
    """The interval of every side's ``s_j`` on the reach boxes, per obstacle, step and side, and what follows.

    The model's bounds on the positions are valid (implied) bounds, so no
    feasible point has ``s_j`` outside ``[s_min, s_max]``: a side whose
    ``s_min`` reaches ``R`` always holds (the pair is always apart), one
    whose ``s_max`` does not can never hold, and ``R - s_min`` is the
    smallest M that frees the side's row.  Build it with :func:`side_reach`.

    Attributes
    ----------
    s_min, s_max
        Smallest and largest ``s_j``, shape ``(n, S, K)``: ``n`` pairs (the
        obstacles, then any contact pairs), ``K`` sides (4 for squares and
        rectangles); ``-inf`` for a side a pair does not have.
    separation
        ``c_j`` (``R`` for a square) of each entry, broadcast to ``(n, S, K)``.
    steps
        The steps the second axis refers to, shape ``(S,)``.
    present
        ``(n, S, K)``: the sides each pair has; None when every pair has all ``K``.
    """

    s_min: np.ndarray
    s_max: np.ndarray
    separation: np.ndarray
    steps: np.ndarray
    present: np.ndarray | None = None

    @property
    def sides(self) -> np.ndarray:
        """``(n, S, K)``: the sides that exist (a pair with fewer sides than ``K`` has the rest absent)."""
        if self.present is None:
            return np.ones(self.s_min.shape, bool)
        return np.broadcast_to(self.present, self.s_min.shape)

    @property
    def always(self) -> np.ndarray:
        """``(n, S, 4)``: sides that hold at every point of the boxes."""
        return self.s_min >= self.separation - TOLERANCE

    @property
    def can_hold(self) -> np.ndarray:
        """``(n, S, 4)``: sides that hold at some point of the boxes."""
        return self.s_max >= self.separation - TOLERANCE

    @property
    def pair_needs_encoding(self) -> np.ndarray:
        """``(n, S)``: pairs for which no side always holds."""
        return np.asarray(~self.always.any(axis=2))

    @property
    def possible(self) -> np.ndarray:
        """``(n, S, 4)``: sides that can hold; all four of a pair where none can, so that the model is infeasible."""
        can = self.can_hold
        hopeless = ~can.any(axis=2, keepdims=True)
        if self.present is None:
            return can | hopeless
        return (can | hopeless) & self.sides

    @property
    def written(self) -> np.ndarray:
        """``(n, S, 4)``: the sides an encoding must write (possible sides of pairs that need encoding)."""
        return self.possible & self.pair_needs_encoding[..., None]

    @property
    def written_count(self) -> np.ndarray:
        """``(n, S)``: how many sides each pair has to choose from (0 for a pair never close)."""
        return self.written.sum(axis=2)

    @property
    def big_m(self) -> np.ndarray:
        """``(n, S, 4)``: the smallest valid M of every side row, ``R - s_min`` (>= 0)."""
        return np.maximum(self.separation - self.s_min, 0.0)

    def pair_counts(self) -> dict[str, int]:
        """The figures every encoding built on these boxes reports.

        Returns
        -------
        dict
            ``pairs``, ``pairs_encoded`` (no side always holds),
            ``pairs_never_close`` (the others) and ``sides_dropped`` (sides
            of encoded pairs that can never hold).
        """
        needs = self.pair_needs_encoding
        return {
            "pairs": int(needs.size),
            "pairs_encoded": int(needs.sum()),
            "pairs_never_close": int(needs.size - needs.sum()),
            "sides_dropped": int((needs[..., None] & self.sides & ~self.possible).sum()),
        }

    def both(self, other: SideReach) -> SideReach:
        """The reach of a side that must hold at this reach's steps and at ``other``'s (a transition's two ends).

        Such a side always holds where it always holds at both, and can hold
        where it can at both, so the joint interval is the smaller of each
        bound; :attr:`always`, :attr:`possible`, :attr:`written` and
        :meth:`pair_counts` then speak of the pair of steps.  Its
        :attr:`big_m` is neither end's: write each end's row with its own.

        Parameters
        ----------
        other
            The reach at the other ends, the same shape.

        Returns
        -------
        SideReach
            The joint reach, with this reach's ``steps``.
        """
        return SideReach(np.minimum(self.s_min, other.s_min), np.minimum(self.s_max, other.s_max),
                         self.separation, self.steps, self.present)


def side_reach(model: MIQPModel, context: CollisionContext, steps: np.ndarray | None = None) -> SideReach:
    """The reach boxes: the interval of every side's ``s_j`` on the model's position bounds.

    Parameters
    ----------
    model
        The model being built; its bounds on the position variables are read.
    context
        The encoding's context (position indices and ``R``).
    steps
        The steps to measure; ``context.steps`` by default.

    Returns
    -------
    SideReach
        The intervals, shape ``(n_obstacles, len(steps), 4)``.
    """
    steps = context.steps if steps is None else steps
    geometry = context.geometry
    lb, ub = model.lb, model.ub
    first = geometry.first[:, steps]  # (P, S, 2)
    second = geometry.second[:, steps]
    d_min = lb[first] - ub[second]  # (P, S, 2): min of p_first - p_second
    d_max = ub[first] - lb[second]
    s_min, s_max = _interval_dot(geometry.normals[:, None, :, :], d_min[:, :, None, :], d_max[:, :, None, :])
    present = np.broadcast_to(geometry.present[:, None, :], s_min.shape)
    s_min = np.where(present, s_min, -np.inf)
    s_max = np.where(present, s_max, -np.inf)
    separation = np.broadcast_to(geometry.offsets[:, None, :], s_min.shape)
    return SideReach(s_min, s_max, separation, np.asarray(steps), None if geometry.present.all() else present)


def _interval_dot(normal: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest ``normal . d`` over the box ``low <= d <= high`` (last axis), ``0 * inf = 0``."""
    with np.errstate(invalid="ignore"):
        a, b = normal * low, normal * high
    a = np.where(normal == 0, 0.0, a)
    b = np.where(normal == 0, 0.0, b)
    return np.minimum(a, b).sum(axis=-1), np.maximum(a, b).sum(axis=-1)


def global_big_m(model: MIQPModel, context: CollisionContext) -> float:
    """One M that frees every side row of every pair at every step: ``max c_j + max_j max (n_j . (p_second - p_first))``.

    The offsets range over the union of the bodies' boxes over all steps
    (the first bodies' box against the second bodies'), so for the paper's
    squares it is ``max_i R_i + max over x, y of max(robot_hi - obstacle_lo,
    obstacle_hi - robot_lo)`` (``bigm``'s M).

    Parameters
    ----------
    model
        The model being built; its bounds on the position variables are read.
    context
        The encoding's context (every pair of ``context.geometry``).

    Returns
    -------
    float
        The M (0 with no pair).

    Raises
    ------
    ModcoreError
        When the positions are unbounded (no finite M).
    """
    geometry = context.geometry
    if geometry.n_pairs == 0:
        return 0.0
    lb, ub = model.lb, model.ub
    first, second = geometry.first, geometry.second
    low = np.array([lb[second[..., a]].min() - ub[first[..., a]].max() for a in (0, 1)])  # of p_second - p_first
    high = np.array([ub[second[..., a]].max() - lb[first[..., a]].min() for a in (0, 1)])
    normals = geometry.normals[geometry.present]
    _, reach = _interval_dot(normals, low[None, :], high[None, :])
    m = float(geometry.offsets[geometry.present].max() + reach.max())
    if not np.isfinite(m):
        raise ModcoreError("the positions are unbounded, so no finite M exists; give robot.bounds in the scene")
    return m


def side_terms(context: CollisionContext, steps: np.ndarray, entries: Entries) -> Terms:
    """The terms of ``s_j = sign_j (p_k - o_{i,k})[axis_j]`` for every entry, ready for ``add_rows``.

    Parameters
    ----------
    context
        The encoding's context.
    steps
        The steps that the entries' ``s`` index (e.g. ``reach.steps``).
    entries
        ``(i, s, j)`` of every row.

    Returns
    -------
    Terms
        Two terms, the robot's coordinate and the obstacle's.
    """
    i, s, j = entries
    geometry = context.geometry
    step = np.asarray(steps)[s]
    normal = geometry.normals[i, j]  # (N, 2)
    first, second = geometry.first[i, step], geometry.second[i, step]  # (N, 2)
    # Zero coefficients are dropped by add_rows, so an axis side is the paper's two-term row.
    return [(normal[:, 0], first[:, 0]), (normal[:, 1], first[:, 1]),
            (-normal[:, 0], second[:, 0]), (-normal[:, 1], second[:, 1])]


def add_side_rows(
    model: MIQPModel,
    name: str,
    context: CollisionContext,
    steps: np.ndarray,
    entries: Entries,
    binary: np.ndarray | None = None,
    big_m: np.ndarray | float | None = None,
    terms: Terms | None = None,
    offset: np.ndarray | float = 0.0,
    indicator: np.ndarray | None = None,
) -> RowGroup:
    """The side rows ``s_j + M xi >= R`` of ``entries``, one M per row.

    A row with a binary ``xi`` is freed by ``xi = 1`` (big-M forms) when its
    M is large enough (``reach.big_m``, ``R - s_min``, is the smallest that
    is); one without is the plain row ``s_j >= R``.  Other ways of relaxing a row
    (a code, as ``log2``'s) come in as ``terms`` with ``offset`` taken off
    ``R``; ``indicator`` makes every row hold only where its binary is 1.

    Parameters
    ----------
    model
        The model to add to.
    name
        The row group's name; a name ending in ``_separation`` marks the
        rows an encoding such as ``lazy`` may add on demand.
    context
        The encoding's context.
    steps
        The steps the entries' ``s`` index (e.g. ``reach.steps``).
    entries
        ``(i, s, j)`` of every row.
    binary
        The variable index of every row's relaxing binary, ``(N,)``, -1 for
        a plain row; None: every row plain.
    big_m
        M of every row, ``(N,)`` (e.g. ``reach.big_m[entries]``), or one for
        all; needed with ``binary``, unused where a row has none.
    terms
        More terms of every row.
    offset
        Taken off ``R`` on the right-hand side.
    indicator
        Binary index of every row: the row holds when it is 1 (needs a
        backend with ``Capabilities.indicator``).

    Returns
    -------
    RowGroup
        The rows added.

    Raises
    ------
    ValueError
        When ``binary`` comes without ``big_m``.
    ModcoreError
        When a relaxed row's M is not finite (the positions are unbounded).
    """
    i, j = entries[0], entries[2]
    row_terms = side_terms(context, steps, entries) + list(terms or [])
    if binary is not None:
        if big_m is None:
            raise ValueError(f"{name}: rows relaxed by a binary need their M (big_m, e.g. reach.big_m[entries])")
        binary = np.asarray(binary)
        m = np.where(binary >= 0, np.broadcast_to(np.asarray(big_m, float), binary.shape), 0.0)
        if not np.all(np.isfinite(m)):
            raise ModcoreError(f"{name}: the positions are unbounded, so no finite M exists; "
                               "give robot.bounds in the scene")
        row_terms.append((m, np.maximum(binary, 0)))
    lower = _start_tolerant(model, context, steps, entries) - offset
    return model.add_rows(name, row_terms, lower=lower, indicator=None if indicator is None else (indicator, 1.0))


def _start_tolerant(model: MIQPModel, context: CollisionContext, steps: np.ndarray, entries: Entries) -> np.ndarray:
    """``c_j`` of every row, lowered to the side's own value where both bodies are fixed and miss it by <= 1e-5.

    A fixed position (``lb == ub``: the start) was validated by the scene to
    :data:`~modcore.scene.SCENE_TOLERANCE` (a window of a sliced solve starts
    where the last one ended, touching to the solver's tolerance); a row on
    it is a constant, and one missing ``c_j`` by a hair would make the
    model infeasible in a solver's presolve.  Rows met exactly keep ``c_j``
    (an old scene's model is unchanged).
    """
    i, s, j = entries
    geometry = context.geometry
    offsets = geometry.offsets[i, j]
    step = np.asarray(steps)[s]
    first, second = geometry.first[i, step], geometry.second[i, step]  # (N, 2)
    lb, ub = model.lb, model.ub
    fixed = np.all(lb[first] == ub[first], axis=1) & np.all(lb[second] == ub[second], axis=1)
    if not fixed.any():
        return offsets
    value = np.einsum("ij,ij->i", geometry.normals[i, j], lb[first] - lb[second])
    short = offsets - value
    return np.where(fixed & (short > 0) & (short <= SCENE_TOLERANCE), value, offsets)


def add_one_side_rows(
    model: MIQPModel, name: str, side_binary: np.ndarray, relaxes: bool = True, exactly_one: bool = False
) -> RowGroup:
    """The row "at least one side holds" of every pair, over its sides' binaries.

    Parameters
    ----------
    model
        The model to add to.
    name
        The row group's name.
    side_binary
        The binary of every side of every pair, shape ``(..., 4)``, -1 where
        a side has none.
    relaxes
        True when a binary at 1 relaxes its side (big-M forms): the row is
        ``sum xi <= c - 1`` with ``c`` the pair's binaries.  False when it
        switches its side on (indicator rows, a hull): ``sum z >= 1``.
    exactly_one
        With ``relaxes=False``: ``sum z = 1``, one side chosen.

    Returns
    -------
    RowGroup
        One row per pair.
    """
    side_binary = np.asarray(side_binary)
    present = side_binary >= 0
    terms = [(present[..., j].astype(float), np.maximum(side_binary[..., j], 0)) for j in range(side_binary.shape[-1])]
    if relaxes:
        return model.add_rows(name, terms, upper=present.sum(axis=-1) - 1.0)
    return model.add_rows(name, terms, lower=1.0, upper=1.0 if exactly_one else np.inf)


def add_tight_big_m(
    model: MIQPModel, context: CollisionContext, reach: SideReach, prefix: str, only: np.ndarray | None = None
) -> EncodingReport:
    """The tight big-M form on ``reach``: per row the smallest valid M, nothing for what cannot happen.

    A pair with a side that always holds gets nothing; a side that can never
    hold is dropped; a pair with one side left gets that side as a plain
    row; the others get a binary per side, the rows ``s_j + M_j xi_j >= R``
    with ``M_j = R - s_min`` and ``sum xi <= c - 1``.  The feasible set is
    the square separation's.

    Parameters
    ----------
    model
        The model to add to.
    context
        The encoding's context.
    reach
        The reach boxes of the steps to separate.
    prefix
        Names: binaries ``<prefix>_side``, rows ``<prefix>_separation`` and
        ``<prefix>_one_side``.
    only
        ``(n, S)`` mask of the pairs to write (another form encodes the rest).

    Returns
    -------
    EncodingReport
        Binaries and rows added; :meth:`SideReach.pair_counts` and the
        largest and mean M as details (only ``pairs = 0`` when there is no
        obstacle or no step, and nothing is added).
    """
    if reach.s_min.size == 0:
        return EncodingReport(0, 0, {"pairs": 0})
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
    entries = cast(Entries, np.nonzero(keep))  # keep is (n, S, 4): three index arrays
    binary, big_m = binary_of[entries], reach.big_m[entries]
    add_side_rows(model, f"{prefix}_separation", context, reach.steps, entries, binary, big_m)
    pairs = np.nonzero(count > 1)
    if len(pairs[0]):
        add_one_side_rows(model, f"{prefix}_one_side", binary_of[pairs])
    return EncodingReport(
        int(xi.size),
        model.n_rows - rows_before,
        {
            **reach.pair_counts(),
            "M_max": float(reach.big_m[keep].max()) if keep.any() else 0.0,
            "M_mean": float(reach.big_m[with_binary].mean()) if with_binary.any() else 0.0,
        },
    )


def transitions(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The transitions ``k -> k+1`` with both ends in ``steps``, and the steps in none of them.

    Parameters
    ----------
    steps
        Steps (0-based), any order.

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


def add_segment_rows(
    model: MIQPModel, context: CollisionContext, prefix: str, isolated: bool = True
) -> EncodingReport:
    """The segment-safe rows: for every pair and transition ``k -> k+1`` one side holds at both ends.

    A side is a half-plane in the pairs' offset, which moves on a straight
    line within a step, so a side that holds at both ends holds all along:
    no corner is cut.  Per pair and transition a binary per possible side
    relaxes it at *both* ends, ``s_j(k) + M_j(k) xi_j >= c_j`` and
    ``s_j(k+1) + M_j(k+1) xi_j >= c_j`` (tight M of each end), and
    ``sum xi <= c - 1``; a side that always holds at both ends makes the
    transition safe (nothing written), one that cannot hold at an end is
    dropped, a row at an end where the side always holds is left out, a
    single side left is plain.  The ``segment`` encoding is this function;
    ``continuous_safety`` adds it beside any encoding's own rows.

    Parameters
    ----------
    model
        The model to add to.
    context
        The encoding's context (every pair of :attr:`CollisionContext.geometry`).
    prefix
        Names: binaries ``<prefix>_side``, rows ``<prefix>_separation`` and ``<prefix>_one_side``.
    isolated
        Separate the steps of ``context.steps`` that are in no transition
        pointwise (tight big-M, ``<prefix>_point``); False leaves them to
        the caller (whose own rows separate every step).

    Returns
    -------
    EncodingReport
        Binaries and rows added; ``transitions`` counts as :meth:`SideReach.pair_counts`.
    """
    if context.n_pairs == 0 or len(context.steps) == 0:
        return EncodingReport(0, 0, {"transitions": 0})
    k_start, k_end, alone = transitions(context.steps)
    rows_before = model.n_rows
    start, end = side_reach(model, context, k_start), side_reach(model, context, k_end)
    joint = start.both(end)  # the side must hold at both ends
    keep, count = joint.written, joint.written_count
    with_binary = keep & (count[..., None] > 1)
    xi = model.add_variables(f"{prefix}_side", int(with_binary.sum()), binary=True)
    binary_of = np.full(keep.shape, -1, dtype=np.int64)
    binary_of[np.nonzero(with_binary)] = xi
    for reach in (start, end):
        # a side that always holds at this end needs no row there
        write = cast(Entries, np.nonzero(keep & ~reach.always))
        binary, big_m = binary_of[write], reach.big_m[write]
        add_side_rows(model, f"{prefix}_separation", context, reach.steps, write, binary, big_m)
    add_one_side_rows(model, f"{prefix}_one_side", binary_of[np.nonzero(count > 1)])
    binaries = int(xi.size)
    details: dict[str, object] = {key.replace("pairs", "transitions"): v for key, v in joint.pair_counts().items()}
    details["M_max"] = float(max(start.big_m[keep].max(), end.big_m[keep].max())) if keep.any() else 0.0
    details["isolated_steps"] = int(len(alone))
    if isolated and len(alone):
        point = add_tight_big_m(model, context, side_reach(model, context, alone), f"{prefix}_point")
        binaries += point.binaries
    return EncodingReport(binaries, model.n_rows - rows_before, details)


@dataclass(frozen=True)
class PathBound:
    """The robot's cost through a position: ``J_robot >= free + weight_k |p_k - centre_k|^2`` at each step.

    Attributes
    ----------
    steps
        The steps (0-based, >= 1), shape ``(S,)``.
    weight
        ``q_k`` of every step, shape ``(S,)`` (0 when the path costs nothing).
    centre
        ``f_k``, where the cheapest path through step ``k`` puts the robot
        with no obstacle, shape ``(S, 2)``.
    free
        ``J_free``, the cheapest robot cost with no obstacle (the same at every step).
    """

    steps: np.ndarray
    weight: np.ndarray
    centre: np.ndarray
    free: float

    def radius(self, cap: float) -> np.ndarray:
        """How far from its centre the robot can be at each step when its cost is at most ``cap``.

        Parameters
        ----------
        cap
            A bound on the robot's cost (e.g. a known solution's whole cost).

        Returns
        -------
        numpy.ndarray
            ``sqrt((cap - free) / q_k)``, shape ``(S,)``; -1 where even the
            free path costs more, inf where ``q_k = 0``.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            r2 = np.where(self.weight > 0, (cap - self.free) / self.weight, np.inf)
        return np.where(r2 >= 0, np.sqrt(np.maximum(r2, 0.0)), -1.0)


def path_bound(
    start: np.ndarray, goal: np.ndarray, path_weight: float, goal_weight: float, horizon: int, steps: np.ndarray
) -> PathBound:
    """The lower bound of the robot's cost through ``p_k``, for the objective ``a sum |step|^2 + b |p_T - goal|^2``.

    From the start to ``p_k`` in ``k`` steps the path costs at least
    ``path_weight |p_k - p_0|^2 / k`` (Cauchy-Schwarz on its steps); from
    ``p_k`` on, ``T - 1 - k`` steps and the goal term at least
    ``path_weight c |p_k - goal|^2`` with ``c = beta / (1 + beta (T - 1 - k))``,
    ``beta = goal_weight / path_weight``.  Their sum is a quadratic in
    ``p_k``: ``J_free + q_k |p_k - f_k|^2``.  Bounds on the positions are
    ignored, so it is a valid lower bound of every path.

    Parameters
    ----------
    start, goal
        The robot's start and goal positions, shape ``(2,)``.
    path_weight, goal_weight
        The weights of the path term and of the goal term (``alpha_r`` and
        ``alpha_r alpha_re`` of the spec).
    horizon
        ``T``, the number of steps.
    steps
        The steps ``k`` (0-based, each >= 1).

    Returns
    -------
    PathBound
        ``q_k``, ``f_k`` and ``J_free``.
    """
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    step = np.asarray(steps, float)
    distance2 = float(np.sum((goal - start) ** 2))
    if path_weight <= 0:
        return PathBound(step, np.zeros_like(step), np.broadcast_to(start, step.shape + (2,)).copy(), 0.0)
    beta = goal_weight / path_weight
    a = 1.0 / step
    c = beta / (1.0 + beta * (horizon - 1 - step))
    centre = (a[:, None] * start + c[:, None] * goal) / (a + c)[:, None]
    free = goal_weight * distance2 / (1.0 + beta * (horizon - 1))
    return PathBound(step, path_weight * (a + c), centre, free)
