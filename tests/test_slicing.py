"""Horizon slicing: the split, uniform, receding and warm-started exact strategies, epsilon."""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np
import pytest

import modcore
from modcore.backend import Capabilities
from modcore.errors import CapabilityError, ConfigError
from modcore.plugin import hookimpl
from modcore.plugin.manager import build_registry
from modcore.slicing import split_transitions
from modcore_plugins.strategies.sliced.receding import receding_schedule
from modcore_plugins.backends.scip import ScipBackend

from conftest import go_around_scene


@pytest.mark.parametrize(
    ("transitions", "slices", "lengths"),
    [(39, 1, [39]), (39, 2, [20, 19]), (39, 4, [10, 10, 10, 9]), (5, 5, [1, 1, 1, 1, 1]), (10, 3, [4, 3, 3])],
)
def test_split_transitions_is_even_with_the_extra_ones_first(transitions: int, slices: int, lengths: list[int]) -> None:
    assert split_transitions(transitions, slices) == lengths


@pytest.mark.parametrize("slices", [0, 6])
def test_split_transitions_refuses_impossible_slice_counts(slices: int) -> None:
    with pytest.raises(ValueError, match="between 1 and 5"):
        split_transitions(5, slices)


def test_receding_schedule_keeps_commit_steps_and_finishes_the_horizon() -> None:
    assert receding_schedule(11, 6, 3) == [(6, 3), (6, 3), (5, 5)]
    assert receding_schedule(4, 10, 5) == [(4, 4)]
    assert sum(kept for _, kept in receding_schedule(29, 8, 3)) == 29


@pytest.fixture(scope="module")
def scene() -> modcore.Scene:
    return go_around_scene()


@pytest.fixture(scope="module")
def exact(scene: modcore.Scene) -> modcore.Result:
    result = modcore.solve(scene, time_limit=60)
    assert result.status is modcore.Status.OPTIMAL
    return result


def _assert_continuous_and_verified(scene: modcore.Scene, result: modcore.Result) -> None:
    assert result.robot.shape[0] == scene.horizon
    assert modcore.verify(scene, result).ok
    # Joined slices share their boundary states: dynamics hold across every boundary.
    steps = np.diff(result.robot[:, :2], axis=0)
    assert np.allclose(steps, scene.tau * result.controls[:, :2], atol=1e-5)


@pytest.mark.solver
def test_uniform_with_one_slice_is_the_exact_solve(scene: modcore.Scene, exact: modcore.Result) -> None:
    result = modcore.solve(scene, slices=1, time_limit=60)
    assert result.status is modcore.Status.OPTIMAL
    assert result.objective == pytest.approx(exact.objective, rel=1e-6)


@pytest.mark.solver
@pytest.mark.parametrize("slices", [2, 3])
def test_uniform_reports_feasible_epsilon_and_the_paper_bound(
    scene: modcore.Scene, exact: modcore.Result, slices: int
) -> None:
    result = modcore.solve(scene, slices=slices, time_limit=60, compare_exact=True)
    assert result.status is modcore.Status.FEASIBLE
    _assert_continuous_and_verified(scene, result)
    extra = result.extra
    assert extra["J_star"] == pytest.approx(exact.objective, rel=1e-6)
    assert result.objective >= exact.objective - 1e-6
    assert extra["epsilon"] == pytest.approx((result.objective - exact.objective) / exact.objective, rel=1e-6)
    # Slice shares add up to J^s and to J*; the bound holds and epsilon < m.
    assert sum(s["J"] for s in extra["slices"]) == pytest.approx(result.objective, rel=1e-9)
    assert sum(extra["J_star_slices"]) == pytest.approx(exact.objective, rel=1e-6)
    assert extra["epsilon"] <= extra["epsilon_bound"] + 1e-9
    assert extra["epsilon"] < slices
    assert [s["transitions"] for s in extra["slices"]] == split_transitions(scene.horizon - 1, slices)
    assert result.slicing == {"strategy": "uniform", "m": slices, "lengths": split_transitions(scene.horizon - 1, slices)}


