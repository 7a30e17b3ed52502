"""Discrete linear dynamics ``x_{k+1} = A x_k + B u_k`` for robots and obstacles.

A dynamics plugin subclasses :class:`LinearDynamics` and says which state
components are the pose (the path term of ``J_r``) and the position (the goal
term and the collision constraints), and which bounds a scene puts on states
and controls.  The model builder and the verifier use nothing else.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from modcore.scene import ObstacleSpec, RobotSpec

INF = np.inf


class LinearDynamics(abc.ABC):
    """A discrete linear model with box bounds, described as data.

    Class attributes
    ----------------
    name
        The key a scene uses (``robot.model``).
    state_names, control_names
        Labels of the state and control components, in order.
    pose_indices
        State components in the path term ``|p_{k+1} - p_k|^2``.
    position_indices
        The (x, y) state components: goal term and collision constraints.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    state_names: ClassVar[tuple[str, ...]]
    control_names: ClassVar[tuple[str, ...]]
    pose_indices: ClassVar[tuple[int, ...]]
    position_indices: ClassVar[tuple[int, int]] = (0, 1)
    requires_modules: ClassVar[tuple[str, ...]] = ()

    @property
    def state_dim(self) -> int:
        """Number of state components."""
        return len(self.state_names)

    @property
    def control_dim(self) -> int:
        """Number of control components."""
        return len(self.control_names)

    @abc.abstractmethod
    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """The matrices ``(A, B)`` of one step of ``tau`` seconds."""

    def step(self, state: np.ndarray, control: np.ndarray, tau: float) -> np.ndarray:
        """One step of the model: ``A x + B u``."""
        a, b = self.matrices(tau)
        return a @ np.asarray(state, float) + b @ np.asarray(control, float)


class RobotDynamics(LinearDynamics):
    """Dynamics of the robot: bounds and start state come from the scene's robot."""

    @abc.abstractmethod
    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds on every state component at every step."""

    @abc.abstractmethod
    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds on every control component."""

    def initial_state(self, robot: RobotSpec) -> np.ndarray:
        """State at step 1: ``robot.start_state`` or the start position with the rest 0."""
        if robot.start_state is not None:
            state = np.asarray(robot.start_state, float)
            if state.shape != (self.state_dim,):
                from modcore.errors import SceneError

                raise SceneError(
                    f"must have {self.state_dim} components ({', '.join(self.state_names)}) for model {self.name!r}",
                    key="robot.start_state",
                )
            return state
        state = np.zeros(self.state_dim)
        state[list(self.position_indices)] = robot.start
        return state


class ObstacleDynamics(LinearDynamics):
    """Dynamics of a movable obstacle: bounds come from its ObstacleSpec."""

    @abc.abstractmethod
    def state_bounds(self, obstacle: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds on the obstacle's state (its ``bounds`` box)."""

    @abc.abstractmethod
    def control_bounds(self, obstacle: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds on the obstacle's velocity (``s_max``/``s_bounds``)."""

    def initial_state(self, obstacle: ObstacleSpec) -> np.ndarray:
        """State at step 1 (x, y, theta)."""
        return np.asarray(obstacle.start_state, float)


OBSTACLE_MODEL = "obstacle"
"""Name of the dynamics plugin used for every obstacle."""
