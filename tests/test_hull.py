"""The ``hull`` encoding and the model's cuts: exact, a higher root bound than ``bigm-tight``, valid cuts.

``hull`` encodes the paper's problem, so its optimum must equal the
reference's; its cost cuts may only raise the relaxation.  The cuts are
checked on their own too: the path bound against random paths, the cost
view against the objective, and the linear hull without its cuts.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import go_around_scene
from modcore.backend import SolveOptions
from modcore.config import SolveConfig
from modcore.errors import ConfigError
from modcore.model import MIQPModel
from modcore.planner import Planner
from modcore.testing.references import reference_problem
from modcore_plugins.hull import HullEncoding, path_bound

REL = 1e-4
TIME_LIMIT = 60.0


def _planner(encoding: str, **options: object) -> Planner:
    return Planner(SolveConfig(encoding=encoding, backend="scip", time_limit=TIME_LIMIT, encoding_options=options))


@pytest.mark.parametrize("name", ["one_obstacle", "fixed_obstacle", "corridor_small", "double_integrator"])
def test_hull_keeps_the_reference_optimum_and_raises_the_root_bound(name: str) -> None:
    reference = reference_problem(name)
    tight = _planner("bigm-tight").solve(reference.scene)
    hull = _planner("hull").solve(reference.scene)
    assert hull.status.value == "optimal" and hull.verification["ok"]
    assert hull.objective == pytest.approx(reference.objective, rel=REL)
    root_tight = tight.extra["backend"]["root_bound"]
    root_hull = hull.extra["backend"]["root_bound"]
    assert root_hull >= root_tight - 1e-6
    assert root_hull <= reference.objective * (1 + REL)


def test_hull_closes_most_of_the_root_gap_for_one_obstacle() -> None:
    """For a single pair the relaxation is exact: one obstacle closes nearly all of bigm-tight's root gap."""
    reference = reference_problem("one_obstacle")
    tight = _planner("bigm-tight").solve(reference.scene).extra["backend"]["root_bound"]
    hull = _planner("hull").solve(reference.scene).extra["backend"]["root_bound"]
    assert (hull - tight) / (reference.objective - tight) > 0.9


def test_all_pairs_option_keeps_the_optimum() -> None:
    """``pairs = "all"`` puts the hull on every encoded pair (slower: fig2_small is not proven in 60 s)."""
    reference = reference_problem("double_integrator")
    result = _planner("hull", pairs="all").solve(reference.scene)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(reference.objective, rel=REL)
    colliding = _planner("hull").build(reference.scene).encoding_report.details["pairs_hull"]
    every = _planner("hull", pairs="all").build(reference.scene).encoding_report.details["pairs_hull"]
    assert 0 < colliding <= every


def test_linear_hull_without_cuts_is_exact_and_cuts_hold_at_the_optimum() -> None:
    """Dropping the cuts leaves an exact encoding (same optimum); SCIP's optimum satisfies every cut."""
    reference = reference_problem("corridor_small")
    planner = _planner("hull")
    built = planner.build(reference.scene)
    with_cuts = planner.backend.solve(built.model, SolveOptions(time_limit=TIME_LIMIT))
    assert built.model.cut_violation(with_cuts.x) < 1e-5
    bare = dataclasses.replace(built.model, cone_rows=[], objective_rows=[], _cache={})
    without = planner.backend.solve(bare, SolveOptions(time_limit=TIME_LIMIT))
    assert without.objective == pytest.approx(reference.objective, rel=REL)
    assert with_cuts.objective == pytest.approx(reference.objective, rel=REL)