@pytest.mark.solver
def test_receding_is_continuous_verified_and_no_better_than_exact(scene: modcore.Scene, exact: modcore.Result) -> None:
    config = modcore.SolveConfig(slicing="receding", slicing_options={"window": 4, "commit": 2}, time_limit=60)
    result = modcore.Planner(config).solve(scene)
    assert result.status is modcore.Status.FEASIBLE
    _assert_continuous_and_verified(scene, result)
    assert result.objective >= exact.objective - 1e-6
    lengths = result.slicing["lengths"]
    assert sum(lengths) == scene.horizon - 1
    assert result.slicing["m"] == len(lengths) == len(result.extra["slices"])


def test_receding_refuses_a_commit_longer_than_its_window() -> None:
    with pytest.raises(ConfigError, match="commit <= window"):
        modcore.Planner(modcore.SolveConfig(slicing="receding", slicing_options={"window": 3, "commit": 4}))


@pytest.mark.solver
def test_warmstart_proves_the_exact_optimum_from_the_sliced_incumbent(scene: modcore.Scene, exact: modcore.Result) -> None:
    result = modcore.solve(scene, slicing="warmstart", slices=2, time_limit=60)
    assert result.status is modcore.Status.OPTIMAL
    # Both are SCIP optima, each within its promised relative 1e-4 of the true one (check_capabilities_declared).
    assert result.objective == pytest.approx(exact.objective, rel=1e-4)
    warm = result.slicing["warm_start"]
    assert warm["slices"] == 2 and warm["status"] == "feasible"
    assert warm["objective"] >= result.objective - 1e-6


class _NoWarmStartScip(ScipBackend):
    name = "scip_cold"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=False)


class _ColdPlugin:
    @hookimpl
    def modcore_register_backends(self, registry) -> None:  # type: ignore[no-untyped-def]
        registry.add_backend(_NoWarmStartScip)


def test_warmstart_is_refused_for_a_backend_without_warm_start() -> None:
    registry = build_registry(extra_plugins=[("cold", _ColdPlugin())])
    with pytest.raises(CapabilityError, match="needs warm starts, which backend 'scip_cold' does not declare; "
                       "installed backends that do: .*scip"):
        modcore.Planner(modcore.SolveConfig(backend="scip_cold", slicing="warmstart"), registry)


@pytest.mark.solver
def test_reference_objective_gives_epsilon_without_a_second_solve(scene: modcore.Scene, exact: modcore.Result) -> None:
    result = modcore.solve(scene, slices=2, time_limit=60, reference_objective=exact.objective)
    assert result.extra["J_star_status"] == "given"
    assert result.extra["epsilon"] == pytest.approx((result.objective - exact.objective) / exact.objective)
    assert "epsilon_bound" not in result.extra and "J_star_seconds" not in result.extra


