"""The public toolkit of encoding authors (``modcore.encodings``) on small hand-checked cases.

The model below has one step, a robot in the unit square and three fixed
obstacles with ``R = 1``:

- ``far`` at x in [3, 4], y = 0.5: the robot is always left of it (pair never close);
- ``near`` at x in [1.5, 2], y = 0: left of it or above it can hold, right and below cannot;
- ``inside`` at (0.5, 0.5): no side can ever hold (the pair keeps all four, infeasible).
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import modcore.encodings as toolkit
from modcore.cost_bounds import cap_bounds, free_path_cost
from modcore.encoding import CollisionContext
from modcore.encodings import (
    SIDE_AXIS,
    SIDE_SIGN,
    SIDES,
    add_one_side_rows,
    add_side_rows,
    add_tight_big_m,
    path_bound,
    side_distance,
    side_reach,
)
from modcore.errors import ModcoreError
from modcore.model import MIQPModel
from modcore.testing.references import reference_problem

PLUGINS = Path(__file__).resolve().parents[1] / "plugins" / "modcore_plugins" / "encodings"
ENCODINGS = ("bigm", "bigm_tight", "hull", "log2", "indicator", "segment", "lazy")

# (x_lo, x_hi, y_lo, y_hi) of the three obstacles at the one step.
OBSTACLES = {"far": (3.0, 4.0, 0.5, 0.5), "near": (1.5, 2.0, 0.0, 0.0), "inside": (0.5, 0.5, 0.5, 0.5)}


def _small() -> tuple[MIQPModel, CollisionContext]:
    """The model and context of the module docstring."""
    model = MIQPModel()
    robot = model.add_variables("robot", (1, 2), 0.0, 1.0)
    lower = np.array([[(x_lo, y_lo)] for x_lo, _, y_lo, _ in OBSTACLES.values()])
    upper = np.array([[(x_hi, y_hi)] for _, x_hi, _, y_hi in OBSTACLES.values()])
    obstacle = model.add_variables("obstacle", (3, 1, 2), lower, upper)
    scene = reference_problem("one_obstacle").scene  # not read by the toolkit
    return model, CollisionContext(scene, robot, obstacle, np.ones(3), np.arange(1))


def _row(model: MIQPModel, group: str, k: int) -> dict[int, float]:
    """Row ``k`` of a row group as {variable: coefficient}."""
    row = model.A.getrow(model.row_groups[group].start + k).tocoo()
    return {int(c): float(v) for c, v in zip(row.col, row.data)}


def _ints(*indices: object) -> list[int]:
    """Variable indices as plain ints (dictionary keys)."""
    return [int(i) for i in indices]  # type: ignore[call-overload]


def test_sides_are_one_definition_with_its_arrays() -> None:
    assert SIDES == ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))
    assert [(int(a), float(s)) for a, s in zip(SIDE_AXIS, SIDE_SIGN)] == list(SIDES)
    assert side_distance(np.array([3.0, -2.0])).tolist() == [3.0, -3.0, -2.0, 2.0]
    assert side_distance(np.zeros((5, 7, 2))).shape == (5, 7, 4)


def test_reach_intervals_by_hand() -> None:
    model, context = _small()
    reach = side_reach(model, context)
    # p - o: far x [-4, -2], y [-0.5, 0.5]; near x [-2, -0.5], y [0, 1]; inside x, y [-0.5, 0.5].
    assert reach.s_min[:, 0].tolist() == [[-4, 2, -0.5, -0.5], [-2, 0.5, 0, -1], [-0.5, -0.5, -0.5, -0.5]]
    assert reach.s_max[:, 0].tolist() == [[-2, 4, 0.5, 0.5], [-0.5, 2, 1, 0], [0.5, 0.5, 0.5, 0.5]]
    assert reach.always[:, 0].tolist() == [[False, True, False, False], [False] * 4, [False] * 4]
    assert reach.pair_needs_encoding[:, 0].tolist() == [False, True, True]
    assert reach.can_hold[1, 0].tolist() == [False, True, True, False]  # above: s_max = R exactly
    assert reach.possible[2, 0].all() and not reach.can_hold[2, 0].any()  # hopeless: all four kept
    assert reach.written[:, 0].tolist() == [[False] * 4, [False, True, True, False], [True] * 4]
    assert reach.written_count[:, 0].tolist() == [0, 2, 4]
    assert reach.big_m[1, 0].tolist() == [3.0, 0.5, 1.0, 2.0]
    assert reach.big_m[0, 0, 1] == 0.0  # never below 0
    assert reach.pair_counts() == {"pairs": 3, "pairs_encoded": 2, "pairs_never_close": 1, "sides_dropped": 2}


def test_reach_of_both_ends_is_the_smaller_bound() -> None:
    model, context = _small()
    reach = side_reach(model, context)
    shifted = type(reach)(reach.s_min + 2.0, reach.s_max - 1.0, reach.separation, reach.steps)
    joint = reach.both(shifted)
    assert np.array_equal(joint.s_min, reach.s_min) and np.array_equal(joint.s_max, shifted.s_max)
    assert np.array_equal(joint.always, reach.always & shifted.always)
    assert np.array_equal(joint.can_hold, reach.can_hold & shifted.can_hold)


def test_side_rows_one_m_per_row_and_plain_rows() -> None:
    model, context = _small()
    reach = side_reach(model, context)
    xi = model.add_variables("xi", 2, binary=True)
    entries = (np.array([1, 1]), np.array([0, 0]), np.array([1, 2]))  # near: left, above
    add_side_rows(model, "t_separation", context, reach.steps, entries, xi, reach.big_m[entries])
    x, y = _ints(*context.robot_position[0])
    ox, oy = _ints(*context.obstacle_position[1, 0])
    assert _row(model, "t_separation", 0) == {x: -1.0, ox: 1.0, int(xi[0]): 0.5}  # -(x - o_x) + 0.5 xi >= 1
    assert _row(model, "t_separation", 1) == {y: 1.0, oy: -1.0, int(xi[1]): 1.0}  # (y - o_y) + 1 xi >= 1
    assert model.row_lower.tolist() == [1.0, 1.0]
    add_side_rows(model, "t_plain", context, reach.steps, entries, np.array([-1, xi[1]]), 7.0, offset=0.25)
    assert _row(model, "t_plain", 0) == {x: -1.0, ox: 1.0}  # no binary: plain
    assert _row(model, "t_plain", 1)[int(xi[1])] == 7.0
    assert model.row_lower[-2:].tolist() == [0.75, 0.75]


def test_side_rows_refuse_an_infinite_m() -> None:
    model = MIQPModel()
    robot = model.add_variables("robot", (1, 2))  # unbounded
    obstacle = model.add_variables("obstacle", (1, 1, 2), 0.0, 0.0)
    context = CollisionContext(reference_problem("one_obstacle").scene, robot, obstacle, np.ones(1), np.arange(1))
    xi = model.add_variables("xi", 1, binary=True)
    reach, entries = side_reach(model, context), (np.zeros(1, int),) * 3
    with pytest.raises(ModcoreError, match="unbounded"):
        add_side_rows(model, "t_separation", context, reach.steps, entries, xi, reach.big_m[entries])
    with pytest.raises(ValueError, match="need their M"):
        add_side_rows(model, "t_separation", context, reach.steps, entries, xi)


def test_one_side_rows_in_their_three_meanings() -> None:
    model = MIQPModel()
    b = model.add_variables("b", 7, binary=True)
    side_binary = np.array([[b[0], b[1], -1, b[2]], [b[3], b[4], b[5], b[6]]])
    add_one_side_rows(model, "relaxed", side_binary)
    add_one_side_rows(model, "holds", side_binary, relaxes=False)
    add_one_side_rows(model, "one", side_binary, relaxes=False, exactly_one=True)
    assert _row(model, "relaxed", 0) == {int(b[0]): 1.0, int(b[1]): 1.0, int(b[2]): 1.0}
    assert model.row_upper.tolist() == [2.0, 3.0, np.inf, np.inf, 1.0, 1.0]
    assert model.row_lower.tolist() == [-np.inf, -np.inf, 1.0, 1.0, 1.0, 1.0]


def test_tight_big_m_form_by_hand() -> None:
    model, context = _small()
    report = add_tight_big_m(model, context, side_reach(model, context), "t")
    assert report.binaries == 6  # near: 2 sides, inside: 4; far: nothing
    assert report.rows == 6 + 2  # a side row each, one "at least one side" row per pair
    assert model.row_upper[model.row_groups["t_one_side"].start:].tolist() == [1.0, 3.0]
    assert report.details["M_max"] == 1.5 and report.details["pairs_never_close"] == 1


def test_path_bound_by_hand() -> None:
    """Start (0, 0), goal (3, 0), both weights 1, T = 4: the free path is four equal springs of 0.75."""
    bound = path_bound(np.zeros(2), np.array([3.0, 0.0]), 1.0, 1.0, 4, np.array([1, 2, 3]))
    assert bound.free == pytest.approx(2.25)
    assert bound.centre[:, 0] == pytest.approx([0.75, 1.5, 2.25]) and not bound.centre[:, 1].any()
    assert bound.weight[0] == pytest.approx(1 + 1 / 3)  # |p|^2 / 1 + |3 - p|^2 / 3 about 0.75
    assert bound.radius(2.25 + 4 / 3)[0] == pytest.approx(1.0)
    assert bound.radius(2.0).tolist() == [-1.0, -1.0, -1.0]  # below the free path: nowhere
    idle = path_bound(np.zeros(2), np.ones(2), 0.0, 1.0, 4, np.array([1, 2]))
    assert idle.free == 0.0 and np.isinf(idle.radius(1.0)).all()


def test_cost_bounds_use_the_same_path_bound() -> None:
    scene = reference_problem("fig2_small").scene
    w, T = scene.weights, scene.horizon
    bound = path_bound(scene.robot.start, scene.robot.goal, w.alpha_r, w.alpha_r * w.alpha_re, T, np.arange(1, T))
    assert free_path_cost(scene) == bound.free
    cap = cap_bounds(scene, 2.0 * bound.free)
    assert np.array_equal(cap.robot_center[1:], bound.centre)
    assert np.array_equal(cap.robot_radius[1:], bound.radius(cap.cap))


def test_public_names_listed_and_documented() -> None:
    """Every public name is in the module's docstring; every function says what it returns (numpydoc)."""
    for name in toolkit.__all__:
        assert f"`{name}`" in toolkit.__doc__, name
        value = getattr(toolkit, name)
        if isinstance(value, type):
            assert value.__doc__ and "Attributes" in value.__doc__, name
        elif callable(value) and not hasattr(value, "__origin__"):
            assert value.__doc__ and "Returns" in value.__doc__ and "Parameters" in value.__doc__, name


