"""The lazy encoding and SCIP's lazy-row constraint handler: same problem, same optimum, fewer rows.

``lazy`` writes its base's model with the separation rows marked lazy; the
SCIP backend gives them to ``modcore_plugins.backends.scip.lazy_rows.LazyRowHandler``,
which adds them where the current solution violates them inside one branch
and bound.  These tests check that the model is the base's, that every
optimum equals the paper form's (``bigm``) and passes ``modcore.verify``,
that SCIP's heuristic incumbents are collision-free, that a backend without
lazy support solves the same model, and that the handler's variable locks
keep presolve from fixing a variable held only by a lazy row.
"""

from __future__ import annotations

import numpy as np
import pytest

import modcore
from conftest import SOLVER_TIME_LIMIT, double_integrator_scene, go_around_scene, make_obstacle, make_robot, \
    make_scene, push_scene
from modcore.backend import SolveOptions, Status
from modcore.errors import ConfigError
from modcore.formulation import build_model
from modcore.model import MIQPModel
from modcore.plugin import default_registry
from modcore.scene import Scene
from modcore.testing.harness import solve_scene
from modcore.testing.references import random_scene, reference_problem

REL = 1e-4
"""Relative tolerance between the lazy optimum and the paper form's."""
TIME_LIMIT = 60.0
"""Seconds per solve: the scenes take a few seconds, more when the 2 cores are shared."""


def _plugin(kind: str, name: str, **options: object):  # type: ignore[no-untyped-def]
    return default_registry().get(kind, name)(**options)


def _build(scene: Scene, encoding: str, **options: object):  # type: ignore[no-untyped-def]
    registry = default_registry()
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                       registry.get("encoding", encoding)(**options))


def _rows(model: MIQPModel) -> list[tuple]:
    """Every row as a sortable tuple: its (column, coefficient) pairs and its sides."""
    a = model.A.tocsr()
    out = []
    for r in range(model.n_rows):
        cols, vals = a.indices[a.indptr[r]:a.indptr[r + 1]], a.data[a.indptr[r]:a.indptr[r + 1]]
        order = np.argsort(cols)
        out.append((tuple(cols[order]), tuple(np.round(vals[order], 12)), model.row_lower[r], model.row_upper[r]))
    return sorted(out)


def four_obstacle_scene() -> Scene:
    """Four obstacles across the way, one fixed, ``T = 8``: SCIP proves it in seconds."""
    robot = make_robot(goal=(3.0, 0.2), bounds={"x": (-0.5, 3.5), "y": (-1.2, 1.2)})
    obstacles = (
        make_obstacle("A", (0.9, 0.1), radius=0.2),
        make_obstacle("B", (1.6, -0.4), radius=0.25, s_max=0.5),
        make_obstacle("C", (2.2, 0.35), radius=0.2, s_bounds={"x": (0.0, 0.0)}),
        make_obstacle("D", (1.6, 0.7), radius=0.15, s_max=0.0),
    )
    return make_scene(horizon=8, robot=robot, obstacles=obstacles, name="four")


def double_two_obstacle_scene() -> Scene:
    """A double integrator past two obstacles, ``T = 10``."""
    robot = make_robot(model="double_integrator", goal=(2.0, 0.0), v_max=1.0, bounds={"x": (-0.5, 2.5), "y": (-1.0, 1.0)})
    obstacles = (make_obstacle("A", (0.7, 0.05)), make_obstacle("B", (1.4, -0.1), s_max=0.0))
    return make_scene(horizon=10, robot=robot, obstacles=obstacles, name="double_two")


SCENES = {
    "go_around": go_around_scene,
    "push": push_scene,
    "double": double_integrator_scene,
    "double_two": double_two_obstacle_scene,
    "four": four_obstacle_scene,
    "fig2_small": lambda: reference_problem("fig2_small").scene,
    "corridor_small": lambda: reference_problem("corridor_small").scene,
    "double_integrator_ref": lambda: reference_problem("double_integrator").scene,
    "random_3": lambda: random_scene(3),
    "random_4_T15": lambda: random_scene(4, horizon=15),
}
"""Small scenes, 1-4 obstacles, T <= 15, single and double integrator."""


