"""Discrete linear dynamics ``x_{k+1} = A x_k + B u_k`` for robots and obstacles.

A dynamics plugin subclasses :class:`LinearDynamics` and says which state
components are the pose (the path term of ``J_r``), the position (the goal
term and the collision constraints) and the velocity (bounded by the scene's
``v_max``), and which bounds a scene puts on states and controls.  The model
builder and the verifier use nothing else.

It also declares the continuous-time model its steps discretise,
``dx/dt = Ac x + Bc u`` (:meth:`LinearDynamics.continuous_matrices`), and how
(``discretisation``: the exact zero-order hold by default), so that the
conformance suite can integrate that model itself and compare.

:func:`robot_position_bounds` reads the scene's box on the robot's position,
for robot models' :meth:`RobotDynamics.state_bounds`.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from modcore.scene import ObstacleSpec, RobotSpec

INF = np.inf

ZERO_ORDER_HOLD = "zoh"
"""Exact discretisation with ``u`` held over the step: ``A = e^(Ac tau)``, ``B = int_0^tau e^(Ac s) ds Bc``."""
FORWARD_EULER = "euler"
"""First-order discretisation: ``A = I + tau Ac``, ``B = tau Bc`` (not exact unless ``Ac^2 = 0`` and ``Ac Bc = 0``)."""
DISCRETISATIONS = (ZERO_ORDER_HOLD, FORWARD_EULER)
"""The discretisations a model may declare."""
EXACT_DISCRETISATIONS = (ZERO_ORDER_HOLD,)
"""Discretisations whose steps compose: two steps of ``tau/2`` with the same control are one of ``tau``."""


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
    velocity_indices
        The state components that are velocities of the position (the
        ones the continuous model integrates into it), bounded by the
        scene's ``v_max``; empty for a model without velocity states.
    discretisation
        How ``matrices(tau)`` discretises :meth:`continuous_matrices`:
        ``"zoh"`` (exact, zero-order hold; the default) or ``"euler"``.
    spec_model
        The model of the spec (``single_integrator``, ``double_integrator``,
        ``obstacle``) this class implements, if any; the conformance suite
        then compares its matrices with the spec's.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    state_names: ClassVar[tuple[str, ...]]
    control_names: ClassVar[tuple[str, ...]]
    pose_indices: ClassVar[tuple[int, ...]]
    position_indices: ClassVar[tuple[int, int]] = (0, 1)
    velocity_indices: ClassVar[tuple[int, ...]] = ()
    discretisation: ClassVar[str] = ZERO_ORDER_HOLD
    spec_model: ClassVar[str | None] = None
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

    def continuous_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Ac, Bc)`` of the continuous model ``dx/dt = Ac x + Bc u`` that ``matrices`` discretises.

        Override it: the conformance suite integrates this model finely and
        compares the result with ``matrices(tau)`` (``discretisation`` says
        which discretisation to expect).
        """
        raise NotImplementedError(
            f"{type(self).__name__} declares no continuous model: define continuous_matrices() -> (Ac, Bc) "
            "for dx/dt = Ac x + Bc u (u held over a step), and set `discretisation` if it is not the exact "
            "zero-order hold"
        )

    def step(self, state: np.ndarray, control: np.ndarray, tau: float) -> np.ndarray:
        """One step of the model: ``A x + B u``."""
        a, b = self.matrices(tau)
        return a @ np.asarray(state, float) + b @ np.asarray(control, float)


def robot_position_bounds(robot: RobotSpec) -> tuple[list[float], list[float]]:
    """The box the scene puts on the robot's position, as ``([x_lo, y_lo], [x_hi, y_hi])``.

    Parameters
    ----------
    robot
        The scene's robot; an axis missing from ``robot.bounds`` is unbounded.

    Returns
    -------
    tuple of list of float
        Lower and upper bounds of ``x`` and ``y`` (``-inf``/``inf`` where unbounded).
    """
    bounds = robot.bounds or {}
    lo = [bounds.get(axis, (-INF, INF))[0] for axis in ("x", "y")]
    hi = [bounds.get(axis, (-INF, INF))[1] for axis in ("x", "y")]
    return lo, hi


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
    """Dynamics of a movable obstacle: bounds come from its ObstacleSpec.

    The verifier and the result file hold every obstacle to the spec's
    eq. obs_dyn on ``(x, y, theta)`` (``spec_model = "obstacle"``); the planner
    uses the model its config's ``obstacle_model`` names.
    """

    spec_model: ClassVar[str | None] = "obstacle"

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
"""Name of the built-in obstacle model (eq. obs_dyn), the default of the config key ``obstacle_model``."""
