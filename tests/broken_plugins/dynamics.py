"""Broken dynamics models: each runs and gives plausible steps, and each has one fault a real author makes.

Each class names in ``must_fail`` the check(s) of ``modcore.testing.checks_dynamics``
(or ``check_state_layout_declared`` of the common checks) that must catch it;
its docstring says what is wrong and why that check sees it.
"""

from __future__ import annotations

import numpy as np

from modcore.scene import AXES, ObstacleSpec, RobotSpec
from modcore.dynamics import robot_position_bounds as _robot_position_bounds
from modcore_plugins.dynamics.double_integrator import DoubleIntegrator
from modcore_plugins.dynamics.obstacle import ObstacleModel
from modcore_plugins.dynamics.single_integrator import SingleIntegrator

INF = np.inf


# ---- steps and discretisation --------------------------------------------------------------------


class StepMismatchDynamics(SingleIntegrator):
    """A single integrator whose ``step`` forgets ``tau`` (``x + u``).

    The model builder and the verifier use the matrices, so only a caller of
    ``step`` sees it: ``check_step_matches_matrices`` compares the two.
    """

    name = "broken_step_mismatch"
    description = "broken on purpose: step() ignores tau"
    must_fail = "check_step_matches_matrices"

    def step(self, state: np.ndarray, control: np.ndarray, tau: float) -> np.ndarray:
        return np.asarray(state, float) + np.asarray(control, float)


class TauSquaredDoubleIntegrator(DoubleIntegrator):
    """A double integrator with ``B`` on the position ``tau^2`` instead of ``tau^2/2`` (the 1/2 forgotten).

    Its steps overshoot the continuous model by ``tau^2/2 a``, so the RK4
    integration of its own ``dp/dt = v, dv/dt = a`` disagrees at every tau,
    and two half steps give ``3/4 tau^2`` where one step gives ``tau^2``.
    """

    name = "broken_tau_squared"
    description = "broken on purpose: double integrator with B = tau^2 on the position"
    must_fail = ("check_matches_continuous_model", "check_steps_compose")

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = super().matrices(tau)
        b[0, 0] = b[1, 1] = tau**2
        return a, b


class HalfTauDoubleIntegrator(DoubleIntegrator):
    """A double integrator with ``B`` on the position ``tau/2`` instead of ``tau^2/2`` (a power of tau lost).

    Right at ``tau = 1`` (where ``tau/2 = tau^2/2``), wrong at every other
    step length: the integration check compares at 0.1, 0.5, 1 and 2 s and
    composition adds ``tau^2`` that ``tau/2`` lacks.
    """

    name = "broken_half_tau"
    description = "broken on purpose: double integrator with B = tau/2 on the position"
    must_fail = ("check_matches_continuous_model", "check_steps_compose")

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = super().matrices(tau)
        b[0, 0] = b[1, 1] = tau / 2
        return a, b


class NoVelocityCouplingDoubleIntegrator(DoubleIntegrator):
    """A double integrator whose ``A`` misses the ``tau`` coupling of velocity into position (``A = I``).

    The position moves only by ``tau^2/2 a`` per step, never by the velocity
    it carries; the integrated model has ``tau`` in ``A[0, 2]``, and two half
    steps disagree with one whole.
    """

    name = "broken_no_velocity_coupling"
    description = "broken on purpose: double integrator with A = I"
    must_fail = ("check_matches_continuous_model", "check_steps_compose")

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        _, b = super().matrices(tau)
        return np.eye(4), b


class EulerAsExactDoubleIntegrator(DoubleIntegrator):
    """A double integrator stepped by forward Euler (``B`` on the position 0) while declaring the exact hold.

    ``A = I + tau Ac``, ``B = tau Bc`` is a fine first-order model if declared
    (``discretisation = "euler"``), but this one keeps the default ``"zoh"``:
    the integration with the control held gives ``tau^2/2`` where it has 0,
    and its steps do not compose.
    """

    name = "broken_euler_as_exact"
    description = "broken on purpose: Euler steps declared as the exact zero-order hold"
    must_fail = ("check_matches_continuous_model", "check_steps_compose")

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        ac, bc = self.continuous_matrices()
        return np.eye(4) + tau * ac, tau * bc


class DegreesThetaSingleIntegrator(SingleIntegrator):
    """A single integrator that takes the theta rate in degrees per second (``B[2, 2] = tau pi/180``).

    Linear in tau, so its steps compose; but its declared continuous model is
    ``dq/dt = u`` (radians), and the integration of it gives ``tau`` where the
    matrices have ``tau pi/180``.
    """

    name = "broken_theta_degrees"
    description = "broken on purpose: theta control in degrees per second"
    must_fail = "check_matches_continuous_model"

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = super().matrices(tau)
        b[2, 2] = tau * np.pi / 180
        return a, b


