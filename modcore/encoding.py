"""The collision-encoding interface: how ``max(|dx|, |dy|) >= r_robot + r_i`` enters the model.

An encoding adds variables and rows to a :class:`~modcore.model.MIQPModel`
through a :class:`CollisionContext` that gives it the variable indices of the
robot and obstacle positions; it knows nothing of solvers.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from modcore.model import MIQPModel
from modcore.options import Configurable
from modcore.scene import Scene


@dataclass(frozen=True)
class CostView:
    """Where the objective's pieces are, for encodings whose cuts bound the cost (e.g. ``hull``).

    With ``term(j)`` the objective's own term of variable ``j``
    (:meth:`MIQPModel.objective_terms`), every solution satisfies

    - ``sum term(robot_parts) + robot_constant >= path_weight * sum_k |p_{k+1} - p_k|^2
      + goal_weight * |p_T - goal|^2`` (positions only);
    - for obstacle ``i``, ``sum term(obstacle_parts[i]) >= displacement_weight[i] * |o_k - o_0|^2 / k``
      after ``k`` steps (Cauchy-Schwarz on its velocities).

    ``displacement_weight`` is None when the obstacle dynamics do not move
    the position by a fixed multiple of a velocity (no such bound is known).
    ``robot_step_bound`` (2,) and ``obstacle_step_bound`` (n, 2) bound how far
    the robot and each obstacle can move along x and y in one step (inf when
    unbounded).
    """

    robot_parts: np.ndarray
    robot_constant: float
    path_weight: float
    goal_weight: float
    goal: np.ndarray
    robot_start: np.ndarray  # (2,)
    obstacle_parts: np.ndarray  # (n, m)
    obstacle_start: np.ndarray  # (n, 2)
    displacement_weight: np.ndarray | None  # (n,)
    robot_step_bound: np.ndarray | None = None  # (2,)
    obstacle_step_bound: np.ndarray | None = None  # (n, 2)


SHAPES = ("square", "rectangle", "polygon")
"""Obstacle shapes an encoding may declare it takes (:attr:`CollisionEncoding.shapes`)."""


@dataclass(frozen=True)
class SeparationPairs:
    """Every pair of bodies to keep apart and its sides: ``n_j . (p_first - p_second) >= c_j`` for some side ``j``.

    The first ``n_robot`` pairs are the robot against obstacle ``i = 0..n-1``
    (in scene order); the others, with ``obstacle_contacts``, obstacle
    against obstacle.  ``K`` is the most sides any pair has; a pair with
    fewer has ``present`` False on the rest.  A square or rectangle pair has
    the four axis sides in the toolkit's order (right of, left of, above,
    below), so a scene of squares gives exactly the paper's rows.

    Attributes
    ----------
    first, second
        Indices of the two bodies' (x, y) at every step, shape ``(P, T, 2)``.
    normals
        Unit outward normals of the sides, ``(P, K, 2)``.
    offsets
        ``c_j`` of the sides, ``(P, K)`` (0 where absent).
    present
        Which sides exist, ``(P, K)``.
    labels
        A name per pair: the obstacle's, or ``"a|b"`` for a contact.
    n_robot
        How many pairs are robot-obstacle pairs (the first ones).
    """

    first: np.ndarray
    second: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    present: np.ndarray
    labels: tuple[str, ...]
    n_robot: int

    @property
    def n_pairs(self) -> int:
        """``P``, the number of pairs."""
        return int(self.first.shape[0])

    @property
    def n_sides(self) -> int:
        """``K``, the most sides of any pair."""
        return int(self.normals.shape[1])

    @property
    def axis_aligned(self) -> bool:
        """True when every pair has the four axis sides of the paper (squares and rectangles)."""
        return bool(self.n_sides == 4 and self.present.all() and np.array_equal(
            self.normals, np.broadcast_to(AXIS_NORMALS, self.normals.shape)))

    @classmethod
    def squares(cls, robot_position: np.ndarray, obstacle_position: np.ndarray, separation: np.ndarray,
                labels: tuple[str, ...] | None = None) -> "SeparationPairs":
        """The paper's pairs: the robot against every obstacle's square of ``R_i = separation[i]``."""
        n = int(obstacle_position.shape[0])
        separation = np.asarray(separation, float)
        return cls(
            first=np.broadcast_to(robot_position[None], obstacle_position.shape),
            second=obstacle_position,
            normals=np.broadcast_to(AXIS_NORMALS, (n, 4, 2)).copy(),
            offsets=np.repeat(separation[:, None], 4, axis=1),
            present=np.ones((n, 4), bool),
            labels=labels if labels is not None else tuple(str(i) for i in range(n)),
            n_robot=n,
        )


AXIS_NORMALS = np.array([(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)])
"""Normals of the four axis sides (right of, left of, above, below)."""


def scene_pairs(scene: Scene, robot_position: np.ndarray, obstacle_position: np.ndarray) -> SeparationPairs:
    """The pairs of a scene: the robot against every obstacle's shape, then the contact pairs (:meth:`Scene.contact_pairs`).

    Parameters
    ----------
    scene
        The scene.
    robot_position
        ``(T, 2)`` indices of the robot's position.
    obstacle_position
        ``(n, T, 2)`` indices of the obstacles' positions.

    Returns
    -------
    SeparationPairs
        Padded to the most sides of any pair.
    """
    sides = [scene.separation_sides(o) for o in scene.obstacles]
    first = [np.asarray(robot_position)] * len(sides)
    second = [obstacle_position[i] for i in range(len(sides))]
    labels = [o.name for o in scene.obstacles]
    for a, b in scene.contact_pairs():
        sides.append(scene.contact_sides(a, b))
        first.append(obstacle_position[a])
        second.append(obstacle_position[b])
        labels.append(f"{scene.obstacles[a].name}|{scene.obstacles[b].name}")
    count = len(sides)
    width = max([4] + [len(offsets) for _, offsets in sides])
    normals = np.zeros((count, width, 2))
    offsets = np.zeros((count, width))
    present = np.zeros((count, width), bool)
    for p, (n, c) in enumerate(sides):
        normals[p, : len(c)], offsets[p, : len(c)], present[p, : len(c)] = n, c, True
    T = robot_position.shape[0]
    return SeparationPairs(
        first=np.stack(first) if count else np.zeros((0, T, 2), np.int64),
        second=np.stack(second) if count else np.zeros((0, T, 2), np.int64),
        normals=normals,
        offsets=offsets,
        present=present,
        labels=tuple(labels),
        n_robot=len(scene.obstacles),
    )


@dataclass(frozen=True)
class CollisionContext:
    """What an encoding may read: the scene and the indices of the position variables.

    Attributes
    ----------
    robot_position
        Indices of the robot's (x, y) at every step, shape ``(T, 2)``.
    obstacle_position
        Indices of every obstacle's (x, y) at every step, shape ``(n_obstacles, T, 2)``.
    separation
        ``r_robot + r_i`` for every obstacle, shape ``(n_obstacles,)``.
    steps
        Which steps (0-based) need separation; all ``T`` by default.
    costs
        Where the objective's pieces are (:class:`CostView`); None when the
        model's builder does not say.
    pairs
        Every pair to keep apart and its sides (:class:`SeparationPairs`):
        shapes and, with ``obstacle_contacts``, obstacle pairs.  None: the
        paper's squares of ``separation`` (:attr:`geometry` builds them).
    """

    scene: Scene
    robot_position: np.ndarray
    obstacle_position: np.ndarray
    separation: np.ndarray
    steps: np.ndarray
    costs: CostView | None = None
    pairs: SeparationPairs | None = None

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles."""
        return int(self.obstacle_position.shape[0])

    @property
    def geometry(self) -> SeparationPairs:
        """The pairs to separate: :attr:`pairs`, or the robot against every obstacle's square."""
        if self.pairs is not None:
            return self.pairs
        return SeparationPairs.squares(self.robot_position, self.obstacle_position, self.separation)

    @property
    def n_pairs(self) -> int:
        """Number of pairs to separate (obstacles, plus contact pairs)."""
        return self.geometry.n_pairs


