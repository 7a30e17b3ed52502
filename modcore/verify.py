"""The independent verifier: re-checks a result against its scene, trusting no solver.

It reads only the scene, the robot's dynamics (A and B) and the result's
arrays, and checks ``tau``, the status, the start, the dynamics residual of
every step, every bound, the square separation of every obstacle at every
step, and the costs, which it recomputes.  It depends on no plugin: the
spec's two robot models and the obstacle model are its own
(:mod:`modcore.spec_dynamics`, from the spec's equations), and the bounds are
the scene's (``u_max``, ``v_max``, ``robot.bounds``, each obstacle's boxes),
never what a plugin declares.  A robot model the spec does not define needs
its dynamics passed in (the CLI, which composes the plugins, passes the
installed one).  A whole result *file* is checked by
:func:`modcore.verify_file.verify_file`, which calls this.  The clearance *between* steps (straight motion of
robot and obstacles, sampled) is reported as information: the paper's problem
checks steps only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from modcore.costs import compute_costs
from modcore.dynamics import RobotDynamics
from modcore.errors import ModcoreError
from modcore.result import Result
from modcore.scene import AXES, Scene
from modcore.spec_dynamics import SPEC_ROBOT_MODELS, scene_robot_bounds, spec_robot_dynamics
from modcore.status import Status

DEFAULT_TOLERANCE = 1e-5
"""Absolute slack allowed on residuals, bounds and separation (solver feasibility tolerance)."""

SEGMENT_SAMPLES = 20
"""Samples per step when the clearance between steps is measured."""


@dataclass
class Verification:
    """What the verifier found; ``ok`` is False when any check failed."""

    ok: bool
    failures: list[str] = field(default_factory=list)
    dynamics_residual: float = 0.0
    bound_violation: float = 0.0
    separation_violation: float = 0.0
    worst_separation: dict[str, Any] = field(default_factory=dict)
    min_clearance_between_steps: float | None = None
    worst_between_steps: dict[str, Any] = field(default_factory=dict)
    J_r: float | None = None
    J_o: float | None = None
    objective: float | None = None
    tolerance: float = DEFAULT_TOLERANCE

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the result file."""
        return asdict(self)

    def summary(self) -> str:
        """One line: passed, or the first failure."""
        if not self.ok:
            return "verification FAILED: " + "; ".join(self.failures)
        between = self.min_clearance_between_steps
        extra = f", min clearance between steps {between:+.4f} m" if between is not None else ""
        return f"verification passed (worst separation violation {self.separation_violation:.2e} m{extra})"


