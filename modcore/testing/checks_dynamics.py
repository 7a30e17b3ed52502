"""Checks of a dynamics model: matrices, one step, the spec's models, bounds, and a solve that keeps them.

A robot model (``RobotDynamics``) is solved on
:func:`~modcore.testing.references.dynamics_probe_scene` with SCIP and big-M; the
obstacle model (``ObstacleDynamics``) on the same scene with the single
integrator.  The models the spec defines (``single_integrator``,
``double_integrator``, ``obstacle``) are also compared with the spec's
matrices, written out independently in :mod:`modcore.testing.enumeration`.
"""

from __future__ import annotations

import numpy as np

from modcore.backend import SolveOptions
from modcore.dynamics import OBSTACLE_MODEL, ObstacleDynamics, RobotDynamics
from modcore.scene import AXES, ObstacleSpec, RobotSpec
from modcore.testing.enumeration import spec_obstacle_model, spec_robot_model
from modcore.testing.harness import (
    REFERENCE_BACKEND,
    REFERENCE_ENCODING,
    Solve,
    Subject,
    cached,
    reference_plugin,
    solve_scene,
)
from modcore.testing.references import dynamics_probe_scene
from modcore.testing.suite import Check, make_check

TAUS = (0.1, 0.5, 1.0)
"""Step lengths the matrices are checked at."""
SPEC_MODELS = ("single_integrator", "double_integrator", OBSTACLE_MODEL)
"""Models whose matrices the spec fixes."""
BOUND_TOLERANCE = 1e-6


def dynamics_checks(subject: Subject) -> list[Check]:
    """The checks of a dynamics model (the spec comparison only for the spec's models)."""
    checks = [
        make_check(check_matrices_well_formed, "dynamics"),
        make_check(check_step_matches_matrices, "dynamics"),
    ]
    if subject.name in SPEC_MODELS:
        checks.append(make_check(check_matches_spec_model, "dynamics"))
    checks += [
        make_check(check_bounds_follow_scene, "dynamics"),
        make_check(check_solution_respects_bounds, "dynamics"),
    ]
    return checks


def _probe_robot(model: str) -> RobotSpec:
    return dynamics_probe_scene(model).robot


def _probe_obstacle() -> ObstacleSpec:
    return dynamics_probe_scene("single_integrator").obstacles[0]


def check_matrices_well_formed(subject: Subject) -> str:
    """``matrices(tau)`` returns finite A (nx, nx) and B (nx, nu) for several step lengths."""
    dyn = subject.make()
    nx, nu = dyn.state_dim, dyn.control_dim
    for tau in TAUS:
        a, b = dyn.matrices(tau)
        assert np.shape(a) == (nx, nx) and np.shape(b) == (nx, nu), (
            f"matrices({tau}) gave shapes {np.shape(a)}, {np.shape(b)}; expected ({nx}, {nx}) and ({nx}, {nu})"
        )
        assert np.all(np.isfinite(a)) and np.all(np.isfinite(b)), f"matrices({tau}) holds a non-finite number"
    return f"A {nx}x{nx}, B {nx}x{nu} at tau = {', '.join(map(str, TAUS))}"


def check_step_matches_matrices(subject: Subject) -> str:
    """One step of the model, ``step(x, u, tau)``, equals ``A x + B u`` of its own matrices."""
    dyn, rng = subject.make(), np.random.default_rng(3)
    worst = 0.0
    for tau in TAUS:
        a, b = dyn.matrices(tau)
        for _ in range(5):
            x, u = rng.normal(size=dyn.state_dim), rng.normal(size=dyn.control_dim)
            worst = max(worst, float(np.max(np.abs(dyn.step(x, u, tau) - (a @ x + b @ u)))))
    assert worst <= 1e-12, (
        f"step() differs from A x + B u by {worst:.3g}; the model builder and the verifier use the matrices, "
        "so step() must not compute anything else"
    )
    return f"max |step - (A x + B u)| = {worst:.1e}"


def check_matches_spec_model(subject: Subject) -> str:
    """The matrices equal the spec's model of the same name (eqs. robot_model1, robot_model2, obs_dyn)."""
    dyn = subject.make()
    for tau in TAUS:
        if subject.name == OBSTACLE_MODEL:
            a_ref, b_ref = spec_obstacle_model(tau)
        else:
            spec = spec_robot_model(subject.name, tau)
            a_ref, b_ref = spec.a, spec.b
            assert tuple(dyn.pose_indices) == spec.pose, (
                f"pose_indices {tuple(dyn.pose_indices)} differ from the spec's path term {spec.pose}"
            )
        a, b = dyn.matrices(tau)
        assert np.allclose(a, a_ref, atol=1e-12) and np.allclose(b, b_ref, atol=1e-12), (
            f"at tau = {tau} the matrices differ from the spec's model {subject.name!r}:\n"
            f"A = {np.asarray(a).tolist()}, spec {a_ref.tolist()}\nB = {np.asarray(b).tolist()}, spec {b_ref.tolist()}"
        )
    return f"equal to the spec's {subject.name!r} at tau = {', '.join(map(str, TAUS))}"


