"""Objective caps (``modcore.cost_bounds``): every trajectory costing at most the cap lies inside its boxes.

The bounds are checked on random trajectories of random scenes (hypothesis)
against the cost the spec defines, computed by ``modcore.costs``; then on
solved scenes: a capped solve reaches the uncapped optimum, the optimum lies
inside the capped model, and warm starts are completed with the encoding's
variables.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_obstacle, make_robot, make_scene, push_scene
from modcore.config import SolveConfig
from modcore.cost_bounds import cap_bounds, free_path_cost
from modcore.costs import compute_costs
from modcore.errors import ConfigError
from modcore.formulation import build_model
from modcore.planner import Planner
from modcore.scene import Weights
from modcore.testing.references import reference_problem
from modcore.warm_start import complete_warm_start, fix_known_variables, warm_start_vector

TOL = 1e-9


@st.composite
def trajectories(draw):  # type: ignore[no-untyped-def]
    """A random scene and a random robot/obstacle trajectory in it (dynamics only, no collision)."""
    T = draw(st.integers(2, 9))
    tau = draw(st.sampled_from([0.25, 0.5, 1.0]))
    weights = Weights(
        alpha_r=draw(st.sampled_from([0.0, 0.5, 2.0])),
        alpha_o=draw(st.sampled_from([0.0, 1.0, 100.0])),
        alpha_re=draw(st.sampled_from([0.0, 1.0, 10.0])),
    )
    n = draw(st.integers(0, 3))
    obstacles = tuple(
        make_obstacle(f"O{i}", (1.0 + i, 0.2 * i), weight=draw(st.sampled_from([0.0, 0.5, 1.0, 3.0])))
        for i in range(n)
    )
    scene = make_scene(horizon=T, tau=tau, weights=weights, obstacles=obstacles)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = draw(st.sampled_from([0.01, 0.3, 2.0]))
    robot = np.zeros((T, 3))
    robot[0, :2] = scene.robot.start
    robot[1:] = robot[0] + np.cumsum(rng.normal(0, scale, (T - 1, 3)), axis=0)
    obs = np.zeros((n, T, 3))
    for i, o in enumerate(obstacles):
        obs[i, 0, :2] = o.position
        obs[i, 1:] = obs[i, 0] + np.cumsum(rng.normal(0, scale, (T - 1, 3)), axis=0)
    return scene, robot, obs


@settings(max_examples=300, deadline=None)
@given(trajectories(), st.sampled_from([1.0, 1.0 + 1e-3, 2.0]))
def test_every_trajectory_under_the_cap_lies_in_its_boxes(case, factor) -> None:  # type: ignore[no-untyped-def]
    scene, robot, obs = case
    cost = compute_costs(scene, robot, obs, (0, 1, 2)).objective
    bounds = cap_bounds(scene, cost * factor)
    assert bounds.feasible
    T = scene.horizon
    assert np.all(np.linalg.norm(robot[:, :2] - bounds.robot_center, axis=1) <= bounds.robot_radius + TOL)
    assert np.all(np.abs(np.diff(robot, axis=0)) <= bounds.robot_step + TOL)
    for i in range(len(scene.obstacles)):
        assert np.all(np.abs(obs[i] - obs[i, 0]) <= bounds.obstacle_displacement[i][:, None] + TOL)
        velocity = np.diff(obs[i], axis=0) / scene.tau
        assert np.all(np.abs(velocity) <= bounds.obstacle_speed[i] + TOL)
    assert bounds.robot_radius.shape == (T,)


def test_the_free_path_is_the_cheapest_trajectory_and_a_lower_cap_is_refused() -> None:
    scene = push_scene()
    planner = Planner(SolveConfig(encoding="bigm-tight"))
    dynamics = planner.robot_dynamics(scene)
    with pytest.raises(ConfigError, match="below the free path's cost"):
        build_model(scene, dynamics, planner.obstacle_dynamics, planner.encoding, 0.5 * free_path_cost(scene))
    assert cap_bounds(scene, free_path_cost(scene)).feasible


@pytest.mark.parametrize("name", ["one_obstacle", "fig2_small", "double_integrator"])
def test_a_capped_solve_keeps_the_optimum_and_shrinks_the_encoding(name: str) -> None:
    ref = reference_problem(name)
    planner = Planner(SolveConfig(encoding="bigm-tight", time_limit=60))
    plain = planner.solve_window(ref.scene)
    assert plain.status.value == "optimal"
    capped = planner.solve_window(ref.scene, objective_cap=plain.objective)
    assert capped.status.value == "optimal" and capped.verification["ok"]
    assert capped.objective == pytest.approx(ref.objective, rel=1e-4)
    assert capped.model["objective_cap"] >= plain.objective
    assert capped.model["binaries"] <= plain.model["binaries"]
    assert capped.model["encoding"]["M_max"] <= plain.model["encoding"]["M_max"] + TOL
    # The optimum itself lies inside the capped model (bounds and rows).
    built = planner.build(ref.scene)
    capped_model = build_model(ref.scene, planner.robot_dynamics(ref.scene), planner.obstacle_dynamics,
                               planner.encoding, plain.objective)
    x = warm_start_vector(capped_model, plain)
    known = np.isfinite(x)
    assert np.all(x[known] >= capped_model.model.lb[known] - 1e-7)
    assert np.all(x[known] <= capped_model.model.ub[known] + 1e-7)
    assert built.model.n_binaries >= capped_model.model.n_binaries


def test_a_warm_start_is_completed_with_the_encodings_variables() -> None:
    ref = reference_problem("fig2_small")
    planner = Planner(SolveConfig(encoding="bigm-tight", time_limit=30))
    solved = planner.solve_window(ref.scene)
    built = planner.build(ref.scene)
    partial = warm_start_vector(built, solved)
    assert np.isnan(partial).sum() == built.model.n_binaries
    fixed = fix_known_variables(built.model, partial)
    assert np.all(fixed.lb[np.isfinite(partial)] == fixed.ub[np.isfinite(partial)])
    from modcore.backend import SolveOptions

    completed, how = complete_warm_start(built.model, partial, planner.backend, SolveOptions(time_limit=10))
    assert how.startswith("completed"), how
    assert not np.isnan(completed).any()
    assert built.model.max_violation(completed) <= 1e-6
    assert built.model.objective_value(completed) == pytest.approx(solved.objective, rel=1e-6)
    again = planner.solve_window(ref.scene, warm_start=solved, objective_cap=solved.objective)
    assert again.extra["warm_start"]["completion"].startswith("completed")
    assert again.objective == pytest.approx(solved.objective, rel=1e-4)


def test_the_warmstart_strategy_caps_its_exact_solve() -> None:
    ref = reference_problem("corridor_small")
    result = Planner(SolveConfig(encoding="bigm-tight", slicing="warmstart", slices=2, time_limit=60)).solve(ref.scene)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(ref.objective, rel=1e-4)
    assert result.model["objective_cap"] >= result.objective
    assert result.extra["warm_start"]["completion"].startswith("completed")


def test_objective_cap_config_and_flag_are_checked(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match="objective_cap"):
        SolveConfig(objective_cap=-1.0)
    with pytest.raises(ConfigError, match="objective_cap"):
        SolveConfig(objective_cap="high")  # type: ignore[arg-type]
    from modcore.cli import main

    scene = ref_scene_file(tmp_path)
    out = tmp_path / "r.json"
    assert main(["solve", str(scene), "--encoding", "bigm-tight", "--objective-cap", "50", "--json", str(out),
                 "--quiet", "--time-limit", "30"]) == 0
    assert json.loads(out.read_text())["model"]["objective_cap"] == pytest.approx(50.0, rel=1e-5)
    assert main(["solve", str(scene), "--objective-cap", "0.001", "--quiet"]) == 2


def ref_scene_file(tmp_path):  # type: ignore[no-untyped-def]
    """The tiny push scene as a TOML file."""
    from modcore.scenegen import scene_to_toml

    path = tmp_path / "push.toml"
    path.write_text(scene_to_toml(make_scene(robot=make_robot(bounds={"x": (-0.5, 2.5), "y": (-0.1, 0.1)}), name="push")))
    return path


@pytest.mark.parametrize("name", ["one_obstacle", "fig2_small", "corridor_small", "double_integrator"])
def test_probing_under_the_cap_keeps_the_optimum(name: str) -> None:
    """Probing fixes only binaries no solution under the cap can use: the capped optimum survives it."""
    from modcore.probing import probe_binaries

    ref = reference_problem(name)
    planner = Planner(SolveConfig(encoding="bigm-tight", time_limit=60))
    solved = planner.solve_window(ref.scene)
    built = build_model(ref.scene, planner.robot_dynamics(ref.scene), planner.obstacle_dynamics,
                        planner.encoding, solved.objective)
    qp = planner._backend_named("qpsolvers")
    probed, report = probe_binaries(built.model, solved.objective, qp, seconds=30)
    assert report.qps >= 1 and not report.infeasible and report.stopped == "done"
    assert report.root_bound is not None and report.root_bound <= solved.objective * (1 + 1e-6)
    fixed = probed.binary & (probed.lb == probed.ub)
    assert int(fixed.sum()) >= report.fixed
    # The optimum with its binaries completed is feasible in the probed model.
    from modcore.backend import SolveOptions

    x, how = complete_warm_start(probed, warm_start_vector(built, solved), planner.backend, SolveOptions(time_limit=10))
    assert how.startswith("completed"), how
    assert probed.max_violation(x) <= 1e-6
    again = Planner(SolveConfig(encoding="bigm-tight", time_limit=60, probe=True)).solve_window(
        ref.scene, objective_cap=solved.objective)
    assert again.status.value == "optimal" and again.objective == pytest.approx(ref.objective, rel=1e-4)
    assert again.extra["probe"]["qps"] >= 1


def test_probing_rules_out_a_cap_below_the_relaxation() -> None:
    """A cap below the relaxation's optimum: the relaxation is above it, nothing is fixed, and it says so."""
    from modcore.probing import probe_binaries

    ref = reference_problem("fig2_small")
    planner = Planner(SolveConfig(encoding="bigm-tight"))
    built = planner.build(ref.scene)
    probed, report = probe_binaries(built.model, 1e-3, planner._backend_named("qpsolvers"), seconds=10)
    assert probed is built.model and report.fixed == 0 and report.infeasible
    assert "above the cap" in report.stopped
    with pytest.raises(ConfigError, match="probe_share"):
        SolveConfig(probe_share=1.5)


def test_scip_stops_at_the_objective_it_is_asked_to_reach() -> None:
    """``stop_at_objective`` (SCIP's limits/primal): the solve ends at the first incumbent that good."""
    ref = reference_problem("corridor_small")
    planner = Planner(SolveConfig(encoding="bigm", time_limit=60))
    stop = ref.objective * 3
    result = planner.solve_window(ref.scene, stop_at_objective=stop)
    assert result.status.value == "feasible" and result.verification["ok"]
    assert result.objective <= stop * (1 + 1e-6)
    assert result.extra["backend"]["scip_status"] == "primallimit"
