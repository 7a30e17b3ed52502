"""The spec's own models, written from its equations, for the verifier: no plugin is trusted to check itself.

``single_integrator`` (eq. robot_model1): state (x, y, theta), control
(ux, uy, utheta), ``q_{k+1} = q_k + tau u_k``.  ``double_integrator`` (eq.
robot_model2): state (x, y, vx, vy), control (ax, ay), position ``+= tau v +
tau^2/2 a``, velocity ``+= tau a``.  The obstacle model (eq. obs_dyn):
``o_{k+1} = o_k + tau s_k`` on (x, y, theta).

Bounds are the scene's (spec section 2), whatever a plugin declares:
:func:`scene_robot_bounds` puts ``robot.bounds`` on the position components,
``v_max`` on the velocity components and ``u_max`` on every control.

Public API
----------
:data:`SPEC_ROBOT_MODELS`, :func:`spec_robot_dynamics`, :func:`scene_robot_bounds`,
:class:`SpecSingleIntegrator`, :class:`SpecDoubleIntegrator`.
"""

from __future__ import annotations

import numpy as np

from modcore.dynamics import RobotDynamics, robot_position_bounds
from modcore.scene import RobotSpec

__all__ = ["SPEC_ROBOT_MODELS", "SpecDoubleIntegrator", "SpecSingleIntegrator", "scene_robot_bounds",
           "spec_robot_dynamics"]


def scene_robot_bounds(dynamics: RobotDynamics, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The scene's bounds on the robot, laid on ``dynamics``' components: state lo, hi; control lo, hi.

    Parameters
    ----------
    dynamics
        The model whose ``position_indices`` and ``velocity_indices`` say
        which state components the scene's box and ``v_max`` bound.
    robot
        The scene's robot.

    Returns
    -------
    tuple of numpy.ndarray
        ``(state_lo, state_hi, control_lo, control_hi)``; unbounded is ``-inf``/``inf``.
    """
    state_lo = np.full(dynamics.state_dim, -np.inf)
    state_hi = np.full(dynamics.state_dim, np.inf)
    lo, hi = robot_position_bounds(robot)
    state_lo[list(dynamics.position_indices)] = lo
    state_hi[list(dynamics.position_indices)] = hi
    velocity = list(dynamics.velocity_indices)
    if velocity and robot.v_max is not None:
        state_lo[velocity] = -robot.v_max
        state_hi[velocity] = robot.v_max
    return state_lo, state_hi, np.full(dynamics.control_dim, -robot.u_max), np.full(dynamics.control_dim, robot.u_max)


class SpecSingleIntegrator(RobotDynamics):
    """Eq. robot_model1: ``q_{k+1} = q_k + tau u_k`` on (x, y, theta)."""

    name = "single_integrator"
    state_names = ("x", "y", "theta")
    control_names = ("ux", "uy", "utheta")
    pose_indices = (0, 1, 2)
    spec_model = "single_integrator"

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """``A = I``, ``B = tau I``."""
        return np.eye(3), tau * np.eye(3)

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        """The scene's box on (x, y); theta free."""
        return scene_robot_bounds(self, robot)[:2]

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        """``|u| <= u_max`` per component."""
        return scene_robot_bounds(self, robot)[2:]


class SpecDoubleIntegrator(RobotDynamics):
    """Eq. robot_model2: ``p += tau v + tau^2/2 a``, ``v += tau a`` on (x, y, vx, vy)."""

    name = "double_integrator"
    state_names = ("x", "y", "vx", "vy")
    control_names = ("ax", "ay")
    pose_indices = (0, 1)
    velocity_indices = (2, 3)
    spec_model = "double_integrator"

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """The exact step of ``dp/dt = v``, ``dv/dt = a`` with ``a`` held."""
        a = np.eye(4)
        a[0, 2] = a[1, 3] = tau
        b = np.array([[tau**2 / 2, 0.0], [0.0, tau**2 / 2], [tau, 0.0], [0.0, tau]])
        return a, b

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        """The scene's box on (x, y), ``|v| <= v_max`` when given."""
        return scene_robot_bounds(self, robot)[:2]

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        """``|a| <= u_max`` per component."""
        return scene_robot_bounds(self, robot)[2:]


SPEC_ROBOT_MODELS: dict[str, type[RobotDynamics]] = {
    "single_integrator": SpecSingleIntegrator,
    "double_integrator": SpecDoubleIntegrator,
}
"""The spec's robot models by name."""


def spec_robot_dynamics(model: str) -> RobotDynamics | None:
    """The spec's own model of that name, or None for a model the spec does not define.

    Parameters
    ----------
    model
        A scene's ``robot.model``.

    Returns
    -------
    RobotDynamics or None
        A fresh instance.
    """
    cls = SPEC_ROBOT_MODELS.get(model)
    return cls() if cls is not None else None