# ---- the model -----------------------------------------------------------------------------


@pytest.mark.parametrize("base", ["bigm", "bigm-tight"])
@pytest.mark.parametrize("eager_steps", [0, 2])
def test_model_is_the_base_model_with_lazy_separation_rows(base: str, eager_steps: int) -> None:
    scene = four_obstacle_scene()
    plain = _build(scene, base).model
    built = _build(scene, "lazy", base=base, eager_steps=eager_steps)
    model = built.model
    assert model.n_variables == plain.n_variables and model.n_binaries == plain.n_binaries
    np.testing.assert_array_equal(model.lb, plain.lb)
    np.testing.assert_array_equal(model.ub, plain.ub)
    assert (model.P != plain.P).nnz == 0 and np.array_equal(model.q, plain.q)
    assert _rows(model) == _rows(plain)  # the same rows, maybe in another order
    prefix = "bigm" if base == "bigm" else "tight"
    separation = model.row_groups[f"{prefix}_separation"]
    in_plain = plain.row_groups[f"{prefix}_separation"]
    assert (separation.start, separation.count) == (in_plain.start, in_plain.count)  # the base's group, in place
    assert not model.row_groups[f"{prefix}_one_side"].lazy
    rows = slice(separation.start, separation.start + separation.count)
    assert not model.row_lazy[: separation.start].any() and not model.row_lazy[rows.stop:].any()
    eager = built.encoding_report.details["eager_separation_rows"]
    assert model.row_lazy.sum() == built.encoding_report.details["lazy_rows"] == separation.count - eager
    if eager_steps == 0:
        assert eager == 0 and separation.lazy and model.row_lazy[rows].all()
    else:  # obstacle A lies on the straight line: some of its rows stay eager, in place
        assert eager > 0 and not separation.lazy


def test_report_counts_what_it_adds() -> None:
    scene = four_obstacle_scene()
    base = _build(scene, "bigm-tight")
    built = _build(scene, "lazy")
    assert built.encoding_report.rows == base.encoding_report.rows
    assert built.encoding_report.binaries == base.encoding_report.binaries
    assert built.encoding_report.details["base"] == "bigm-tight"


def test_no_obstacles_adds_nothing() -> None:
    built = _build(make_scene(obstacles=()), "lazy")
    assert built.encoding_report.binaries == 0 and built.encoding_report.rows == 0
    assert not built.model.row_lazy.any()


@pytest.mark.parametrize(
    ("options", "fragment"),
    [({"base": "nonesuch"}, "not found"), ({"base": "lazy"}, "cannot be 'lazy'"), ({"eager_steps": -1}, ">= 0"),
     ({"base_options": {"big_m": -1.0}, "base": "bigm"}, "big_m")],
)
def test_bad_options_are_refused(options: dict, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment):
        _plugin("encoding", "lazy", **options)


def test_scip_declares_lazy_support() -> None:
    assert default_registry().get("backend", "scip").capabilities.lazy


# ---- solving -------------------------------------------------------------------------------


def _solve(scene: Scene, encoding: str, backend: str = "scip", time_limit: float = TIME_LIMIT,
           backend_options: dict | None = None, **encoding_options: object):  # type: ignore[no-untyped-def]
    return solve_scene(scene, _plugin("backend", backend, **(backend_options or {})),
                       _plugin("encoding", encoding, **encoding_options), SolveOptions(time_limit=time_limit))


@pytest.fixture(scope="module")
def paper_optimum() -> dict[str, float]:
    """The ``bigm`` optimum of every scene in :data:`SCENES`, solved once."""
    out = {}
    for name, factory in SCENES.items():
        solve = _solve(factory(), "bigm")
        assert solve.outcome.status is Status.OPTIMAL, f"{name}: bigm {solve.describe()}"
        out[name] = float(solve.result.objective)  # type: ignore[arg-type]
    return out


