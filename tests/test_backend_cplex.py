"""The cplex backend: the licence limit refused before solving (and CPLEX's own error mapped), what the
conformance suite must skip on the Community Edition (time limit, threads, warm start, on models that fit),
the anytime trace, the stop at an objective, options refused in one line, and the T = 20 Fig. 2 optimum of
the hand transcription (benchmarks/native_backends.py)."""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cplex", reason="the cplex package is not installed (pip install 'modcore[cplex]')")

from modcore.backend import SolveOptions, Status  # noqa: E402
from modcore.errors import ConfigError, PluginError  # noqa: E402
from modcore.formulation import build_model  # noqa: E402
from modcore.plugin import default_registry  # noqa: E402
from modcore.scene_io import load_scene  # noqa: E402
from modcore.testing.checks_backend import CpuWatch, gap_probe  # noqa: E402
from modcore.testing.references import reference_problem, time_limit_scene  # noqa: E402
from modcore.verify import verify  # noqa: E402
from modcore_plugins.backends.cplex.backend import COMMUNITY_EDITION_LIMIT, cplex_size, installed_size_limit  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HAND_OPTIMUM_T20 = 570.5263003662967
"""J of the T = 20 Fig. 2 scene by the hand transcription of the paper's form in the cplex API
(``python benchmarks/native_backends.py --hand-cplex SCENE``: 905 variables, 688 rows, 30 nodes, proven)."""


def backend(**options):  # type: ignore[no-untyped-def]
    return default_registry().get("backend", "cplex")(**options)


def big_m_model(scene):  # type: ignore[no-untyped-def]
    registry = default_registry()
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                       registry.get("encoding", "bigm")())


def community_edition() -> bool:
    return installed_size_limit() == COMMUNITY_EDITION_LIMIT


def test_the_community_edition_limit_refuses_before_solving_naming_size_and_limit() -> None:
    if not community_edition():
        pytest.skip("a full CPLEX licence is installed: no size limit to refuse with")
    model = big_m_model(time_limit_scene()).model
    reason = backend().size_refusal(model)
    assert reason is not None and "\n" not in reason
    assert "1000 variables and 1000 rows" in reason and "1553 variables and 1213 rows" in reason
    with pytest.raises(PluginError, match=re.escape(reason)):
        backend().solve(model, SolveOptions(time_limit=1.0))
    fits = big_m_model(reference_problem("fig2_small").scene).model  # 570 variables, 438 rows
    assert backend().size_refusal(fits) is None
    size = cplex_size(fits)
    assert (size.variables, size.rows) == (570, 438)


def test_cplex_own_licence_error_becomes_the_same_plugin_error() -> None:
    if not community_edition():
        pytest.skip("a full CPLEX licence is installed: CPLEX raises no licence error")
    model = big_m_model(time_limit_scene()).model
    lifted = backend(size_limit=100_000)  # claims a full licence: CPLEX itself refuses (error 1016)
    assert lifted.size_refusal(model) is None
    with pytest.raises(PluginError, match=r"CPLEX refused model 'time_limit' \(1553 variables, 1213 rows\) under its "
                                          r"licence: CPLEX Error +1016"):
        lifted.solve(model, SolveOptions(time_limit=1.0))


def test_bad_options_are_refused_in_one_line_naming_them() -> None:
    with pytest.raises(ConfigError, match="option 'size_limit' must be an int >= 1 or None, got 0"):
        backend(size_limit=0)
    model = big_m_model(reference_problem("one_obstacle").scene).model
    with pytest.raises(ConfigError, match=r"parameter 'mip.nosuch' = 1 refused"):
        backend(parameters={"mip.nosuch": 1}).solve(model, SolveOptions())