@pytest.mark.parametrize("module", ENCODINGS)
def test_no_encoding_takes_geometry_from_another_plugin(module: str) -> None:
    """The side geometry comes from the toolkit, never from another encoding's module."""
    tree = ast.parse((PLUGINS / f"{module}.py").read_text())
    imports = [node for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    for node in imports:
        if (node.module or "").startswith("modcore_plugins"):
            taken = {alias.name for alias in node.names} & set(toolkit.__all__)
            assert not taken, f"{module}.py imports {sorted(taken)} from {node.module}: use modcore.encodings"
    assert module == "lazy" or any(node.module == "modcore.encodings" for node in imports), module


def test_bigm_tight_model_unchanged_by_the_toolkit() -> None:
    """fig2_small: the counts bigm-tight had before the geometry moved (139 binaries, 175 rows), and J*."""
    from modcore.backend import SolveOptions
    from modcore.config import SolveConfig
    from modcore.planner import Planner

    reference = reference_problem("fig2_small")
    planner = Planner(SolveConfig(encoding="bigm-tight", backend="scip", time_limit=120.0))
    built = planner.build(reference.scene)
    report = built.encoding_report
    assert (report.binaries, report.rows, built.model.n_rows) == (139, 175, 373)
    assert {g: built.model.row_groups[g].count for g in ("tight_separation", "tight_one_side")} == {
        "tight_separation": 139, "tight_one_side": 36}
    assert report.details["M_max"] == pytest.approx(9.4)
    assert report.details["M_mean"] == pytest.approx(4.8366906474820155)
    assert report.details["pairs_never_close"] == 12 and report.details["sides_dropped"] == 5
    solved = planner.backend.solve(built.model, SolveOptions(time_limit=120.0))
    assert solved.status.value == "optimal"
    assert solved.objective == pytest.approx(reference.objective, rel=1e-4)
