"""The copt backend: the size limit without a licence file refused before solving (and COPT's own refusal
mapped), the tolerances that make its optimum modcore's, the trace, options refused in one line."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("coptpy", reason="coptpy is not installed (pip install 'modcore[copt]')")

from modcore.backend import SolveOptions, Status  # noqa: E402
from modcore.errors import ConfigError, PluginError  # noqa: E402
from modcore.formulation import build_model  # noqa: E402
from modcore.model import MIQPModel  # noqa: E402
from modcore.plugin import default_registry  # noqa: E402
from modcore.testing.references import reference_problem  # noqa: E402
from modcore.verify import verify  # noqa: E402


def backend(**options):  # type: ignore[no-untyped-def]
    return default_registry().get("backend", "copt")(**options)


def wide_model(columns: int) -> MIQPModel:
    """``min sum x_j^2 - x_j`` over ``columns`` variables in [0, 1] with one row: optimum -columns / 4."""
    model = MIQPModel(f"wide_{columns}")
    x = model.add_variables("x", columns, 0.0, 1.0)
    model.add_squares(x, 1.0)
    model.add_linear(x, -1.0)
    model.add_rows("sum", [(1.0, x[j]) for j in range(columns)], upper=float(columns))
    return model


def test_the_size_limit_refuses_2001_variables_before_solving() -> None:
    assert backend().size_refusal(wide_model(2000)) is None
    reason = backend().size_refusal(wide_model(2001))
    assert reason is not None and "at most 2000 variables and 2000 rows" in reason and "2001 variables" in reason
    with pytest.raises(PluginError, match="backend 'copt': COPT without a licence file"):
        backend().solve(wide_model(2001), SolveOptions(time_limit=1.0))


@pytest.mark.solver
def test_copt_own_licence_refusal_becomes_a_plugin_error() -> None:
    with pytest.raises(PluginError, match=r"COPT refused model 'wide_2001' \(2001 variables, 1 rows\) under its licence"):
        backend(size_limited=False).solve(wide_model(2001), SolveOptions(time_limit=1.0))


def test_bad_parameters_are_refused_in_one_line_naming_them() -> None:
    with pytest.raises(ConfigError, match=r"backend 'copt': parameter 'NoSuchParam' = 1 refused"):
        backend(parameters={"NoSuchParam": 1}).solve(wide_model(3), SolveOptions())


@pytest.mark.solver
def test_a_continuous_qp_and_a_reference_miqp_reach_their_optima() -> None:
    qp = backend().solve(wide_model(50), SolveOptions(time_limit=10))
    assert qp.status is Status.OPTIMAL and qp.objective == pytest.approx(-12.5, rel=1e-6)
    ref = reference_problem("double_integrator")
    registry = default_registry()
    built = build_model(ref.scene, registry.get("dynamics", ref.scene.robot.model)(),
                        registry.get("dynamics", "obstacle")(), registry.get("encoding", "bigm")())
    outcome = backend().solve(built.model, SolveOptions(time_limit=20, threads=1))
    assert outcome.status is Status.OPTIMAL and outcome.objective == pytest.approx(ref.objective, rel=1e-4)
    assert outcome.gap is not None and outcome.gap <= 1e-4
    assert outcome.incumbents and outcome.incumbents[-1][1] == outcome.objective
    assert all(a[1] > b[1] for a, b in zip(outcome.incumbents, outcome.incumbents[1:]))
    from modcore.result import Result

    trajectory = built.trajectory(outcome.x)
    result = Result(ref.scene.name, outcome.status, "copt", "bigm", {}, ref.scene.tau, 0.0, robot=trajectory.robot,
                    controls=trajectory.controls, obstacles={o.name: trajectory.obstacles[i]
                                                             for i, o in enumerate(ref.scene.obstacles)},
                    robot_model=ref.scene.robot.model)
    dynamics = registry.get("dynamics", ref.scene.robot.model)()
    result.recompute_costs(ref.scene, dynamics)
    assert verify(ref.scene, result, dynamics).ok