@pytest.mark.solver
@pytest.mark.parametrize("base", ["bigm-tight", "bigm"])
@pytest.mark.parametrize("name", list(SCENES))
def test_lazy_reaches_the_paper_optimum(name: str, base: str, paper_optimum: dict[str, float]) -> None:
    solve = _solve(SCENES[name](), "lazy", base=base)
    assert solve.outcome.status is Status.OPTIMAL, solve.describe()
    assert solve.verification is not None and solve.verification.ok, solve.verification.failures  # type: ignore[union-attr]
    assert solve.result.objective == pytest.approx(paper_optimum[name], rel=REL)
    # the solution satisfies every row of the model, lazy rows included
    model = solve.built.model
    assert model.max_violation(solve.x) <= 1e-5
    stats = solve.outcome.details["lazy"]
    assert stats["lazy_rows"] == int(model.row_lazy.sum())
    assert 0 < stats["rows_added"] <= stats["lazy_rows"]  # lazy rows bind here, and not all were needed up front
    assert stats["rounds"] >= 1


@pytest.mark.solver
@pytest.mark.parametrize("name", ["fig2_small", "corridor_small", "double_integrator"])
def test_lazy_matches_the_enumerated_reference_optimum(name: str) -> None:
    ref = reference_problem(name)
    solve = _solve(ref.scene, "lazy")
    assert solve.outcome.status is Status.OPTIMAL and solve.verification.ok, solve.describe()  # type: ignore[union-attr]
    assert solve.result.objective == pytest.approx(ref.objective, rel=REL)


@pytest.mark.solver
def test_infeasible_scene_is_proved_infeasible() -> None:
    # Without the lazy rows the robot could drive through the wall; the handler must find that it cannot.
    solve = _solve(reference_problem("infeasible_walled_goal").scene, "lazy")
    assert solve.outcome.status is Status.INFEASIBLE, solve.describe()


@pytest.mark.solver
def test_fewer_rows_than_the_model_on_a_scene_with_room() -> None:
    # Four obstacles, most far from the optimal path most of the time: far fewer rows are needed.
    solve = _solve(four_obstacle_scene(), "lazy", base="bigm")
    stats = solve.outcome.details["lazy"]
    assert solve.outcome.status is Status.OPTIMAL
    assert stats["rows_added"] < 0.6 * stats["lazy_rows"], stats


@pytest.mark.solver
@pytest.mark.parametrize("eager_steps", [1, 3])
def test_eager_steps_give_the_same_optimum(eager_steps: int, paper_optimum: dict[str, float]) -> None:
    solve = _solve(reference_problem("fig2_small").scene, "lazy", eager_steps=eager_steps)
    assert solve.outcome.status is Status.OPTIMAL and solve.verification.ok, solve.describe()  # type: ignore[union-attr]
    assert solve.result.objective == pytest.approx(paper_optimum["fig2_small"], rel=REL)
    assert solve.built.encoding_report.details["eager_separation_rows"] > 0


@pytest.mark.solver
@pytest.mark.parametrize("name", ["fig2_small", "four", "corridor_small"])
def test_heuristic_incumbent_is_collision_free(name: str) -> None:
    # One node: whatever SCIP returns was found by its heuristics (or the handler's repair) at the root
    # and passed the handler's check, so it must satisfy every lazy row.
    solve = _solve(SCENES[name](), "lazy", backend_options={"parameters": {"limits/nodes": 1}})
    assert solve.outcome.status in (Status.OPTIMAL, Status.FEASIBLE, Status.NO_SOLUTION), solve.describe()
    if solve.outcome.status.has_solution:
        assert solve.verification is not None and solve.verification.ok, solve.verification.failures  # type: ignore[union-attr]
        assert solve.built.model.max_violation(solve.x) <= 1e-5