def verify(
    scene: Scene,
    result: Result,
    dynamics: RobotDynamics | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    cost_tolerance: float = 1e-6,
) -> Verification:
    """Check ``result`` against ``scene``; see the module docstring for what is checked.

    Parameters
    ----------
    scene
        The scene the result claims to solve.
    result
        The result; one without a solution verifies trivially (nothing to check).
    dynamics
        The robot model, needed only for a model the spec does not define; for
        ``single_integrator`` and ``double_integrator`` the verifier's own
        (:mod:`modcore.spec_dynamics`) is used whatever is passed.
    tolerance
        Absolute slack on residuals, bounds and separation.
    cost_tolerance
        Relative slack on a reported cost against the recomputed one.

    Returns
    -------
    Verification
        ``ok`` and the failures, with the measured residuals and costs.

    Raises
    ------
    ModcoreError
        For a robot model outside the spec with no ``dynamics`` given.
    """
    dynamics = reference_dynamics(scene, dynamics)
    report = Verification(ok=True, tolerance=tolerance)
    if not result.has_solution:
        return report
    failures = report.failures
    if result.status not in (Status.OPTIMAL, Status.FEASIBLE):
        failures.append(f"status {getattr(result.status, 'value', result.status)!r} carries a solution "
                        "(only optimal and feasible may)")
    if isinstance(result.tau, bool) or not isinstance(result.tau, (int, float)) or not math.isclose(result.tau, scene.tau, rel_tol=1e-12):
        failures.append(f"tau {result.tau!r} is not the scene's {scene.tau!r}")
    if result.robot_model is not None and result.robot_model != scene.robot.model:
        failures.append(f"robot_model {result.robot_model!r} is not the scene's {scene.robot.model!r}")
    robot = np.asarray(result.robot, float)
    controls = np.asarray(result.controls, float)
    if not _shapes_ok(scene, result, robot, controls, dynamics, failures):
        report.ok = False
        return report
    obstacles = result.obstacle_array(scene)

    # Start states.
    start_error = float(np.max(np.abs(robot[0] - dynamics.initial_state(scene.robot))))
    if start_error > tolerance:
        failures.append(f"robot does not start at its start state (off by {start_error:.3g})")
    for i, obstacle in enumerate(scene.obstacles):
        off = float(np.max(np.abs(obstacles[i, 0] - np.asarray(obstacle.start_state))))
        if off > tolerance:
            failures.append(f"obstacle {obstacle.name!r} does not start at its position (off by {off:.3g})")

    # Dynamics residuals.
    a, b = dynamics.matrices(scene.tau)
    residual = robot[1:] - (robot[:-1] @ a.T + controls @ b.T)
    report.dynamics_residual = float(np.max(np.abs(residual), initial=0.0))
    if report.dynamics_residual > tolerance:
        k = int(np.argmax(np.max(np.abs(residual), axis=1)))
        failures.append(f"robot dynamics residual {report.dynamics_residual:.3g} at step {k + 1} -> {k + 2}")

    # Bounds.
    state_lo, state_hi, control_lo, control_hi = scene_robot_bounds(dynamics, scene.robot)
    bound_checks = [
        ("robot state", robot, state_lo, state_hi),
        ("robot control", controls, control_lo, control_hi),
    ]
    for i, obstacle in enumerate(scene.obstacles):
        lo = np.array([obstacle.bounds.get(a_, (-np.inf, np.inf))[0] for a_ in AXES])
        hi = np.array([obstacle.bounds.get(a_, (-np.inf, np.inf))[1] for a_ in AXES])
        bound_checks.append((f"obstacle {obstacle.name!r} position", obstacles[i], lo, hi))
        velocity = np.diff(obstacles[i], axis=0) / scene.tau
        vlo = np.array([obstacle.velocity_bound(a_)[0] for a_ in AXES])
        vhi = np.array([obstacle.velocity_bound(a_)[1] for a_ in AXES])
        bound_checks.append((f"obstacle {obstacle.name!r} velocity", velocity, vlo, vhi))
    for label, values, lo, hi in bound_checks:
        if values.size == 0:
            continue
        excess = np.maximum(lo - values, values - hi)
        worst = float(np.max(excess))
        report.bound_violation = max(report.bound_violation, worst)
        if worst > tolerance:
            k, c = map(int, np.unravel_index(int(np.argmax(excess)), excess.shape))
            failures.append(f"{label} out of bounds by {worst:.3g} (step {k + 1}, component {c})")

    # Separation at every step.
    if scene.obstacles:
        pos = robot[:, list(dynamics.position_indices)]
        separation = np.array([scene.separation(o) for o in scene.obstacles])
        clearance = _square_clearance(pos[None, :, :], obstacles[:, :, :2], separation[:, None])
        for index, obstacle in enumerate(scene.obstacles):  # a rectangle or polygon: its own sides, not its box
            if obstacle.shape != "square":
                normals, offsets = scene.separation_sides(obstacle)
                clearance[index] = np.max((pos - obstacles[index, :, :2]) @ np.asarray(normals).T - offsets, axis=1)
        i, k = map(int, np.unravel_index(int(np.argmin(clearance)), clearance.shape))
        report.separation_violation = max(0.0, -float(clearance[i, k]))
        report.worst_separation = {
            "obstacle": scene.obstacles[i].name,
            "step": int(k + 1),
            "clearance": float(clearance[i, k]),
        }
        if report.separation_violation > tolerance:
            failures.append(
                f"robot overlaps obstacle {scene.obstacles[i].name!r} at step {k + 1} "
                f"by {report.separation_violation:.4g} m"
            )
        _between_steps(report, scene, pos, obstacles, separation)

    # Costs, recomputed; a reported objective must match.
    costs = compute_costs(scene, robot, obstacles, dynamics.pose_indices, dynamics.position_indices)
    report.J_r, report.J_o, report.objective = costs.J_r, costs.J_o, costs.objective
    for name in ("objective", "J_r", "J_o"):
        claimed = getattr(result, name)
        actual = getattr(costs, name)
        if claimed is None:
            continue
        if isinstance(claimed, bool) or not isinstance(claimed, (int, float)):
            failures.append(f"reported {name} {claimed!r} is not a number; the recomputed one is {actual:.8g}")
        elif not abs(claimed - actual) <= cost_tolerance * max(1.0, abs(actual)):  # NaN fails too
            failures.append(f"reported {name} {claimed:.8g} differs from the recomputed {actual:.8g}")
    report.ok = not failures
    return report


