"""The paper's first robot model (eq. robot_model1): the pose driven by velocity."""

from __future__ import annotations

import numpy as np

from modcore.dynamics import RobotDynamics, robot_position_bounds
from modcore.plugin import hookimpl
from modcore.scene import RobotSpec

INF = np.inf


class SingleIntegrator(RobotDynamics):
    """``q_{k+1} = q_k + tau u_k`` on the pose (x, y, theta); ``|u| <= u_max`` per component."""

    name = "single_integrator"
    description = "pose (x, y, theta) driven by velocity (eq. robot_model1)"
    state_names = ("x", "y", "theta")
    control_names = ("ux", "uy", "utheta")
    pose_indices = (0, 1, 2)
    spec_model = "single_integrator"

    def continuous_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``dq/dt = u``."""
        return np.zeros((3, 3)), np.eye(3)

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(3), tau * np.eye(3)

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = robot_position_bounds(robot)
        return np.array(lo + [-INF]), np.array(hi + [INF])

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        return np.full(3, -robot.u_max), np.full(3, robot.u_max)


@hookimpl
def modcore_register_dynamics(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the single integrator."""
    registry.add_dynamics(SingleIntegrator)