@pytest.mark.solver
def test_fig2_counterexample_exact_moves_c_sliced_moves_a_and_b(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """The paper's Fig. 2: unsliced moves C (~3 units); m = 2 moves A and B (~2 each, ~4 in all)."""
    from modcore.cli import main

    out = tmp_path / "fig2_m2.json"
    code = main(["solve", "examples/scenes/fig2.toml", "--slices", "2", "--compare-exact",
                 "--time-limit", "300", "--json", str(out)])
    printed = capsys.readouterr().out
    assert code == 0
    data = json.loads(out.read_text())
    assert data["status"] == "feasible"
    moved = {n: float(np.hypot(d[0], d[1])) for n, d in data["displacements"].items() if np.hypot(d[0], d[1]) > 1e-3}
    assert set(moved) == {"A", "B"}
    assert moved["A"] == pytest.approx(2.0, abs=0.05) and moved["B"] == pytest.approx(2.0, abs=0.05)
    extra = data["extra"]
    assert extra["J_star_status"] == "optimal"
    assert extra["J_star_moved"] == ["C"]
    assert extra["epsilon"] > 0
    assert extra["epsilon"] <= extra["epsilon_bound"]
    # epsilon < m holds here; the paper's bound itself need not be below m (delta_max may exceed J*).
    assert extra["epsilon"] < 2
    assert "epsilon =" in printed and "bound m*delta_max/J*" in printed


def test_warmstart_keeps_the_sliced_answer_when_the_exact_solve_does_worse() -> None:
    """A backend may drop a MIP start it cannot complete: the strategy then returns the warm incumbent."""
    from modcore_plugins.strategies.exact.capped import _no_worse_than

    scene = go_around_scene()
    warm = modcore.solve(scene, slices=2, time_limit=60)
    worse = modcore.Result(scene=scene.name, status=modcore.Status.FEASIBLE, backend="scip", encoding="bigm",
                           slicing={}, tau=scene.tau, solve_seconds=1.0, objective=warm.objective * 2,
                           best_bound=warm.objective / 2, robot=warm.robot, controls=warm.controls,
                           obstacles=warm.obstacles)
    kept = _no_worse_than(worse, warm)
    assert kept.objective == warm.objective and kept.status is modcore.Status.FEASIBLE
    assert kept.best_bound == warm.objective / 2
    assert kept.mip_gap == pytest.approx(0.5)
    assert "warm start is kept" in kept.message
    lost = dataclasses.replace(worse, status=modcore.Status.NO_SOLUTION, robot=None, controls=None, obstacles=None)
    assert _no_worse_than(lost, warm).objective == warm.objective


class _ScriptedSolver:
    """A WindowSolver whose exact solves return scripted objectives and record what they were asked."""

    def __init__(self, scene: modcore.Scene, template: modcore.Result, script: list[tuple[str, float]]) -> None:
        self.scene, self.template, self.script, self.calls = scene, template, list(script), []

    time_limit = None

    def robot_dynamics(self, scene):  # type: ignore[no-untyped-def]
        return modcore.Planner().robot_dynamics(scene)

    def solve_window(self, scene, time_limit=None, warm_start=None, objective_cap=None, stop_at_objective=None):  # type: ignore[no-untyped-def]
        self.calls.append({"cap": objective_cap, "stop": stop_at_objective,
                           "warm": None if warm_start is None else warm_start.objective})
        status, objective = self.script.pop(0)
        if objective is None:
            return dataclasses.replace(self.template, status=modcore.Status(status), objective=None, robot=None,
                                       controls=None, obstacles=None, best_bound=None, model={})
        return dataclasses.replace(self.template, status=modcore.Status(status), objective=objective,
                                   best_bound=objective * 0.9, model={"binaries": 10})


def test_warmstart_recaps_when_the_incumbent_cuts_the_budget_and_stops_at_the_proof() -> None:
    """Each round is capped at the incumbent's cost; a round stopped at ``stop_at`` starts another."""
    from modcore.cost_bounds import free_path_cost
    from modcore_plugins.strategies.exact.capped import CappedExact

    scene = go_around_scene()
    warm = modcore.solve(scene, slices=2, time_limit=60)
    free = free_path_cost(scene)
    first_stop = free + 0.7 * (warm.objective - free)
    solver = _ScriptedSolver(scene, warm, [("feasible", first_stop - 1e-3), ("feasible", warm.objective * 10),
                                           ("optimal", 0.0)])
    exact, rounds = CappedExact(recap=0.3)._capped_rounds(scene, solver, warm, 0.0)
    assert [c["cap"] for c in solver.calls] == [warm.objective, first_stop - 1e-3]
    assert solver.calls[0]["stop"] == pytest.approx(first_stop)
    # The second round did worse than its start and was not stopped early: the start is kept and the loop ends.
    assert len(rounds) == 2 and exact.objective == pytest.approx(first_stop - 1e-3)
    solver = _ScriptedSolver(scene, warm, [("optimal", warm.objective)])
    exact, rounds = CappedExact(recap=0.0)._capped_rounds(scene, solver, warm, 0.0)
    assert solver.calls == [{"cap": warm.objective, "stop": None, "warm": warm.objective}]
    assert exact.status is modcore.Status.OPTIMAL and len(rounds) == 1
    from modcore.errors import ConfigError

    with pytest.raises(ConfigError, match="recap"):
        CappedExact(recap=1.0)


@pytest.mark.parametrize("source", ["cpsat", "both"])
def test_warmstart_takes_its_incumbent_from_cpsat_and_proves_it(source: str) -> None:
    """CP-SAT's polished answer starts the capped exact solve; a start proven optimal is reported optimal."""
    from modcore.testing.references import reference_problem

    ref = reference_problem("corridor_small")
    config = modcore.SolveConfig(encoding="bigm-tight", slicing="warmstart", slices=2, time_limit=60,
                                 slicing_options={"incumbent": source})
    result = modcore.Planner(config).solve(ref.scene)
    record = result.slicing["warm_start"]
    assert record["source"] == source and record["cpsat_objective"] is not None
    assert ("uniform_objective" in record) == (source == "both")
    assert result.status is modcore.Status.OPTIMAL and result.verification["ok"]
    assert result.objective == pytest.approx(ref.objective, rel=1e-4)
    assert result.objective <= record["objective"] + 1e-9


def test_warmstart_solves_cold_when_the_uniform_pass_finds_nothing() -> None:
    """No sliced incumbent (a window of m and of 2m slices timed out, no short-window fallback): the exact solve
    runs uncapped, cold."""
    from modcore_plugins.strategies.exact.capped import CappedExact

    scene = go_around_scene()
    template = modcore.solve(scene, time_limit=60)
    script = [("no_solution", None), ("no_solution", None), ("optimal", template.objective)]
    solver = _ScriptedSolver(scene, template, script)
    result = CappedExact(windows_fallback=False).run(scene, 2, solver)
    assert result.status is modcore.Status.OPTIMAL
    assert solver.calls[-1] == {"cap": None, "stop": None, "warm": None}
    assert result.slicing["warm_start"]["uniform_status"] == "no_solution" and result.slicing["rounds"] == []


def test_warmstart_retries_the_uniform_pass_with_shorter_windows() -> None:
    """A window of m slices found nothing: 2m slices are tried before the exact solve goes cold."""
    from modcore_plugins.strategies.exact.capped import CappedExact

    scene = go_around_scene()
    template = modcore.solve(scene, time_limit=60)
    # m = 2: the first window fails; 2m = 4 windows succeed (their results only need a trajectory), then exact.
    script = [("no_solution", None)] + [("optimal", template.objective)] * 5
    solver = _ScriptedSolver(scene, template, script)
    result = CappedExact(recap=0.0).run(scene, 2, solver)
    assert result.slicing["warm_start"]["slices"] == 4
    assert solver.calls[-1]["cap"] is not None


class _EncodingRecorder(_ScriptedSolver):
    """A scripted solver that also records the encoding each exact solve was asked for."""

    def solve_window(self, scene, time_limit=None, warm_start=None, objective_cap=None, stop_at_objective=None,  # type: ignore[no-untyped-def]
                     encoding=None):
        result = super().solve_window(scene, time_limit, warm_start, objective_cap, stop_at_objective)
        self.calls[-1]["encoding"] = encoding
        self.calls[-1]["limit"] = time_limit
        return result


def test_warmstart_two_phase_rounds_switch_encoding_for_the_last_round() -> None:
    """incumbent_encoding: improving rounds with it (under its share of the limit), the last with the configured one."""
    from modcore_plugins.strategies.exact.capped import CappedExact

    scene = go_around_scene()
    warm = modcore.solve(scene, slices=2, time_limit=60)
    solver = _EncodingRecorder(scene, warm, [("feasible", warm.objective * 0.999), ("optimal", warm.objective * 0.99)])
    solver.time_limit = 100.0
    strategy = CappedExact(incumbent_encoding="bigm-tight", incumbent_share=0.4, recap=0.0)
    exact, rounds = strategy._two_phase_rounds(scene, solver, warm, time.perf_counter())
    assert [c["encoding"] for c in solver.calls] == ["bigm-tight", None]
    assert solver.calls[0]["limit"] <= 40.0 + 1e-6 and solver.calls[1]["limit"] > 40.0
    assert solver.calls[1]["cap"] == pytest.approx(warm.objective * 0.999)
    assert exact.status is modcore.Status.OPTIMAL and [r.get("encoding") for r in rounds] == ["bigm-tight", None]
    from modcore.errors import ConfigError

    with pytest.raises(ConfigError, match="incumbent_share"):
        CappedExact(incumbent_share=1.0)