def reference_dynamics(scene: Scene, dynamics: RobotDynamics | None = None) -> RobotDynamics:
    """The robot model the verifier holds ``scene`` to: the spec's own, or the one passed for another model.

    Parameters
    ----------
    scene
        The scene; its ``robot.model`` picks the model.
    dynamics
        The model for a ``robot.model`` the spec does not define.

    Returns
    -------
    RobotDynamics
        :mod:`modcore.spec_dynamics`' model for a spec model, else ``dynamics``.

    Raises
    ------
    ModcoreError
        For a model outside the spec with no ``dynamics`` given.
    """
    spec = spec_robot_dynamics(scene.robot.model)
    if spec is not None:
        return spec
    if dynamics is None:
        raise ModcoreError(
            f"verify: robot model {scene.robot.model!r} is not one of the spec's "
            f"({', '.join(SPEC_ROBOT_MODELS)}); pass its dynamics (verify(scene, result, dynamics))"
        )
    return dynamics


def _shapes_ok(
    scene: Scene, result: Result, robot: np.ndarray, controls: np.ndarray, dynamics: RobotDynamics, failures: list[str]
) -> bool:
    T = scene.horizon
    if robot.shape != (T, dynamics.state_dim):
        failures.append(f"robot must have shape ({T}, {dynamics.state_dim}), got {robot.shape}")
    if controls.shape != (T - 1, dynamics.control_dim):
        failures.append(f"controls must have shape ({T - 1}, {dynamics.control_dim}), got {controls.shape}")
    names = set((result.obstacles or {}).keys())
    if names != set(scene.obstacle_names):
        missing = sorted(set(scene.obstacle_names) - names)
        unknown = sorted(names - set(scene.obstacle_names))
        failures.append(f"obstacles do not match the scene (missing {missing}, unknown {unknown})")
    else:
        for name, states in (result.obstacles or {}).items():
            if np.shape(states) != (T, 3):
                failures.append(f"obstacle {name!r} must have shape ({T}, 3), got {np.shape(states)}")
    if failures:
        return False
    arrays = [("robot", robot), ("controls", controls)]
    arrays += [(f"obstacle {name!r}", np.asarray(v, float)) for name, v in (result.obstacles or {}).items()]
    for label, values in arrays:
        if not np.all(np.isfinite(values)):
            failures.append(f"{label} holds non-finite values (NaN or infinity)")
    return not failures


def _square_clearance(robot_xy: np.ndarray, obstacle_xy: np.ndarray, separation: np.ndarray) -> np.ndarray:
    """``max(|dx|, |dy|) - (r_robot + r_i)``; negative means overlap."""
    delta = np.abs(robot_xy - obstacle_xy)
    return np.max(delta, axis=-1) - separation


def _between_steps(
    report: Verification, scene: Scene, pos: np.ndarray, obstacles: np.ndarray, separation: np.ndarray
) -> None:
    """Worst square clearance along the straight motion between consecutive steps."""
    if len(pos) < 2:
        return
    t = np.linspace(0.0, 1.0, SEGMENT_SAMPLES + 1)[1:-1]
    robot_path = pos[:-1, None, :] + t[None, :, None] * np.diff(pos, axis=0)[:, None, :]  # (T-1, S, 2)
    obstacle_xy = obstacles[:, :, :2]
    obstacle_path = obstacle_xy[:, :-1, None, :] + t[None, None, :, None] * np.diff(obstacle_xy, axis=1)[:, :, None, :]
    clearance = _square_clearance(robot_path[None], obstacle_path, separation[:, None, None])  # (n, T-1, S)
    for index, obstacle in enumerate(scene.obstacles):  # a rectangle or polygon: its own sides, as at the steps
        if obstacle.shape != "square":
            normals, offsets = scene.separation_sides(obstacle)
            relative = robot_path - obstacle_path[index]
            clearance[index] = np.max(relative @ np.asarray(normals).T - offsets, axis=-1)
    i, k, s = np.unravel_index(int(np.argmin(clearance)), clearance.shape)
    report.min_clearance_between_steps = float(clearance[i, k, s])
    report.worst_between_steps = {
        "obstacle": scene.obstacles[i].name,
        "between_steps": [int(k + 1), int(k + 2)],
        "clearance": float(clearance[i, k, s]),
    }
