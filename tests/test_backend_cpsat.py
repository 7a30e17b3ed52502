"""The CP-SAT backend and its grid (modcore.discretise): inner/outer rows, grids, offsets, polish, status."""

from __future__ import annotations

import numpy as np
import pytest

from modcore import Scene, SolveConfig
from modcore.backend import SolveOptions, Status
from modcore.errors import ConfigError
from modcore.planner import Planner
from modcore.plugin import default_registry
from modcore.scene import ObstacleSpec, RobotSpec

pytest.importorskip("ortools")
pytest.importorskip("qpsolvers")

from modcore.discretise import (  # noqa: E402 - after the skips
    GridError,
    build_grid_map,
    integer_rows,
    rational_unit,
)

LIMIT = 20.0


def cpsat(**options):  # type: ignore[no-untyped-def]
    return default_registry().get("backend", "cpsat")(**options)


def single(start=(0.0, 0.0), obstacle=(1.5, 0.05)) -> Scene:  # type: ignore[no-untyped-def]
    robot = RobotSpec("single_integrator", 0.2, start, (3.0, 0.0), 1.0, bounds={"x": (-0.5, 3.5), "y": (-0.4, 0.4)})
    return Scene("cpsat_single", 9, 0.5, robot, (ObstacleSpec("A", obstacle, 0.3, 1.0),))


def double() -> Scene:
    robot = RobotSpec("double_integrator", 0.2, (0.0, 0.0), (2.5, 0.0), 1.0, bounds={"x": (-0.5, 3.0), "y": (-0.4, 0.4)},
                      v_max=1.0)
    return Scene("cpsat_double", 9, 0.5, robot, (ObstacleSpec("A", (1.25, 0.05), 0.3, 1.0),))


def infeasible() -> Scene:
    """The double integrator cannot stop before a fixed wall (see modcore.testing.references.infeasible_walled_goal)."""
    robot = RobotSpec("double_integrator", 0.1, (0.0, 0.0), (3.5, 0.0), 0.5, bounds={"x": (-1.0, 4.0), "y": (-1.0, 1.0)},
                      start_state=(0.0, 0.0, 1.0, 0.0))
    return Scene("cpsat_infeasible", 8, 0.5, robot, (ObstacleSpec("W", (1.4, 0.0), 1.0, 0.0),))


def built(scene: Scene, encoding: str = "bigm"):  # type: ignore[no-untyped-def]
    return Planner(SolveConfig(encoding=encoding)).build(scene)


@pytest.fixture(scope="module")
def reference():  # type: ignore[no-untyped-def]
    """SCIP's optimum of the single-integrator scene (the exact reference)."""
    pytest.importorskip("pyscipopt")
    b = built(single())
    outcome = default_registry().get("backend", "scip")().solve(b.model, SolveOptions(time_limit=LIMIT))
    assert outcome.status is Status.OPTIMAL
    return b, outcome


# ---- the grid, solver-free --------------------------------------------------------------------------
def test_rational_unit_finds_the_common_unit() -> None:
    unit, integers = rational_unit([0.05, 0.05, 0.025])
    assert unit == pytest.approx(0.025) and integers == [2, 2, 1]
    assert rational_unit([1.0, np.sqrt(2.0)]) is None


def test_grids_follow_the_dynamics() -> None:
    single_grids = build_grid_map(built(single()).model, 0.05).class_grids
    assert single_grids["robot_state[0]"] == pytest.approx(0.05)
    assert single_grids["robot_control[0]"] == pytest.approx(0.05 / 0.5)  # u = grid / tau
    assert single_grids["robot_step[0]"] == pytest.approx(0.05)
    double_grids = build_grid_map(built(double()).model, 0.05).class_grids
    assert double_grids["robot_state[2]"] == pytest.approx(0.05 / 0.5)  # velocity = grid / tau
    assert double_grids["robot_control[0]"] == pytest.approx(0.05 / 0.25)  # acceleration = grid / tau^2
    seeded = build_grid_map(built(single()).model, 0.05, block_grids={"obstacle_velocity": 0.02}).class_grids
    assert seeded["obstacle_velocity[1]"] == pytest.approx(0.02) and seeded["obstacle_state[1]"] == pytest.approx(0.01)