def check_bounds_follow_scene(subject: Subject) -> str:
    """State and control bounds have the right shapes, hold the start, and are the scene's boxes."""
    dyn = subject.make()
    if isinstance(dyn, RobotDynamics):
        robot = _probe_robot(subject.name)
        lo, hi = dyn.state_bounds(robot)
        ulo, uhi = dyn.control_bounds(robot)
        start = dyn.initial_state(robot)
        expected_position = [robot.bounds[a] for a in ("x", "y")]  # type: ignore[index]
        controls_limit = (-robot.u_max, robot.u_max)
    else:
        obstacle = _probe_obstacle()
        lo, hi = dyn.state_bounds(obstacle)
        ulo, uhi = dyn.control_bounds(obstacle)
        start = dyn.initial_state(obstacle)
        expected_position = [obstacle.bounds.get(a, (-np.inf, np.inf)) for a in ("x", "y")]
        controls_limit = None
    nx, nu = dyn.state_dim, dyn.control_dim
    assert np.shape(lo) == np.shape(hi) == (nx,), f"state_bounds must be two arrays of shape ({nx},)"
    assert np.shape(ulo) == np.shape(uhi) == (nu,), f"control_bounds must be two arrays of shape ({nu},)"
    assert np.all(lo <= hi) and np.all(ulo <= uhi), "a lower bound is above its upper bound"
    assert np.all(lo - BOUND_TOLERANCE <= start) and np.all(start <= hi + BOUND_TOLERANCE), (
        f"the initial state {start.tolist()} lies outside the state bounds"
    )
    for axis, index in zip("xy", dyn.position_indices):
        assert (lo[index], hi[index]) == tuple(expected_position["xy".index(axis)]), (
            f"position {axis} bounds ({lo[index]}, {hi[index]}) are not the scene's box "
            f"{tuple(expected_position['xy'.index(axis)])}"
        )
    if controls_limit is not None:
        assert np.all(ulo >= controls_limit[0]) and np.all(uhi <= controls_limit[1]), (
            f"control bounds {ulo.tolist()}..{uhi.tolist()} exceed |u| <= u_max = {controls_limit[1]}"
        )
    else:
        obstacle = _probe_obstacle()
        wanted = [obstacle.velocity_bound(a) for a in AXES]
        assert [tuple(p) for p in zip(ulo, uhi)] == wanted, (
            f"velocity bounds {list(zip(ulo.tolist(), uhi.tolist()))} are not the obstacle's s_max/s_bounds {wanted}"
        )
    return "bounds are the scene's boxes"


def _probe_solve(subject: Subject) -> Solve:
    dyn = subject.make()
    robot_model = subject.name if isinstance(dyn, RobotDynamics) else "single_integrator"
    scene = dynamics_probe_scene(robot_model)

    def compute() -> Solve:
        backend = reference_plugin("backend", REFERENCE_BACKEND)
        encoding = reference_plugin("encoding", REFERENCE_ENCODING)
        return solve_scene(scene, backend, encoding, SolveOptions(time_limit=60.0),
                           robot_dynamics=dyn if isinstance(dyn, RobotDynamics) else None,
                           obstacle_dynamics=dyn if isinstance(dyn, ObstacleDynamics) else None)

    return cached((subject.key(), "dynamics probe"), compute)


def check_solution_respects_bounds(subject: Subject) -> str:
    """A solve with the model keeps every bound and follows the model's A, B step by step."""
    dyn, solve = subject.make(), _probe_solve(subject)
    assert solve.trajectory is not None, f"the probe scene (always feasible) ended {solve.describe()}"
    assert solve.verification is not None and solve.verification.ok, (
        "modcore.verify rejects the solution: " + "; ".join(solve.verification.failures if solve.verification else [])
    )
    traj, scene, tau = solve.trajectory, solve.scene, solve.scene.tau
    if isinstance(dyn, RobotDynamics):
        states, controls = traj.robot, traj.controls
        lo, hi = dyn.state_bounds(scene.robot)
        ulo, uhi = dyn.control_bounds(scene.robot)
    else:
        states, controls = traj.obstacles[0], traj.velocities[0]
        lo, hi = dyn.state_bounds(scene.obstacles[0])
        ulo, uhi = dyn.control_bounds(scene.obstacles[0])
    a, b = dyn.matrices(tau)
    residual = float(np.max(np.abs(states[1:] - (states[:-1] @ a.T + controls @ b.T))))
    assert residual <= BOUND_TOLERANCE, f"the solved trajectory breaks x_(k+1) = A x_k + B u_k by {residual:.3g}"
    excess = max(float(np.max(lo - states)), float(np.max(states - hi)),
                 float(np.max(ulo - controls)), float(np.max(controls - uhi)))
    assert excess <= BOUND_TOLERANCE, f"the solved trajectory leaves the model's bounds by {excess:.3g}"
    moved = float(np.hypot(*(traj.obstacles[0, -1, :2] - traj.obstacles[0, 0, :2])))
    return f"{scene.name}: residual {residual:.1e}, bound excess {max(excess, 0):.1e}, obstacle moved {moved:.3f}"
