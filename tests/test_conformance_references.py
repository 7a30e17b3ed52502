"""The reference problems' stored optima, recomputed from scratch.

Every number hard-coded in ``modcore/testing/references.py`` is derived again
here: by the enumeration of side choices (one Clarabel QP each, no
``modcore.formulation``), and by the closed form or the hand argument of its
docstring where there is one.  The enumeration's own solutions are checked
by ``modcore.verify``, so the two independent pieces vouch for each other.
"""

from __future__ import annotations

import ast
import inspect
import math

import numpy as np
import pytest

from modcore.backend import Status
from modcore.plugin import default_registry
from modcore.result import Result
from modcore.testing import ONE_OBSTACLE_PROBLEMS, REFERENCE_PROBLEMS, enumerate_optimum, enumeration, reference_problem
from modcore.testing.references import ENCODING_PROBLEMS
from modcore.testing.references import (
    RANDOM_SEEDS,
    random_scene,
    stand_still_objective,
    stand_still_result,
    time_limit_scene,
)
from modcore.verify import verify

ALL_PROBLEMS = sorted({*REFERENCE_PROBLEMS, *ONE_OBSTACLE_PROBLEMS, *ENCODING_PROBLEMS})


def _as_result(scene, found) -> Result:  # type: ignore[no-untyped-def]
    return Result(scene.name, Status.OPTIMAL, "enumeration", "sides", {}, scene.tau, 0.0, robot=found.robot,
                  controls=found.controls, obstacles={o.name: found.obstacles[i] for i, o in enumerate(scene.obstacles)})


@pytest.mark.parametrize("name", ALL_PROBLEMS)
def test_stored_optimum_is_the_enumeration_optimum(name: str) -> None:
    ref = reference_problem(name)
    found = enumerate_optimum(ref.scene)
    assert found.status == ref.status
    if not ref.feasible:
        assert ref.objective is None and found.objective is None
        return
    assert found.objective == pytest.approx(ref.objective, rel=1e-7)
    assert found.moved(ref.scene) == ref.moved


@pytest.mark.parametrize("name", [n for n in ALL_PROBLEMS if reference_problem(n).feasible])
def test_enumeration_solution_passes_the_verifier_at_the_stored_cost(name: str) -> None:
    ref = reference_problem(name)
    found = enumerate_optimum(ref.scene)
    dynamics = default_registry().get("dynamics", ref.scene.robot.model)()
    report = verify(ref.scene, _as_result(ref.scene, found), dynamics)
    assert report.ok, report.failures
    assert report.objective == pytest.approx(ref.objective, rel=1e-7)


def test_free_path_closed_form() -> None:
    ref = reference_problem("free_path")
    scene, w = ref.scene, ref.scene.weights
    n, d2 = scene.horizon - 1, float(np.sum(np.square(np.subtract(scene.robot.goal, scene.robot.start))))
    assert ref.objective == pytest.approx(w.alpha_r * w.alpha_re * d2 / (1 + w.alpha_re * n), rel=1e-15)
    assert ref.objective == pytest.approx(80 / 101, rel=1e-15)
    step = w.alpha_re * n / (w.alpha_re * n + 1) * math.sqrt(d2) / n
    assert step / scene.tau <= scene.robot.u_max  # the control bound is not active


def test_infeasible_scene_hand_argument() -> None:
    """At step 2 the robot's x is inside the wall's band and |y| <= 1 < R, whatever it does."""
    scene = reference_problem("infeasible_walled_goal").scene
    robot, wall = scene.robot, scene.obstacles[0]
    tau, v, a = scene.tau, robot.start_state[2], robot.u_max  # type: ignore[index]
    x_low, x_high = tau * v - tau**2 / 2 * a, tau * v + tau**2 / 2 * a
    R = robot.radius + wall.radius
    assert wall.position[0] - R < x_low and x_high < wall.position[0] + R
    assert robot.bounds["y"][1] < R and -robot.bounds["y"][0] < R  # type: ignore[index]
    assert wall.is_fixed


def test_mirrored_obstacle_has_the_same_optimum() -> None:
    assert reference_problem("fixed_obstacle_mirrored").objective == reference_problem("fixed_obstacle").objective
    below = enumerate_optimum(reference_problem("fixed_obstacle").scene)
    above = enumerate_optimum(reference_problem("fixed_obstacle_mirrored").scene)
    assert set(below.sides.values()) == {3} and set(above.sides.values()) == {2}  # below, above


def _clearance(scene, found) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``max(|dx|, |dy|) - R`` of the enumeration's optimum, shape (n, T)."""
    gap = np.max(np.abs(found.robot[None, :, :2] - found.obstacles[:, :, :2]), axis=-1)
    return gap - np.array([scene.robot.radius + o.radius for o in scene.obstacles])[:, None]


def _free_path_objective(scene) -> float:  # type: ignore[no-untyped-def]
    """The closed form of :func:`free_path` for ``scene``'s start, goal and horizon."""
    w, n = scene.weights, scene.horizon - 1
    d2 = float(np.sum(np.square(np.subtract(scene.robot.goal, scene.robot.start))))
    return w.alpha_r * w.alpha_re * d2 / (1 + w.alpha_re * n)


