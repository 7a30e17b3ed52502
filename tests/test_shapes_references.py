"""The shape, contact and continuous-safety references, recomputed, and the enumeration's geometry cross-checked.

Every optimum stored for :data:`SHAPE_PROBLEMS`, :data:`CONTACT_PROBLEMS` and
:data:`GROUP_PROBLEMS` and :data:`CONTINUOUS_PROBLEMS` is derived again by the enumeration (its own
half-planes and convex hull, no shapely, no ``modcore.encodings``); the
numbers the docstrings quote for the wrong models (a rectangle as a square
of ``max`` or ``min``, a polygon as its box, contacts off, no group, no
continuous safety) are recomputed too, so each reference really tells them
apart; and the enumeration's Minkowski sums agree with ``modcore.shapes``
(shapely) on the edges.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from modcore.backend import Status
from modcore.plugin import default_registry
from modcore.result import Result
from modcore.scene import ObstacleSpec
from modcore.shapes import minkowski_outline, separation_sides
from modcore.testing import enumerate_optimum, reference_problem
from modcore.testing.enumeration import convex_hull, minkowski_sides
from modcore.testing.references import CONTACT_PROBLEMS, CONTINUOUS_PROBLEMS, GROUP_PROBLEMS, SHAPE_PROBLEMS
from modcore.verify import verify

NEW_PROBLEMS = sorted({*SHAPE_PROBLEMS, *CONTACT_PROBLEMS, *GROUP_PROBLEMS, *CONTINUOUS_PROBLEMS})


@pytest.mark.parametrize("name", NEW_PROBLEMS)
def test_stored_optimum_is_the_enumeration_optimum(name: str) -> None:
    ref = reference_problem(name)
    found = enumerate_optimum(ref.scene)
    assert found.status == "optimal"
    assert found.objective == pytest.approx(ref.objective, rel=1e-7)
    assert found.moved(ref.scene) == ref.moved


@pytest.mark.parametrize("name", NEW_PROBLEMS)
def test_enumeration_solution_passes_the_verifier_at_the_stored_cost(name: str) -> None:
    ref = reference_problem(name)
    found = enumerate_optimum(ref.scene)
    result = Result(ref.scene.name, Status.OPTIMAL, "enumeration", "sides", {}, ref.scene.tau, 0.0, robot=found.robot,
                    controls=found.controls,
                    obstacles={o.name: found.obstacles[i] for i, o in enumerate(ref.scene.obstacles)})
    report = verify(ref.scene, result, default_registry().get("dynamics", ref.scene.robot.model)())
    assert report.ok, report.failures
    assert report.objective == pytest.approx(ref.objective, rel=1e-7)


def _with_obstacle(name: str, index: int, **changes: object):  # type: ignore[no-untyped-def]
    scene = reference_problem(name).scene
    obstacles = list(scene.obstacles)
    obstacles[index] = dataclasses.replace(obstacles[index], **changes)
    return scene.replace(obstacles=tuple(obstacles))


def _optimum(scene) -> float:  # type: ignore[no-untyped-def]
    found = enumerate_optimum(scene)
    assert found.objective is not None
    return found.objective


@pytest.mark.parametrize("changes, expected", [
    ({"half_extents": None, "radius": 0.6}, 0.8422657623398351),  # the square of max(hx, hy)
    ({"half_extents": None, "radius": 0.1}, 80 / 101),  # the square of min(hx, hy): the free path
])
def test_rectangle_wall_tells_the_squares_apart(changes: dict, expected: float) -> None:
    J = _optimum(_with_obstacle("rectangle_wall", 0, **changes))
    assert J == pytest.approx(expected, rel=1e-7)
    assert abs(J - reference_problem("rectangle_wall").objective) > 1e-3  # type: ignore[operator]


def test_polygon_diamond_is_not_its_box() -> None:
    box = _with_obstacle("polygon_diamond", 0, vertices=None, radius=0.5)
    assert _optimum(box) == pytest.approx(reference_problem("fixed_obstacle").objective, rel=1e-7)
    assert reference_problem("polygon_diamond").objective < reference_problem("fixed_obstacle").objective - 1e-2


def test_contacts_change_the_optimum() -> None:
    off = reference_problem("contacts_push").scene.replace(obstacle_contacts=False)
    assert _optimum(off) == pytest.approx(1.5970254739294774, rel=1e-7)
    scene = reference_problem("contacts_group").scene
    apart = scene.replace(obstacles=tuple(dataclasses.replace(o, group=None) for o in scene.obstacles))
    assert _optimum(apart) == pytest.approx(3.1631986415043514, rel=1e-7)


def test_continuous_safety_changes_the_optimum() -> None:
    step_only = reference_problem("continuous_corner").scene.replace(continuous_safety=False)
    assert _optimum(step_only) == pytest.approx(reference_problem("fixed_obstacle").objective, rel=1e-7)


@pytest.mark.parametrize("vertices", [
    ((0.5, 0.0), (0.0, 0.5), (-0.5, 0.0), (0.0, -0.5)),
    ((0.0, 0.0), (1.0, 0.2), (0.3, 0.9)),
    ((-0.4, -0.1), (0.6, -0.3), (0.8, 0.4), (0.1, 0.7), (-0.5, 0.3)),
])
@pytest.mark.parametrize("box", [(0.2, 0.2), (0.0, 0.0), (0.3, 0.05)])
def test_enumeration_minkowski_sum_matches_shapely(vertices: tuple, box: tuple) -> None:
    """The enumeration's own hull and the core's shapely sum have the same edges (normals and offsets)."""
    mine = minkowski_sides(box, np.array(vertices))
    theirs = separation_sides(box, second_outline=vertices)
    key = lambda sides: sorted(zip(np.round(sides[0][:, 0], 9), np.round(sides[0][:, 1], 9), np.round(sides[1], 9)))  # noqa: E731
    assert key(mine) == key(theirs)
    assert len(minkowski_outline(box, vertices)) == len(convex_hull(
        (np.array(vertices)[:, None, :] + np.array([(-box[0], -box[1]), (box[0], -box[1]), (box[0], box[1]),
                                                     (-box[0], box[1])])[None]).reshape(-1, 2)))


def test_rectangle_sides_are_the_papers_order() -> None:
    normals, offsets = separation_sides((0.2, 0.2), (0.1, 0.6))
    assert normals.tolist() == [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
    assert offsets.tolist() == pytest.approx([0.3, 0.3, 0.8, 0.8])
    square = ObstacleSpec("S", (0.0, 0.0), 0.5, 0.0)
    assert square.extents == (0.5, 0.5) and square.shape == "square"