@pytest.mark.solver
def test_a_too_large_scene_is_one_line_and_exit_2_from_the_cli(capsys: pytest.CaptureFixture[str]) -> None:
    if not community_edition():
        pytest.skip("a full CPLEX licence is installed: fig2 at T = 30 fits")
    from modcore.cli import main

    code = main(["solve", str(ROOT / "examples" / "scenes" / "fig2.toml"), "--backend", "cplex", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "CPLEX Community Edition takes at most 1000 variables and 1000 rows" in err[0]
    assert "model 'fig2' would be 1452 variables and 1122 rows" in err[0]


@pytest.mark.solver
def test_time_limit_threads_and_honest_bound_on_a_model_that_fits() -> None:
    """What check_respects_time_limit / honest_bound / honours_threads cannot test on the CE (their scene is too big)."""
    probe = gap_probe()  # 38 variables: a gap at once, a proof in millions of nodes
    limit = 1.0
    start = time.perf_counter()
    with CpuWatch() as watch:
        outcome = backend().solve(probe.model, SolveOptions(time_limit=limit, threads=1))
    seconds = time.perf_counter() - start
    assert seconds <= 1.1 * limit + 2.0
    assert outcome.status is Status.FEASIBLE, outcome.message
    assert probe.model.max_violation(outcome.x) <= 1e-6
    assert outcome.objective == pytest.approx(probe.model.objective_value(outcome.x), rel=1e-9)
    assert outcome.best_bound is not None and outcome.best_bound <= probe.optimum + 1e-6
    assert outcome.gap is not None and outcome.gap > 0
    assert 0.5 * seconds - 0.1 <= outcome.wall_seconds <= seconds + 0.1
    use = watch.use
    assert use is not None and use.cpu <= 1.25 * use.wall + 0.25
    if use.overlap is not None:
        assert use.overlap <= max(0.2, 0.15 * (use.sampled or 0.0)), use.describe()


@pytest.mark.solver
def test_anytime_trace_and_root_bound_are_ordered() -> None:
    ref = reference_problem("fig2_small")
    model = big_m_model(ref.scene).model
    outcome = backend().solve(model, SolveOptions(time_limit=30, threads=1))
    assert outcome.status is Status.OPTIMAL
    assert outcome.objective == pytest.approx(ref.objective, rel=1e-4)
    trace = outcome.incumbents
    assert trace and trace[-1][1] == outcome.objective
    assert all(a[0] <= b[0] and a[1] > b[1] for a, b in zip(trace, trace[1:]))
    assert outcome.root_bound is not None and outcome.root_bound <= outcome.best_bound + 1e-9
    assert outcome.nodes is not None and outcome.nodes > 0


@pytest.mark.solver
def test_stop_at_objective_aborts_at_a_good_enough_incumbent() -> None:
    probe = gap_probe()
    outcome = backend().solve(probe.model, SolveOptions(time_limit=10, threads=1, stop_at_objective=140.0))
    assert outcome.status is Status.FEASIBLE and outcome.objective <= 140.0
    assert outcome.details["stopped_at_objective"] is True
    assert outcome.wall_seconds < 5


@pytest.mark.solver
def test_a_complete_warm_start_is_kept_and_a_partial_one_completed() -> None:
    ref = reference_problem("corridor_small")
    built = big_m_model(ref.scene)
    model = built.model
    first = backend().solve(model, SolveOptions(time_limit=30, threads=1))
    assert first.status is Status.OPTIMAL
    kept = backend().solve(model, SolveOptions(time_limit=0.05, threads=1, warm_start=first.x))
    assert kept.status.has_solution and kept.objective <= first.objective * (1 + 1e-9)
    partial = np.where(model.binary, np.nan, first.x)  # the trajectory only: the binaries left to complete
    completed = backend().solve(model, SolveOptions(time_limit=5, threads=1, warm_start=partial))
    assert completed.status.has_solution and completed.objective <= first.objective * (1 + 1e-6)
    assert "warm_start_completion" in completed.details
    result = built.trajectory(completed.x)
    assert result.robot.shape == (ref.scene.horizon, 3)


@pytest.mark.solver
def test_t20_fig2_optimum_equals_the_hand_transcription(tmp_path: Path) -> None:
    text = (ROOT / "examples" / "scenes" / "fig2.toml").read_text()
    path = tmp_path / "fig2_t20.toml"
    path.write_text(re.sub(r"(?m)^horizon = 30", "horizon = 20", text))
    scene = load_scene(path)
    built = big_m_model(scene)
    assert backend().size_refusal(built.model) is None  # 962 variables, 742 rows: fits the CE
    outcome = backend().solve(built.model, SolveOptions(time_limit=60, threads=1))
    assert outcome.status is Status.OPTIMAL
    assert outcome.objective == pytest.approx(HAND_OPTIMUM_T20, rel=1e-6)
    from modcore.planner import Planner
    from modcore import SolveConfig

    result = Planner(SolveConfig(backend="cplex", encoding="bigm")).solve(scene)
    assert result.status is Status.OPTIMAL and result.objective == pytest.approx(HAND_OPTIMUM_T20, rel=1e-6)
    dynamics = default_registry().get("dynamics", scene.robot.model)()
    assert verify(scene, result, dynamics).ok
    assert result.moved_obstacles() == ["C"]


@pytest.mark.solver
def test_indicator_rows_ranged_constant_and_of_both_values_agree_with_scip() -> None:
    """``z0 = 1 -> 0 >= 1`` forbids z0 = 1, ``z1 = 0 -> 0 >= 1`` forbids z1 = 0, ``z1 = 1 -> 0.5 <= x <= 0.75``:
    min x^2 - z0 + z1 is 1.25 at (0, 1, 0.5) (by hand)."""
    from modcore.model import MIQPModel

    model = MIQPModel("indicator_cases")
    z = model.add_variables("z", 2, binary=True)
    x = model.add_variables("x", 1, -1.0, 1.0)
    model.add_rows("forbid_one", [(0.0, x)], lower=1.0, indicator=(z[0:1], 1.0))
    model.add_rows("forbid_zero", [(0.0, x)], lower=1.0, indicator=(z[1:2], 0.0))
    model.add_rows("ranged", [(1.0, x)], lower=0.5, upper=0.75, indicator=(z[1:2], 1.0))
    model.add_linear(z, np.array([-1.0, 1.0]))
    model.add_squares(x, 1.0)
    outcome = backend().solve(model, SolveOptions(time_limit=10))
    assert outcome.status is Status.OPTIMAL and outcome.objective == pytest.approx(1.25, abs=1e-9)
    np.testing.assert_allclose(outcome.x, [0.0, 1.0, 0.5], atol=1e-9)
    if "scip" in default_registry().names("backend", available_only=True):
        scip = default_registry().get("backend", "scip")().solve(model, SolveOptions(time_limit=10))
        assert scip.objective == pytest.approx(outcome.objective, abs=1e-6)
