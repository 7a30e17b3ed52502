"""The neutral MIQP model (modcore.model) and the MOD formulation built into it (modcore.formulation)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from conftest import double_integrator_scene, make_obstacle, make_robot, make_scene, straight_line_result
from modcore.costs import compute_costs
from modcore.errors import SceneError
from modcore.formulation import (
    OBSTACLE_STATE,
    OBSTACLE_VELOCITY,
    ROBOT_CONTROL,
    ROBOT_STATE,
    ROBOT_STEP,
    build_model,
    reachable_boxes,
)
from modcore.model import MIQPModel
from modcore.plugin import default_registry
from modcore.scene import ObstacleSpec, Scene


def _plugin(kind: str, name: str):  # type: ignore[no-untyped-def]
    return default_registry().get(kind, name)()


def _build(scene: Scene):  # type: ignore[no-untyped-def]
    return build_model(
        scene, _plugin("dynamics", scene.robot.model), _plugin("dynamics", "obstacle"), _plugin("encoding", "bigm")
    )


def _group_residual(model: MIQPModel, group: str, x: np.ndarray) -> float:
    """Largest violation of the rows of one group at ``x``."""
    g = model.row_groups[group]
    rows = slice(g.start, g.start + g.count)
    ax = model.A[rows] @ x
    return float(max(np.max(model.row_lower[rows] - ax, initial=0.0), np.max(ax - model.row_upper[rows], initial=0.0)))


# ---- MIQPModel -------------------------------------------------------------------------


def test_add_variables_blocks_and_bounds() -> None:
    m = MIQPModel()
    a = m.add_variables("a", (2, 3), lower=[-1.0, -2.0, -3.0], upper=5.0)
    b = m.add_variables("b", 4, binary=True)
    c = m.add_variables("c", (2,), lower=-np.inf, upper=np.inf)
    assert a.shape == (2, 3) and b.shape == (4,) and c.shape == (2,)
    np.testing.assert_array_equal(a.reshape(-1), np.arange(6))
    np.testing.assert_array_equal(b, np.arange(6, 10))
    assert m.n_variables == 12 and m.n_binaries == 4
    assert set(m.blocks) == {"a", "b", "c"}
    np.testing.assert_array_equal(m.lb[a], [[-1, -2, -3], [-1, -2, -3]])  # lower broadcast over rows
    assert np.all(m.ub[a] == 5.0)
    # binaries are clipped to [0, 1]
    assert np.all(m.lb[b] == 0.0) and np.all(m.ub[b] == 1.0)
    np.testing.assert_array_equal(m.binary, [False] * 6 + [True] * 4 + [False] * 2)
    assert np.isneginf(m.lb[c]).all() and np.isposinf(m.ub[c]).all()


def test_add_variables_refuses_duplicates_and_crossed_bounds() -> None:
    m = MIQPModel()
    m.add_variables("a", 2)
    with pytest.raises(ValueError, match="exists already"):
        m.add_variables("a", 1)
    with pytest.raises(ValueError, match="lower bound above"):
        m.add_variables("bad", 2, lower=[0.0, 2.0], upper=1.0)


def test_tighten_bounds() -> None:
    m = MIQPModel()
    x = m.add_variables("x", 3, lower=-1.0, upper=1.0)
    m.add_variables("z", 1, binary=True)
    m.tighten_bounds(x[1:], lower=[0.0, -5.0], upper=0.5)
    np.testing.assert_array_equal(m.lb[x], [-1.0, 0.0, -1.0])
    np.testing.assert_array_equal(m.ub[x], [1.0, 0.5, 0.5])
    assert m.n_binaries == 1
    with pytest.raises(ValueError, match="cross"):
        m.tighten_bounds(x[:1], lower=2.0)


def test_add_rows_broadcasts_every_term() -> None:
    m = MIQPModel()
    x = m.add_variables("x", 3)
    y = m.add_variables("y", 3)
    s = m.add_variables("s", 1)
    # row r: x_r - c_r y_r + 4 s >= l_r, with a scalar coefficient, a per-row coefficient and one shared variable
    group = m.add_rows("link", [(1.0, x), (-np.array([1.0, 2.0, 3.0]), y), (4.0, s[0])], lower=[0.0, 1.0, 2.0])
    assert (group.start, group.count) == (0, 3)
    expected = np.array(
        [
            [1, 0, 0, -1, 0, 0, 4],
            [0, 1, 0, 0, -2, 0, 4],
            [0, 0, 1, 0, 0, -3, 4],
        ],
        float,
    )
    np.testing.assert_array_equal(m.A.toarray(), expected)
    np.testing.assert_array_equal(m.row_lower, [0.0, 1.0, 2.0])
    assert np.isposinf(m.row_upper).all()
    # 2-d terms: a (2, 3) block of rows in one call, bounds broadcast from a scalar
    z = m.add_variables("z", (2, 3))
    group = m.add_rows("pairs", [(1.0, z), (-1.0, x[None, :])], lower=-1.0, upper=1.0)
    assert (group.start, group.count) == (3, 6)
    block = m.A.toarray()[3:9]
    for r, (i, j) in enumerate(np.ndindex(2, 3)):
        assert block[r, z[i, j]] == 1.0 and block[r, x[j]] == -1.0
        assert np.count_nonzero(block[r]) == 2
    assert m.n_rows == 9
    assert np.all(m.row_lower[3:] == -1.0) and np.all(m.row_upper[3:] == 1.0)


def test_add_rows_drops_zero_coefficients_and_extends_a_contiguous_group() -> None:
    m = MIQPModel()
    x = m.add_variables("x", 4)
    m.add_rows("g", [(np.array([1.0, 0.0, 2.0, 0.0]), x)], upper=1.0)
    assert m.A.nnz == 2
    m.add_rows("g", [(1.0, x[:2])], lower=0.0)  # appended right after: same group
    assert (m.row_groups["g"].start, m.row_groups["g"].count) == (0, 6)
    m.add_rows("h", [(1.0, x[:1])], lower=0.0)
    with pytest.raises(ValueError, match="not contiguous"):
        m.add_rows("g", [(1.0, x[:1])], lower=0.0)
    empty = m.add_rows("empty", [(1.0, x[:0])], lower=0.0)
    assert empty.count == 0


def test_objective_p_q_constant_and_value() -> None:
    m = MIQPModel()
    x = m.add_variables("x", 3)
    m.add_squares(x[:2], [2.0, 3.0])  # 2 x0^2 + 3 x1^2
    m.add_squares(x[0], 1.0)  # another x0^2: terms add up
    m.add_linear(np.array([x[2], x[2]]), [1.5, 0.5])  # 2 x2, repeated indices accumulate
    m.add_linear(x[0], -4.0)
    m.add_constant(7.0)
    m.add_constant(0.5)
    np.testing.assert_allclose(m.P.toarray(), np.diag([6.0, 6.0, 0.0]))  # objective 0.5 x'Px
    np.testing.assert_allclose(m.q, [-4.0, 0.0, 2.0])
    assert m.constant == 7.5
    assert m.has_quadratic_objective and m.is_separable
    point = np.array([1.0, -2.0, 3.0])
    by_hand = 3 * 1.0**2 + 3 * (-2.0) ** 2 + 2 * 3.0 - 4 * 1.0 + 7.5
    assert m.objective_value(point) == pytest.approx(by_hand)
    # an off-diagonal term (both triangles): x0 * x1
    m.add_quadratic([x[0], x[1]], [x[1], x[0]], 1.0)
    assert not m.is_separable
    assert m.objective_value(point) == pytest.approx(by_hand + 1.0 * -2.0)


def test_empty_model() -> None:
    m = MIQPModel()
    assert m.n_variables == 0 and m.n_rows == 0
    assert m.A.shape == (0, 0) and m.P.shape == (0, 0)
    assert not m.has_quadratic_objective
    assert m.objective_value(np.zeros(0)) == 0.0
    assert m.max_violation(np.zeros(0)) == 0.0


def test_max_violation_of_rows_bounds_and_integrality() -> None:
    m = MIQPModel()
    x = m.add_variables("x", 2, lower=0.0, upper=2.0)
    b = m.add_variables("b", 1, binary=True)
    m.add_rows("sum", [(1.0, x[0]), (1.0, x[1])], lower=1.0, upper=3.0)
    assert m.max_violation(np.array([0.5, 0.5, 1.0])) == 0.0
    assert m.max_violation(np.array([0.2, 0.3, 0.0])) == pytest.approx(0.5)  # row below its lower side
    assert m.max_violation(np.array([2.0, 1.8, 0.0])) == pytest.approx(0.8)  # row above its upper side
    assert m.max_violation(np.array([2.5, 0.0, 0.0])) == pytest.approx(0.5)  # x0 above its bound
    assert m.max_violation(np.array([0.5, 0.5, 0.3])) == pytest.approx(0.3)  # fractional binary
    assert m.max_violation(np.array([0.5, 0.5, -0.25])) == pytest.approx(0.25)  # binary below 0
    assert m.value(np.array([0.5, 0.25, 1.0]), "x").tolist() == [0.5, 0.25]
    assert m.summary() == {"variables": 3, "binaries": 1, "rows": 1, "nonzeros": 2, "quadratic_nonzeros": 0}


# ---- transforms: new models, the original untouched ----------------------------------------


def _small_mixed() -> MIQPModel:
    """x in [-2, 2]^2, binaries z0, z1; a plain row, a lazy group, an indicator row on each binary."""
    m = MIQPModel("small")
    x = m.add_variables("x", 2, lower=-2.0, upper=2.0)
    z = m.add_variables("z", 2, binary=True)
    m.add_rows("sum", [(1.0, x[0]), (1.0, x[1])], lower=-1.0, upper=3.0)
    m.add_rows("sep", [(1.0, x), (4.0, z)], lower=1.0)
    m.add_rows("on_when_1", [(1.0, x[0])], lower=0.5, indicator=(z[0:1], 1.0))
    m.add_rows("on_when_0", [(1.0, x[1])], upper=-0.5, indicator=(z[1:2], 0.0))
    m.add_squares(x, 1.0)
    m.add_linear(z, 0.5)
    m.add_constant(2.0)
    return m


def _snapshot(m: MIQPModel) -> dict:
    """Everything a transform could change, copied."""
    return {
        "name": m.name, "lb": m.lb.copy(), "ub": m.ub.copy(), "binary": m.binary.copy(), "A": m.A.toarray(),
        "l": m.row_lower.copy(), "u": m.row_upper.copy(), "lazy": m.row_lazy.copy(), "ind": m.row_indicator.copy(),
        "groups": dict(m.row_groups), "P": m.P.toarray(), "q": m.q.copy(), "c": m.constant,
    }


def _assert_unchanged(m: MIQPModel, before: dict) -> None:
    after = _snapshot(m)
    for key, value in before.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(after[key], value, err_msg=key)
        else:
            assert after[key] == value, key


def test_copy_is_independent() -> None:
    m = _small_mixed()
    before = _snapshot(m)
    c = m.copy(name="other")
    assert c is not m and c.name == "other"
    _assert_unchanged(c, {**before, "name": "other"})
    c.add_variables("extra", 3)
    c.add_rows("more", [(1.0, c.blocks["extra"])], lower=0.0)
    c.tighten_bounds(c.blocks["x"], upper=1.0)
    _assert_unchanged(m, before)
    assert m.n_variables == 4 and "extra" not in m.blocks


def test_with_bounds_tightens_only_and_leaves_the_original() -> None:
    m = _small_mixed()
    before = _snapshot(m)
    t = m.with_bounds(lb=[-1.0, -5.0, np.nan, -np.inf], ub=np.array([np.inf, 1.5, 0.0, 1.0]))
    np.testing.assert_array_equal(t.lb, [-1.0, -2.0, 0.0, 0.0])  # -5 does not widen; NaN and -inf leave it
    np.testing.assert_array_equal(t.ub, [2.0, 1.5, 0.0, 1.0])
    assert t.n_binaries == 2 and t.name == "small" and (t.A != m.A).nnz == 0
    assert m.with_bounds(ub=0.5).ub.tolist() == [0.5, 0.5, 0.5, 0.5]  # a scalar broadcasts
    with pytest.raises(ValueError, match="cross"):
        m.with_bounds(lb=[3.0, 0.0, 0.0, 0.0])
    _assert_unchanged(m, before)


def test_fixed_binaries_by_default_with_nan_left_free() -> None:
    m = _small_mixed()
    before = _snapshot(m)
    f = m.fixed(np.array([0.3, -0.7, 0.9999, np.nan]))
    np.testing.assert_array_equal(f.lb, [-2.0, -2.0, 1.0, 0.0])  # z0 rounded to 1, z1 NaN: free, x not touched
    np.testing.assert_array_equal(f.ub, [2.0, 2.0, 1.0, 1.0])
    assert f.n_binaries == 2 and f.has_indicators and f.name == "small-fixed"  # a restriction of the same model
    _assert_unchanged(m, before)
    with pytest.raises(ValueError, match="values"):
        m.fixed(np.zeros(3))


def test_fixed_given_variables_clipped_into_their_bounds() -> None:
    m = _small_mixed()
    before = _snapshot(m)
    x = np.array([5.0, np.nan, 0.0, 1.0])
    f = m.fixed(x, np.array([0, 1]), name="pinned")
    np.testing.assert_array_equal(f.lb, [2.0, -2.0, 0.0, 0.0])  # 5 clipped to the upper bound 2; x1 NaN: free
    np.testing.assert_array_equal(f.ub, [2.0, 2.0, 1.0, 1.0])  # binaries not among the given ones
    mask = m.fixed(x, np.array([False, False, False, True]))
    assert mask.lb.tolist() == [-2.0, -2.0, 0.0, 1.0] and mask.ub.tolist() == [2.0, 2.0, 1.0, 1.0]
    assert f.name == "pinned"
    _assert_unchanged(m, before)


def test_relaxed_drops_integrality_and_frees_indicator_rows() -> None:
    m = _small_mixed()
    before = _snapshot(m)
    r = m.relaxed()
    assert r.n_binaries == 0 and not r.has_indicators and r.name == "small-relaxed"
    np.testing.assert_array_equal(r.lb, m.lb)
    np.testing.assert_array_equal(r.ub, m.ub)
    assert np.isinf(r.row_lower[3]) and np.isinf(r.row_upper[4])  # both indicator rows freed, kept in place
    np.testing.assert_array_equal(r.row_lower[:3], m.row_lower[:3])
    assert r.n_rows == m.n_rows and not any(g.indicator for g in r.row_groups.values())
    assert r.objective_value(np.array([0.5, 0.5, 0.5, 0.5])) == m.objective_value(np.array([0.5, 0.5, 0.5, 0.5]))
    _assert_unchanged(m, before)


def test_fixed_then_relaxed_resolves_indicator_rows_by_their_fixed_binary() -> None:
    m = _small_mixed()
    q = m.fixed(np.array([np.nan, np.nan, 1.0, 1.0])).relaxed()  # z0 = 1: its row on; z1 = 1: its row off
    assert q.n_binaries == 0 and not q.has_indicators
    assert q.row_lower[3] == 0.5 and np.isinf(q.row_lower[4]) and np.isinf(q.row_upper[4])
    assert q.max_violation(np.array([0.0, 0.0, 1.0, 1.0])) == pytest.approx(0.5)  # the plain row x0 >= 0.5 binds
    half = m.fixed(np.array([np.nan, np.nan, 0.0, np.nan])).relaxed()  # z0 = 0: its row off; z1 free: off too
    assert np.isinf(half.row_lower[3]) and np.isinf(half.row_upper[4])


def test_mark_lazy_by_group_mask_or_index() -> None:
    m = _small_mixed()
    before = _snapshot(m)
    by_name = m.mark_lazy("sep")
    assert by_name.row_lazy.tolist() == [False, True, True, False, False] and by_name.row_groups["sep"].lazy
    assert not by_name.row_groups["sum"].lazy and by_name.name == "small"
    by_names = m.mark_lazy(["sum", "on_when_1"])
    assert by_names.row_lazy.tolist() == [True, False, False, True, False]
    by_mask = m.mark_lazy(np.array([False, True, False, False, False]))
    assert by_mask.row_lazy.tolist() == [False, True, False, False, False]
    assert not by_mask.row_groups["sep"].lazy  # a group is lazy when all of its rows are
    by_index = m.mark_lazy(np.array([4]))
    assert by_index.row_lazy.tolist() == [False, False, False, False, True] and by_index.row_groups["on_when_0"].lazy
    with pytest.raises(ValueError, match="no row group 'nonesuch'"):
        m.mark_lazy("nonesuch")
    with pytest.raises(ValueError, match="one entry per row"):
        m.mark_lazy(np.array([True, False]))
    with pytest.raises(ValueError, match="out of range"):
        m.mark_lazy(np.array([5]))
    _assert_unchanged(m, before)


def test_set_lazy_is_the_in_place_builder() -> None:
    m = _small_mixed()
    m.set_lazy("sep")
    assert m.row_lazy.tolist() == [False, True, True, False, False] and m.row_groups["sep"].lazy
    m.set_lazy(np.array([2]), lazy=False)
    assert m.row_lazy.tolist() == [False, True, False, False, False] and not m.row_groups["sep"].lazy
    m.add_rows("late", [(1.0, m.blocks["x"])], lower=0.0, lazy=True)  # rows added after keep their own flag
    assert m.row_lazy.tolist() == [False, True, False, False, False, True, True]


def test_transforms_keep_blocks_and_do_not_share_what_they_change() -> None:
    m = _small_mixed()
    for derived in (m.copy(), m.with_bounds(ub=1.0), m.fixed(np.ones(4)), m.relaxed(), m.mark_lazy("sum")):
        assert derived.blocks.keys() == m.blocks.keys() and derived.n_variables == m.n_variables
        derived.add_variables("new", 1)
        derived.add_rows("new_row", [(1.0, derived.blocks["new"])], lower=0.0)
        assert "new" not in m.blocks and m.n_rows == 5 and m.n_variables == 4


# ---- build_model ---------------------------------------------------------------------------


def test_build_model_blocks_single_integrator() -> None:
    scene = make_scene(horizon=6, obstacles=(make_obstacle(), make_obstacle("B", (1.0, 0.8), s_max=0.0)))
    model = _build(scene).model
    T, n = 6, 2
    shapes = {name: block.shape for name, block in model.blocks.items()}
    assert shapes == {
        ROBOT_STATE: (T, 3),
        ROBOT_CONTROL: (T - 1, 3),
        ROBOT_STEP: (T - 1, 3),
        OBSTACLE_STATE: (n, T, 3),
        OBSTACLE_VELOCITY: (n, T - 1, 3),
        "bigm_side": (n, T, 4),
    }
    assert model.n_binaries == 4 * n * T
    assert model.row_groups["robot_dynamics"].count == 3 * (T - 1)
    assert model.row_groups["obstacle_dynamics"].count == 3 * n * (T - 1)
    assert model.row_groups["robot_step"].count == 3 * (T - 1)
    assert model.is_separable
    # the start is fixed by the bounds
    np.testing.assert_array_equal(model.lb[model.blocks[ROBOT_STATE][0]], [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(model.ub[model.blocks[ROBOT_STATE][0]], [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(model.lb[model.blocks[OBSTACLE_STATE][1, 0]], [1.0, 0.8, 0.0])
    # controls are boxed by u_max, a fixed obstacle's velocity by 0
    assert np.all(model.ub[model.blocks[ROBOT_CONTROL]] == 1.0)
    assert np.all(model.lb[model.blocks[OBSTACLE_VELOCITY][1]] == 0.0)
    assert np.all(model.ub[model.blocks[OBSTACLE_VELOCITY][1]] == 0.0)
    # a fixed obstacle stays where it is in every step's bounds
    assert np.all(model.ub[model.blocks[OBSTACLE_STATE][1, :, 0]] == 1.0)


def test_build_model_blocks_double_integrator() -> None:
    scene = double_integrator_scene()
    model = _build(scene).model
    T = scene.horizon
    assert model.blocks[ROBOT_STATE].shape == (T, 4)
    assert model.blocks[ROBOT_CONTROL].shape == (T - 1, 2)
    assert model.blocks[ROBOT_STEP].shape == (T - 1, 2)  # pose = position only
    assert model.row_groups["robot_dynamics"].count == 4 * (T - 1)
    velocity = model.blocks[ROBOT_STATE][:, 2:]
    assert np.all(model.ub[velocity] <= 1.0) and np.all(model.lb[velocity] >= -1.0)  # v_max


def _feasible_vector(built, robot: np.ndarray, controls: np.ndarray, obstacles: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Every variable of the model from a trajectory, binaries set to the sides that hold."""
    model, scene = built.model, built.scene
    x = np.zeros(model.n_variables)
    x[model.blocks[ROBOT_STATE]] = robot
    x[model.blocks[ROBOT_CONTROL]] = controls
    pose = list(built.robot_dynamics.pose_indices)
    x[model.blocks[ROBOT_STEP]] = np.diff(robot[:, pose], axis=0)
    x[model.blocks[OBSTACLE_STATE]] = obstacles
    x[model.blocks[OBSTACLE_VELOCITY]] = np.diff(obstacles, axis=1) / scene.tau
    if "bigm_side" in model.blocks:
        separation = np.array([scene.separation(o) for o in scene.obstacles])
        delta = robot[None, :, :2] - obstacles[:, :, :2]  # (n, T, 2)
        margins = np.stack([delta[..., 0], -delta[..., 0], delta[..., 1], -delta[..., 1]], axis=-1)
        holds = margins >= separation[:, None, None] - 1e-12
        assert holds.any(axis=-1).all(), "test bug: the trajectory collides"
        x[model.blocks["bigm_side"]] = np.where(holds, 0.0, 1.0)
    return x


