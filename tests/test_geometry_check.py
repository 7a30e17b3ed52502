"""The shapely verifier: hand-made cases with known distances, and cross-checks against modcore.verify's squares."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modcore.geometry_check import (check_geometry, minkowski_difference, obstacle_outline, segment_clearance,
                                    signed_clearance)
from modcore.result import Result
from modcore.scene import ObstacleSpec, RobotSpec, Scene
from modcore.status import Status
from modcore.verify import DEFAULT_TOLERANCE, verify

FREE = 100.0
"""A velocity bound no test trajectory reaches."""


def scene_of(obstacles, robot_radius=0.5, horizon=2, **keys) -> Scene:
    """A scene of ``horizon`` steps, the robot starting at (-50, -50), far from everything."""
    robot = RobotSpec("single_integrator", robot_radius, (-50.0, -50.0), (50.0, 50.0), FREE)
    return Scene("geometry", horizon, 1.0, robot, tuple(obstacles), **keys)


def result_of(scene: Scene, robot_xy, obstacle_xy: dict) -> Result:
    """A result with the robot at ``robot_xy`` (T, 2) and each obstacle at ``obstacle_xy[name]`` (T, 2)."""
    robot_xy = np.asarray(robot_xy, float)
    robot = np.column_stack([robot_xy, np.zeros(len(robot_xy))])
    obstacles = {}
    for o in scene.obstacles:
        xy = np.asarray(obstacle_xy.get(o.name, [o.position] * len(robot_xy)), float)
        obstacles[o.name] = np.column_stack([xy, np.zeros(len(xy))])
    return Result(scene.name, Status.OPTIMAL, "test", "test", {}, scene.tau, 0.0, robot=robot,
                  controls=np.diff(robot, axis=0) / scene.tau, obstacles=obstacles)


def square(name, x, y, r, s_max=0.0, **keys) -> ObstacleSpec:
    return ObstacleSpec(name, (x, y), r, s_max, **keys)


def rectangle(name, x, y, hx, hy, s_max=0.0, **keys) -> ObstacleSpec:
    return ObstacleSpec(name, (x, y), None, s_max, half_extents=(hx, hy), **keys)


def at_steps(scene, robot_xy, obstacle_xy=None):
    return check_geometry(scene, result_of(scene, robot_xy, obstacle_xy or {}))


# ---- known distances -----------------------------------------------------------------------


@pytest.mark.parametrize("position, half, expected", [
    ((3.0, 0.0), (1.0, 2.0), 1.5),                      # beside the long side
    ((3.0, 3.0), (1.0, 1.0), math.hypot(1.5, 1.5)),     # corner to corner
    ((0.0, 4.0), (3.0, 0.5), 3.0),                      # above a wide rectangle
    ((1.0, 0.0), (1.0, 2.0), -0.5),                     # overlapping: 0.5 m to push out along x
    ((0.0, 0.0), (2.0, 0.25), -0.75),                   # centred on a flat one: out along y
])
def test_robot_against_a_rectangle_at_known_distances(position, half, expected):
    scene = scene_of([rectangle("R", *position, *half)])
    report = at_steps(scene, [(0.0, 0.0), (0.0, 0.0)])
    assert report.robot_at_steps.clearance == pytest.approx(expected, abs=1e-12)
    assert report.ok is (expected >= 0)


def test_robot_against_a_triangle_at_known_distances():
    triangle = ObstacleSpec("T", (0.0, 0.0), None, 0.0, vertices=((0.0, 0.0), (2.0, 0.0), (0.0, 2.0)))
    region_point = minkowski_difference(obstacle_outline(triangle), np.zeros((1, 2)))
    # A point robot: distance to the hypotenuse x + y = 2, and inside the distance to the nearest edge.
    assert signed_clearance(np.array([2.0, 2.0]), region_point) == pytest.approx(math.sqrt(2))
    assert signed_clearance(np.array([0.5, 0.5]), region_point) == pytest.approx(-0.5)
    assert signed_clearance(np.array([0.2, 1.0]), region_point) == pytest.approx(-0.2)
    # The square robot of half-size 0.5 at (2, 2): its corner (1.5, 1.5) is 1 / sqrt(2) from the hypotenuse.
    scene = scene_of([triangle], robot_radius=0.5)
    assert at_steps(scene, [(2.0, 2.0)] * 2).robot_at_steps.clearance == pytest.approx(1 / math.sqrt(2))
    # Left of the triangle, beside its vertical edge: 3 - 0.5.
    assert at_steps(scene, [(-3.0, 1.0)] * 2).robot_at_steps.clearance == pytest.approx(2.5)
    # Below, past the corner (2, 0): the footprint's corner (2.5, -0.5) to (2, 0).
    assert at_steps(scene, [(3.0, -1.0)] * 2).robot_at_steps.clearance == pytest.approx(math.hypot(0.5, 0.5))


def test_a_corner_cut_between_steps_has_its_exact_depth_and_place():
    # A point robot from (-1.5, 0) to (0.5, 2) on y = x + 1.5 past the corner (-1, 1) of the square [-1, 1]^2:
    # inside for x in [-1, -0.5], deepest at x = -0.75 (0.25 from both the left and the top edge).
    scene = scene_of([square("S", 0.0, 0.0, 1.0)], robot_radius=0.0)
    report = at_steps(scene, [(-1.5, 0.0), (0.5, 2.0)])
    assert report.robot_at_steps.clearance == pytest.approx(0.5)
    (cut,) = report.corner_cuts
    assert (cut.second, cut.step, cut.clearance, cut.t) == ("S", 1, pytest.approx(-0.25), pytest.approx(0.375))
    assert cut.point == pytest.approx((-0.75, 0.75))
    assert report.ok  # continuous safety off: reported, not a failure
    words = "\n".join(report.summary_lines())
    assert "deepest 0.25 m into 'S' between steps 1 and 2 at (-0.75, 0.75)" in words
    assert "--continuous-safety" in words
    strict = check_geometry(scene.replace(continuous_safety=True), result_of(scene, [(-1.5, 0.0), (0.5, 2.0)], {}))
    assert not strict.ok and "continuous_safety" in strict.failures[0]


def test_a_segment_that_misses_has_its_exact_distance():
    scene = scene_of([square("S", 0.0, 0.0, 1.0)], robot_radius=0.0)
    report = at_steps(scene, [(-3.0, 2.0), (0.0, 5.0)])  # y = x + 5: (-1, 1) is 3 / sqrt(2) away
    assert report.robot_between_steps.clearance == pytest.approx(3 / math.sqrt(2))
    assert report.corner_cuts == []


def test_an_obstacle_moving_through_a_robot_standing_still_is_caught():
    # At both steps 2 m apart; the obstacle's straight motion passes right through the robot (depth 1 at t = 0.5).
    scene = scene_of([square("M", 3.0, 0.0, 0.5, s_max=FREE)])
    report = at_steps(scene, [(0.0, 0.0)] * 2, {"M": [(3.0, 0.0), (-3.0, 0.0)]})
    assert report.robot_at_steps.clearance == pytest.approx(2.0)
    assert report.deepest_cut.clearance == pytest.approx(-1.0)
    assert report.deepest_cut.t == pytest.approx(0.5)


def test_pushing_in_contact_is_not_a_cut():
    scene = scene_of([square("P", 1.0, 0.0, 0.5, s_max=FREE)])
    report = at_steps(scene, [(0.0, 0.0), (1.0, 0.0), (1.5, 0.5)], {"P": [(1.0, 0.0), (2.0, 0.0), (2.5, 0.5)]})
    assert report.robot_between_steps.clearance == pytest.approx(0.0, abs=1e-12)
    assert report.ok and report.corner_cuts == [] and report.robot_overlaps == []


def test_obstacle_pairs_overlap_depth_and_what_is_required():
    obstacles = [square("A", 0.0, 0.0, 1.0, s_max=FREE), rectangle("B", 4.0, 0.0, 1.0, 0.5, s_max=FREE)]
    path = {"A": [(0.0, 0.0), (0.0, 0.0)], "B": [(4.0, 0.0), (1.5, 0.2)]}  # B is pushed 0.5 m into A
    robot = [(-9.0, -9.0)] * 2
    off = check_geometry(scene_of(obstacles), result_of(scene_of(obstacles), robot, path))
    (overlap,) = off.obstacle_overlaps
    assert (overlap.first, overlap.second, overlap.steps, overlap.at_start) == ("A", "B", (2,), False)
    assert overlap.depth == pytest.approx(0.5)
    assert off.ok and any("obstacle_contacts = true" in line for line in off.summary_lines())
    on = scene_of(obstacles, obstacle_contacts=True)
    report = check_geometry(on, result_of(on, robot, path))
    assert not report.ok and "'A' and 'B' overlap by 0.5 m at step 2" in report.failures[0]
    grouped = [square("A", 0.0, 0.0, 1.0, s_max=FREE, group="g"), rectangle("B", 4.0, 0.0, 1.0, 0.5, s_max=FREE, group="g")]
    same_group = scene_of(grouped, obstacle_contacts=True)
    assert check_geometry(same_group, result_of(same_group, robot, path)).pairs_checked == 0


def test_obstacle_pairs_between_steps_with_contacts_and_continuous_safety():
    obstacles = [square("A", 0.0, 0.0, 0.5), square("B", 2.0, 0.0, 0.5, s_max=FREE)]
    path = {"B": [(2.0, 0.0), (-2.0, 0.0)]}  # B jumps over A within one step
    scene = scene_of(obstacles, obstacle_contacts=True, continuous_safety=True)
    report = check_geometry(scene, result_of(scene, [(-9.0, -9.0)] * 2, path))
    assert report.obstacle_overlaps == []
    assert report.obstacles_between_steps.clearance == pytest.approx(-1.0)
    assert not report.ok and "obstacles 'A' and 'B' pass 1 m into each other" in report.failures[0]


def test_two_fixed_obstacles_are_never_a_pair():
    scene = scene_of([square("W1", 0.0, 0.0, 1.0), square("W2", 1.0, 0.0, 1.0)], obstacle_contacts=False)
    report = at_steps(scene, [(-9.0, -9.0)] * 2)
    assert report.pairs_checked == 0 and report.obstacle_overlaps == []


def test_a_result_without_a_solution_passes_trivially():
    scene = scene_of([square("S", 0.0, 0.0, 1.0)])
    empty = Result(scene.name, Status.INFEASIBLE, "test", "test", {}, scene.tau, 0.0)
    assert check_geometry(scene, empty).ok


# ---- cross-checks --------------------------------------------------------------------------

coordinate = st.floats(-4.0, 4.0, allow_nan=False, allow_subnormal=False)
half_size = st.floats(0.05, 1.5, allow_nan=False)
robot_size = st.one_of(st.just(0.0), st.floats(1e-3, 1.0))


@st.composite
def square_scenes(draw):
    """A random square scene (1-3 obstacles, some fixed) and a random 2-4 step trajectory of robot and obstacles."""
    n = draw(st.integers(1, 3))
    horizon = draw(st.integers(2, 4))
    obstacles = [square(f"O{i}", 0.0, 0.0, draw(half_size), s_max=draw(st.sampled_from([0.0, FREE])))
                 for i in range(n)]
    paths = {}
    for i, o in enumerate(obstacles):
        start = (draw(coordinate), draw(coordinate))
        obstacles[i] = square(o.name, *start, o.radius, s_max=o.s_max)
        moves = [start] + [(draw(coordinate), draw(coordinate)) for _ in range(horizon - 1)]
        paths[o.name] = [start] * horizon if o.s_max == 0 else moves
    scene = scene_of(obstacles, robot_radius=draw(robot_size), horizon=horizon)
    robot = [(draw(coordinate), draw(coordinate)) for _ in range(horizon)]
    return scene, result_of(scene, robot, paths)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(square_scenes())
def test_square_separation_agrees_with_the_verifiers_arithmetic(case):
    """At every step: inside, the penetration depth equals the square verifier's shortfall; outside, the
    Euclidean gap lies between the square gap and sqrt(2) times it; the two agree on overlap."""
    scene, result = case
    square_report = verify(scene, result)
    shapes = check_geometry(scene, result)
    worst_square = square_report.worst_separation["clearance"]
    worst_shape = shapes.robot_at_steps.clearance
    if worst_square < 0 or worst_shape < 0:
        assert worst_shape == pytest.approx(worst_square, abs=1e-9)
    else:
        assert worst_square - 1e-9 <= worst_shape <= math.sqrt(2) * worst_square + 1e-9
    overlapping = square_report.separation_violation > DEFAULT_TOLERANCE
    assert bool(shapes.robot_overlaps) is overlapping


@st.composite
def shaped_scenes(draw):
    """A random rectangle (movable), a random convex polygon (fixed: corners on an ellipse), a 2-3 step trajectory."""
    horizon = draw(st.integers(2, 3))
    sides = draw(st.integers(3, 7))
    a, b, turn = draw(half_size), draw(half_size), draw(st.floats(0.0, 2 * math.pi))
    angles = turn + 2 * math.pi * np.arange(sides) / sides
    vertices = tuple((round(a * math.cos(t), 6), round(b * math.sin(t), 6)) for t in angles)
    obstacles = [rectangle("R", draw(coordinate), draw(coordinate), draw(half_size), draw(half_size), s_max=FREE),
                 ObstacleSpec("P", (draw(coordinate), draw(coordinate)), None, 0.0, vertices=vertices)]
    scene = scene_of(obstacles, robot_radius=draw(robot_size), horizon=horizon)
    robot = [(draw(coordinate), draw(coordinate)) for _ in range(horizon)]
    moves = {"R": [obstacles[0].position] + [(draw(coordinate), draw(coordinate)) for _ in range(horizon - 1)]}
    return scene, result_of(scene, robot, moves)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shaped_scenes())
def test_rectangle_and_polygon_separation_agrees_with_the_verifiers_sides(case):
    """verify's sides (max_j n_j . d - c_j) against the shapely distances: equal when overlapping, never above;
    between steps the exact minimum is never kinder than verify's samples."""
    scene, result = case
    square_report, report = verify(scene, result), check_geometry(scene, result)
    sides, shapes = square_report.worst_separation["clearance"], report.robot_at_steps.clearance
    if sides < 0 or shapes < 0:
        assert shapes == pytest.approx(sides, abs=1e-7)
    else:
        assert sides <= shapes + 1e-9
    sampled, exact = square_report.min_clearance_between_steps, report.robot_between_steps.clearance
    if sampled < 0:  # between steps: the exact minimum is at least as deep as the sampled one
        assert exact <= sampled + 1e-7
    if exact >= 0:
        assert sampled >= -1e-9


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(square_scenes())
def test_between_steps_is_never_kinder_than_the_sampled_squares(case):
    """The exact minimum over a step is at most the verifier's 20-sample one where that one overlaps,
    and never an overlap where every sample of the square verifier is clear by more than the sampling gap."""
    scene, result = case
    sampled = verify(scene, result).min_clearance_between_steps
    exact = check_geometry(scene, result).robot_between_steps.clearance
    if sampled < 0:
        assert exact <= sampled + 1e-9
    if exact >= 0:
        assert sampled >= -1e-9


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=8, unique=True),
       st.tuples(coordinate, coordinate), st.tuples(coordinate, coordinate))
