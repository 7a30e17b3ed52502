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
from modcore.encodings import path_bound
from modcore.errors import ConfigError
from modcore.model import MIQPModel
from modcore.planner import Planner
from modcore.testing.references import reference_problem
from modcore_plugins.encodings.hull import HullEncoding

REL = 1e-4
TIME_LIMIT = 60.0


def _cost_view_of(built):  # type: ignore[no-untyped-def]
    """The CostView the encoding saw when ``built`` was made (rebuilt from its parts)."""
    from modcore.formulation import _cost_view

    scene = built.scene
    return _cost_view(scene, built.robot_dynamics, built.obstacle_dynamics, built.model,
                      built.robot_dynamics.initial_state(scene.robot),
                      np.array([built.obstacle_dynamics.initial_state(o) for o in scene.obstacles]))


def _planner(encoding: str, **options: object) -> Planner:
    return Planner(SolveConfig(encoding=encoding, backend="scip", time_limit=TIME_LIMIT, encoding_options=options))


@pytest.mark.parametrize("name", ["one_obstacle", "fixed_obstacle", "corridor_small", "double_integrator"])
def test_hull_keeps_the_reference_optimum_and_raises_the_root_bound(name: str) -> None:
    reference = reference_problem(name)
    tight = _planner("bigm-tight").solve(reference.scene)
    hull = _planner("hull").solve(reference.scene)
    assert hull.status.value == "optimal" and hull.verification["ok"]
    assert hull.objective == pytest.approx(reference.objective, rel=REL)
    root_tight = tight.extra["anytime"]["root_bound"]
    root_hull = hull.extra["anytime"]["root_bound"]
    assert root_hull >= root_tight - 1e-6
    assert root_hull <= reference.objective * (1 + REL)


def conic_relaxation(model: MIQPModel, with_cuts: bool = True) -> float:
    """The continuous relaxation of ``model`` with its cuts as cones, by cvxpy and Clarabel (no binaries)."""
    import cvxpy as cp

    n = model.n_variables
    x, t = cp.Variable(n), cp.Variable(n)
    half = 0.5 * model.P.diagonal()
    sq = np.flatnonzero(half > 0)
    a, lower, upper, lb, ub = model.A.tocsr(), model.row_lower, model.row_upper, model.lb, model.ub
    rows = [a[np.isfinite(lower)] @ x >= lower[np.isfinite(lower)], a[np.isfinite(upper)] @ x <= upper[np.isfinite(upper)],
            x[np.isfinite(lb)] >= lb[np.isfinite(lb)], x[np.isfinite(ub)] <= ub[np.isfinite(ub)],
            t[sq] >= cp.multiply(half[sq], cp.square(x[sq]))]
    if with_cuts:
        for cone in model.cone_rows:
            for r in range(len(cone.epigraph)):
                scaled = cp.multiply(np.sqrt(cone.weight[r]), x[cone.square[r]])
                scale = x[cone.scale[r]] if cone.scale[r] >= 0 else 1.0
                rows.append(cp.quad_over_lin(scaled, scale) <= x[cone.epigraph[r]])
        for obj in model.objective_rows:
            linear = obj.linear.tocsr()
            for r in range(len(obj.lower)):
                part = obj.part[r]
                terms = cp.sum(cp.multiply(obj.coef[r], t[part] + cp.multiply(model.q[part], x[part])))
                rows.append(terms + linear[r] @ x[: linear.shape[1]] >= obj.lower[r])
    problem = cp.Problem(cp.Minimize(cp.sum(t[sq]) + model.q @ x + model.constant), rows)
    problem.solve(solver="CLARABEL")
    return float(problem.value)


def test_hull_cuts_lift_the_relaxation_for_one_obstacle() -> None:
    """The cuts lift the conic relaxation above the free path (each step alone is exact; steps only max up)."""
    reference = reference_problem("one_obstacle")
    built = _planner("hull").build(reference.scene)
    plain = conic_relaxation(built.model, with_cuts=False)
    lifted = conic_relaxation(built.model)
    assert (lifted - plain) / (reference.objective - plain) > 0.1
    assert lifted <= reference.objective * (1 + REL)
    scip_root = _planner("hull").solve(reference.scene).extra["anytime"]["root_bound"]
    tight_root = _planner("bigm-tight").solve(reference.scene).extra["anytime"]["root_bound"]
    assert scip_root > tight_root + 0.05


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
    bare = dataclasses.replace(built.model.copy(), cone_rows=[], objective_rows=[])  # the cuts dropped
    without = planner.backend.solve(bare, SolveOptions(time_limit=TIME_LIMIT))
    assert without.objective == pytest.approx(reference.objective, rel=REL)
    assert with_cuts.objective == pytest.approx(reference.objective, rel=REL)


