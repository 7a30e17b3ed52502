"""Boxes implied by an objective cap: where a solution costing at most ``J_cap`` can be.

With an incumbent of cost ``J_cap`` (a sliced answer, a warm start, a user's
bound), every better solution is confined far more than by the dynamics:

- the robot at step ``k`` (``j = k - 1`` steps from the start ``s``) has paid
  at least ``alpha_r |p - s|^2 / j`` to get there (Cauchy-Schwarz on its
  steps) and will pay at least ``alpha_r b |g - p|^2`` to finish, with
  ``b = alpha_re / (1 + alpha_re (T - k))`` (the cheapest way from ``p`` to the
  goal term in ``T - k`` steps).  Their sum is ``alpha_r (a + b) |p - c|^2 +
  alpha_r (ab / (a + b)) |s - g|^2`` with ``a = 1 / j`` and ``c`` the weighted
  mean of ``s`` and ``g``: ``p`` lies in a disk about ``c``
  (:func:`modcore.encodings.path_bound`, the bound ``hull``'s cost cuts use too);
- obstacle ``i`` displaced by ``d`` after ``j`` steps has paid at least
  ``alpha_o w_i |d|^2 / (j tau)``, and each of its velocities ``alpha_o w_i
  tau |v|^2``, out of what the robot leaves: ``J_cap`` minus the free path's
  cost (the robot's cheapest trajectory ignoring obstacles);
- each robot step ``|p_{k+1} - p_k|`` costs ``alpha_r |step|^2``.

These are valid bounds for every solution with ``J <= J_cap`` (the cap's own
solution included: the cap is widened by a relative 1e-6), so the problem
keeps its optimum while big-M constants shrink and far pairs drop out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modcore.encodings import PathBound, path_bound
from modcore.scene import Scene

CAP_SLACK = 1e-6
"""Relative widening of the cap so the incumbent that set it stays strictly inside."""


@dataclass(frozen=True)
class CapBounds:
    """Bounds implied by ``J <= cap``; ``inf`` where a weight is zero and nothing follows."""

    cap: float
    robot_center: np.ndarray  # (T, 2) centre of each step's disk
    robot_radius: np.ndarray  # (T,)  its radius (-1 where no solution fits under the cap)
    robot_step: float  # bound on every |p_{k+1} - p_k| component
    obstacle_displacement: np.ndarray  # (n, T) bound on |o_k - o_1| per component
    obstacle_speed: np.ndarray  # (n,) bound on |v| per component

    @property
    def feasible(self) -> bool:
        """False when even the free path costs more than the cap."""
        return bool((self.robot_radius >= 0).all())


def _scene_path_bound(scene: Scene) -> PathBound:
    """The robot's cost bound through each step ``1 .. T-1`` of ``scene`` (:func:`modcore.encodings.path_bound`)."""
    w = scene.weights
    start, goal = np.asarray(scene.robot.start, float), np.asarray(scene.robot.goal, float)
    return path_bound(start, goal, w.alpha_r, w.alpha_r * w.alpha_re, scene.horizon, np.arange(1, scene.horizon))


def free_path_cost(scene: Scene) -> float:
    """The robot's cheapest cost ignoring obstacles: ``alpha_r alpha_re D^2 / (1 + alpha_re (T - 1))``."""
    return _scene_path_bound(scene).free


def cap_bounds(scene: Scene, cap: float) -> CapBounds:
    """What ``J <= cap`` implies for the robot's positions and steps and the obstacles' motion."""
    w, T, tau = scene.weights, scene.horizon, scene.tau
    cap = float(cap) * (1.0 + CAP_SLACK) + CAP_SLACK
    start = np.asarray(scene.robot.start, float)
    n = len(scene.obstacles)

    path = _scene_path_bound(scene)
    center = np.tile(start, (T, 1))
    radius = np.zeros(T)
    center[1:] = path.centre
    radius[1:] = path.radius(cap)
    robot_step = float(np.sqrt(cap / w.alpha_r)) if w.alpha_r > 0 else np.inf

    budget = max(cap - path.free, 0.0) + CAP_SLACK
    weight = np.array([o.weight for o in scene.obstacles], float) * w.alpha_o
    with np.errstate(divide="ignore"):
        per_weight = np.where(weight > 0, budget / np.where(weight > 0, weight, 1.0), np.inf)
    steps = np.arange(T, dtype=float)  # j = k - 1
    with np.errstate(invalid="ignore"):
        displacement = np.where(
            np.isinf(per_weight)[:, None], np.inf, np.sqrt(per_weight[:, None] * steps[None, :] * tau)
        )
    speed = np.sqrt(per_weight / tau)
    return CapBounds(cap, center, radius, robot_step, displacement.reshape(n, T), speed)


def _intersect(lo: np.ndarray, hi: np.ndarray, cap_lo: np.ndarray, cap_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi] ∩ [cap_lo, cap_hi]``; where that is empty the box is kept as it was."""
    new_lo, new_hi = np.maximum(lo, cap_lo), np.minimum(hi, cap_hi)
    empty = new_lo > new_hi
    return np.where(empty, lo, new_lo), np.where(empty, hi, new_hi)


def shrink_robot_boxes(
    lo: np.ndarray, hi: np.ndarray, bounds: CapBounds, position: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """The robot's per-step state boxes ``(T, nx)`` cut to each step's disk (its bounding box)."""
    lo, hi = lo.copy(), hi.copy()
    cols = list(position)
    radius = np.where(bounds.robot_radius < 0, np.inf, bounds.robot_radius)[:, None]
    lo[:, cols], hi[:, cols] = _intersect(lo[:, cols], hi[:, cols], bounds.robot_center - radius, bounds.robot_center + radius)
    return lo, hi


def shrink_obstacle_boxes(
    lo: np.ndarray, hi: np.ndarray, start: np.ndarray, bounds: CapBounds
) -> tuple[np.ndarray, np.ndarray]:
    """Obstacle state boxes ``(n, T, 3)`` cut to ``|o_k - o_1| <= d_k`` per component."""
    d = bounds.obstacle_displacement[:, :, None]
    return _intersect(lo, hi, start[:, None, :] - d, start[:, None, :] + d)


def shrink_speeds(lo: np.ndarray, hi: np.ndarray, bounds: CapBounds) -> tuple[np.ndarray, np.ndarray]:
    """Obstacle velocity bounds ``(n, 3)`` cut to what the cap can pay for."""
    v = bounds.obstacle_speed[:, None]
    return _intersect(lo, hi, -v, v)