def test_equality_rows_are_exact_in_integers() -> None:
    model = built(double()).model
    gmap = build_grid_map(model, 0.05)
    rows = integer_rows(model, gmap)
    for name in ("robot_dynamics", "obstacle_dynamics", "robot_step"):
        group = model.row_groups[name]
        assert all(r.exact for r in rows[group.start:group.start + group.count]), name


def test_an_inconsistent_velocity_grid_is_refused_by_name() -> None:
    model = built(single()).model
    with pytest.raises(GridError, match="(?s)robot_dynamics.*velocity_grid"):
        grids = {"robot_state": 0.05, "robot_control": 0.1 * np.sqrt(2.0)}
        integer_rows(model, build_grid_map(model, 0.05, block_grids=grids))


def test_offsets_put_an_off_grid_start_on_the_grid() -> None:
    model = built(single(start=(0.013, -0.021), obstacle=(1.517, 0.043))).model
    gmap = build_grid_map(model, 0.05)
    state = model.blocks["robot_state"]
    # the start is fixed and exact; standing still (the same offsets at every step) is on the grid
    assert gmap.offset[state[0, 0]] == pytest.approx(0.013) and gmap.fixed[state[0, 0]]
    assert np.allclose(gmap.to_x(np.zeros(model.n_variables))[state[1:, 0]] % 0.05, 0.013, atol=1e-12)
    control = model.blocks["robot_control"]
    assert np.allclose(gmap.offset[control], 0.0)  # zero motion stays representable


def test_inner_rows_hold_at_every_grid_solution_and_outer_rows_at_every_solution(reference) -> None:  # type: ignore[no-untyped-def]
    b, outcome = reference
    model = b.model
    gmap = build_grid_map(model, 0.05)
    # outer: the nearest grid point of the exact optimum satisfies every outer row
    z = np.round((outcome.x - gmap.offset) / gmap.grid)
    z[gmap.fixed] = 0
    for row in integer_rows(model, gmap, outer=True):
        value = float(row.coefs @ z[row.cols]) if row.cols.size else 0.0
        assert row.lower is None or value >= row.lower, row
        assert row.upper is None or value <= row.upper, row
    # inner: CP-SAT's grid solution (polish off) is feasible in the model itself
    result = cpsat(polish=False).solve(model, SolveOptions(time_limit=LIMIT))
    assert result.status is Status.FEASIBLE and model.max_violation(result.x) <= 1e-9


# ---- the backend ----------------------------------------------------------------------------------------
@pytest.mark.solver
def test_cpsat_polished_result_is_verified_and_within_tolerance(reference) -> None:  # type: ignore[no-untyped-def]
    b, outcome = reference
    exact = b.model.objective_value(outcome.x)
    result = Planner(SolveConfig(backend="cpsat", time_limit=LIMIT)).solve(single())
    assert result.status is Status.FEASIBLE and result.verification["ok"], result.message
    details = result.extra["backend"]
    assert details["polished_objective"] <= details["discretised_objective"] + 1e-9
    assert set(details["grid"]) >= {"robot_state[0]", "robot_control[0]", "obstacle_velocity[0]"}
    backend = cpsat()
    assert abs(result.objective - exact) / exact <= backend.capabilities.tolerance
    assert result.best_bound is None or result.best_bound <= exact + 1e-6  # only a valid bound is reported


@pytest.mark.solver
@pytest.mark.parametrize("binary_rows", ["linear", "enforce"])
@pytest.mark.parametrize("squares", ["secants", "table"])
def test_cpsat_formulations_agree(reference, binary_rows: str, squares: str) -> None:  # type: ignore[no-untyped-def]
    b, outcome = reference
    exact = b.model.objective_value(outcome.x)
    result = cpsat(binary_rows=binary_rows, squares=squares).solve(b.model, SolveOptions(time_limit=LIMIT))
    assert result.status is Status.FEASIBLE and b.model.max_violation(result.x) <= 1e-6
    assert abs(result.objective - exact) / exact <= cpsat().capabilities.tolerance