def test_path_bound_is_below_every_path() -> None:
    """``J_r >= J_free + q_k |p_k - f_k|^2`` for random paths (the robot cut's premise)."""
    built = _planner("hull").build(go_around_scene())
    view = _cost_view_of(built)
    T = built.scene.horizon
    steps = np.arange(1, T)
    bound = path_bound(view.robot_start, view.goal, view.path_weight, view.goal_weight, T, steps)
    q, f, free = bound.weight, bound.centre, bound.free
    rng = np.random.default_rng(3)
    for _ in range(200):
        path = np.cumsum(rng.normal(scale=0.5, size=(T, 2)), axis=0)
        path[0] = view.robot_start
        cost = view.path_weight * np.sum(np.diff(path, axis=0) ** 2) + view.goal_weight * np.sum((path[-1] - view.goal) ** 2)
        bound = free + q * np.sum((path[1:] - f) ** 2, axis=1)
        assert np.all(cost >= bound - 1e-9)


def test_cost_view_adds_up_to_the_objective() -> None:
    """Robot parts + constant + obstacle parts are the whole objective (what the objective rows rely on)."""
    built = _planner("hull").build(go_around_scene())
    model = built.model
    view = _cost_view_of(built)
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


@pytest.mark.parametrize("name", ["one_obstacle", "fig2_small", "corridor_small", "double_integrator"])
def test_capped_hull_with_passages_keeps_the_optimum(name: str) -> None:
    """Capped just above J*, the boxes force passages (cost cuts for obstacles the robot must pass); J* stays."""
    reference = reference_problem(name)
    planner = _planner("hull")
    cap = reference.objective * (1 + 1e-3)
    result = planner.solve_window(reference.scene, objective_cap=cap)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(reference.objective, rel=REL)
    assert result.extra["anytime"]["root_bound"] <= reference.objective * (1 + REL)


def test_passages_found_and_raise_the_capped_root_bound() -> None:
    """corridor_small capped near J*: every obstacle must be passed; the passage cuts lift the root bound."""
    from modcore.encodings import side_reach  # noqa: F401 - the windows come from the same boxes

    reference = reference_problem("corridor_small")
    cap = reference.objective * 1.01
    with_passages = _planner("hull").solve_window(reference.scene, objective_cap=cap)
    without = _planner("hull", passage=False).solve_window(reference.scene, objective_cap=cap)
    assert with_passages.model["encoding"]["passages"] >= 3
    assert without.model["encoding"]["passages"] == 0
    assert with_passages.extra["anytime"]["root_bound"] > without.extra["anytime"]["root_bound"] + 1e-3
    assert with_passages.objective == pytest.approx(reference.objective, rel=REL)


def test_tangent_rows_hold_at_every_perspective_point() -> None:
    """``rho >= 2 t u.d - t^2 z`` wherever ``rho >= |d|^2 / z``: the tangent rows cut off no point of the cones."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        z = rng.uniform(1e-3, 1.0)
        d = rng.normal(size=2)
        rho = d @ d / z
        u = rng.normal(size=2)
        u /= np.linalg.norm(u)
        t = rng.uniform(0, 3)
        assert rho >= 2 * t * u @ d - t * t * z - 1e-9


def test_warmstart_two_phase_uses_the_incumbent_encoding_then_the_configured_one() -> None:
    reference = reference_problem("corridor_small")
    config = SolveConfig(encoding="hull", backend="scip", time_limit=TIME_LIMIT, slicing="warmstart", slices=2,
                         slicing_options={"incumbent_encoding": "bigm-tight"})
    result = Planner(config).solve(reference.scene)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(reference.objective, rel=REL)
    encodings = [r.get("encoding") for r in result.slicing["rounds"]]
    assert encodings[0] == "bigm-tight"
    assert result.encoding in ("hull", "bigm-tight")


def test_tangents_only_keep_the_optimum() -> None:
    """``cones = false``: the perspective costs by their tangent rows alone; no cone rows, the same optimum."""
    reference = reference_problem("corridor_small")
    planner = _planner("hull", cones=False)
    built = planner.build(reference.scene)
    assert not built.model.cone_rows and built.model.objective_rows
    result = planner.solve_window(reference.scene, objective_cap=reference.objective * 1.01)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(reference.objective, rel=REL)
