"""The paper's obstacle model (eq. obs_dyn): a movable obstacle's pose driven by velocity."""

from __future__ import annotations

import numpy as np

from modcore.dynamics import OBSTACLE_MODEL, ObstacleDynamics
from modcore.plugin import hookimpl
from modcore.scene import AXES, ObstacleSpec

INF = np.inf


class ObstacleModel(ObstacleDynamics):
    """``o_{k+1} = o_k + tau s_k`` on (x, y, theta), with the obstacle's own boxes."""

    name = OBSTACLE_MODEL
    description = "movable obstacle (x, y, theta) driven by velocity (eq. obs_dyn)"
    state_names = AXES
    control_names = ("sx", "sy", "stheta")
    pose_indices = (0, 1, 2)
    spec_model = OBSTACLE_MODEL

    def continuous_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``do/dt = s``."""
        return np.zeros((3, 3)), np.eye(3)

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(3), tau * np.eye(3)

    def state_bounds(self, obstacle: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([obstacle.bounds.get(axis, (-INF, INF))[0] for axis in AXES])
        hi = np.array([obstacle.bounds.get(axis, (-INF, INF))[1] for axis in AXES])
        return lo, hi

    def control_bounds(self, obstacle: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
        bounds = [obstacle.velocity_bound(axis) for axis in AXES]
        return np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])


@hookimpl
def modcore_register_dynamics(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the obstacle model."""
    registry.add_dynamics(ObstacleModel)