class CachedMatricesDoubleIntegrator(DoubleIntegrator):
    """A double integrator that caches its matrices on first use and returns them for every later tau.

    Stale state: one instance solving scenes of one tau is right, so the
    probe solve passes; asked for several step lengths it answers each with
    the first one's matrices, which the integration at 0.1, 0.5, 1 and 2 s sees.
    """

    name = "broken_cached_matrices"
    description = "broken on purpose: matrices cached across step lengths"
    must_fail = "check_matches_continuous_model"

    def __init__(self) -> None:
        self._cache: tuple[np.ndarray, np.ndarray] | None = None

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        if self._cache is None:
            self._cache = super().matrices(tau)
        return self._cache[0].copy(), self._cache[1].copy()


class UndeclaredVelocityDoubleIntegrator(DoubleIntegrator):
    """A third-party double integrator that declares no velocity components and so never bounds them by v_max.

    Its bounds are consistent with its declaration (velocity unbounded, as for
    "other" components), but its own continuous model integrates vx, vy into
    the position: ``velocity_indices`` must name them, and the integration
    check compares the two.
    """

    name = "broken_undeclared_velocity"
    description = "broken on purpose: velocities not declared, v_max never applied"
    velocity_indices = ()
    spec_model = None
    must_fail = "check_matches_continuous_model"

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = _robot_position_bounds(robot)
        return np.array(lo + [-INF, -INF]), np.array(hi + [INF, INF])


class TauTableDoubleIntegrator(DoubleIntegrator):
    """A double integrator whose matrices come from a table precomputed at the shipped scenes' steps (0.5 s, 1 s).

    Any other tau gets the table's fill value, NaN. Every shipped scene and
    the probe solve work; ``check_matrices_well_formed`` asks for 0.05 s.
    """

    name = "broken_tau_table"
    description = "broken on purpose: matrices only for tau = 0.5 and 1"
    must_fail = "check_matrices_well_formed"
    TABLE = {0.5: DoubleIntegrator().matrices(0.5), 1.0: DoubleIntegrator().matrices(1.0)}

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        if tau in self.TABLE:
            a, b = self.TABLE[tau]
            return a.copy(), b.copy()
        return np.full((4, 4), np.nan), np.full((4, 2), np.nan)


# ---- layout and the spec ---------------------------------------------------------------------------


class ThetaOutOfPathSingleIntegrator(SingleIntegrator):
    """A single integrator with theta dropped from the path term (``pose_indices = (0, 1)``).

    Everything else is the spec's, but the spec's ``J_r`` sums
    ``|q_{k+1} - q_k|^2`` over (x, y, theta): ``check_matches_spec_model``
    compares the pose with the spec's.
    """

    name = "broken_theta_out_of_path"
    description = "broken on purpose: single integrator whose path term skips theta"
    pose_indices = (0, 1)
    must_fail = "check_matches_spec_model"


class StalePositionDoubleIntegrator(DoubleIntegrator):
    """A double integrator with its state reordered to (vx, vy, x, y), ``position_indices`` left at (0, 1).

    Matrices, pose and velocity indices follow the new order; the position
    still names vx, vy, which is not part of the pose (2, 3):
    ``check_state_layout_declared`` refuses a position outside the pose.
    """

    name = "broken_stale_position"
    description = "broken on purpose: state reordered, position_indices not updated"
    state_names = ("vx", "vy", "x", "y")
    pose_indices = (2, 3)
    velocity_indices = (0, 1)
    must_fail = "check_state_layout_declared"
    ORDER = [2, 3, 0, 1]

    def continuous_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        ac, bc = super().continuous_matrices()
        return ac[np.ix_(self.ORDER, self.ORDER)], bc[self.ORDER]

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = super().matrices(tau)
        return a[np.ix_(self.ORDER, self.ORDER)], b[self.ORDER]


# ---- bounds ------------------------------------------------------------------------------------------


class IgnoresVMaxDoubleIntegrator(DoubleIntegrator):
    """A double integrator that never applies ``v_max`` (velocity always unbounded).

    ``check_bounds_follow_scene`` expects vx, vy at ``+-v_max`` on the
    robots that give one; on the probe scene the optimum cruises at v_max,
    so without it the solution runs faster than the scene allows.
    """

    name = "broken_ignores_v_max"
    description = "broken on purpose: double integrator without the v_max bound"
    must_fail = ("check_bounds_follow_scene", "check_solution_respects_bounds")

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = _robot_position_bounds(robot)
        return np.array(lo + [-INF, -INF]), np.array(hi + [INF, INF])


class SwappedLimitsDoubleIntegrator(DoubleIntegrator):
    """A double integrator that bounds the velocity by ``u_max`` and the acceleration by ``v_max`` (swapped).

    On the probe (u_max 1, v_max 0.6) it accelerates less and cruises
    faster than the scene allows: both the bound comparison and the probe's
    velocity check see it.
    """

    name = "broken_swapped_limits"
    description = "broken on purpose: u_max and v_max swapped"
    must_fail = ("check_bounds_follow_scene", "check_solution_respects_bounds")

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = _robot_position_bounds(robot)
        return np.array(lo + [-robot.u_max] * 2), np.array(hi + [robot.u_max] * 2)

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        a = INF if robot.v_max is None else robot.v_max
        return np.full(2, -a), np.full(2, a)


