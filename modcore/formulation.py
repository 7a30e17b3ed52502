"""Building the MOD problem (eq. optimization_problem) as a neutral MIQP model.

Blocks of the model (names are the keys of ``model.blocks``):

``robot_state`` (T, nx), ``robot_control`` (T-1, nu), ``robot_step`` (T-1,
n_pose) = ``p_{k+1} - p_k``, ``obstacle_state`` (n, T, 3) and
``obstacle_velocity`` (n, T-1, 3); encodings add their own.  The objective is
separable (a sum of ``w x_j^2`` and linear terms): the path term is written on
``robot_step`` so that every squared term has its own variable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from modcore.cost_bounds import cap_bounds, free_path_cost, shrink_obstacle_boxes, shrink_robot_boxes, shrink_speeds
from modcore.dynamics import LinearDynamics, ObstacleDynamics, RobotDynamics
from modcore.encoding import CollisionContext, CollisionEncoding, CostView, EncodingReport, scene_pairs
from modcore.encodings import add_segment_rows
from modcore.errors import ConfigError, SceneError
from modcore.model import MIQPModel
from modcore.scene import SCENE_TOLERANCE, Scene

if TYPE_CHECKING:
    from modcore.result import Result

ROBOT_STATE = "robot_state"
ROBOT_CONTROL = "robot_control"
ROBOT_STEP = "robot_step"
OBSTACLE_STATE = "obstacle_state"
OBSTACLE_VELOCITY = "obstacle_velocity"


@dataclass
class Trajectory:
    """Arrays of one solution: robot states and controls, obstacle states and velocities."""

    robot: np.ndarray  # (T, nx)
    controls: np.ndarray  # (T-1, nu)
    obstacles: np.ndarray  # (n, T, 3)
    velocities: np.ndarray  # (n, T-1, 3)


@dataclass
class BuiltModel:
    """A model with what is needed to read it back and to explain it.

    :meth:`trajectory` reads a solution vector's arrays, :meth:`vector` writes
    a trajectory (or a result's) back into a vector.
    """

    model: MIQPModel
    scene: Scene
    robot_dynamics: RobotDynamics
    obstacle_dynamics: ObstacleDynamics
    encoding_report: EncodingReport
    objective_cap: float | None = None  # the (widened) cap the boxes were cut to, if any

    def trajectory(self, x: np.ndarray) -> Trajectory:
        """Read the trajectory arrays out of a solution vector."""
        m = self.model
        n = len(self.scene.obstacles)
        T = self.scene.horizon
        return Trajectory(
            robot=m.value(x, ROBOT_STATE),
            controls=m.value(x, ROBOT_CONTROL),
            obstacles=m.value(x, OBSTACLE_STATE).reshape(n, T, 3),
            velocities=m.value(x, OBSTACLE_VELOCITY).reshape(n, T - 1, 3),
        )

    def vector(self, source: Trajectory | Result) -> np.ndarray:
        """The solution vector of a trajectory: the inverse of :meth:`trajectory`.

        Parameters
        ----------
        source
            A :class:`Trajectory`, or a :class:`~modcore.result.Result` with a
            solution (its obstacles by name in the scene's order; their
            velocities are then ``diff(states) / tau``).

        Returns
        -------
        numpy.ndarray
            ``(n_variables,)``: the robot's states, controls and steps
            (``p_{k+1} - p_k`` over the pose), the obstacles' states and
            velocities; NaN for every variable the trajectory does not give
            (the encoding's own: side binaries, copies), e.g. a partial warm
            start to complete (:func:`modcore.warm_start.complete_warm_start`).
        """
        model, scene = self.model, self.scene
        x = np.full(model.n_variables, np.nan)
        robot = np.asarray(source.robot, float)
        x[model.blocks[ROBOT_STATE]] = robot
        x[model.blocks[ROBOT_CONTROL]] = np.asarray(source.controls, float)
        x[model.blocks[ROBOT_STEP]] = np.diff(robot[:, list(self.robot_dynamics.pose_indices)], axis=0)
        if scene.obstacles:
            if isinstance(source, Trajectory):
                obstacles, velocities = np.asarray(source.obstacles, float), np.asarray(source.velocities, float)
            else:
                obstacles = source.obstacle_array(scene)
                velocities = np.diff(obstacles, axis=1) / scene.tau
            x[model.blocks[OBSTACLE_STATE]] = obstacles
            x[model.blocks[OBSTACLE_VELOCITY]] = velocities
        return x


def reachable_boxes(
    dynamics: LinearDynamics,
    tau: float,
    start: np.ndarray,
    state_bounds: tuple[np.ndarray, np.ndarray],
    control_bounds: tuple[np.ndarray, np.ndarray],
    horizon: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step boxes that hold every state the dynamics can reach, shape ``(..., T, nx)``.

    Interval arithmetic on ``x_{k+1} = A x_k + B u_k`` from the start, each step
    intersected with the state bounds; valid (implied) bounds for the model.
    ``start`` may be a batch ``(..., nx)`` (e.g. every obstacle at once), with
    bounds broadcasting against it.  Where the intersection is empty no state
    is reachable (the scene is infeasible); that component keeps the plain
    state bounds, so the model stays well formed and the solver proves the
    infeasibility.
    """
    a, b = dynamics.matrices(tau)
    a_pos, a_neg = np.maximum(a, 0), np.minimum(a, 0)
    b_pos, b_neg = np.maximum(b, 0), np.minimum(b, 0)
    start = np.asarray(start, float)
    batch = start.shape[:-1]
    u_lo, u_hi = (np.broadcast_to(np.asarray(u, float), batch + (b.shape[1],)) for u in control_bounds)
    x_lo_bound, x_hi_bound = (np.broadcast_to(np.asarray(x, float), start.shape) for x in state_bounds)
    # The control's contribution is the same at every step.
    control_lo = _safe_dot(b_pos, u_lo) + _safe_dot(b_neg, u_hi)
    control_hi = _safe_dot(b_pos, u_hi) + _safe_dot(b_neg, u_lo)
    lo = np.empty(batch + (horizon, start.shape[-1]))
    hi = np.empty_like(lo)
    lo[..., 0, :] = hi[..., 0, :] = start
    for k in range(1, horizon):
        prev_lo, prev_hi = lo[..., k - 1, :], hi[..., k - 1, :]
        nxt_lo = _safe_dot(a_pos, prev_lo) + _safe_dot(a_neg, prev_hi) + control_lo
        nxt_hi = _safe_dot(a_pos, prev_hi) + _safe_dot(a_neg, prev_lo) + control_hi
        step_lo = np.maximum(nxt_lo, x_lo_bound)
        step_hi = np.minimum(nxt_hi, x_hi_bound)
        empty = step_lo > step_hi
        lo[..., k, :] = np.where(empty, x_lo_bound, step_lo)
        hi[..., k, :] = np.where(empty, x_hi_bound, step_hi)
    return lo, hi


def _safe_dot(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v @ m.T`` over the last axis of ``v``, treating ``0 * inf`` as 0 (infinities stay)."""
    with np.errstate(invalid="ignore"):
        products = np.where(m != 0, m * v[..., None, :], 0.0)
    return products.sum(axis=-1)


def _add_dynamics_rows(
    model: MIQPModel, name: str, dynamics: LinearDynamics, tau: float, state: np.ndarray, control: np.ndarray
) -> None:
    """Rows ``x_{k+1} - A x_k - B u_k = 0`` for every step; ``state`` is (..., T, nx)."""
    a, b = dynamics.matrices(tau)
    for r in range(dynamics.state_dim):
        terms = [(1.0, state[..., 1:, r])]
        terms += [(-a[r, c], state[..., :-1, c]) for c in range(dynamics.state_dim) if a[r, c] != 0]
        terms += [(-b[r, c], control[..., :, c]) for c in range(dynamics.control_dim) if b[r, c] != 0]
        model.add_rows(name, terms, 0.0, 0.0)


def _check_start_in_bounds(
    scene: Scene, dynamics: RobotDynamics, start: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
) -> None:
    """Refuse a start state outside the dynamics' state bounds (e.g. a start velocity above v_max)."""
    low, high = bounds
    outside = np.flatnonzero((start < low - SCENE_TOLERANCE) | (start > high + SCENE_TOLERANCE))
    if outside.size:
        j = int(outside[0])
        key = "robot.start_state" if scene.robot.start_state is not None else "robot.start"
        raise SceneError(
            f"{dynamics.state_names[j]} = {start[j]:g} lies outside the {dynamics.name} state bounds "
            f"[{low[j]:g}, {high[j]:g}]",
            source=scene.source,
            key=key,
        )


def _step_bound(dynamics: LinearDynamics, tau: float, state: np.ndarray, control: np.ndarray,
                model: MIQPModel) -> np.ndarray:
    """``max |x_{k+1} - x_k|`` per step and component from the model's bounds, shape ``(..., T-1, nx)``.

    ``x_{k+1} - x_k = (A - I) x_k + B u_k``, by interval arithmetic (``0 * inf = 0``).
    """
    a, b = dynamics.matrices(tau)
    lb, ub = model.lb, model.ub
    x_abs = np.maximum(np.abs(lb[state[..., :-1, :]]), np.abs(ub[state[..., :-1, :]]))
    u_abs = np.maximum(np.abs(lb[control]), np.abs(ub[control]))
    return _safe_dot(np.abs(a - np.eye(a.shape[0])), x_abs) + _safe_dot(np.abs(b), u_abs)


def _cost_view(
    scene: Scene,
    robot_dynamics: RobotDynamics,
    obstacle_dynamics: ObstacleDynamics,
    model: MIQPModel,
    robot_start: np.ndarray,
    obstacle_start: np.ndarray,
) -> CostView | None:
    """The objective's pieces as built above (:class:`CostView`); None if the path term misses a position."""
    position = list(robot_dynamics.position_indices)
    if not set(position) <= set(robot_dynamics.pose_indices):
        return None
    w, T, n = scene.weights, scene.horizon, len(scene.obstacles)
    goal = np.asarray(scene.robot.goal, float)
    final_position = model.blocks[ROBOT_STATE][T - 1, position]
    robot_parts = np.concatenate([model.blocks[ROBOT_STEP].reshape(-1), final_position])
    velocity = model.blocks[OBSTACLE_VELOCITY].reshape(n, (T - 1) * obstacle_dynamics.control_dim)
    o_position = list(obstacle_dynamics.position_indices)
    displacement = None
    a, b = obstacle_dynamics.matrices(scene.tau)
    b_position = b[o_position]
    moves_by_velocity = (
        np.allclose(a[o_position], np.eye(a.shape[0])[o_position])
        and np.all(np.count_nonzero(b_position, axis=1) == 1)
        and len(set(np.flatnonzero(b_position.any(axis=0)))) == len(o_position)
    )
    if moves_by_velocity and n:
        gain = float(np.max(np.abs(b_position)))  # o_k - o_0 = gain * sum of k velocities
        if np.allclose(np.abs(b_position[b_position != 0]), gain):
            weights = np.array([o.weight for o in scene.obstacles], float)
            displacement = w.alpha_o * weights * scene.tau / gain**2
    return CostView(
        robot_step_bound=_step_bound(robot_dynamics, scene.tau, model.blocks[ROBOT_STATE], model.blocks[ROBOT_CONTROL],
                                     model)[..., position].max(axis=0),
        obstacle_step_bound=_step_bound(obstacle_dynamics, scene.tau, model.blocks[OBSTACLE_STATE],
                                        model.blocks[OBSTACLE_VELOCITY], model)[..., o_position].max(axis=-2)
        if n else np.zeros((0, 2)),
        robot_parts=robot_parts,
        robot_constant=w.alpha_r * w.alpha_re * float(goal @ goal),
        path_weight=w.alpha_r,
        goal_weight=w.alpha_r * w.alpha_re,
        goal=goal,
        robot_start=np.asarray(robot_start, float)[position],
        obstacle_parts=velocity,
        obstacle_start=np.asarray(obstacle_start, float)[:, o_position] if n else np.zeros((0, 2)),
        displacement_weight=displacement,
    )


def build_model(
    scene: Scene,
    robot_dynamics: RobotDynamics,
    obstacle_dynamics: ObstacleDynamics,
    encoding: CollisionEncoding,
    objective_cap: float | None = None,
) -> BuiltModel:
    """The whole MOD problem of ``scene`` with ``encoding``'s collision constraints.

    With ``objective_cap`` (the cost of a known solution) every box is cut to
    what a solution with ``J <= objective_cap`` can reach
    (:mod:`modcore.cost_bounds`): the optimum stays, the encoding's M shrink.
    The pairs the encoding separates are the scene's shapes and, with
    ``obstacle_contacts``, its obstacle pairs (:func:`modcore.encoding.scene_pairs`);
    obstacles of one ``group`` get equal velocities; with
    ``continuous_safety`` the segment-safe rows
    (:func:`modcore.encodings.add_segment_rows`) are added beside the
    encoding's own unless it is ``segment_safe`` already.
    """
    T, tau, w = scene.horizon, scene.tau, scene.weights
    n = len(scene.obstacles)
    model = MIQPModel(name=scene.name)
    cap = None
    if objective_cap is not None:
        cap = cap_bounds(scene, objective_cap)
        if not cap.feasible:
            raise ConfigError(
                f"objective cap {objective_cap:g} is below the free path's cost {free_path_cost(scene):g}: "
                "no solution can cost that little"
            )

    # Robot: states bounded by the scene and by reachability, start fixed, controls boxed.
    x1 = robot_dynamics.initial_state(scene.robot)
    x_bounds = robot_dynamics.state_bounds(scene.robot)
    _check_start_in_bounds(scene, robot_dynamics, x1, x_bounds)
    u_bounds = robot_dynamics.control_bounds(scene.robot)
    r_lo, r_hi = reachable_boxes(robot_dynamics, tau, x1, x_bounds, u_bounds, T)
    if cap is not None:
        r_lo, r_hi = shrink_robot_boxes(r_lo, r_hi, cap, robot_dynamics.position_indices)
    robot_state = model.add_variables(ROBOT_STATE, (T, robot_dynamics.state_dim), r_lo, r_hi)
    robot_control = model.add_variables(ROBOT_CONTROL, (T - 1, robot_dynamics.control_dim), *u_bounds)
    _add_dynamics_rows(model, "robot_dynamics", robot_dynamics, tau, robot_state, robot_control)

    # Obstacles: same, one block for all of them.
    s_lo = np.empty((n, obstacle_dynamics.control_dim))
    s_hi = np.empty_like(s_lo)
    x_lo = np.empty((n, obstacle_dynamics.state_dim))
    x_hi = np.empty_like(x_lo)
    o_start = np.empty_like(x_lo)
    for i, obstacle in enumerate(scene.obstacles):
        s_lo[i], s_hi[i] = obstacle_dynamics.control_bounds(obstacle)
        x_lo[i], x_hi[i] = obstacle_dynamics.state_bounds(obstacle)
        o_start[i] = obstacle_dynamics.initial_state(obstacle)
    if cap is not None and n:
        s_lo, s_hi = shrink_speeds(s_lo, s_hi, cap)
    o_lo, o_hi = reachable_boxes(obstacle_dynamics, tau, o_start, (x_lo, x_hi), (s_lo, s_hi), T)
    if cap is not None and n:
        o_lo, o_hi = shrink_obstacle_boxes(o_lo, o_hi, o_start, cap)
    obstacle_state = model.add_variables(OBSTACLE_STATE, (n, T, obstacle_dynamics.state_dim), o_lo, o_hi)
    obstacle_velocity = model.add_variables(
        OBSTACLE_VELOCITY, (n, T - 1, obstacle_dynamics.control_dim), s_lo[:, None, :], s_hi[:, None, :]
    )
    if n:
        _add_dynamics_rows(model, "obstacle_dynamics", obstacle_dynamics, tau, obstacle_state, obstacle_velocity)
    _add_group_rows(model, scene, obstacle_velocity)

    # Objective (eqs. obj_x, obj_u_o), separable.
    pose = list(robot_dynamics.pose_indices)
    step_bound = np.inf if cap is None else cap.robot_step
    robot_step = model.add_variables(ROBOT_STEP, (T - 1, len(pose)), -step_bound, step_bound)
    for j, c in enumerate(pose):
        model.add_rows(
            "robot_step", [(1.0, robot_step[:, j]), (-1.0, robot_state[1:, c]), (1.0, robot_state[:-1, c])], 0.0, 0.0
        )
    model.add_squares(robot_step, w.alpha_r)
    goal = np.asarray(scene.robot.goal, float)
    final_position = robot_state[T - 1, list(robot_dynamics.position_indices)]
    goal_weight = w.alpha_r * w.alpha_re
    model.add_squares(final_position, goal_weight)
    model.add_linear(final_position, -2.0 * goal_weight * goal)
    model.add_constant(goal_weight * float(goal @ goal))
    if n:
        obstacle_weight = np.array([o.weight for o in scene.obstacles]) * w.alpha_o * tau
        model.add_squares(obstacle_velocity, np.broadcast_to(obstacle_weight[:, None, None], obstacle_velocity.shape))

    # Collision constraints, by the encoding.
    position = list(robot_dynamics.position_indices)
    robot_position = robot_state[:, position]
    obstacle_position = obstacle_state[:, :, list(obstacle_dynamics.position_indices)]
    context = CollisionContext(
        scene=scene,
        robot_position=robot_position,
        obstacle_position=obstacle_position,
        separation=np.array([scene.separation(o) for o in scene.obstacles], float),
        steps=np.arange(T),
        costs=_cost_view(scene, robot_dynamics, obstacle_dynamics, model, x1, o_start),
        pairs=scene_pairs(scene, robot_position, obstacle_position),
    )
    report = encoding.encode(model, context)
    if scene.continuous_safety and not encoding.segment_safe:
        report = _add_continuous_safety(model, context, report)
    return BuiltModel(model, scene, robot_dynamics, obstacle_dynamics, report, None if cap is None else cap.cap)


CONTINUOUS_PREFIX = "continuous"
"""Names of the segment-safe rows ``continuous_safety`` adds (``continuous_side``, ``continuous_separation``, ...)."""


def _add_continuous_safety(model: MIQPModel, context: CollisionContext, report: EncodingReport) -> EncodingReport:
    """The segment-safe rows beside the encoding's own (every step is already separated by them: no isolated rows)."""
    added = add_segment_rows(model, context, CONTINUOUS_PREFIX, isolated=False)
    details = dict(report.details)
    details["continuous_safety"] = {"binaries": added.binaries, "rows": added.rows, **added.details}
    return EncodingReport(report.binaries + added.binaries, report.rows + added.rows, details)


def _add_group_rows(model: MIQPModel, scene: Scene, velocity: np.ndarray) -> None:
    """``s^m_k = s^first_k`` for every member ``m`` of a rigid group and every step: they move as one body."""
    groups: dict[str, list[int]] = {}
    for i, obstacle in enumerate(scene.obstacles):
        if obstacle.group is not None:
            groups.setdefault(obstacle.group, []).append(i)
    for members in groups.values():
        for other in members[1:]:
            model.add_rows("obstacle_group", [(1.0, velocity[other]), (-1.0, velocity[members[0]])], 0.0, 0.0)
