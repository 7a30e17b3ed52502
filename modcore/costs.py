"""The MOD objective recomputed from trajectory arrays (spec section 1).

Used for every reported cost, so that any reader can check a result file with
nothing but its arrays and the scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from modcore.scene import Scene


@dataclass(frozen=True)
class Costs:
    """``J_r``, ``J_o`` and ``J = alpha_r J_r + alpha_o J_o``."""

    J_r: float
    J_o: float
    objective: float


@dataclass(frozen=True)
class StepCosts:
    """The objective split by transition: ``path[k]`` and ``obstacle[k]`` for step k -> k+1.

    ``path`` is ``|p_{k+1} - p_k|^2``, ``obstacle`` is ``sum_i w_i tau |s^i_k|^2``
    and ``goal`` is ``|pos_T - goal|^2``, all unweighted by the alphas.
    """

    path: np.ndarray
    obstacle: np.ndarray
    goal: float

    def totals(self, scene: Scene, transitions: slice = slice(None), with_goal: bool = True) -> Costs:
        """Costs of a range of transitions (and the goal term, when asked)."""
        J_r = float(np.sum(self.path[transitions])) + (scene.weights.alpha_re * self.goal if with_goal else 0.0)
        J_o = float(np.sum(self.obstacle[transitions]))
        return Costs(J_r, J_o, scene.weights.alpha_r * J_r + scene.weights.alpha_o * J_o)


def step_costs(
    scene: Scene,
    robot: np.ndarray,
    obstacles: np.ndarray,
    pose_indices: Sequence[int],
    position_indices: Sequence[int] = (0, 1),
) -> StepCosts:
    """Per-transition costs of robot states ``(T, nx)`` and obstacle states ``(n, T, 3)``."""
    robot = np.asarray(robot, float)
    pose = robot[:, list(pose_indices)]
    path = np.sum(np.diff(pose, axis=0) ** 2, axis=1)
    final = robot[-1, list(position_indices)]
    goal = float(np.sum((final - np.asarray(scene.robot.goal, float)) ** 2))
    obstacle = np.zeros(len(path))
    if len(scene.obstacles):
        weights = np.array([o.weight for o in scene.obstacles], float)
        squared = np.sum(np.diff(np.asarray(obstacles, float), axis=1) ** 2, axis=2) / scene.tau  # (n, T-1)
        obstacle = weights @ squared
    return StepCosts(path, obstacle, goal)


def compute_costs(
    scene: Scene,
    robot: np.ndarray,
    obstacles: np.ndarray,
    pose_indices: Sequence[int],
    position_indices: Sequence[int] = (0, 1),
) -> Costs:
    """Costs of robot states ``(T, nx)`` and obstacle states ``(n, T, 3)``.

    ``J_r = sum |p_{k+1} - p_k|^2 + alpha_re |pos_T - goal|^2`` over the pose
    components, ``J_o = sum_i w_i sum_k tau |s_k|^2`` with ``s_k = (o_{k+1} - o_k) / tau``.
    """
    return step_costs(scene, robot, obstacles, pose_indices, position_indices).totals(scene)
