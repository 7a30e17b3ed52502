"""The fast first plan (issue 16.4): short windows on the obstacles in reach, then the exact solve from it.

The default command (``uniform``, ``m = 1``) with a time limit on a scene of at least
``first_plan_size`` obstacle-steps runs ``capped`` with ``incumbent = "windows"``
(:func:`modcore_plugins.strategies.exact.capped.first_plan_windows`); without a limit, or on
a smaller scene, it is the plain exact solve it always was.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

import modcore
from modcore.backend import Status
from modcore.errors import ModcoreError
from modcore.scene import ObstacleSpec
from modcore.scenegen import random_scene
from modcore_plugins.strategies.exact import capped

from conftest import SOLVER_TIME_LIMIT


def crowded_scene() -> modcore.Scene:
    """24 obstacles, T = 12 (1,056 bigm binaries): SCIP proves nothing in 2 s, two-transition windows take ~0.2 s."""
    return random_scene(24, seed=3, width=12.0, height=8.0, horizon=12, tau=1.0, name="crowded")


def _dynamics(scene: modcore.Scene) -> object:
    return modcore.Planner().robot_dynamics(scene)


# ---- no solver ---------------------------------------------------------------------------------

def test_step_reach_of_both_robot_models() -> None:
    scene = crowded_scene()
    assert capped.step_reach(scene, _dynamics(scene)) == pytest.approx(np.sqrt(2) * scene.tau * scene.robot.u_max)
    robot = dataclasses.replace(scene.robot, model="double_integrator", u_max=1.0, v_max=2.0)
    di = dataclasses.replace(scene, robot=robot)
    assert capped.step_reach(di, _dynamics(di)) == pytest.approx(np.sqrt(2) * (2.0 + 0.5))
    unbounded = dataclasses.replace(scene, robot=dataclasses.replace(robot, v_max=None))
    assert capped.step_reach(unbounded, _dynamics(unbounded)) is None  # no speed bound: nothing is dropped


def test_near_obstacles_keeps_every_obstacle_the_robot_can_touch() -> None:
    scene = dataclasses.replace(crowded_scene(), horizon=3)
    near, kept = capped.near_obstacles(scene, _dynamics(scene))
    assert 0 < len(kept) < len(scene.obstacles)
    assert [o.name for o in near.obstacles] == [scene.obstacles[i].name for i in kept]
    start = np.asarray(scene.robot.start)
    for index, obstacle in enumerate(scene.obstacles):
        distance = float(np.hypot(*(np.asarray(obstacle.position) - start)))
        # Two steps of 2.83 m, plus the squares' corners: nothing closer is dropped.
        if distance <= 2 * np.sqrt(2) * 2.0 + np.sqrt(2) * (scene.robot.radius + obstacle.radius):
            assert index in kept, obstacle.name
    apart = dataclasses.replace(scene, obstacles=(
        ObstacleSpec(name="A", position=(2.0, 4.0), radius=0.3, s_max=1.0),
        ObstacleSpec(name="B", position=(11.0, 7.0), radius=0.3, s_max=1.0)))
    assert capped.near_obstacles(apart, _dynamics(apart))[1] == [0]
    contacts = dataclasses.replace(apart, obstacle_contacts=True)  # pushing A into B would matter: keep both
    assert capped.near_obstacles(contacts, _dynamics(contacts))[1] == [0, 1]


def test_standing_still_only_when_the_robot_can_stop() -> None:
    scene = crowded_scene()
    still = capped.standing_still(scene, _dynamics(scene))
    assert still is not None and modcore.verify(scene, still).ok
    assert still.J_o == 0.0
    robot = dataclasses.replace(scene.robot, model="double_integrator", u_max=1.0, v_max=2.0,
                                start_state=(*scene.robot.start, 1.0, 0.0))
    moving = dataclasses.replace(scene, robot=robot)
    assert capped.standing_still(moving, _dynamics(moving)) is None


def test_a_bad_first_plan_option_is_refused_naming_it() -> None:
    with pytest.raises(ModcoreError, match="first_plan") as info:
        modcore.Planner(modcore.SolveConfig(slicing_options={"first_plan": "sometimes"}))
    assert "\n" not in str(info.value)


# ---- with SCIP -----------------------------------------------------------------------------------

@pytest.mark.solver
def test_fast_path_returns_a_verified_plan_where_the_exact_solve_cannot_finish_in_2_s() -> None:
    scene = crowded_scene()
    plain = modcore.solve(scene, time_limit=2.0, slicing_options={"first_plan": "never"})
    assert plain.status is not Status.OPTIMAL and "first_plan" not in plain.slicing
    began = time.perf_counter()
    result = modcore.solve(scene, time_limit=2.0, slicing_options={"first_plan": "always"})
    seconds = time.perf_counter() - began
    assert result.status in (Status.FEASIBLE, Status.OPTIMAL), result.message
    assert result.verification["ok"] and modcore.verify(scene, result).ok
    assert result.slicing["first_plan"] is True and result.slicing["warm_start"]["source"] == "windows"
    still = capped.standing_still(scene, _dynamics(scene))
    assert still is not None and result.objective <= still.objective + 1e-9  # never worse than moving nothing
    assert result.slicing["warm_start"]["solved"] >= 1
    assert result.objective >= capped.free_path_cost(scene) - 1e-9  # nothing beats the robot alone
    assert seconds <= 1.1 * 2.0 + 2.0


@pytest.mark.solver
def test_the_first_plan_path_ends_at_the_exact_optimum_given_the_time() -> None:
    obstacle = ObstacleSpec(name="A", position=(1.0, 0.0), radius=0.3, s_max=1.0)
    scene = random_scene(0, seed=0, width=3.0, height=2.0, horizon=7, tau=0.5, name="one")
    scene = dataclasses.replace(scene, obstacles=(obstacle,), robot=dataclasses.replace(
        scene.robot, start=(0.0, 0.0), goal=(2.0, 0.0), bounds={"x": (-0.5, 2.5), "y": (-1.0, 1.0)}, u_max=1.0))
    plain = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT)
    assert "first_plan" not in plain.slicing  # 1 obstacle x 6 transitions: below auto's threshold
    fast = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT, slicing_options={"first_plan": "always"})
    assert plain.status is Status.OPTIMAL and fast.status is Status.OPTIMAL, fast.message
    assert fast.slicing["first_plan"] is True
    assert fast.objective == pytest.approx(plain.objective, rel=1e-4)  # both optimal within SCIP's gap
    assert modcore.verify(scene, fast).ok


@pytest.mark.solver
def test_no_time_limit_is_the_plain_exact_solve() -> None:
    obstacle = ObstacleSpec(name="A", position=(1.0, 0.05), radius=0.3, s_max=1.0)
    scene = random_scene(0, seed=0, width=3.0, height=2.0, horizon=6, tau=0.5, name="unlimited")
    scene = dataclasses.replace(scene, obstacles=(obstacle,), robot=dataclasses.replace(
        scene.robot, start=(0.0, 0.0), goal=(2.0, 0.0), bounds={"x": (-0.5, 2.5), "y": (-1.0, 1.0)}, u_max=1.0))
    result = modcore.solve(scene, slicing_options={"first_plan": "always"})
    assert result.status is Status.OPTIMAL and "first_plan" not in result.slicing
    assert "warm_start" not in result.slicing


@pytest.mark.solver
def test_a_long_horizon_past_the_window_share_is_held_still_in_one_piece() -> None:
    scene = dataclasses.replace(crowded_scene(), horizon=400)
    began = time.perf_counter()
    result = modcore.solve(scene, time_limit=1.0, slicing_options={"first_plan": "always"})
    seconds = time.perf_counter() - began
    assert result.status is Status.FEASIBLE and result.verification["ok"], result.message
    record = result.slicing["warm_start"]
    assert record["still"] >= 1 and sum(record["windows"]) == scene.horizon - 1
    assert seconds <= 1.1 * 1.0 + 2.0 + 1.0  # + 1 s: verifying and checking 400 steps of 24 obstacles


@pytest.mark.solver
def test_a_skipped_exact_solve_reports_the_robot_cost_alone_as_a_proven_bound(
        tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    import json

    from modcore.backend import relative_gap
    from modcore.result_provenance import BOUND_SOURCES
    from modcore.verify_file import verify_file

    obstacle = ObstacleSpec(name="A", position=(1.0, 0.0), radius=0.3, s_max=1.0)
    scene = random_scene(0, seed=0, width=3.0, height=2.0, horizon=7, tau=0.5, name="skipped")
    scene = dataclasses.replace(scene, obstacles=(obstacle,), robot=dataclasses.replace(
        scene.robot, start=(0.0, 0.0), goal=(2.0, 0.0), bounds={"x": (-0.5, 2.5), "y": (-0.1, 0.1)}, u_max=1.0))
    monkeypatch.setattr(capped, "exact_phase_seconds", lambda scene: 1e9)  # never time for the exact solve
    result = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT, slicing_options={"first_plan": "always"})
    assert result.status is Status.FEASIBLE and result.verification["ok"], result.message
    assert result.slicing["warm_start"]["exact"] == "skipped: not enough time left"
    free = capped.free_path_cost(scene)  # 0.5 * 10 * 4 / (1 + 10 * 6) = 0.3279
    assert free == pytest.approx(0.5 * 10.0 * 4.0 / (1.0 + 10.0 * 6))
    assert result.best_bound == pytest.approx(free) and result.best_bound <= result.objective
    assert result.mip_gap == pytest.approx(relative_gap(result.objective, free)) and result.mip_gap > 0
    assert (result.bound_source, result.gap_meaning) == ("free_path", BOUND_SOURCES["free_path"])
    path = tmp_path / "result.json"
    result.write_json(path)
    assert verify_file(scene, path).ok  # a bound <= the objective, with its gap, passes the file check
    data = json.loads(path.read_text())
    data["best_bound"] = data["objective"] * 1.01  # a bound above the objective is not one
    path.write_text(json.dumps(data))
    assert not verify_file(scene, path).ok


@pytest.mark.solver
def test_an_exact_solve_that_ends_without_a_bound_keeps_the_robot_cost_alone_as_one(
        monkeypatch: pytest.MonkeyPatch) -> None:
    obstacle = ObstacleSpec(name="A", position=(1.0, 0.0), radius=0.3, s_max=1.0)
    scene = random_scene(0, seed=0, width=3.0, height=2.0, horizon=7, tau=0.5, name="unbounded")
    scene = dataclasses.replace(scene, obstacles=(obstacle,), robot=dataclasses.replace(
        scene.robot, start=(0.0, 0.0), goal=(2.0, 0.0), bounds={"x": (-0.5, 2.5), "y": (-0.1, 0.1)}, u_max=1.0))

    def no_bound(self, scene, solver, warm, start):  # type: ignore[no-untyped-def]
        """The exact solve stopped at its limit with the start and no bound (RANDOM-100 at 20 s)."""
        return dataclasses.replace(warm, status=Status.FEASIBLE, best_bound=None, mip_gap=None), []

    monkeypatch.setattr(capped.CappedExact, "_capped_rounds", no_bound)
    result = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT, slicing_options={"first_plan": "always"})
    assert result.status is Status.FEASIBLE and result.verification["ok"], result.message
    assert result.best_bound == pytest.approx(capped.free_path_cost(scene)) and result.bound_source == "free_path"
    assert 0 < result.mip_gap < 1


def test_a_solver_bound_above_the_robot_cost_alone_is_kept() -> None:
    scene = crowded_scene()
    free = capped.free_path_cost(scene)
    plan = modcore.Result(scene=scene.name, status=Status.FEASIBLE, backend="scip", encoding="bigm", slicing={},
                          tau=scene.tau, solve_seconds=1.0, objective=10 * free + 1.0, best_bound=2 * free,
                          mip_gap=0.5, robot=np.zeros((scene.horizon, 2)))
    kept = capped.with_path_bound(plan, scene, _dynamics(scene))
    assert kept.best_bound == 2 * free and kept.bound_source == plan.bound_source
    raised = capped.with_path_bound(dataclasses.replace(plan, best_bound=0.5 * free), scene, _dynamics(scene))
    assert raised.best_bound == pytest.approx(free) and raised.bound_source == "free_path"


@pytest.mark.solver
def test_capped_falls_back_on_the_short_windows_when_its_uniform_pass_finds_nothing(
        tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    from modcore.verify_file import verify_file
    from modcore_plugins.strategies.sliced.uniform import UniformSlicing

    scene = crowded_scene()
    real_run = UniformSlicing.run

    def nothing(self, scene, slices, solver):  # type: ignore[no-untyped-def]
        """The uniform pass of ROBOT-74 at 5-20 s: no window finishes."""
        found = real_run(self, scene, slices, solver)
        return dataclasses.replace(found, status=Status.NO_SOLUTION, robot=None, controls=None, obstacles=None,
                                   objective=None, J_r=None, J_o=None, best_bound=None, mip_gap=None)

    monkeypatch.setattr(UniformSlicing, "run", nothing)
    result = modcore.solve(scene, slicing="capped", time_limit=4.0)
    record = result.slicing["warm_start"]
    assert record["uniform_status"] == "no_solution" and record["fallback"] == "windows", record
    assert record["fallback_status"] == "feasible" and record["fallback_windows"] >= 1
    assert result.has_solution and result.verification["ok"] and modcore.verify(scene, result).ok, result.message
    assert result.objective <= record["fallback_objective"] + 1e-6  # the exact phase starts from it, never worse
    path = tmp_path / "result.json"
    result.write_json(path)
    assert verify_file(scene, path).ok
