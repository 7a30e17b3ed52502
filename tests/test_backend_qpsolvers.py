"""The QP polish: modcore.polish (fix, relax, release binaries) and the qpsolvers backend plugin."""

from __future__ import annotations

import numpy as np
import pytest

from modcore import Scene, SolveConfig
from modcore.backend import SolveOptions, Status, check_capabilities
from modcore.config import config_from_dict
from modcore.errors import CapabilityError, ConfigError
from modcore.model import MIQPModel
from modcore.planner import Planner
from modcore.plugin import default_registry
from modcore.polish import fix_binaries, polish, relax_binaries, release_binaries
from modcore.scene import ObstacleSpec, RobotSpec

qpsolvers = pytest.importorskip("qpsolvers")

QP_SOLVERS = [s for s in ("clarabel", "highs") if s in qpsolvers.available_solvers]


def qp_backend(**options):  # type: ignore[no-untyped-def]
    return default_registry().get("backend", "qpsolvers")(**options)


def small_qp() -> MIQPModel:
    """min (x - 1)^2 + (y - 2)^2  s.t.  x + y = 2,  0 <= x <= 0.8,  y <= 5;  optimum x = 0.5, y = 1.5, J = 0.5."""
    m = MIQPModel("small")
    v = m.add_variables("v", 2, lower=[0.0, -np.inf], upper=[0.8, 5.0])
    m.add_rows("sum", [(1.0, v[0]), (1.0, v[1])], 2.0, 2.0)
    m.add_squares(v, 1.0)
    m.add_linear(v, [-2.0, -4.0])
    m.add_constant(5.0)
    return m


def scene() -> Scene:
    robot = RobotSpec("single_integrator", 0.2, (0.0, 0.0), (3.0, 0.0), 1.0, bounds={"x": (-0.5, 3.5), "y": (-0.4, 0.4)})
    obstacles = (ObstacleSpec("A", (1.5, 0.05), 0.3, 1.0), ObstacleSpec("B", (2.0, 1.0), 0.2, 0.0))
    return Scene("polish", 9, 0.5, robot, obstacles)


@pytest.fixture(scope="module")
def scip_solution():  # type: ignore[no-untyped-def]
    pytest.importorskip("pyscipopt")
    planner = Planner(SolveConfig(backend="scip", time_limit=30))
    built = planner.build(scene())
    outcome = planner.backend.solve(built.model, SolveOptions(time_limit=30))
    assert outcome.status is Status.OPTIMAL
    return built, outcome


# ---- modcore.polish, solver-free --------------------------------------------------------------------
def test_fix_binaries_copies_with_bounds_fixed_and_no_binary_flags(scip_solution) -> None:  # type: ignore[no-untyped-def]
    built, outcome = scip_solution
    model = built.model
    fixed = fix_binaries(model, outcome.x)
    b = model.binary
    assert fixed.n_binaries == 0 and model.n_binaries == b.sum() > 0
    assert np.array_equal(fixed.lb[b], np.round(outcome.x[b])) and np.array_equal(fixed.ub[b], fixed.lb[b])
    assert np.array_equal(fixed.lb[~b], model.lb[~b]) and fixed.blocks.keys() == model.blocks.keys()
    assert (fixed.A != model.A).nnz == 0 and fixed.objective_value(outcome.x) == pytest.approx(model.objective_value(outcome.x))


def test_fix_binaries_resolves_indicator_rows() -> None:
    m = MIQPModel("ind")
    x = m.add_variables("x", 1, -10.0, 10.0)
    z = m.add_variables("z", 2, binary=True)
    m.add_rows("on_when_1", [(1.0, x)], lower=1.0, indicator=(z[0:1], 1.0))
    m.add_rows("on_when_0", [(1.0, x)], upper=-1.0, indicator=(z[1:2], 0.0))
    fixed = fix_binaries(m, np.array([0.0, 1.0, 1.0]))  # z0 = 1: first row on; z1 = 1: second row off
    assert not fixed.has_indicators
    assert fixed.row_lower[0] == 1.0 and np.isinf(fixed.row_lower[1]) and np.isinf(fixed.row_upper[1])
    relaxed = relax_binaries(m)
    assert relaxed.n_binaries == 0 and not relaxed.has_indicators and np.isinf(relaxed.row_lower).all()
    assert relaxed.lb[1:].tolist() == [0.0, 0.0] and relaxed.ub[1:].tolist() == [1.0, 1.0]


def test_fix_binaries_refuses_a_wrong_vector() -> None:
    from modcore.errors import ModcoreError

    with pytest.raises(ModcoreError, match="values"):
        fix_binaries(small_qp(), np.zeros(5))


def _every_holding_side_enforced(model: MIQPModel, x: np.ndarray) -> np.ndarray:
    """``x`` with each big-M side that holds at ``x`` enforced (0): feasible, and as tight as it gets."""
    x = x.copy()
    group = model.row_groups["bigm_separation"]
    rows = np.arange(group.start, group.start + group.count)
    a = model.A.tocsr()
    for r in rows:
        cols = a.indices[a.indptr[r]:a.indptr[r + 1]]
        side = cols[model.binary[cols]][0]
        trial = x.copy()
        trial[side] = 0.0
        if model.max_violation(trial) <= 1e-9:
            x = trial
    return x