@pytest.mark.solver
def test_cpsat_takes_indicator_rows(reference) -> None:  # type: ignore[no-untyped-def]
    b, outcome = reference
    exact = b.model.objective_value(outcome.x)
    result = Planner(SolveConfig(backend="cpsat", encoding="indicator", time_limit=LIMIT)).solve(single())
    assert result.status is Status.FEASIBLE and result.verification["ok"], result.message
    assert abs(result.objective - exact) / exact <= cpsat().capabilities.tolerance


@pytest.mark.solver
def test_cpsat_double_integrator() -> None:
    pytest.importorskip("pyscipopt")
    scene = double()
    exact = Planner(SolveConfig(backend="scip", time_limit=LIMIT)).solve(scene)
    result = Planner(SolveConfig(backend="cpsat", time_limit=LIMIT)).solve(scene)
    assert result.status is Status.FEASIBLE and result.verification["ok"], result.message
    assert abs(result.objective - exact.objective) / exact.objective <= cpsat().capabilities.tolerance


@pytest.mark.solver
def test_cpsat_proves_infeasibility_through_the_outer_grid() -> None:
    result = cpsat().solve(built(infeasible()).model, SolveOptions(time_limit=LIMIT))
    assert result.status is Status.INFEASIBLE, result.message
    assert result.details["outer_status"] == "INFEASIBLE" and "outer grid" in result.message


@pytest.mark.solver
def test_cpsat_keeps_a_warm_start() -> None:
    from modcore.testing.references import stand_still_objective, stand_still_result, time_limit_scene

    scene = time_limit_scene()
    start_j = stand_still_objective(scene)
    planner = Planner(SolveConfig(backend="cpsat"))
    result = planner.solve_window(scene, time_limit=2.0, warm_start=stand_still_result(scene))
    assert result.status is Status.FEASIBLE and result.objective <= start_j * (1 + 1e-9)


def test_cpsat_options_are_checked() -> None:
    with pytest.raises(ConfigError, match="grid"):
        cpsat(grid=-0.1)
    with pytest.raises(ConfigError, match="squares.*secants"):
        cpsat(squares="cubes")
    with pytest.raises(ConfigError, match="binary_rows"):
        cpsat(binary_rows="maybe")
    with pytest.raises(ConfigError, match="num_workers"):
        cpsat(num_workers=0)
    assert cpsat(grid=0.1).capabilities.tolerance == pytest.approx(2 * cpsat().capabilities.tolerance)
    caps = type(cpsat()).capabilities
    assert not caps.exact and caps.binary and caps.warm_start and caps.indicator


def test_cpsat_refuses_a_raw_parameter_cp_sat_does_not_know() -> None:
    with pytest.raises(ConfigError, match="no_such_parameter"):
        cpsat(parameters={"no_such_parameter": 1}).solve(built(single()).model, SolveOptions(time_limit=5))


# ---- time limits (issue 16.2): every phase counts, CP-SAT gets what is left -------------------------------
def test_cpsat_budget_is_what_is_left_less_the_polish_reserve() -> None:
    import time

    from modcore_plugins.backends.cpsat.backend import _budget

    now = time.perf_counter()
    assert _budget(None, 1.0) is None
    assert _budget(now + 10.0, 1.0) == pytest.approx(9.0, abs=0.05)  # 10 % kept for the polish
    assert _budget(now + 10.0, 1.0, polish_seconds=3.0) == pytest.approx(7.0, abs=0.05)  # a QP that took 3 s
    assert _budget(now + 10.0, 0.5, polish_seconds=8.0) == pytest.approx(2.5, abs=0.05)  # at most half kept
    assert _budget(now - 1.0, 1.0) == 0.0  # past the deadline: nothing, never a negative or minimum limit


