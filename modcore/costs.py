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
    robot = np.asarray(robot, float)
    pose = robot[:, list(pose_indices)]
    path = float(np.sum(np.diff(pose, axis=0) ** 2))
    final = robot[-1, list(position_indices)]
    goal_term = float(np.sum((final - np.asarray(scene.robot.goal, float)) ** 2))
    J_r = path + scene.weights.alpha_re * goal_term
    J_o = 0.0
    if len(scene.obstacles):
        obstacles = np.asarray(obstacles, float)
        weights = np.array([o.weight for o in scene.obstacles], float)
        per_obstacle = np.sum(np.diff(obstacles, axis=1) ** 2, axis=(1, 2)) / scene.tau
        J_o = float(weights @ per_obstacle)
    return Costs(J_r, J_o, scene.weights.alpha_r * J_r + scene.weights.alpha_o * J_o)