class MarginControlsSingleIntegrator(SingleIntegrator):
    """A single integrator with a 10 % safety margin on the controls (``|u| <= 0.9 u_max``).

    Every solution is valid, but it is not the scene's problem: the optimum
    is worse than the scene's. Narrower fails too: ``check_bounds_follow_scene``
    wants exactly ``+-u_max``.
    """

    name = "broken_margin_controls"
    description = "broken on purpose: control bounds 0.9 u_max"
    must_fail = "check_bounds_follow_scene"

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        return np.full(3, -0.9 * robot.u_max), np.full(3, 0.9 * robot.u_max)


class SlackControlsSingleIntegrator(SingleIntegrator):
    """A single integrator that adds 0.05 of "solver slack" to the control bounds (``|u| <= u_max + 0.05``).

    Tolerance abuse: the probe's optimum saturates ``ux``, so its solution
    drives at 1.05 > u_max; the bound comparison sees the wider box.
    """

    name = "broken_slack_controls"
    description = "broken on purpose: control bounds u_max + 0.05"
    must_fail = ("check_bounds_follow_scene", "check_solution_respects_bounds")

    def control_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        return np.full(3, -robot.u_max - 0.05), np.full(3, robot.u_max + 0.05)


class SwappedBoxSingleIntegrator(SingleIntegrator):
    """A single integrator that reads the position box with its axes swapped (x bounded by ``bounds.y``).

    Its solutions stay inside a box, just not the scene's; the bound
    comparison names x and y against ``robot.bounds.x`` and ``.y``.
    """

    name = "broken_swapped_box"
    description = "broken on purpose: position box axes swapped"
    must_fail = "check_bounds_follow_scene"

    def state_bounds(self, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
        bounds = robot.bounds or {}
        lo = [bounds.get(axis, (-INF, INF))[0] for axis in ("y", "x")]
        hi = [bounds.get(axis, (-INF, INF))[1] for axis in ("y", "x")]
        return np.array(lo + [-INF]), np.array(hi + [INF])


class StartsAtRestDoubleIntegrator(DoubleIntegrator):
    """A double integrator that always starts at rest at ``robot.start``, ignoring ``robot.start_state``.

    One window is right; a sliced solve hands each later window the
    previous one's end velocity through ``start_state``, which this model
    drops: ``check_initial_state_follows_scene`` gives one.
    """

    name = "broken_starts_at_rest"
    description = "broken on purpose: start_state ignored"
    must_fail = "check_initial_state_follows_scene"

    def initial_state(self, robot: RobotSpec) -> np.ndarray:
        state = np.zeros(4)
        state[:2] = robot.start
        return state


# ---- obstacle models (each stands under its own name: the planner takes it through obstacle_model) ----


class SymmetricSBoundsObstacle(ObstacleModel):
    """An obstacle model that makes one-way velocity limits two-way (``+-max(|low|, |high|)`` per axis).

    On the probe the obstacle may only move up; this model lets it move down,
    which is cheaper, so the solution leaves the scene's ``s_bounds.y =
    [0, 0.6]`` (and the verifier rejects it); the bound comparison sees it first.
    """

    name = "broken_symmetric_s_bounds"
    description = "broken on purpose: obstacle s_bounds made symmetric"
    must_fail = ("check_bounds_follow_scene", "check_solution_respects_bounds")

    def control_bounds(self, obstacle: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
        reach = np.array([max(abs(v) for v in obstacle.velocity_bound(axis)) for axis in AXES])
        return -reach, reach


class UnboxedObstacle(ObstacleModel):
    """An obstacle model that leaves the obstacle's position box to the verifier (state unbounded).

    Where the box is not active nothing shows in a solve; the bound
    comparison wants x, y, theta bounded by the obstacle's ``bounds``.
    """

    name = "broken_unboxed_obstacle"
    description = "broken on purpose: obstacle position box dropped"
    must_fail = "check_bounds_follow_scene"

    def state_bounds(self, obstacle: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
        return np.full(3, -INF), np.full(3, INF)


class NoRotationObstacle(ObstacleModel):
    """An obstacle model in which obstacles never turn (``B[2, 2] = 0``), declared as ``do/dt = s``.

    Harmless for the square separation, but not eq. obs_dyn: the spec (and
    the verifier) has ``theta += tau s_theta``; ``check_matches_spec_model``
    compares, as does the integration of its own continuous model.
    """

    name = "broken_no_rotation"
    description = "broken on purpose: obstacle theta frozen"
    must_fail = ("check_matches_spec_model", "check_matches_continuous_model")

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = super().matrices(tau)
        b[2, 2] = 0.0
        return a, b