def test_path_bound_is_below_every_path() -> None:
    """``J_r >= J_free + q_k |p_k - f_k|^2`` for random paths (the robot cut's premise)."""
    from modcore.formulation import _cost_view

    built = _planner("hull").build(go_around_scene())

    view = _cost_view(built.scene, built.robot_dynamics, built.obstacle_dynamics, built.model,
                      built.robot_dynamics.initial_state(built.scene.robot),
                      np.array([built.obstacle_dynamics.initial_state(o) for o in built.scene.obstacles]))
    T = built.scene.horizon
    steps = np.arange(1, T)
    q, f, free = path_bound(view, T, steps)
    rng = np.random.default_rng(3)
    for _ in range(200):
        path = np.cumsum(rng.normal(scale=0.5, size=(T, 2)), axis=0)
        path[0] = view.robot_start
        cost = view.path_weight * np.sum(np.diff(path, axis=0) ** 2) + view.goal_weight * np.sum((path[-1] - view.goal) ** 2)
        bound = free + q * np.sum((path[1:] - f) ** 2, axis=1)
        assert np.all(cost >= bound - 1e-9)


def test_cost_view_adds_up_to_the_objective() -> None:
    """Robot parts + constant + obstacle parts are the whole objective (what the objective rows rely on)."""
    from modcore.formulation import _cost_view

    built = _planner("hull").build(go_around_scene())
    model = built.model
    view = _cost_view(built.scene, built.robot_dynamics, built.obstacle_dynamics, model,
                      built.robot_dynamics.initial_state(built.scene.robot),
                      np.array([built.obstacle_dynamics.initial_state(o) for o in built.scene.obstacles]))
    x = np.random.default_rng(0).normal(size=model.n_variables)
    terms = model.objective_terms(x)
    total = terms[view.robot_parts].sum() + view.robot_constant + terms[view.obstacle_parts].sum()
    assert total == pytest.approx(model.objective_value(x), rel=1e-12)


def test_unknown_pairs_option_is_refused() -> None:
    with pytest.raises(ConfigError, match="pairs"):
        HullEncoding(pairs="some")


def test_cut_rows_refuse_non_convex_input() -> None:
    model = MIQPModel()
    x = model.add_variables("x", 2)
    y = model.add_variables("y", 1, lower=0.0)
    free = model.add_variables("free", 1)
    with pytest.raises(ValueError, match="negative"):
        model.add_cone_rows("bad", [(-1.0, x[0])], y)
    with pytest.raises(ValueError, match="may be negative"):
        model.add_cone_rows("bad", [(1.0, x[0])], free)
    with pytest.raises(ValueError, match="negative"):
        model.add_objective_rows("bad", [(-1.0, x[0])], [], 0.0)


def test_cut_violation_reads_cone_and_objective_rows() -> None:
    model = MIQPModel()
    x = model.add_variables("x", 1)
    t = model.add_variables("t", 1, lower=0.0)
    model.add_squares(x, 1.0)
    model.add_cone_rows("cone", [(1.0, x)], t)
    model.add_objective_rows("floor", [(1.0, x)], [], 4.0)  # x^2 >= 4
    assert model.has_cuts and model.summary()["cone_rows"] == 1
    assert model.cut_violation(np.array([2.0, 4.0])) == pytest.approx(0.0)
    assert model.cut_violation(np.array([1.0, 4.0])) == pytest.approx(3.0)
    assert model.cut_violation(np.array([2.0, 1.0])) == pytest.approx(3.0)
    assert model.max_violation(np.array([1.0, 0.0])) == 0.0  # cuts are not feasibility


def test_backend_without_cuts_solves_the_same_problem_and_says_so() -> None:
    pytest.importorskip("cvxpy")
    reference = reference_problem("one_obstacle")
    config = SolveConfig(encoding="hull", backend="cvxpy", time_limit=TIME_LIMIT)
    result = Planner(config).solve(reference.scene)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(reference.objective, rel=REL)
    assert "cuts_ignored" in result.extra["backend"]


def test_no_jump_rows_keep_the_optimum_where_steps_are_short() -> None:
    """corridor_small: steps shorter than 2R, so opposite faces at consecutive steps are forbidden; J* stays."""
    reference = reference_problem("corridor_small")
    built = _planner("hull", pairs="all").build(reference.scene)
    assert built.encoding_report.details["no_jump_rows"] > 0
    result = _planner("hull", pairs="all").solve(reference.scene)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(reference.objective, rel=REL)
    off = _planner("hull", pairs="all", no_jump=False).build(reference.scene)
    assert off.encoding_report.details["no_jump_rows"] == 0