def test_mixed_sizes_lists_obstacles_out_of_every_order_and_each_moves_by_its_own_size() -> None:
    scene = reference_problem("mixed_sizes").scene
    names = [o.name for o in scene.obstacles]
    along_the_way = [o.name for o in sorted(scene.obstacles, key=lambda o: o.position[0])]
    orders = [names, sorted(names), sorted(names, key=str.casefold), along_the_way]
    assert len({tuple(order) for order in orders}) == len(orders)  # all four orders differ
    radii = [o.radius for o in scene.obstacles]
    assert len(set(radii)) == len(radii)
    found = enumerate_optimum(scene)
    half_width = scene.robot.bounds["y"][1]  # type: ignore[index]
    for i, obstacle in enumerate(scene.obstacles):  # each moves its minimum R - 0.3 (to 0.1 mm)
        moved = abs(found.obstacles[i, -1, 1] - found.obstacles[i, 0, 1])
        assert moved == pytest.approx(scene.robot.radius + obstacle.radius - half_width, abs=1e-4)


def test_large_m_is_the_free_path_and_needs_rows_with_m_above_15() -> None:
    ref = reference_problem("large_m")
    scene, (obstacle,) = ref.scene, ref.scene.obstacles
    assert ref.objective == pytest.approx(_free_path_objective(scene), rel=1e-15) == pytest.approx(1125 / 51)
    found = enumerate_optimum(scene)
    R = scene.robot.radius + obstacle.radius
    needed = R + found.robot[:, 0] - obstacle.position[0]  # M freeing the left side of F at each step
    assert needed.max() > 18 and np.sum(needed > 15) == 2
    # The robot's reachable box covers F's square from step 2 on, so no encoding may drop those rows.
    reach = np.minimum(scene.robot.bounds["x"][1], scene.robot.u_max * scene.tau * np.arange(scene.horizon))  # type: ignore[index]
    assert np.all(reach[1:] >= obstacle.position[0] + R) and scene.robot.bounds["x"][0] <= obstacle.position[0] - R  # type: ignore[index]
    step = np.diff(found.robot[:, 0])
    assert np.all(step / scene.tau <= scene.robot.u_max)


def test_last_step_is_decided_by_its_last_step_alone() -> None:
    ref = reference_problem("last_step")
    scene, (obstacle,) = ref.scene, ref.scene.obstacles
    R = scene.robot.radius + obstacle.radius
    assert np.max(np.abs(np.subtract(scene.robot.goal, obstacle.position))) < R  # the goal is inside G's square
    clearance = _clearance(scene, enumerate_optimum(scene))[0]
    assert clearance[-1] == pytest.approx(0.0, abs=1e-6) and clearance[:-1].min() > 0.1
    assert _free_path_objective(scene) < ref.objective  # leaving the last step out lowers J


def test_middle_step_is_decided_by_one_middle_step() -> None:
    ref = reference_problem("middle_step")
    scene, (obstacle,) = ref.scene, ref.scene.obstacles
    R = scene.robot.radius + obstacle.radius
    assert 2 * R > scene.robot.u_max * scene.tau  # no step jumps the band
    n = scene.horizon - 1
    free_x = np.arange(scene.horizon) * scene.robot.goal[0] * (10 * n / (10 * n + 1)) / n
    in_band = np.nonzero(np.abs(free_x - obstacle.position[0]) < R)[0]
    assert in_band.tolist() == [5]  # step 6 (1-based) only
    clearance = _clearance(scene, enumerate_optimum(scene))[0]
    active = np.nonzero(clearance < 1e-6)[0]
    assert active.tolist() == [5]
    assert _free_path_objective(scene) < ref.objective


@pytest.mark.parametrize("name", ALL_PROBLEMS)
def test_reference_problems_are_small(name: str) -> None:
    scene = reference_problem(name).scene
    assert scene.horizon <= 20 and len(scene.obstacles) <= 4
    assert reference_problem(name).derivation  # the derivation is written beside the value


def test_enumeration_does_not_use_the_code_it_checks() -> None:
    tree = ast.parse(inspect.getsource(enumeration))
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    assert not {m for m in imported if m and (m.startswith("modcore.") and m != "modcore.scene")}
    assert not {m for m in imported if m and m.startswith("modcore_plugins")}


def test_enumeration_agrees_with_brute_force_on_a_tiny_scene() -> None:
    """Every one of the 4^5 side assignments of a tiny scene's pairs, solved as a QP: same optimum.

    The obstacle stands in the robot's way (the enumeration needs more than
    one QP, and 192 of the 1024 assignments are feasible), so the search's
    branching and bounding are what is compared.
    """
    import itertools

    from modcore.scene import ObstacleSpec, RobotSpec, Scene

    robot = RobotSpec("single_integrator", 0.1, (0.0, 0.0), (2.0, 0.0), 1.0, bounds={"x": (-1.0, 3.0), "y": (-0.25, 0.25)})
    scene = Scene("tiny", 5, 0.5, robot, (ObstacleSpec("M", (1.0, 0.05), 0.2, 1.0),))
    problem = enumeration._Problem(scene)
    found = enumerate_optimum(scene)
    assert found.nodes > 1 and found.sides  # the obstacle is in the way
    pairs = [(0, k) for k in range(scene.horizon)]
    best = math.inf
    for sides in itertools.product(range(4), repeat=len(pairs)):
        solved = problem.solve(dict(zip(pairs, sides)))
        if solved is not None:
            best = min(best, solved[0])
    assert found.objective == pytest.approx(best, rel=1e-7)


@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_random_scenes_are_valid_and_reproducible(seed: int) -> None:
    assert random_scene(seed) == random_scene(seed)
    assert 1 <= len(random_scene(seed).obstacles) <= 3


def test_stand_still_is_feasible_on_the_time_limit_scene() -> None:
    scene = time_limit_scene()
    result = stand_still_result(scene)
    report = verify(scene, result, default_registry().get("dynamics", "single_integrator")())
    assert report.ok, report.failures
    assert report.objective == pytest.approx(stand_still_objective(scene)) == pytest.approx(180.0)