@dataclass
class EncodingReport:
    """What an encoding added: binary and row counts, and free-form figures (e.g. its M)."""

    binaries: int
    rows: int
    details: dict[str, object] = field(default_factory=dict)


class CollisionEncoding(Configurable, abc.ABC):
    """Base class of collision-encoding plugins.

    ``requires`` names the backend features the encoding's rows need
    (``"binary"``; ``"indicator"`` for indicator rows); the planner refuses a
    backend that lacks one.  ``exact`` is False for an encoding that changes
    the problem on purpose (e.g. a stricter, segment-safe separation): its
    optimum may lie above the step-only problem's, never below.

    ``shapes`` names the obstacle shapes (:data:`SHAPES`) it separates and
    ``contacts`` whether it separates the obstacle pairs of
    ``obstacle_contacts`` (:attr:`CollisionContext.geometry`); the planner
    refuses a scene with anything else (:func:`scene_refusal`).  The
    defaults are the paper's: squares only, no contacts.  ``segment_safe``
    says its rows already hold along every step, so ``continuous_safety``
    adds nothing to them.
    """

    description: ClassVar[str] = ""
    requires: ClassVar[frozenset[str]] = frozenset({"binary"})
    exact: ClassVar[bool] = True
    requires_modules: ClassVar[tuple[str, ...]] = ()
    shapes: ClassVar[frozenset[str]] = frozenset({"square"})
    contacts: ClassVar[bool] = False
    segment_safe: ClassVar[bool] = False

    @classmethod
    def kind(cls) -> str:
        return "encoding"

    @abc.abstractmethod
    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        """Add the separation constraints of ``context`` to ``model``."""


def scene_refusal(encoding: CollisionEncoding | type[CollisionEncoding], scene: Scene,
                  capable: list[str] | None = None) -> str | None:
    """Why ``encoding`` cannot take ``scene`` (an obstacle shape or contacts it does not declare), or None.

    Parameters
    ----------
    encoding
        The encoding or its class (its ``name``, ``shapes`` and ``contacts``).
    scene
        The scene.
    capable
        Names of the installed encodings to list as ones that can; None
        lists none.

    Returns
    -------
    str or None
        One line naming the obstacle and its shape (or the key), and the encodings that can.
    """
    def can(names: list[str] | None) -> str:
        return "" if names is None else f"; encodings that can: {', '.join(names) or 'none'}"

    for obstacle in scene.obstacles:
        if obstacle.shape not in encoding.shapes:
            return (f"encoding {encoding.name!r} cannot take obstacle {obstacle.name!r}, a {obstacle.shape} "
                    f"(it takes {', '.join(s for s in SHAPES if s in encoding.shapes)})"
                    + can(None if capable is None else [n for n in capable if n != encoding.name]))
    if scene.contact_pairs() and not encoding.contacts:
        return (f"encoding {encoding.name!r} cannot take obstacle_contacts = true (it separates the robot from "
                "obstacles only)" + can(None if capable is None else [n for n in capable if n != encoding.name]))
    return None