def test_release_only_relaxes_and_keeps_the_point_feasible(scip_solution) -> None:  # type: ignore[no-untyped-def]
    built, outcome = scip_solution
    model = built.model
    tight = _every_holding_side_enforced(model, outcome.x)
    assert model.max_violation(tight) <= 1e-9
    released = release_binaries(model, tight)
    assert model.max_violation(released) <= 1e-9
    changed = np.round(released[model.binary]) != np.round(tight[model.binary])
    assert changed.any(), "sides that merely hold were enforced; release should free some"
    assert np.all(released[model.binary][changed] == 1.0)  # 0 -> 1 is the only direction that relaxes a big-M row
    backend = qp_backend()
    without = polish(model, tight, backend, SolveOptions(), release=False)
    with_release = polish(model, tight, backend, SolveOptions())
    assert with_release.objective <= without.objective + 1e-7  # the QP solver's own accuracy
    assert with_release.details["released_binaries"] == int(changed.sum())


# ---- the qpsolvers backend ---------------------------------------------------------------------------
@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_qpsolvers_solves_a_known_qp(solver: str) -> None:
    result = qp_backend(solver=solver).solve(small_qp(), SolveOptions(time_limit=5))
    assert result.status is Status.OPTIMAL, result.message
    np.testing.assert_allclose(result.x, [0.5, 1.5], atol=1e-6)
    assert result.objective == pytest.approx(0.5, abs=1e-7)
    assert result.details["qp_solver"] == solver and result.details["qp_status"]


def test_qpsolvers_reports_an_infeasible_qp() -> None:
    m = small_qp()
    m.add_rows("impossible", [(1.0, m.blocks["v"][0])], lower=1.0)  # x >= 1 but x <= 0.8
    result = qp_backend().solve(m, SolveOptions())
    assert result.status is Status.INFEASIBLE and result.x is None
    assert "Infeasible" in result.details["qp_status"]


def test_qpsolvers_reports_a_row_broken_by_fixed_values() -> None:
    m = MIQPModel("fixed")
    v = m.add_variables("v", 2, lower=[1.0, 0.0], upper=[1.0, 1.0])
    m.add_rows("needs_two", [(1.0, v[0])], lower=2.0)
    result = qp_backend().solve(m, SolveOptions())
    assert result.status is Status.INFEASIBLE and "needs_two" in result.message


def test_qpsolvers_refuses_free_binaries_and_unknown_solvers(scip_solution) -> None:  # type: ignore[no-untyped-def]
    built, _ = scip_solution
    backend = qp_backend()
    with pytest.raises(CapabilityError, match="qpsolvers.*binary"):
        check_capabilities(backend, built.model, SolveOptions())
    direct = backend.solve(built.model, SolveOptions())
    assert direct.status is Status.ERROR and "fix_binaries" in direct.message
    with pytest.raises(ConfigError, match="available here: .*clarabel"):
        qp_backend(solver="no_such_solver").solve(small_qp(), SolveOptions())


def test_qpsolvers_time_limit_and_options_reach_the_solver() -> None:
    backend = qp_backend(solver="clarabel", solver_options={"max_iter": 3})
    assert backend._solver_kwargs(SolveOptions(time_limit=2.5)) == {"time_limit": 2.5, "max_iter": 3}
    stopped = backend.solve(small_qp(), SolveOptions())
    assert stopped.status is not Status.OPTIMAL or stopped.details["qp_status"] == "Solved"


# ---- polish -------------------------------------------------------------------------------------------
def test_polish_lowers_the_objective_for_the_same_side_choices(scip_solution) -> None:  # type: ignore[no-untyped-def]
    built, outcome = scip_solution
    model = built.model
    result = polish(model, outcome.x, qp_backend(), SolveOptions(time_limit=10))
    assert result.status is Status.OPTIMAL
    assert result.objective <= model.objective_value(outcome.x) + 1e-9
    assert model.max_violation(result.x) <= 1e-6
    assert result.details["polish_backend"] == "qpsolvers" and result.details["qp_status"] == "Solved"
    assert result.best_bound is None  # a bound for these side choices only, not for the MIQP


def test_polish_reports_infeasible_side_choices(scip_solution) -> None:  # type: ignore[no-untyped-def]
    built, outcome = scip_solution
    x = outcome.x.copy()
    sides = built.model.blocks["bigm_side"]
    x[sides] = 0.0  # every side of the obstacle at every step at once: impossible
    result = polish(built.model, x, qp_backend(), SolveOptions(), release=False)
    assert result.status is Status.INFEASIBLE and result.x is None


def test_planner_polish_option_records_both_objectives(scip_solution) -> None:  # type: ignore[no-untyped-def]
    config = config_from_dict({"backend": "scip", "time_limit": 30, "polish": True, "polish_options": {"solver": "highs"}})
    result = Planner(config).solve(scene())
    assert result.status is Status.OPTIMAL and result.verification["ok"]
    record = result.extra["polish"]
    assert record["backend"] == "qpsolvers" and record["status"] == "optimal" and record["kept"]
    assert record["objective_after"] <= record["objective_before"] + 1e-9
    assert result.objective == pytest.approx(record["objective_after"], rel=1e-7)


def test_polish_config_is_checked() -> None:
    with pytest.raises(ConfigError, match="polish"):
        SolveConfig(polish="yes")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="polish_options"):
        SolveConfig(polish_options=3)  # type: ignore[arg-type]
    with pytest.raises(Exception, match="no_such"):
        Planner(SolveConfig(polish=True, polish_backend="no_such"))