@pytest.mark.solver
def test_every_incumbent_on_the_way_is_collision_free(monkeypatch: pytest.MonkeyPatch) -> None:
    # Every solution SCIP stored during the solve, not only the last, satisfies all rows of the model.
    from modcore_plugins.backends.scip import backend as scip_module

    kept: list[np.ndarray] = []
    original = scip_module.ScipBackend._outcome

    def outcome(self, scip, model, variables, start):  # type: ignore[no-untyped-def]
        kept.extend(np.array([scip.getSolVal(sol, v) for v in variables]) for sol in scip.getSols())
        return original(self, scip, model, variables, start)

    monkeypatch.setattr(scip_module.ScipBackend, "_outcome", outcome)
    solve = _solve(four_obstacle_scene(), "lazy")
    assert solve.outcome.status is Status.OPTIMAL and len(kept) >= 1
    model = solve.built.model
    for x in kept:
        x[model.binary] = np.round(x[model.binary])
        assert model.max_violation(x) <= 1e-5


@pytest.mark.solver
@pytest.mark.parametrize("backend", ["cvxpy", "scip_eager"])
def test_backend_without_lazy_support_solves_the_same_model(backend: str, paper_optimum: dict[str, float]) -> None:
    scene = SCENES["fig2_small"]()
    if backend == "cvxpy":
        if not default_registry().entries["backend"].get("cvxpy") or not default_registry().entries["backend"]["cvxpy"].available:
            pytest.skip("the cvxpy backend is not installed")
        assert not default_registry().get("backend", "cvxpy").capabilities.lazy
        solve = _solve(scene, "lazy", backend="cvxpy")
    else:  # SCIP with the lazy rows added up front
        solve = _solve(scene, "lazy", backend_options={"lazy_rows": False})
        assert "lazy" not in solve.outcome.details
    assert solve.outcome.status is Status.OPTIMAL, solve.describe()
    assert solve.verification is not None and solve.verification.ok
    assert solve.result.objective == pytest.approx(paper_optimum["fig2_small"], rel=REL)


@pytest.mark.solver
def test_lazy_solution_satisfies_every_row_when_checked_eagerly() -> None:
    # The lazy solution, read against the model with all its rows (what an eager backend would enforce).
    scene = SCENES["four"]()
    solve = _solve(scene, "lazy")
    eager_model = _build(scene, "bigm-tight").model
    x = solve.x
    assert x is not None and eager_model.n_variables == x.size
    assert eager_model.max_violation(x) <= 1e-5


@pytest.mark.solver
def test_planner_end_to_end() -> None:
    result = modcore.solve(reference_problem("corridor_small").scene, encoding="lazy", time_limit=SOLVER_TIME_LIMIT)
    assert result.status is Status.OPTIMAL and result.verification["ok"] is True
    assert result.objective == pytest.approx(reference_problem("corridor_small").objective, rel=REL)
    assert result.extra["backend"]["lazy"]["rows_added"] > 0


# ---- the handler on hand-made models ---------------------------------------------------------


def _scip(model: MIQPModel, **options: object):  # type: ignore[no-untyped-def]
    return _plugin("backend", "scip", **options).solve(model, SolveOptions(time_limit=SOLVER_TIME_LIMIT))


