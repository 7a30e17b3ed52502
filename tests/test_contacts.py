"""Obstacle contacts and rigid groups: which pairs are kept apart, refusals at the start, the rows in the model."""

from __future__ import annotations

import numpy as np
import pytest

from modcore.encoding import scene_pairs
from modcore.errors import SceneError
from modcore.formulation import build_model
from modcore.plugin import default_registry
from modcore.scene import Scene
from modcore.scene_io import scene_from_dict
from modcore.testing import reference_problem

ROBOT = {"model": "single_integrator", "radius": 0.2, "start": [0.0, 0.0], "goal": [4.0, 0.0], "u_max": 1.0,
         "bounds": {"x": [-1.0, 5.0], "y": [-2.0, 2.0]}}


def _scene(obstacles: list[dict], contacts: bool = True) -> Scene:
    return scene_from_dict({"name": "c", "horizon": 6, "tau": 0.5, "robot": ROBOT, "obstacles": obstacles,
                            "obstacle_contacts": contacts})


def _built(scene: Scene, encoding: str = "bigm-tight"):  # type: ignore[no-untyped-def]
    registry = default_registry()
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                       registry.get("encoding", encoding)(registry=registry))


def test_obstacles_overlapping_at_the_start_are_refused_naming_the_pair() -> None:
    obstacles = [{"name": "A", "position": [2.0, 0.0], "radius": 0.3, "s_max": 1.0},
                 {"name": "B", "position": [2.5, 0.0], "half_extents": [0.3, 0.1], "s_max": 0.0}]
    with pytest.raises(SceneError) as info:
        _scene(obstacles)
    assert info.value.key == "obstacle_contacts" and "'A' and 'B' overlap" in info.value.reason
    _scene(obstacles, contacts=False)  # the paper's model lets them overlap
    _scene([{**o, "group": "AB"} for o in obstacles])  # one rigid body


def test_two_fixed_obstacles_may_overlap_and_get_no_pair() -> None:
    scene = _scene([{"name": "W1", "position": [2.0, 0.0], "half_extents": [0.1, 1.0], "s_max": 0.0},
                    {"name": "W2", "position": [2.5, 0.9], "half_extents": [0.6, 0.1], "s_max": 0.0},
                    {"name": "A", "position": [3.5, -1.0], "radius": 0.2, "s_max": 1.0}])
    assert scene.contact_pairs() == [(0, 2), (1, 2)]


def test_a_polygon_is_never_the_first_body_of_a_pair() -> None:
    scene = _scene([{"name": "P", "position": [2.0, 1.0], "vertices": [[0, 0], [0.5, 0], [0, 0.5]], "s_max": 0.0},
                    {"name": "A", "position": [3.0, -1.0], "radius": 0.2, "s_max": 1.0}])
    assert scene.contact_pairs() == [(1, 0)]
    normals, offsets = scene.contact_sides(1, 0)
    assert len(offsets) >= 5  # triangle + square: up to 3 + 4 edges, merged where parallel


def test_scene_pairs_put_the_robot_first_then_contacts() -> None:
    scene = reference_problem("contacts_push").scene
    robot = np.arange(scene.horizon * 2).reshape(scene.horizon, 2)
    obstacles = 100 + np.arange(2 * scene.horizon * 2).reshape(2, scene.horizon, 2)
    pairs = scene_pairs(scene, robot, obstacles)
    assert pairs.n_robot == 2 and pairs.n_pairs == 3 and pairs.labels == ("A", "B", "A|B")
    assert np.array_equal(pairs.first[2], obstacles[0]) and np.array_equal(pairs.second[2], obstacles[1])
    assert pairs.offsets[2].tolist() == pytest.approx([0.6, 0.6, 0.4, 0.4])  # A 0.3 x 0.3 + B 0.3 x 0.1


def test_contact_rows_appear_only_with_the_key() -> None:
    scene = reference_problem("contacts_push").scene
    on, off = _built(scene, "bigm"), _built(scene.replace(obstacle_contacts=False), "bigm")
    assert on.model.n_binaries == off.model.n_binaries + 4 * scene.horizon


def test_pairs_that_cannot_meet_get_nothing() -> None:
    """Far apart (their reach boxes never touch): no binary, no row for the pair, with the tight forms."""
    near = _scene([{"name": "A", "position": [2.0, 1.5], "radius": 0.2, "s_max": 0.2},
                   {"name": "B", "position": [2.0, -1.5], "radius": 0.2, "s_max": 0.2}])
    far = near.replace(obstacle_contacts=False)
    assert _built(near).model.n_binaries == _built(far).model.n_binaries
    assert _built(near).encoding_report.details["pairs_never_close"] >= near.horizon


def test_a_rigid_group_moves_with_one_velocity() -> None:
    scene = reference_problem("contacts_group").scene
    model = _built(scene).model
    rows = model.row_groups["obstacle_group"]
    assert rows.count == (scene.horizon - 1) * 3  # A2 = A1 at every transition, x, y and theta
    no_group = _built(scene.replace(obstacles=tuple(o.__class__(**{**o.__dict__, "group": None})
                                                    for o in scene.obstacles))).model
    assert "obstacle_group" not in no_group.row_groups


@pytest.mark.solver
def test_the_group_reference_is_solved_to_its_optimum_with_the_group_intact() -> None:
    """``contacts_group`` through the Planner (bigm-tight): the enumeration's J*, both halves moved alike."""
    from modcore.config import SolveConfig
    from modcore.planner import Planner

    ref = reference_problem("contacts_group")
    result = Planner(SolveConfig(encoding="bigm-tight", time_limit=60)).solve(ref.scene)
    assert result.status.value == "optimal", result.message
    assert result.objective == pytest.approx(ref.objective, rel=1e-4)
    a1, a2 = (np.asarray(result.obstacles[n])[:, :2] for n in ("A1", "A2"))
    assert np.allclose(a2 - a1, a2[0] - a1[0], atol=1e-6)  # rigid: the same displacement at every step
