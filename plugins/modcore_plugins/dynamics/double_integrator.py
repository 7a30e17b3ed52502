"""The paper's second robot model (eq. robot_model2): position and velocity driven by acceleration."""

from __future__ import annotations

import numpy as np

from modcore.dynamics import RobotDynamics, robot_position_bounds
from modcore.plugin import hookimpl
from modcore.scene import RobotSpec

INF = np.inf


class DoubleIntegrator(RobotDynamics):
    """Position and velocity driven by acceleration (eq. robot_model2, after van den Berg et al.).

    ``|a| <= u_max`` per component; ``|v| <= v_max`` when the scene gives it.
    """

    name = "double_integrator"
    description = "position and velocity (x, y, vx, vy) driven by acceleration (eq. robot_model2)"
    state_names = ("x", "y", "vx", "vy")
    control_names = ("ax", "ay")
    pose_indices = (0, 1)
    velocity_indices = (2, 3)
    spec_model = "double_integrator"

    def continuous_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``dp/dt = v``, ``dv/dt = a``."""
        ac = np.zeros((4, 4))
        ac[0, 2] = ac[1, 3] = 1.0
        bc = np.zeros((4, 2))
        bc[2, 0] = bc[3, 1] = 1.0
        return ac, bc

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        a = np.eye(4)
        a[0, 2] = a[1, 3] = tau
        b = np.array([[tau**2 / 2, 0.0], [0.0, tau**2 / 2], [tau, 0.0], [0.0, tau]])
        return a, b

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = robot_position_bounds(robot)
        v = INF if robot.v_max is None else robot.v_max
        return np.array(lo + [-v, -v]), np.array(hi + [v, v])

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        return np.full(2, -robot.u_max), np.full(2, robot.u_max)


@hookimpl
def modcore_register_dynamics(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the double integrator."""
    registry.add_dynamics(DoubleIntegrator)