def test_the_exact_deepest_point_of_a_segment_beats_dense_sampling(points, start, end):
    """On a random convex polygon the exact segment minimum is <= every one of 400 sampled points, and close to the best."""
    region = shapely.MultiPoint(points).convex_hull
    if not isinstance(region, shapely.Polygon) or region.area < 1e-3:
        return
    clearance, t = segment_clearance(np.array([start]), np.array([end]), region)
    ts = np.linspace(0.0, 1.0, 401)
    samples = signed_clearance(np.array(start) + ts[:, None] * (np.array(end) - np.array(start)), region)
    assert clearance[0] <= samples.min() + 1e-9
    step = math.dist(start, end) / 400
    assert clearance[0] >= samples.min() - step - 1e-9
    at_t = signed_clearance(np.array(start) + t[0] * (np.array(end) - np.array(start)), region)
    assert at_t == pytest.approx(clearance[0], abs=1e-9)


# ---- the report: CLI summary and plot ------------------------------------------------------


def corner_cut_case():
    scene = scene_of([square("S", 0.0, 0.0, 1.0)], robot_radius=0.0)
    result = result_of(scene, [(-1.5, 0.0), (0.5, 2.0)], {})
    result.objective = result.J_r = result.J_o = 0.0
    return scene, result


def test_the_solve_summary_tells_the_corner_cut_in_words():
    import argparse

    from modcore.cli.solve import summary

    scene, result = corner_cut_case()
    result.verification = verify(scene, result).to_dict()
    text = summary(scene, result, argparse.Namespace(json=None, plot=None))
    assert "min clearance between steps" not in text
    assert "corner cut" in text and "deepest 0.25 m into 'S' between steps 1 and 2" in text
    assert "--continuous-safety" in text


def test_the_plot_marks_the_corner_cut_in_red():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from modcore.plot import draw_result

    scene, result = corner_cut_case()
    figure, ax = plt.subplots()
    draw_result(ax, scene, result)
    red = [line for line in ax.lines if line.get_color() == "red"]
    plt.close(figure)
    assert any(line.get_marker() == "x" and list(line.get_xdata()) == pytest.approx([-0.75]) for line in red)
    assert any(list(line.get_xdata()) == pytest.approx([-1.5, 0.5]) for line in red)  # the step's segment
