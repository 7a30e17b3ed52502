"""The built-in dynamics plugins (the paper's two robot models and the obstacle model), their declared
continuous models, and the config key ``obstacle_model`` that lets a third party supply the obstacle model."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import make_obstacle, make_robot, push_scene
from modcore.config import SolveConfig, config_from_dict
from modcore.dynamics import (
    FORWARD_EULER,
    OBSTACLE_MODEL,
    ZERO_ORDER_HOLD,
    LinearDynamics,
    ObstacleDynamics,
    RobotDynamics,
)
from modcore.errors import ConfigError, PluginError, SceneError
from modcore.planner import Planner
from modcore.plugin import default_registry
from modcore.testing import as_subject, checks_dynamics, checks_for, run_checks
from modcore.testing.checks_dynamics import integrate_held_control, spec_model_of
from modcore.testing.harness import registry_with
from modcore_plugins.dynamics.double_integrator import DoubleIntegrator
from modcore_plugins.dynamics.obstacle import ObstacleModel
from modcore_plugins.dynamics.single_integrator import SingleIntegrator


def _dynamics(name: str):  # type: ignore[no-untyped-def]
    return default_registry().get("dynamics", name)()


def test_registered_kinds() -> None:
    assert isinstance(_dynamics("single_integrator"), RobotDynamics)
    assert isinstance(_dynamics("double_integrator"), RobotDynamics)
    assert isinstance(_dynamics(OBSTACLE_MODEL), ObstacleDynamics)
    assert OBSTACLE_MODEL == "obstacle"


# ---- single integrator (eq. robot_model1) ------------------------------------------------


def test_single_integrator_matrices_and_step() -> None:
    model = _dynamics("single_integrator")
    a, b = model.matrices(0.5)
    np.testing.assert_array_equal(a, np.eye(3))
    np.testing.assert_array_equal(b, 0.5 * np.eye(3))
    # q_{k+1} = q_k + tau u_k, by hand
    nxt = model.step(np.array([1.0, -2.0, 0.3]), np.array([0.4, 1.0, -0.2]), 0.5)
    np.testing.assert_allclose(nxt, [1.2, -1.5, 0.2])
    np.testing.assert_allclose(nxt, a @ [1.0, -2.0, 0.3] + b @ [0.4, 1.0, -0.2])


def test_single_integrator_indices() -> None:
    model = _dynamics("single_integrator")
    assert model.state_dim == 3 and model.control_dim == 3
    assert model.state_names == ("x", "y", "theta")
    assert tuple(model.pose_indices) == (0, 1, 2)  # theta is in the path term
    assert tuple(model.position_indices) == (0, 1)


def test_single_integrator_bounds_from_scene() -> None:
    model = _dynamics("single_integrator")
    robot = make_robot(u_max=0.7, bounds={"x": (-1.0, 4.0), "y": (-2.0, 3.0)})
    lo, hi = model.state_bounds(robot)
    np.testing.assert_array_equal(lo, [-1.0, -2.0, -np.inf])
    np.testing.assert_array_equal(hi, [4.0, 3.0, np.inf])
    ulo, uhi = model.control_bounds(robot)
    np.testing.assert_array_equal(ulo, [-0.7] * 3)
    np.testing.assert_array_equal(uhi, [0.7] * 3)


def test_robot_without_bounds_is_unbounded_in_position() -> None:
    model = _dynamics("single_integrator")
    lo, hi = model.state_bounds(make_robot(bounds=None))
    assert np.all(np.isneginf(lo)) and np.all(np.isposinf(hi))
    # one axis given, the other unbounded
    lo, hi = model.state_bounds(make_robot(bounds={"y": (-1.0, 1.0)}))
    np.testing.assert_array_equal(lo[:2], [-np.inf, -1.0])
    np.testing.assert_array_equal(hi[:2], [np.inf, 1.0])


def test_single_integrator_initial_state() -> None:
    model = _dynamics("single_integrator")
    np.testing.assert_array_equal(model.initial_state(make_robot(start=(0.5, -0.25))), [0.5, -0.25, 0.0])
    robot = make_robot(start=(0.5, -0.25), start_state=(0.5, -0.25, 1.2))
    np.testing.assert_array_equal(model.initial_state(robot), [0.5, -0.25, 1.2])


def test_start_state_of_the_wrong_length_is_a_scene_error() -> None:
    model = _dynamics("single_integrator")
    robot = make_robot(start_state=(0.0, 0.0, 1.0, 2.0))
    with pytest.raises(SceneError) as info:
        model.initial_state(robot)
    assert info.value.key == "robot.start_state"
    assert "3 components" in str(info.value)


# ---- double integrator (eq. robot_model2) --------------------------------------------------


def test_double_integrator_matrices() -> None:
    model = _dynamics("double_integrator")
    tau = 0.4
    a, b = model.matrices(tau)
    expected_a = np.array([[1, 0, tau, 0], [0, 1, 0, tau], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    expected_b = np.array([[tau**2 / 2, 0], [0, tau**2 / 2], [tau, 0], [0, tau]])
    np.testing.assert_allclose(a, expected_a)
    np.testing.assert_allclose(b, expected_b)


def test_double_integrator_step_by_hand() -> None:
    model = _dynamics("double_integrator")
    # position += tau v + tau^2/2 a ; velocity += tau a, with tau = 0.5
    state = np.array([1.0, 2.0, 0.5, -1.0])
    control = np.array([2.0, 0.4])
    nxt = model.step(state, control, 0.5)
    np.testing.assert_allclose(nxt, [1.0 + 0.25 + 0.25, 2.0 - 0.5 + 0.05, 0.5 + 1.0, -1.0 + 0.2])


def test_double_integrator_indices_and_start() -> None:
    model = _dynamics("double_integrator")
    assert model.state_names == ("x", "y", "vx", "vy")
    assert model.control_names == ("ax", "ay")
    assert tuple(model.pose_indices) == (0, 1)  # the path term is over position only
    assert tuple(model.position_indices) == (0, 1)
    np.testing.assert_array_equal(model.initial_state(make_robot(model="double_integrator", start=(1.0, 2.0))), [1.0, 2.0, 0.0, 0.0])
    robot = make_robot(model="double_integrator", start=(0.0, 0.0), start_state=(0.0, 0.0, 0.3, -0.1))
    np.testing.assert_array_equal(model.initial_state(robot), [0.0, 0.0, 0.3, -0.1])


def test_double_integrator_bounds_with_and_without_v_max() -> None:
    model = _dynamics("double_integrator")
    robot = make_robot(model="double_integrator", u_max=0.5, v_max=1.5, bounds={"x": (-1.0, 2.0), "y": (-3.0, 3.0)})
    lo, hi = model.state_bounds(robot)
    np.testing.assert_array_equal(lo, [-1.0, -3.0, -1.5, -1.5])
    np.testing.assert_array_equal(hi, [2.0, 3.0, 1.5, 1.5])
    ulo, uhi = model.control_bounds(robot)
    np.testing.assert_array_equal(ulo, [-0.5, -0.5])
    np.testing.assert_array_equal(uhi, [0.5, 0.5])
    lo, hi = model.state_bounds(make_robot(model="double_integrator", v_max=None))
    assert np.isneginf(lo[2:]).all() and np.isposinf(hi[2:]).all()


# ---- obstacle (eq. obs_dyn) ----------------------------------------------------------


def test_obstacle_model_step() -> None:
    model = _dynamics(OBSTACLE_MODEL)
    a, b = model.matrices(0.25)
    np.testing.assert_array_equal(a, np.eye(3))
    np.testing.assert_array_equal(b, 0.25 * np.eye(3))
    np.testing.assert_allclose(model.step([3.0, 0.5, 0.0], [1.0, -2.0, 0.4], 0.25), [3.25, 0.0, 0.1])
    assert model.state_names == ("x", "y", "theta")
    assert tuple(model.position_indices) == (0, 1)


def test_obstacle_bounds_from_spec() -> None:
    model = _dynamics(OBSTACLE_MODEL)
    obstacle = make_obstacle(
        position=(1.0, 0.5),
        theta=0.2,
        s_max=0.8,
        s_bounds={"x": (0.0, 0.0), "y": (-1.0, 0.0)},
        bounds={"x": (0.0, 2.0), "theta": (-1.0, 1.0)},
    )
    lo, hi = model.state_bounds(obstacle)
    np.testing.assert_array_equal(lo, [0.0, -np.inf, -1.0])
    np.testing.assert_array_equal(hi, [2.0, np.inf, 1.0])
    slo, shi = model.control_bounds(obstacle)
    np.testing.assert_array_equal(slo, [0.0, -1.0, -0.8])  # theta keeps s_max
    np.testing.assert_array_equal(shi, [0.0, 0.0, 0.8])
    np.testing.assert_array_equal(model.initial_state(obstacle), [1.0, 0.5, 0.2])


def test_fixed_obstacle() -> None:
    model = _dynamics(OBSTACLE_MODEL)
    fixed = make_obstacle(s_max=0.0)
    assert fixed.is_fixed
    slo, shi = model.control_bounds(fixed)
    assert np.all(slo == 0) and np.all(shi == 0)
    assert not make_obstacle(s_max=0.0, s_bounds={"y": (-0.1, 0.0)}).is_fixed


# ---- the continuous model each built-in declares ---------------------------------------------


def test_builtins_declare_their_continuous_model_velocities_and_spec() -> None:
    single, double, obstacle = (_dynamics(n) for n in ("single_integrator", "double_integrator", OBSTACLE_MODEL))
    ac, bc = single.continuous_matrices()
    np.testing.assert_array_equal(ac, np.zeros((3, 3)))
    np.testing.assert_array_equal(bc, np.eye(3))
    ac, bc = double.continuous_matrices()
    assert ac[0, 2] == ac[1, 3] == 1 and np.count_nonzero(ac) == 2  # dp/dt = v
    assert bc[2, 0] == bc[3, 1] == 1 and np.count_nonzero(bc) == 2  # dv/dt = a
    assert tuple(single.velocity_indices) == () and tuple(double.velocity_indices) == (2, 3)
    assert tuple(obstacle.velocity_indices) == ()
    for model in (single, double, obstacle):
        assert model.discretisation == ZERO_ORDER_HOLD
    assert (single.spec_model, double.spec_model, obstacle.spec_model) == (
        "single_integrator", "double_integrator", OBSTACLE_MODEL)


def test_a_model_without_a_continuous_model_says_what_to_declare() -> None:
    class Bare(SingleIntegrator):
        name = "bare"

        def continuous_matrices(self):  # type: ignore[no-untyped-def]
            return LinearDynamics.continuous_matrices(self)

    with pytest.raises(NotImplementedError, match="continuous_matrices"):
        Bare().continuous_matrices()
    outcome = run_checks(Bare, only=["check_matches_continuous_model"]).outcome("check_matches_continuous_model")
    assert outcome.result == "fail" and "declares no continuous model" in outcome.message


def test_rk4_integration_matches_a_closed_form_with_drag() -> None:
    # dv/dt = -c v + a, dp/dt = v: A and B in closed form, independent of the RK4 in the suite
    c, tau = 0.8, 1.7
    ac = np.array([[0.0, 1.0], [0.0, -c]])
    bc = np.array([[0.0], [1.0]])
    e = np.exp(-c * tau)
    a_exact = np.array([[1.0, (1 - e) / c], [0.0, e]])
    b_exact = np.array([[(tau - (1 - e) / c) / c], [(1 - e) / c]])
    a, b = integrate_held_control(ac, bc, tau)
    np.testing.assert_allclose(a, a_exact, atol=1e-12)
    np.testing.assert_allclose(b, b_exact, atol=1e-12)


class DragDoubleIntegrator(DoubleIntegrator):
    """A third-party robot model with linear drag, discretised exactly with the matrix exponential."""

    name = "drag_double_integrator"
    description = "position and velocity with linear drag 0.5 1/s"
    spec_model = None
    DRAG = 0.5

    def continuous_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        ac, bc = super().continuous_matrices()
        ac[2, 2] = ac[3, 3] = -self.DRAG
        return ac, bc

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        from scipy.linalg import expm

        ac, bc = self.continuous_matrices()
        m = np.zeros((6, 6))
        m[:4, :4], m[:4, 4:] = ac, bc
        flow = expm(m * tau)
        return flow[:4, :4], flow[:4, 4:]


class EulerDoubleIntegrator(DoubleIntegrator):
    """A third-party first-order model that says so: forward Euler of the double integrator."""

    name = "euler_double_integrator"
    description = "double integrator stepped by forward Euler"
    discretisation = FORWARD_EULER
    spec_model = None

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        ac, bc = self.continuous_matrices()
        return np.eye(4) + tau * ac, tau * bc


def test_an_exact_model_that_is_not_an_integrator_passes_the_step_checks() -> None:
    report = run_checks(DragDoubleIntegrator, only=["check_matches_continuous_model", "check_steps_compose",
                                                   "check_bounds_follow_scene"])
    assert report.ok, report.failure_text()
    assert "check_matches_spec_model" not in {c.base_name for c in checks_for(DragDoubleIntegrator)}


def test_a_declared_euler_model_is_held_to_euler_and_not_to_composition() -> None:
    names = {c.base_name for c in checks_for(EulerDoubleIntegrator)}
    assert "check_matches_continuous_model" in names and "check_steps_compose" not in names
    report = run_checks(EulerDoubleIntegrator, only=["check_matches_continuous_model"])
    assert report.ok, report.failure_text()
    assert "euler" in report.outcomes[0].message


def test_every_obstacle_model_is_held_to_the_spec() -> None:
    class Renamed(ObstacleModel):
        name = "renamed_obstacle"

    assert spec_model_of(Renamed) == OBSTACLE_MODEL
    assert "check_matches_spec_model" in {c.base_name for c in checks_for(Renamed)}


# ---- the probe scene presses on every bound -----------------------------------------------------


@pytest.mark.solver
@pytest.mark.parametrize("model", ["single_integrator", "double_integrator"])
def test_the_probe_optimum_presses_on_the_bounds(model: str) -> None:
    solve = checks_dynamics._probe_solve(as_subject(model, "dynamics"))
    traj, robot = solve.trajectory, solve.scene.robot
    assert traj is not None and solve.verification is not None and solve.verification.ok
    assert np.max(np.abs(traj.controls)) == pytest.approx(robot.u_max, abs=1e-6)
    assert np.min(traj.robot[:, 1]) == pytest.approx(-0.4, abs=1e-6)  # passes below, on the box
    if model == "double_integrator":
        assert np.max(np.abs(traj.robot[:, 2:])) == pytest.approx(robot.v_max, abs=1e-6)
    shift = traj.obstacles[0, -1, :2] - traj.obstacles[0, 0, :2]
    assert shift[1] == pytest.approx(0.15, abs=2e-3)  # up, the one way it may move; down would cost 0.05
    assert np.min(traj.velocities[0][:, 1]) >= -1e-9


# ---- third-party obstacle models: the config key obstacle_model -----------------------------------


class ThirdPartyObstacle(ObstacleModel):
    """The spec's obstacle model written again by someone else, under its own name."""

    name = "third_party_obstacle"
    description = "eq. obs_dyn, reimplemented"
    calls = 0

    def matrices(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        type(self).calls += 1
        return np.eye(3), np.diag([tau, tau, tau])


def test_config_names_the_obstacle_model_default_the_builtin() -> None:
    assert SolveConfig().obstacle_model == OBSTACLE_MODEL
    assert config_from_dict({"obstacle-model": "third_party_obstacle"}).obstacle_model == "third_party_obstacle"
    with pytest.raises(ConfigError, match="obstacle_model"):
        SolveConfig(obstacle_model="")


def test_planner_uses_the_obstacle_model_the_config_names() -> None:
    registry = registry_with(as_subject(ThirdPartyObstacle))
    planner = Planner(SolveConfig(obstacle_model="third_party_obstacle"), registry)
    assert type(planner.obstacle_dynamics) is ThirdPartyObstacle
    before = ThirdPartyObstacle.calls
    built = planner.build(push_scene())
    assert built.obstacle_dynamics is planner.obstacle_dynamics and ThirdPartyObstacle.calls > before
    assert type(Planner(SolveConfig(), registry).obstacle_dynamics).__name__ == "ObstacleModel"


def test_an_unknown_obstacle_model_is_refused_naming_the_installed_ones() -> None:
    registry = registry_with(as_subject(ThirdPartyObstacle))
    with pytest.raises(PluginError, match=r"obstacle_model 'nope' is not installed; installed obstacle models: "
                                          r"obstacle, third_party_obstacle"):
        Planner(SolveConfig(obstacle_model="nope"), registry)
    with pytest.raises(PluginError, match="'single_integrator' is a robot model, not an ObstacleDynamics"):
        Planner(SolveConfig(obstacle_model="single_integrator"), registry)


def test_cli_obstacle_model_flag(valid_scene_file, capsys) -> None:  # type: ignore[no-untyped-def]
    from modcore.cli import main

    assert main(["solve", str(valid_scene_file), "--obstacle-model", "nope", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "obstacle_model 'nope' is not installed; installed obstacle models: obstacle" in err


@pytest.mark.solver
def test_a_third_party_obstacle_model_is_checked_under_its_own_name() -> None:
    subject = as_subject(ThirdPartyObstacle)
    _, obstacles, _ = checks_dynamics.planner_models(subject)
    assert type(obstacles) is ThirdPartyObstacle
    report = run_checks(ThirdPartyObstacle, strict=True)
    assert report.ok, report.failure_text()
    assert "check_matches_spec_model" in {o.name for o in report.outcomes}