def test_hand_made_feasible_trajectory_satisfies_every_row_and_the_objective_is_J() -> None:
    scene = make_scene()
    built = _build(scene)
    hand = straight_line_result(scene, through=False)  # detours at y = 0.45 around the obstacle at (1, 0)
    obstacles = hand.obstacle_array(scene).copy()
    # let the obstacle drift a little, within its velocity bound, so that J_o is not zero
    obstacles[0, 1:, 1] -= 0.05 * np.arange(1, scene.horizon)
    x = _feasible_vector(built, hand.robot, hand.controls, obstacles)
    model = built.model
    for group in ("robot_dynamics", "obstacle_dynamics", "robot_step", "bigm_separation", "bigm_one_side"):
        assert _group_residual(model, group, x) <= 1e-12, group
    assert model.max_violation(x) <= 1e-12
    costs = compute_costs(scene, hand.robot, obstacles, (0, 1, 2))
    assert costs.J_o > 0
    assert model.objective_value(x) == pytest.approx(costs.objective, rel=1e-12)
    # the trajectory read back is the one put in
    trajectory = built.trajectory(x)
    np.testing.assert_allclose(trajectory.robot, hand.robot)
    np.testing.assert_allclose(trajectory.obstacles, obstacles)


def test_vector_is_the_inverse_of_trajectory() -> None:
    scene = make_scene()
    built = _build(scene)
    hand = straight_line_result(scene, through=False)
    obstacles = hand.obstacle_array(scene).copy()
    obstacles[0, 1:, 1] -= 0.05 * np.arange(1, scene.horizon)
    x = _feasible_vector(built, hand.robot, hand.controls, obstacles)
    again = built.vector(built.trajectory(x))
    sides = built.model.blocks["bigm_side"].reshape(-1)
    assert np.isnan(again[sides]).all()  # the encoding's variables are not in a trajectory
    known = np.setdiff1d(np.arange(built.model.n_variables), sides)
    np.testing.assert_allclose(again[known], x[known], atol=1e-12)
    # from a result (obstacles by name; velocities from their states): the same vector
    hand.obstacles = {o.name: obstacles[i] for i, o in enumerate(scene.obstacles)}
    np.testing.assert_allclose(built.vector(hand), again, atol=1e-12, equal_nan=True)


