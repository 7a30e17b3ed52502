"""Rectangles and polygons: the scene keys, the per-edge sides in the model, the planner's refusal, continuous safety.

Old scenes keep their models (a rectangle ``[r, r]`` builds exactly the
model of the square ``r``); a bad shape is refused naming its key; an
encoding that does not declare a shape is refused naming the obstacle, its
shape and the encodings that can; ``continuous_safety`` (scene key, config
key, CLI flag) adds the segment-safe rows beside any encoding's.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from modcore.cli import main
from modcore.config import SolveConfig
from modcore.errors import CapabilityError, ConfigError, SceneError
from modcore.formulation import build_model
from modcore.planner import Planner
from modcore.plugin import default_registry
from modcore.scene import ObstacleSpec, RobotSpec, Scene
from modcore.scene_io import scene_from_dict
from modcore.testing import reference_problem

ROBOT = {"model": "single_integrator", "radius": 0.2, "start": [0.0, 0.0], "goal": [4.0, 0.0], "u_max": 1.0,
         "bounds": {"x": [-1.0, 5.0], "y": [-2.0, 2.0]}}


def _scene(obstacles: list[dict], **top: object) -> Scene:
    return scene_from_dict({"name": "s", "horizon": 6, "tau": 0.5, "robot": ROBOT, "obstacles": obstacles, **top})


def _built(scene: Scene, encoding: str = "bigm"):  # type: ignore[no-untyped-def]
    registry = default_registry()
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                       registry.get("encoding", encoding)(registry=registry))


# ---- the scene keys --------------------------------------------------------------------------------
def test_rectangle_and_polygon_load_with_their_derived_fields() -> None:
    scene = _scene([{"name": "W", "position": [2.0, 0.5], "half_extents": [0.1, 0.8], "s_max": 0.0},
                    {"name": "P", "position": [3.0, -1.0], "vertices": [[0, 0], [0, 0.5], [0.4, 0]], "s_max": 0.0}])
    wall, poly = scene.obstacles
    assert (wall.shape, wall.extents, wall.radius) == ("rectangle", (0.1, 0.8), 0.8)
    assert poly.shape == "polygon" and poly.radius == 0.5 and poly.extents == (0.4, 0.5)
    assert poly.vertices == ((0.4, 0.0), (0.0, 0.5), (0.0, 0.0))  # clockwise given, stored counter-clockwise


@pytest.mark.parametrize("obstacle, key, fault", [
    ({"vertices": [[0, 0], [1, 1], [0, 1], [1, 0]], "s_max": 0.0}, "obstacles[0] (X).vertices", "convex"),
    ({"vertices": [[0, 0], [1, 1], [2, 2]], "s_max": 0.0}, "obstacles[0] (X).vertices", "collinear"),
    ({"vertices": [[0, 0], [1, 0], [0, 1]], "s_max": 1.0}, "obstacles[0] (X).vertices", "must be fixed"),
    ({"vertices": [[0, 0], [1, 0]], "s_max": 0.0}, "obstacles[0] (X).vertices", "at least 3 points"),
    ({"vertices": [[0, 0], [1, 0, 2], [0, 1]], "s_max": 0.0}, "obstacles[0] (X).vertices[1]", "2 numbers"),
    ({"half_extents": [0.1, -0.2], "s_max": 0.0}, "obstacles[0] (X).half_extents", ">= 0"),
    ({"half_extents": [0.1], "s_max": 0.0}, "obstacles[0] (X).half_extents", "2 numbers"),
    ({"half_extents": [0.1, 0.2], "radius": 0.3, "s_max": 0.0}, "obstacles[0] (X).radius", "not both"),
    ({"half_extents": [0.1, 0.2], "vertices": [[0, 0], [1, 0], [0, 1]], "s_max": 0.0}, "obstacles[0] (X).vertices",
     "not both"),
    ({"s_max": 0.0}, "obstacles[0] (X).radius", "missing"),
    ({"radius": 0.1, "s_max": 0.0, "group": ""}, "obstacles[0] (X).group", "non-empty"),
])
def test_bad_shapes_are_refused_naming_the_key(obstacle: dict, key: str, fault: str) -> None:
    with pytest.raises(SceneError) as info:
        _scene([{"name": "X", "position": [2.0, 1.0], **obstacle}])
    assert info.value.key == key and fault in info.value.reason and "\n" not in str(info.value)


@pytest.mark.parametrize("obstacle", [
    {"half_extents": [0.1, 1.0]},  # the start is 0.3 from the wall's long side, inside r + hx
    {"vertices": [[-0.3, -0.5], [0.3, -0.5], [0.0, 0.5]]},
])
def test_a_start_inside_a_shape_is_refused(obstacle: dict) -> None:
    with pytest.raises(SceneError, match="inside obstacle 'X'"):
        _scene([{"name": "X", "position": [0.25, 0.0], "s_max": 0.0, **obstacle}])


def test_a_start_clear_of_the_shape_but_inside_its_box_loads() -> None:
    # the diamond's box (0.5) holds the start's square; the diamond itself does not
    _scene([{"name": "D", "position": [0.55, 0.55], "s_max": 0.0,
             "vertices": [[0.5, 0], [0, 0.5], [-0.5, 0], [0, -0.5]]}])


@pytest.mark.parametrize("key", ["obstacle_contacts", "continuous_safety"])
def test_the_top_level_keys_must_be_booleans(key: str) -> None:
    with pytest.raises(SceneError) as info:
        _scene([], **{key: "yes"})
    assert info.value.key == key


# ---- the model -----------------------------------------------------------------------------------
@pytest.mark.parametrize("encoding", ["bigm", "bigm-tight", "log2", "segment"])
def test_a_square_rectangle_builds_the_squares_model(encoding: str) -> None:
    """``half_extents = [r, r]`` is the square of ``radius = r``: the same rows, bounds and M."""
    square = reference_problem("fig2_small").scene
    rect = square.replace(obstacles=tuple(dataclasses.replace(o, radius=None, half_extents=(o.radius, o.radius))
                                          for o in square.obstacles))
    a, b = _built(square, encoding).model, _built(rect, encoding).model
    assert (a.n_variables, a.n_rows) == (b.n_variables, b.n_rows)
    assert abs(a.A - b.A).max() == 0 and np.array_equal(a.row_lower, b.row_lower)
    assert np.array_equal(a.lb, b.lb) and np.array_equal(a.ub, b.ub)


def test_rectangle_rows_use_each_sides_own_offset() -> None:
    scene = _scene([{"name": "W", "position": [2.0, 0.35], "half_extents": [0.1, 0.6], "s_max": 0.0}])
    model = _built(scene, "bigm").model
    rows = model.row_groups["bigm_separation"]
    big_m = _built(scene, "bigm").encoding_report.details["M"]
    lower = model.row_lower[rows.start: rows.start + rows.count].reshape(4, -1)  # side by side
    assert lower[:, 0].tolist() == pytest.approx([0.3, 0.3, 0.8, 0.8])
    assert big_m == pytest.approx(0.8 + 3.0)  # max c + the widest reach: wall x 2 minus robot x down to -1


def test_a_polygon_gets_one_binary_per_edge_of_its_sum() -> None:
    scene = reference_problem("polygon_diamond").scene  # diamond + square: an octagon
    built = _built(scene, "bigm")
    assert built.model.n_binaries == 8 * scene.horizon
    assert _built(scene, "bigm-tight").model.n_binaries < built.model.n_binaries  # steps it cannot reach pruned


def test_wall_as_one_rectangle_is_smaller_than_a_row_of_squares() -> None:
    squares = _scene([{"name": f"S{i}", "position": [2.0, -0.5 + 0.2 * i], "radius": 0.1, "s_max": 0.0}
                      for i in range(6)])
    wall = _scene([{"name": "W", "position": [2.0, 0.0], "half_extents": [0.1, 0.6], "s_max": 0.0}])
    T = wall.horizon
    assert (_built(wall, "bigm").model.n_binaries, _built(squares, "bigm").model.n_binaries) == (4 * T, 24 * T)
    assert _built(wall, "bigm-tight").model.n_binaries < _built(squares, "bigm-tight").model.n_binaries
    assert _built(wall, "bigm-tight").model.n_rows < _built(squares, "bigm-tight").model.n_rows


# ---- the planner refuses what an encoding does not declare ----------------------------------------------
def test_planner_refuses_a_polygon_for_log2_naming_obstacle_shape_and_the_encodings_that_can() -> None:
    scene = reference_problem("polygon_diamond").scene
    with pytest.raises(CapabilityError) as info:
        Planner(SolveConfig(encoding="log2")).build(scene)
    message = str(info.value)
    assert "'D'" in message and "polygon" in message and "\n" not in message
    capable = message.split("encodings that can: ")[1].split(", ")
    assert {"bigm", "bigm-tight", "indicator", "segment"} <= set(capable) and "log2" not in capable
    assert "hull" not in capable


def test_cli_refuses_the_scene_with_exit_2(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "poly.toml"
    path.write_text('name = "p"\nhorizon = 5\ntau = 0.5\n[robot]\nmodel = "single_integrator"\nradius = 0.2\n'
                    'start = [0.0, 0.0]\ngoal = [4.0, 0.0]\nu_max = 1.0\n[robot.bounds]\nx = [-1.0, 5.0]\n'
                    'y = [-2.0, 2.0]\n[[obstacles]]\nname = "D"\nposition = [2.0, 0.1]\ns_max = 0.0\n'
                    'vertices = [[0.5, 0.0], [0.0, 0.5], [-0.5, 0.0], [0.0, -0.5]]\n', encoding="utf-8")
    assert main(["solve", str(path), "--encoding", "hull"]) == 2
    err = capsys.readouterr().err.strip()
    assert "obstacle 'D', a polygon" in err and "Traceback" not in err and len(err.splitlines()) == 1


# ---- continuous safety: scene key, config key, flag ------------------------------------------------------------
def test_continuous_safety_adds_segment_rows_beside_the_encoding() -> None:
    scene = reference_problem("fixed_obstacle").scene
    plain, safe = _built(scene, "bigm"), _built(scene.replace(continuous_safety=True), "bigm")
    assert "continuous_side" not in plain.model.blocks and "continuous_side" in safe.model.blocks
    extra = safe.encoding_report.details["continuous_safety"]
    assert safe.model.n_binaries == plain.model.n_binaries + extra["binaries"]
    assert safe.encoding_report.binaries == safe.model.n_binaries
    # segment is segment-safe already: nothing is added beside it
    assert "continuous_side" not in _built(scene.replace(continuous_safety=True), "segment").model.blocks


@pytest.mark.parametrize("scene_key, config_key, expected", [
    (False, True, True), (True, False, False), (True, None, True), (False, None, False)])
def test_the_config_overrides_the_scenes_continuous_safety(scene_key: bool, config_key: bool | None,
                                                            expected: bool) -> None:
    scene = reference_problem("fixed_obstacle").scene.replace(continuous_safety=scene_key)
    built = Planner(SolveConfig(continuous_safety=config_key)).build(scene)
    assert ("continuous_side" in built.model.blocks) is expected


def test_config_continuous_safety_must_be_a_boolean() -> None:
    with pytest.raises(ConfigError, match="continuous_safety: must be true or false"):
        SolveConfig(continuous_safety="yes")  # type: ignore[arg-type]


@pytest.mark.solver
def test_continuous_safety_flag_gives_the_segment_optimum_with_bigm() -> None:
    """``--continuous-safety`` on ``fixed_obstacle``: the enumeration's per-transition optimum, no corner cut."""
    scene = reference_problem("fixed_obstacle").scene
    result = Planner(SolveConfig(continuous_safety=True, time_limit=60)).solve(scene)
    assert result.status.value == "optimal"
    assert result.objective == pytest.approx(reference_problem("continuous_corner").objective, rel=1e-4)
    from modcore.verify import verify
    report = verify(scene, result, default_registry().get("dynamics", scene.robot.model)())
    assert report.ok and report.min_clearance_between_steps >= -1e-6


