"""The paper's robot models (eqs. robot_model1, robot_model2) and the obstacle model (eq. obs_dyn)."""

from __future__ import annotations

import numpy as np

from modcore.dynamics import OBSTACLE_MODEL, ObstacleDynamics, RobotDynamics
from modcore.plugin import hookimpl
from modcore.scene import AXES, ObstacleSpec, RobotSpec

INF = np.inf


def _robot_position_bounds(robot: RobotSpec) -> tuple[list[float], list[float]]:
    bounds = robot.bounds or {}
    lo = [bounds.get(axis, (-INF, INF))[0] for axis in ("x", "y")]
    hi = [bounds.get(axis, (-INF, INF))[1] for axis in ("x", "y")]
    return lo, hi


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
        lo, hi = _robot_position_bounds(robot)
        return np.array(lo + [-INF]), np.array(hi + [INF])

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        return np.full(3, -robot.u_max), np.full(3, robot.u_max)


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
        lo, hi = _robot_position_bounds(robot)
        v = INF if robot.v_max is None else robot.v_max
        return np.array(lo + [-v, -v]), np.array(hi + [v, v])

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        return np.full(2, -robot.u_max), np.full(2, robot.u_max)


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
    """Register the two robot models and the obstacle model."""
    registry.add_dynamics(SingleIntegrator)
    registry.add_dynamics(DoubleIntegrator)
    registry.add_dynamics(ObstacleModel)
