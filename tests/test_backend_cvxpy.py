"""The cvxpy backend: MIQP-capable solvers only, options mapped per solver, status from the solver's own statistics."""

from __future__ import annotations

import numpy as np
import pytest

from modcore import Scene, SolveConfig
from modcore.backend import SolveOptions, Status
from modcore.errors import ConfigError
from modcore.planner import Planner
from modcore.plugin import default_registry
from modcore.scene import ObstacleSpec, RobotSpec

cvxpy = pytest.importorskip("cvxpy")
pytest.importorskip("pyscipopt")

from modcore_plugins.backends.cvxpy import SOLVER_PROFILES, _merge, installed_miqp_solvers  # noqa: E402

LIMIT = 30.0


def backend(**options):  # type: ignore[no-untyped-def]
    return default_registry().get("backend", "cvxpy")(**options)


def scene() -> Scene:
    robot = RobotSpec("single_integrator", 0.2, (0.0, 0.0), (3.0, 0.0), 1.0, bounds={"x": (-0.5, 3.5), "y": (-0.4, 0.4)})
    return Scene("cvxpy_scene", 9, 0.5, robot, (ObstacleSpec("A", (1.5, 0.05), 0.3, 1.0),))


def test_a_solver_without_miqp_is_refused_with_the_ones_that_can() -> None:
    for solver in ("CLARABEL", "OSQP", "HIGHS", "clarabel"):
        with pytest.raises(ConfigError, match="cannot take a mixed-integer QP.*that can: .*SCIP"):
            backend(solver=solver)
    assert "SCIP" in installed_miqp_solvers() and "CLARABEL" not in installed_miqp_solvers()


def test_an_miqp_solver_that_is_not_installed_is_refused_on_solve() -> None:
    missing = next((s for s in ("MOSEK", "XPRESS", "COPT") if s not in cvxpy.installed_solvers()), None)
    if missing is None:
        pytest.skip("every commercial solver is installed here")
    model = Planner(SolveConfig()).build(scene()).model
    with pytest.raises(ConfigError, match=f"{missing}.*not installed.*SCIP"):
        backend(solver=missing).solve(model, SolveOptions())


def test_options_are_mapped_per_solver_and_merged_with_solver_options() -> None:
    scip = backend(solver_options={"scip_params": {"limits/nodes": 100}})
    kwargs = scip._solve_kwargs(SolveOptions(time_limit=5.0, mip_gap=0.01, threads=1, seed=3), "/private/ipopt.opt")
    params = kwargs["scip_params"]
    assert params["limits/time"] == 5.0 and params["limits/gap"] == 0.01 and params["limits/nodes"] == 100
    assert params["randomization/randomseedshift"] == 3 and params["nlpi/ipopt/optfile"] == "/private/ipopt.opt"
    assert SOLVER_PROFILES["GUROBI"].time_limit(7.0) == {"TimeLimit": 7.0}
    assert SOLVER_PROFILES["CPLEX"].time_limit(7.0) == {"cplex_params": {"timelimit": 7.0}}
    assert _merge({"cplex_params": {"timelimit": 1}}, {"cplex_params": {"threads": 2}}) == {
        "cplex_params": {"timelimit": 1, "threads": 2}
    }


@pytest.mark.solver
@pytest.mark.parametrize("objective", ["blocks", "separable"])
def test_cvxpy_scip_matches_the_scip_backend(objective: str) -> None:
    exact = Planner(SolveConfig(backend="scip", time_limit=LIMIT)).solve(scene())
    result = Planner(SolveConfig(backend="cvxpy", time_limit=LIMIT, backend_options={"objective": objective})).solve(scene())
    assert result.status is Status.OPTIMAL and result.verification["ok"], result.message
    tolerance = 1e-4 if objective == "blocks" else 1e-3  # one cone per term adds up SCIP's cone tolerances
    assert abs(result.objective - exact.objective) / exact.objective <= tolerance
    assert result.best_bound is not None and result.best_bound <= result.objective * (1 + 1e-6)
    assert result.extra["backend"]["solver_status"] == "optimal"


@pytest.mark.solver
def test_a_time_limited_solve_is_feasible_not_optimal() -> None:
    """cvxpy labels SCIP's time-limit stop ``optimal_inaccurate``; the solver's own status says ``timelimit``."""
    from modcore.testing.references import time_limit_scene

    model = Planner(SolveConfig()).build(time_limit_scene()).model
    result = backend().solve(model, SolveOptions(time_limit=1.0))
    assert result.status in (Status.FEASIBLE, Status.NO_SOLUTION), result.message
    if result.details.get("solver_status") != "timelimit":
        # SCIP never started (cvxpy's compile took the second, under load): said, and no solution claimed
        assert result.status is Status.NO_SOLUTION and "time limit" in result.message, result.message
    if result.status is Status.FEASIBLE:
        assert result.details["cvxpy_status"] == "optimal_inaccurate" and model.max_violation(result.x) <= 1e-5
        assert result.gap is not None and result.gap > 0


@pytest.mark.solver
def test_infeasible_is_reported() -> None:
    robot = RobotSpec("double_integrator", 0.1, (0.0, 0.0), (3.5, 0.0), 0.5, bounds={"x": (-1.0, 4.0), "y": (-1.0, 1.0)},
                      start_state=(0.0, 0.0, 1.0, 0.0))
    walled = Scene("walled", 8, 0.5, robot, (ObstacleSpec("W", (1.4, 0.0), 1.0, 0.0),))
    result = Planner(SolveConfig(backend="cvxpy", time_limit=LIMIT)).solve(walled)
    assert result.status is Status.INFEASIBLE and not result.has_solution


def test_binaries_come_back_integral() -> None:
    model = Planner(SolveConfig()).build(scene()).model
    result = backend().solve(model, SolveOptions(time_limit=LIMIT))
    assert result.status is Status.OPTIMAL
    assert np.array_equal(result.x[model.binary], np.round(result.x[model.binary]))