# ---- a start touching to the solver's tolerance (a sliced solve's next window) ------------------------------------
def _touching_scene() -> Scene:
    """The robot starts 3e-8 m inside a wall's side (the scene allows 1e-5): where a window of a sliced solve starts."""
    return _scene([{"name": "W", "position": [0.3 - 3e-8, 0.0], "half_extents": [0.1, 1.0], "s_max": 0.0}])


def test_a_start_inside_by_a_hair_keeps_its_rows_feasible() -> None:
    built = _built(_touching_scene(), "bigm")
    rows = built.model.row_groups["bigm_separation"]
    lower = built.model.row_lower[rows.start: rows.start + rows.count].reshape(4, -1)  # side by side, then steps
    assert lower[1, 0] == pytest.approx(0.3 - 3e-8, abs=1e-12)  # left of W at the start: its own value
    assert np.all(lower[1, 1:] == pytest.approx(0.3)) and np.all(lower[[0, 2, 3], 0] != lower[1, 0])


@pytest.mark.solver
@pytest.mark.parametrize("encoding", ["bigm", "bigm-tight"])
def test_a_start_inside_by_a_hair_is_not_infeasible(encoding: str) -> None:
    result = Planner(SolveConfig(encoding=encoding, time_limit=30)).solve(_touching_scene())
    assert result.status.has_solution, result.message