def test_writing_the_grid_model_stops_at_the_deadline() -> None:
    import time

    from ortools.sat.python import cp_model

    from modcore.discretise import GridDeadline, integer_objective
    from modcore_plugins.backends.cpsat.writer import WriteStopped, add_objective, add_rows, add_variables

    model = built(single()).model
    gmap = build_grid_map(model, 0.05)
    past = time.perf_counter() - 1.0
    with pytest.raises(GridDeadline, match=f"0 of {model.n_rows} rows"):
        integer_rows(model, gmap, deadline=past)
    rows = integer_rows(model, gmap)
    cp = cp_model.CpModel()
    z = add_variables(cp, gmap, gmap.lo, gmap.hi)
    with pytest.raises(WriteStopped, match="rows written"):
        add_rows(cp, model, gmap, rows, z, False, deadline=past)
    with pytest.raises(WriteStopped, match=r"squares written \(secants\)"):
        add_objective(cp, gmap, integer_objective(model, gmap), z, "auto", deadline=past)


def test_auto_squares_are_secants_unless_they_are_too_many(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from modcore.discretise import integer_objective
    from modcore_plugins.backends.cpsat import writer

    model = built(single()).model
    gmap = build_grid_map(model, 0.05)
    objective = integer_objective(model, gmap)
    chords = int((gmap.hi - gmap.lo)[objective.square != 0].sum())
    assert writer.squares_for(gmap, objective, "auto") == "secants"
    assert writer.squares_for(gmap, objective, "table") == "table"
    monkeypatch.setattr(writer, "SECANT_CHORD_LIMIT", chords - 1)
    assert writer.squares_for(gmap, objective, "auto") == "multiplication"


@pytest.mark.solver
def test_cpsat_gets_only_the_time_left(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import time

    from modcore_plugins.backends.cpsat.backend import CpsatBackend

    limits: list[tuple[float, float]] = []
    original = CpsatBackend._set_parameters

    def spy(self, solver, options, seconds):  # type: ignore[no-untyped-def]
        limits.append((time.perf_counter(), seconds))
        original(self, solver, options, seconds)

    monkeypatch.setattr(CpsatBackend, "_set_parameters", spy)
    model = built(single()).model
    begin = time.perf_counter()
    result = cpsat(registry=default_registry()).solve(model, SolveOptions(time_limit=4.0))
    assert result.status is Status.FEASIBLE and model.max_violation(result.x) <= 1e-6
    assert limits and all(seconds is not None and at + seconds <= begin + 4.0 for at, seconds in limits)


@pytest.mark.solver
def test_cpsat_stops_at_its_first_solution_past_the_polish_reserve_point() -> None:
    import time

    from ortools.sat.python import cp_model

    from modcore_plugins.backends.cpsat.backend import _SearchWatch

    # market split (Cornuejols-Dawande, 4 x 30) as least total slack: solutions at once, no proof in seconds
    rng = np.random.default_rng(7)
    a = rng.integers(0, 100, size=(4, 30))
    cp = cp_model.CpModel()
    x = [cp.new_bool_var(f"x{j}") for j in range(30)]
    slack = []
    for i in range(4):
        s = cp.new_int_var(-3000, 3000, f"s{i}")
        cp.add(sum(int(a[i, j]) * x[j] for j in range(30)) - int(a[i].sum()) // 2 == s)
        slack.append(cp.new_int_var(0, 3000, f"abs{i}"))
        cp.add_abs_equality(slack[-1], s)
    cp.minimize(sum(slack))
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds, solver.parameters.num_workers = 5.0, 1
    model = built(single()).model
    watch = _SearchWatch(solver, model, build_grid_map(model, 0.05), None, stop_after=0.3)
    begin = time.perf_counter()
    with watch:
        code = solver.solve(cp, watch.callback)
    assert code == cp_model.FEASIBLE and watch.found and time.perf_counter() - begin < 2.0


@pytest.mark.solver
def test_cpsat_stops_at_a_limit_shorter_than_writing_its_model() -> None:
    result = Planner(SolveConfig(backend="cpsat")).solve_window(single(), time_limit=0.05)
    assert result.status is Status.NO_SOLUTION and "time limit reached" in result.message, result.message
    assert result.extra["backend"]["cpsat_status"] == "NOT_STARTED"
    assert result.solve_seconds < 0.05 + 1.0  # the relaxation's 0.1 s floor and one clock step, loaded