def test_broken_dynamics_shows_in_the_dynamics_rows() -> None:
    scene = make_scene()
    built = _build(scene)
    hand = straight_line_result(scene, through=False)
    x = _feasible_vector(built, hand.robot, hand.controls, hand.obstacle_array(scene))
    x[built.model.blocks[ROBOT_CONTROL][2, 0]] += 0.1  # u_3 no longer moves the robot from x_3 to x_4
    assert _group_residual(built.model, "robot_dynamics", x) == pytest.approx(0.5 * 0.1)
    assert _group_residual(built.model, "robot_step", x) == 0.0


def test_double_integrator_trajectory_satisfies_the_dynamics_rows() -> None:
    scene = make_scene(
        horizon=7,
        robot=make_robot(model="double_integrator", u_max=1.0, v_max=None, bounds={"x": (-5.0, 5.0), "y": (-5.0, 5.0)}),
        obstacles=(),
    )
    built = _build(scene)
    tau, T = scene.tau, scene.horizon
    rng = np.random.default_rng(3)
    accel = rng.uniform(-1.0, 1.0, size=(T - 1, 2))
    state = np.zeros((T, 4))
    for k in range(T - 1):  # position += tau v + tau^2/2 a ; velocity += tau a (by hand)
        state[k + 1, :2] = state[k, :2] + tau * state[k, 2:] + tau**2 / 2 * accel[k]
        state[k + 1, 2:] = state[k, 2:] + tau * accel[k]
    x = _feasible_vector(built, state, accel, np.zeros((0, T, 3)))
    assert built.model.max_violation(x) <= 1e-12
    costs = compute_costs(scene, state, np.zeros((0, T, 3)), (0, 1))
    assert built.model.objective_value(x) == pytest.approx(costs.objective, rel=1e-12)
    assert built.encoding_report.binaries == 0


