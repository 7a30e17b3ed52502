"""The built-in dynamics plugins: the paper's two robot models and the obstacle model."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import make_obstacle, make_robot
from modcore.dynamics import OBSTACLE_MODEL, ObstacleDynamics, RobotDynamics
from modcore.errors import SceneError
from modcore.plugin import default_registry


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