@pytest.mark.solver
@pytest.mark.parametrize("dual_reductions", [False, True])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_locks_keep_presolve_from_fixing_a_variable_held_only_by_a_lazy_row(
    sign: float, dual_reductions: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # min x^2 s.t. x + sign*y >= 5 (lazy), y in [-10, 10] with no cost and no other row: the optimum is
    # x = 0 with y = 5*sign.  Unlocked, dual fixing would fix y (zero cost, no locks) at 0 and force x
    # up to 5.  With strong dual reductions allowed, only the handler's locks prevent it.
    from modcore_plugins.backends.scip import lazy_rows as scip_lazy

    if dual_reductions:
        monkeypatch.delitem(scip_lazy.SAFETY_PARAMETERS, "misc/allowstrongdualreds")
    model = MIQPModel("locks")
    x = model.add_variables("x", 1, -10.0, 10.0)
    y = model.add_variables("y", 1, -10.0, 10.0)
    model.add_squares(x, 1.0)
    model.add_rows("lazy_row", [(1.0, x), (sign, y)], lower=5.0, lazy=True)
    outcome = _scip(model)
    assert outcome.status is Status.OPTIMAL
    assert outcome.objective == pytest.approx(0.0, abs=1e-6)
    assert model.max_violation(outcome.x) <= 1e-6


@pytest.mark.solver
def test_symmetric_binaries_of_the_visible_model_are_not_broken() -> None:
    # Four binaries that only an eager row sum(b) <= 3 sees are interchangeable to SCIP; the lazy rows
    # make them differ.  Symmetry handling on the visible model would cut off the optimum.
    model = MIQPModel("symmetry")
    x = model.add_variables("x", 1, -5.0, 5.0)
    b = model.add_variables("b", 4, binary=True)
    model.add_squares(x, 1.0)
    model.add_linear(x, -2.0 * 3.0)  # (x - 3)^2 - 9: x wants 3
    model.add_constant(9.0)
    # side j holds unless b_j: x >= 4 (j=0), x <= -4 (j=1), x <= 1 (j=2), x <= -1 (j=3); M = 10
    for j, (coef, side) in enumerate([(1.0, 4.0), (-1.0, 4.0), (-1.0, -1.0), (-1.0, 1.0)]):
        model.add_rows("sides", [(coef, x), (10.0, b[j:j + 1])], lower=side, lazy=True)
    model.add_rows("one_side", [(1.0, b[j:j + 1]) for j in range(4)], upper=3.0)
    eager = _scip(model, lazy_rows=False)
    lazy = _scip(model)
    assert eager.status is Status.OPTIMAL and lazy.status is Status.OPTIMAL
    assert eager.objective == pytest.approx(1.0, abs=1e-6)  # x = 4: side 0 holds
    assert lazy.objective == pytest.approx(1.0, abs=1e-6)
    assert model.max_violation(lazy.x) <= 1e-6


def test_repair_selects_the_rows_of_a_colliding_pair_only() -> None:
    pyscipopt = pytest.importorskip("pyscipopt")
    from modcore_plugins.backends.scip.lazy_rows import LazyRowHandler

    scene = make_scene(obstacles=(make_obstacle("A", (1.0, 0.0)), make_obstacle("B", (1.0, 0.8), radius=0.1)))
    built = _build(scene, "lazy", base="bigm")
    model = built.model
    scip = pyscipopt.Model()
    variables = [scip.addVar(lb=None) for _ in range(model.n_variables)]
    rows = np.flatnonzero(model.row_lazy)
    handler = LazyRowHandler(model, variables, rows)
    # The robot stands at A's centre at every step (colliding with A); B is far; every side binary 0.
    x = np.zeros(model.n_variables)
    x[model.blocks["robot_state"][:, 0]] = 1.0
    x[model.blocks["obstacle_state"][0, :, 0]] = 1.0
    x[model.blocks["obstacle_state"][1, :, 0:2]] = (1.0, 0.8)
    values = x[handler.columns]
    violated = handler.violated_rows(values)
    repaired, to_add = handler.repair(values, violated)
    assert repaired is None
    obstacle_b = set(model.blocks["obstacle_state"][1].reshape(-1).tolist())
    a = model.A.tocsr()
    chosen = handler.row_index[to_add]
    for r in chosen:  # rows of A only (B is separated: its binaries just need setting)
        assert not obstacle_b & set(a.indices[a.indptr[r]:a.indptr[r + 1]].tolist())
    assert len(chosen) == 4 * scene.horizon  # all four sides of A at every step
    # With A moved out of the way the point is repairable: no row needs adding.
    x[model.blocks["obstacle_state"][0, :, 1]] = -0.9
    values = x[handler.columns]
    repaired, _ = handler.repair(values, handler.violated_rows(values))
    assert repaired is not None
