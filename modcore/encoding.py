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
    """

    scene: Scene
    robot_position: np.ndarray
    obstacle_position: np.ndarray
    separation: np.ndarray
    steps: np.ndarray
    costs: CostView | None = None

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles."""
        return int(self.obstacle_position.shape[0])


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
    """

    description: ClassVar[str] = ""
    requires: ClassVar[frozenset[str]] = frozenset({"binary"})
    exact: ClassVar[bool] = True
    requires_modules: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def kind(cls) -> str:
        return "encoding"

    @abc.abstractmethod
    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        """Add the separation constraints of ``context`` to ``model``."""
