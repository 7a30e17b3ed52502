"""The cvxpy backend: MIQP-capable solvers only, options mapped per solver, status from the solver's own statistics."""

from __future__ import annotations

import time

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
    # SCIP proves it, or stops at the cone form's proof gap (SCIP_CONIC_PROOF_GAP), reported optimal with that gap
    assert result.extra["backend"]["solver_status"] in ("optimal", "gaplimit") and result.mip_gap <= 1e-6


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


def test_the_static_miqp_list_is_cvxpys_own() -> None:
    """The backend accepts these names without importing cvxpy (its import is timed inside solve)."""
    from modcore_plugins.backends.cvxpy import MIQP_SOLVERS, miqp_capable_solvers

    assert sorted(MIQP_SOLVERS) == miqp_capable_solvers()


class _CplexAnswer:
    """What cvxpy's CPLEX route keeps as extra statistics (CPLEX's own model), stubbed to a status and bounds."""

    def __init__(self, code: int, text: str, primal: float, bound: float) -> None:
        from types import SimpleNamespace

        self.solution = SimpleNamespace(get_status=lambda: code, get_status_string=lambda: text,
                                        get_objective_value=lambda: primal,
                                        MIP=SimpleNamespace(get_best_objective=lambda: bound))


class _CvxpyAnswer:
    """A solved cvxpy problem as ``_outcome`` reads it: cvxpy's label, its statistics, the point."""

    def __init__(self, label: str, extra: object) -> None:
        from types import SimpleNamespace

        self.status, self.solver_stats = label, SimpleNamespace(extra_stats=extra, solve_time=0.1)


@pytest.mark.parametrize("bound_share, asked_gap, status", [
    (0.77, None, Status.FEASIBLE),  # stopped within a gap of 0.23: cvxpy says optimal, it is not proven
    (1 - 5e-5, None, Status.OPTIMAL),  # within CPLEX's own proof tolerance 1e-4
    (1 - 5e-5, 1e-6, Status.FEASIBLE),  # but not within the gap the user asked
])
def test_cplex_optimal_within_the_gap_is_optimal_only_within_the_proof_gap(bound_share, asked_gap, status) -> None:
    from types import SimpleNamespace

    model = Planner(SolveConfig()).build(scene()).model
    point = np.zeros(model.n_variables)
    objective = model.objective_value(point)
    solver = backend(solver="CPLEX")
    solver._asked_gap = asked_gap
    answer = _CplexAnswer(102, "integer optimal, tolerance", objective, bound_share * objective)
    outcome = solver._outcome(model, _CvxpyAnswer("optimal", answer), SimpleNamespace(value=point), 0.0)
    assert outcome.status is status, outcome.message
    assert outcome.best_bound == pytest.approx(bound_share * objective)
    assert outcome.gap == pytest.approx(1 - bound_share, rel=1e-6) and "(102)" in outcome.details["solver_status"]


def test_cplex_size_refusal_names_the_limit_and_the_size_cvxpy_writes() -> None:
    from modcore.errors import PluginError
    from modcore.testing.references import reference_problem

    model = Planner(SolveConfig()).build(reference_problem("one_obstacle").scene).model  # 200 variables, 145 rows
    assert backend().size_refusal(model) is None  # SCIP: no licence limit
    assert backend(solver="CPLEX", size_limit=300).size_refusal(model) is None
    # cvxpy writes 263 variables (the squares' own), the bounds as CPLEX's bounds, not rows
    reason = backend(solver="CPLEX", size_limit=250).size_refusal(model)
    assert reason is not None and "at most 250 variables and 250 rows" in reason and "263 variables" in reason
    reason = backend(solver="CPLEX", size_limit=150).size_refusal(model)
    assert reason is not None and "at least 200 variables" in reason  # refused before any compile
    with pytest.raises(PluginError, match="at most 250 variables"):
        backend(solver="CPLEX", size_limit=250).solve(model, SolveOptions(time_limit=5.0))


def test_a_limit_spent_before_scip_starts_is_no_solution_saying_so() -> None:
    model = Planner(SolveConfig()).build(scene()).model
    result = backend().solve(model, SolveOptions(time_limit=1e-4))
    assert result.status is Status.NO_SOLUTION and result.x is None
    assert "did not start" in result.message and "time limit" in result.message, result.message


def test_a_large_block_is_split_into_cones_scip_can_check() -> None:
    """SCIP's curvature check is a dense eigen-decomposition per cone (ROBOT-74's 10,878 squares: 284 s)."""
    from types import SimpleNamespace

    from modcore_plugins.backends.cvxpy import CONE_TERMS, _square_groups

    weights = np.ones(700)
    weights[:5] = 0.0
    model = SimpleNamespace(n_variables=700, blocks={"small": np.arange(0, 40), "large": np.arange(40, 650)})
    groups = _square_groups(model, weights, "blocks")
    assert max(g.size for g in groups) <= CONE_TERMS and [g.size for g in groups][:1] == [35]
    assert np.array_equal(np.sort(np.concatenate(groups)), np.arange(5, 700))  # every square once
    assert len(groups) == 1 + 3 + 1  # 35; 610 in three; the 50 outside every block


def test_a_signal_before_scip_starts_stops_the_solve_there() -> None:
    """SCIP would not see a SIGINT that came while cvxpy compiled (it would run its whole limit): it never starts."""
    from modcore import interrupt

    model = Planner(SolveConfig()).build(scene()).model
    with interrupt.handle_signals():
        interrupt.request()
        began = time.perf_counter()
        result = backend().solve(model, SolveOptions(time_limit=LIMIT))
        seconds = time.perf_counter() - began
    interrupt.reset()
    assert result.status is Status.NO_SOLUTION and result.x is None
    assert "stopped by SIGINT" in result.message and "did not start" in result.message, result.message
    assert seconds < 5