def test_building_a_100_obstacle_100_step_model_is_fast() -> None:
    obstacles = tuple(
        ObstacleSpec(name=f"O{i}", position=(1.0 + (i % 10), -5.0 + (i // 10)), radius=0.2, s_max=0.5) for i in range(100)
    )
    scene = make_scene(
        horizon=100,
        robot=make_robot(goal=(12.0, 0.0), bounds={"x": (-1.0, 13.0), "y": (-6.0, 6.0)}),
        obstacles=obstacles,
    )
    start = time.perf_counter()
    built = _build(scene)
    model = built.model
    model.A, model.P, model.lb  # noqa: B018 - assemble the sparse matrices too
    seconds = time.perf_counter() - start
    print(f"\nbuilt a 100-obstacle, 100-step model in {seconds:.3f} s: {model.summary()}")
    assert model.n_binaries == 4 * 100 * 100
    assert built.encoding_report.rows == 5 * 100 * 100
    assert seconds < 2.0


# ---- reachable_boxes ---------------------------------------------------------------------------


def test_reachable_boxes_single_integrator() -> None:
    dynamics = _plugin("dynamics", "single_integrator")
    robot = make_robot()
    lo, hi = reachable_boxes(
        dynamics, 0.5, np.zeros(3), dynamics.state_bounds(robot), dynamics.control_bounds(robot), horizon=7
    )
    k = np.arange(7)
    np.testing.assert_allclose(lo[:, 0], np.maximum(-0.5 * k, -0.5))  # x >= -0.5 (robot.bounds)
    np.testing.assert_allclose(hi[:, 0], np.minimum(0.5 * k, 2.5))
    np.testing.assert_allclose(lo[:, 1], np.maximum(-0.5 * k, -1.0))
    np.testing.assert_allclose(hi[:, 2], 0.5 * k)  # theta: no bound, only reach


def test_reachable_boxes_double_integrator_by_hand() -> None:
    dynamics = _plugin("dynamics", "double_integrator")
    robot = make_robot(model="double_integrator", bounds=None, v_max=0.6)
    lo, hi = reachable_boxes(
        dynamics, 0.5, np.zeros(4), dynamics.state_bounds(robot), dynamics.control_bounds(robot), horizon=4
    )
    # tau = 0.5, |a| <= 1: step 2: x <= tau^2/2 = 0.125, v <= 0.5
    # step 3: x <= 0.125 + 0.5 * 0.5 + 0.125 = 0.5, v <= min(1.0, v_max) = 0.6
    # step 4: x <= 0.5 + 0.5 * 0.6 + 0.125 = 0.925, v <= 0.6
    np.testing.assert_allclose(hi[:, 0], [0.0, 0.125, 0.5, 0.925])
    np.testing.assert_allclose(hi[:, 2], [0.0, 0.5, 0.6, 0.6])
    np.testing.assert_allclose(lo, -hi)


def test_reachable_boxes_hold_every_simulated_trajectory() -> None:
    dynamics = _plugin("dynamics", "double_integrator")
    robot = make_robot(model="double_integrator", u_max=0.8, v_max=1.0, bounds=None)
    start = np.array([0.3, -0.2, 0.4, -0.9])
    tau, T = 0.3, 12
    lo, hi = reachable_boxes(dynamics, tau, start, dynamics.state_bounds(robot), dynamics.control_bounds(robot), T)
    rng = np.random.default_rng(0)
    a, b = dynamics.matrices(tau)
    for _ in range(200):
        state = start.copy()
        for k in range(1, T):
            state = a @ state + b @ rng.choice([-0.8, 0.8], size=2)
            state[2:] = np.clip(state[2:], -1.0, 1.0)  # stay inside v_max, as a feasible trajectory must
            assert np.all(state >= lo[k] - 1e-12) and np.all(state <= hi[k] + 1e-12)


def test_reachable_boxes_keep_infinity() -> None:
    dynamics = _plugin("dynamics", "single_integrator")
    unbounded = (np.full(3, -np.inf), np.full(3, np.inf))
    lo, hi = reachable_boxes(dynamics, 0.5, np.zeros(3), unbounded, unbounded, horizon=3)
    np.testing.assert_array_equal(lo[0], 0.0)
    assert np.all(np.isneginf(lo[1:])) and np.all(np.isposinf(hi[1:]))


def test_model_bounds_are_reachable_boxes() -> None:
    scene = make_scene()
    built = _build(scene)
    dynamics = built.robot_dynamics
    lo, hi = reachable_boxes(
        dynamics,
        scene.tau,
        dynamics.initial_state(scene.robot),
        dynamics.state_bounds(scene.robot),
        dynamics.control_bounds(scene.robot),
        scene.horizon,
    )
    index = built.model.blocks[ROBOT_STATE]
    np.testing.assert_array_equal(built.model.lb[index], lo)
    np.testing.assert_array_equal(built.model.ub[index], hi)


def test_an_empty_reachable_box_keeps_the_plain_bounds() -> None:
    """From x = 0 at 2 m/s with |a| <= 0.1 the robot is at x >= 0.99 at step 2, beyond x <= 0.2: nothing is reachable."""
    dynamics = _plugin("dynamics", "double_integrator")
    robot = make_robot(model="double_integrator", u_max=0.1, v_max=3.0, bounds={"x": (-1.0, 0.2), "y": (-1.0, 1.0)})
    start = np.array([0.0, 0.0, 2.0, 0.0])
    bounds = dynamics.state_bounds(robot)
    lo, hi = reachable_boxes(dynamics, 0.5, start, bounds, dynamics.control_bounds(robot), horizon=3)
    assert np.all(lo <= hi)  # a well-formed box for the model; the solver proves the infeasibility
    assert (lo[1, 0], hi[1, 0]) == (-1.0, 0.2)
    scene = make_scene(horizon=3, robot=dataclasses.replace(robot, start_state=tuple(start)), obstacles=())
    built = _build(scene)  # no crash on crossed bounds
    assert built.model.n_variables > 0


def test_a_start_state_outside_the_state_bounds_is_a_scene_error() -> None:
    robot = make_robot(model="double_integrator", v_max=1.0, start_state=(0.0, 0.0, 2.0, 0.0))
    with pytest.raises(SceneError) as info:
        _build(make_scene(robot=robot, obstacles=()))
    assert info.value.key == "robot.start_state"
    assert "vx = 2 lies outside the double_integrator state bounds [-1, 1]" in str(info.value)


def test_feasible_start_rounds_binaries_and_refuses_what_is_not_a_complete_solution() -> None:
    m = MIQPModel()
    x = m.add_variables("x", 2, lower=0.0, upper=1.0)
    b = m.add_variables("b", 1, binary=True)
    m.add_rows("link", [(1.0, x[0]), (-1.0, b[0])], upper=0.0)  # x0 <= b
    solution = m.feasible_start(np.array([0.5, 0.2, 0.9999999]))
    assert solution is not None and solution[2] == 1.0 and solution[0] == 0.5
    assert m.feasible_start(np.array([0.5, 0.2, 0.0])) is None  # x0 <= b broken
    assert m.feasible_start(np.array([0.5, np.nan, 1.0])) is None  # partial: a hint, not a solution
    assert m.feasible_start(np.array([0.5, 1.0])) is None and m.feasible_start(None) is None
    assert m.feasible_start(np.array([0.5, 1.0 + 1e-3, 1.0])) is None
    assert m.feasible_start(np.array([0.5, 1.0 + 1e-3, 1.0]), tolerance=1e-2) is not None
