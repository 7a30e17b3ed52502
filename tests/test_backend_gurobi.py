"""The gurobi backend: the restricted licence's limit refused before solving (and Gurobi's own error mapped),
what the conformance suite skips under it (time limit, threads, warm start, on models that fit), the trace,
the stop at an objective, and options refused in one line."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

pytest.importorskip("gurobipy", reason="gurobipy is not installed (pip install 'modcore[gurobi]')")

from modcore.backend import SolveOptions, Status  # noqa: E402
from modcore.errors import ConfigError, PluginError  # noqa: E402
from modcore.formulation import build_model  # noqa: E402
from modcore.plugin import default_registry  # noqa: E402
from modcore.testing.checks_backend import CpuWatch, gap_probe  # noqa: E402
from modcore.testing.references import reference_problem  # noqa: E402
from modcore_plugins.backends.gurobi import gurobi_size  # noqa: E402


def backend(**options):  # type: ignore[no-untyped-def]
    return default_registry().get("backend", "gurobi")(**options)


def big_m_model(name: str):  # type: ignore[no-untyped-def]
    scene = reference_problem(name).scene
    registry = default_registry()
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                       registry.get("encoding", "bigm")()).model


def restricted_licence() -> bool:
    """True when the installed licence refuses a 201-variable quadratic model (the PyPI package's)."""
    import gurobipy as gp

    with gp.Env(empty=True) as env:
        env.setParam("OutputFlag", 0)
        env.start()
        with gp.Model(env=env) as m:
            x = m.addMVar(201, lb=0.0, ub=1.0)
            m.setObjective(x @ x)
            try:
                m.optimize()
            except gp.GurobiError as exc:
                return exc.errno == 10010
    return False


def test_the_restricted_limit_lets_200_quadratic_variables_through_and_refuses_209() -> None:
    fits, refused = big_m_model("one_obstacle"), big_m_model("double_integrator")
    assert (fits.n_variables, refused.n_variables) == (200, 209)
    assert backend().size_refusal(fits) is None
    reason = backend().size_refusal(refused)
    assert reason is not None and "\n" not in reason
    assert "at most 200 variables with a quadratic objective" in reason and "has 209 variables and 159 rows" in reason
    with pytest.raises(PluginError, match=re.escape(reason)):
        backend().solve(refused, SolveOptions(time_limit=1.0))
    linear = gap_probe().model  # 38 variables, linear: the 2000-variable limit
    assert not linear.has_quadratic_objective and backend().size_refusal(linear) is None
    assert gurobi_size(refused).rows == 159


@pytest.mark.solver
def test_gurobi_own_licence_error_becomes_a_plugin_error() -> None:
    if not restricted_licence():
        pytest.skip("a full Gurobi licence is installed: Gurobi raises no size error")
    model = big_m_model("double_integrator")
    with pytest.raises(PluginError, match=r"Gurobi refused model 'double_integrator' \(209 variables, 159 rows\): "
                                          r"model too large for a size-limited licence \(error 10010"):
        backend(restricted_licence=False).solve(model, SolveOptions(time_limit=1.0))


def test_bad_parameters_are_refused_in_one_line_naming_them() -> None:
    with pytest.raises(ConfigError, match="option 'restricted_licence' must be a bool"):
        backend(restricted_licence="yes")
    with pytest.raises(ConfigError, match=r"backend 'gurobi': parameter 'NoSuchParam' = 1 refused"):
        backend(parameters={"NoSuchParam": 1}).solve(big_m_model("one_obstacle"), SolveOptions())


@pytest.mark.solver
def test_time_limit_threads_trace_and_honest_bound_on_a_model_that_fits() -> None:
    probe = gap_probe()
    limit = 1.0
    start = time.perf_counter()
    with CpuWatch() as watch:
        outcome = backend().solve(probe.model, SolveOptions(time_limit=limit, threads=1))
    seconds = time.perf_counter() - start
    assert seconds <= 1.1 * limit + 2.0
    assert outcome.status is Status.FEASIBLE, outcome.message
    assert probe.model.max_violation(outcome.x) <= 1e-6
    assert outcome.best_bound is not None and outcome.best_bound <= probe.optimum + 1e-6
    assert outcome.gap is not None and outcome.gap > 0
    assert outcome.incumbents and outcome.incumbents[-1][1] == outcome.objective
    assert all(a[1] > b[1] for a, b in zip(outcome.incumbents, outcome.incumbents[1:]))
    use = watch.use
    assert use is not None and use.cpu <= 1.25 * use.wall + 0.25
    if use.overlap is not None:
        assert use.overlap <= max(0.2, 0.15 * (use.sampled or 0.0)), use.describe()


@pytest.mark.solver
def test_stop_at_objective_and_a_kept_warm_start() -> None:
    probe = gap_probe()
    stopped = backend().solve(probe.model, SolveOptions(time_limit=10, threads=1, stop_at_objective=140.0))
    assert stopped.status is Status.FEASIBLE and stopped.objective <= 140.0 and stopped.wall_seconds < 5
    model = big_m_model("one_obstacle")
    first = backend().solve(model, SolveOptions(time_limit=20, threads=1))
    assert first.status is Status.OPTIMAL
    assert first.objective == pytest.approx(reference_problem("one_obstacle").objective, rel=1e-4)
    kept = backend().solve(model, SolveOptions(time_limit=0.05, threads=1, warm_start=first.x))
    assert kept.status.has_solution and kept.objective <= first.objective * (1 + 1e-9)
    partial = np.where(model.binary, np.nan, first.x)
    completed = backend().solve(model, SolveOptions(time_limit=5, threads=1, warm_start=partial))
    assert completed.status.has_solution and completed.objective <= first.objective * (1 + 1e-6)
