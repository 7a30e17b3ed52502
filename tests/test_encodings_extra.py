"""The encodings of issue 7: ``log2``, ``indicator`` and ``segment``, against ``bigm`` on small scenes.

``log2`` and ``indicator`` encode the paper's problem, so their optimum must
equal ``bigm``'s; ``segment`` encodes a stricter one (one side through each
step), so its optimum is no lower and no solution of it cuts a corner between
steps.  Every solution passes ``modcore.verify``.
"""

from __future__ import annotations

import itertools
import types

import numpy as np
import pytest

from conftest import go_around_scene, infeasible_scene, make_obstacle, make_robot, make_scene, push_scene
from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, check_capabilities
from modcore.config import SolveConfig
from modcore.errors import CapabilityError
from modcore.formulation import build_model
from modcore.model import MIQPModel
from modcore.planner import Planner
from modcore.plugin import default_registry, hookimpl
from modcore.plugin.manager import build_registry
from modcore.polish import fix_binaries
from modcore.result import Result
from modcore.scene import ObstacleSpec, RobotSpec, Scene
from modcore.verify import verify

TIME_LIMIT = 30.0
REL = 1e-4
"""Relative optimum agreement; SCIP's default gap is 1e-4."""
EXACT_ENCODINGS = ("log2", "indicator")


def random_scene(seed: int, n_obstacles: int | None = None) -> Scene:
    """A small seeded scene: 1-3 obstacles near the line from start to goal, ``T`` in 6-9, boxed robot."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 4)) if n_obstacles is None else n_obstacles
    T = int(rng.integers(6, 10))
    length = 0.45 * (T - 1)
    robot = RobotSpec("single_integrator", float(rng.uniform(0.1, 0.25)), (0.0, 0.0),
                      (length, float(rng.uniform(-0.3, 0.3))), 1.0,
                      bounds={"x": (-0.5, length + 0.5), "y": (-1.2, 1.2)})
    obstacles = []
    for i in range(n):
        radius = float(rng.uniform(0.15, 0.35))
        position = (float(rng.uniform(robot.radius + radius + 0.3, length)), float(rng.uniform(-0.6, 0.6)))
        s_bounds = {"x": (0.0, 0.0)} if rng.random() < 0.3 else {}
        obstacles.append(ObstacleSpec(f"O{i}", position, radius, float(rng.choice([0.0, 0.5, 1.0])), s_bounds=s_bounds))
    return Scene(f"random_{seed}", T, 0.5, robot, tuple(obstacles))


def wall_scene() -> Scene:
    """A fixed obstacle against the upper edge of the robot's box: 'above' is impossible at every step.

    The obstacle at (1, 0.6), R = 0.4, the robot's y in [-1, 0.8]: ``y - o_y <= 0.2 < R``,
    so pairs have three or two possible sides.
    """
    robot = make_robot(bounds={"x": (-0.5, 2.5), "y": (-1.0, 0.8)})
    return make_scene(robot=robot, obstacles=(make_obstacle(position=(1.0, 0.6), s_max=0.0),), name="wall")


SMALL_SCENES = {
    "go_around": go_around_scene,
    "push": push_scene,
    "wall": wall_scene,
    **{f"random_{seed}": (lambda seed=seed: random_scene(seed)) for seed in (11, 12, 14, 16)},
}


def _registry():  # type: ignore[no-untyped-def]
    return default_registry()


def _solve(scene: Scene, encoding: str, **options: object) -> Result:
    planner = Planner(SolveConfig(encoding=encoding, time_limit=TIME_LIMIT, threads=1, encoding_options=options))
    return planner.solve(scene)


_CACHE: dict[tuple[str, str], Result] = {}


def solved(scene_name: str, encoding: str) -> Result:
    """The planner's verified result for a scene of :data:`SMALL_SCENES` (cached per test session)."""
    key = (scene_name, encoding)
    if key not in _CACHE:
        _CACHE[key] = _solve(SMALL_SCENES[scene_name](), encoding)
    return _CACHE[key]


def _built(scene: Scene, encoding: str):  # type: ignore[no-untyped-def]
    registry = _registry()
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(),
                       registry.get("encoding", encoding)())


# ---- log2 -------------------------------------------------------------------------------------


def test_log2_codes_select_exactly_one_side() -> None:
    """For every number of sides and every code, exactly one side's row has no mismatch."""
    from modcore_plugins.encodings.log2 import BITS, CODES, DONT_CARE

    for count in (2, 3, 4):
        for code in itertools.product((0, 1), repeat=int(BITS[count])):
            code = code + (0,) * (2 - len(code))
            enforced = [r for r in range(count)
                        if all(CODES[count, r, bit] in (DONT_CARE, code[bit]) for bit in range(2))]
            assert len(enforced) == 1, (count, code, enforced)
        assert np.all(CODES[count, count:] == DONT_CARE)


def test_log2_two_binaries_per_pair_and_tight_m() -> None:
    built = _built(go_around_scene(), "log2")
    report, model = built.encoding_report, built.model
    pairs = report.details["pairs_by_sides"]
    assert report.binaries == 2 * (pairs["3"] + pairs["4"]) + pairs["2"]
    assert report.binaries == model.n_binaries
    assert report.rows == sum(int(c) * k for c, k in pairs.items())
    bigm = _built(go_around_scene(), "bigm")
    assert report.binaries <= bigm.encoding_report.binaries / 2
    assert report.details["M_max"] <= bigm.encoding_report.details["M"]


def test_log2_with_fewer_than_four_sides() -> None:
    """The wall scene has pairs with 3 and 2 possible sides; codes map only to possible sides."""
    report = _built(wall_scene(), "log2").encoding_report
    assert report.details["pairs_by_sides"]["3"] > 0
    assert report.details["sides_dropped"] > 0


def test_no_obstacles_add_nothing() -> None:
    for name in ("log2", "indicator", "segment"):
        report = _built(make_scene(obstacles=()), name).encoding_report
        assert (report.binaries, report.rows) == (0, 0), name


# ---- log2 and indicator: the same optimum as bigm ------------------------------------------------


@pytest.mark.solver
@pytest.mark.parametrize("scene_name", sorted(SMALL_SCENES))
@pytest.mark.parametrize("encoding", EXACT_ENCODINGS)
def test_same_optimum_as_bigm(encoding: str, scene_name: str) -> None:
    reference, result = solved(scene_name, "bigm"), solved(scene_name, encoding)
    assert reference.status is Status.OPTIMAL and result.status is Status.OPTIMAL, result.message
    assert result.verification["ok"], result.verification
    assert abs(result.objective - reference.objective) <= REL * abs(reference.objective), (
        f"{encoding} J = {result.objective:.8g}, bigm J = {reference.objective:.8g}"
    )


@pytest.mark.solver
@pytest.mark.parametrize("encoding", ("log2", "indicator", "segment"))
def test_infeasible_scene_is_proven_infeasible(encoding: str) -> None:
    assert _solve(infeasible_scene(), encoding).status is Status.INFEASIBLE


@pytest.mark.solver
@pytest.mark.parametrize("encoding", ("log2", "indicator", "segment"))
def test_double_integrator(encoding: str) -> None:
    from conftest import double_integrator_scene

    scene = double_integrator_scene()
    reference, result = _solve(scene, "bigm"), _solve(scene, encoding)
    assert result.status is Status.OPTIMAL and result.verification["ok"]
    if encoding == "segment":
        assert result.objective >= reference.objective * (1 - REL)
    else:
        assert abs(result.objective - reference.objective) <= REL * abs(reference.objective)


# ---- indicator ------------------------------------------------------------------------------------


def test_indicator_rows_and_requirement() -> None:
    from modcore_plugins.encodings.indicator import IndicatorEncoding

    assert IndicatorEncoding.requires == frozenset({"binary", "indicator"})
    built = _built(go_around_scene(), "indicator")
    model = built.model
    assert model.has_indicators and model.row_groups["indicator_separation"].indicator
    group = model.row_groups["indicator_separation"]
    ind = model.row_indicator[group.start:group.start + group.count]
    assert np.all(ind >= 0) and np.all(model.binary[ind])
    assert np.all(model.row_indicator_value[group.start:group.start + group.count] == 1.0)
    assert np.all(model.A[group.start:group.start + group.count][:, model.binary].nnz == 0)  # no big-M term


class _NoIndicatorBackend(Backend):
    name = "no_indicator_probe"
    description = "test backend without indicator constraints"
    capabilities = Capabilities(binary=True, quadratic_objective=True, indicator=False)

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        raise AssertionError("an indicator model must be refused before it reaches the backend")


def test_planner_refuses_a_backend_without_indicators() -> None:
    plugin = types.ModuleType("modcore_test_no_indicator")
    plugin.modcore_register_backends = hookimpl(lambda registry: registry.add_backend(_NoIndicatorBackend))
    registry = build_registry(extra_plugins=[("no_indicator_probe", plugin)])
    with pytest.raises(CapabilityError, match="indicator rows, which backend 'no_indicator_probe' does not declare"):
        Planner(SolveConfig(backend="no_indicator_probe", encoding="indicator"), registry=registry)  # before any build


def test_cvxpy_backend_refuses_indicator_models() -> None:
    registry = _registry()
    if "cvxpy" not in registry.names("backend"):
        pytest.skip("the cvxpy backend is not installed")
    model = _built(go_around_scene(), "indicator").model
    with pytest.raises(CapabilityError, match="indicator"):
        check_capabilities(registry.get("backend", "cvxpy"), model, SolveOptions())


def _indicator_model(active_value: float, lower: float, upper: float, binary_cost: float, fix_on: bool = False) -> MIQPModel:
    """min (x - 3)^2 + binary_cost b, x in [0, 5], with the indicator row ``b = active_value -> lower <= x <= upper``."""
    model = MIQPModel("indicator_probe")
    x = model.add_variables("x", 1, 0.0, 5.0)
    b = model.add_variables("b", 1, 1.0 if fix_on else 0.0, 1.0, binary=True)
    model.add_squares(x, 1.0)
    model.add_linear(x, -6.0)
    model.add_constant(9.0)
    model.add_linear(b, binary_cost)
    model.add_rows("probe", [(1.0, x)], lower, upper, indicator=(b, active_value))
    return model


@pytest.mark.solver
@pytest.mark.parametrize(
    ("value", "lower", "upper", "cost", "fix_on", "x_star", "b_star", "J_star"),
    [
        (0.0, -np.inf, 1.0, 2.0, False, 3.0, 1.0, 2.0),  # b = 0 -> x <= 1: paying 2 for b = 1 beats (3 - 1)^2
        (0.0, -np.inf, 1.0, 5.0, False, 1.0, 0.0, 4.0),  # b = 1 costs 5 > 4: b = 0, x = 1
        (1.0, 1.0, 2.0, 0.0, True, 2.0, 1.0, 1.0),  # two-sided, b forced on: x = 2
        (1.0, 3.5, 4.0, 0.0, True, 3.5, 1.0, 0.25),  # two-sided, its lower side binds
    ],
)
def test_scip_indicator_rows(value, lower, upper, cost, fix_on, x_star, b_star, J_star) -> None:  # type: ignore[no-untyped-def]
    scip = _registry().get("backend", "scip")()
    assert scip.capabilities.indicator
    model = _indicator_model(value, lower, upper, cost, fix_on)
    outcome = scip.solve(model, SolveOptions(time_limit=TIME_LIMIT))
    assert outcome.status is Status.OPTIMAL
    assert outcome.x is not None and outcome.x[1] == b_star
    assert abs(outcome.x[0] - x_star) <= 1e-2  # SCIP's quadratic epigraph is accurate to ~1e-6 in J, not in x
    assert abs(outcome.objective - J_star) <= 1e-5
    assert model.max_violation(outcome.x) <= 1e-6


@pytest.mark.solver
def test_fix_binaries_of_an_indicator_model_gives_the_same_optimum() -> None:
    """The QP polish of SCIP's indicator solution: rows whose binary is on become plain, the others free."""
    registry = _registry()
    if "qpsolvers" not in registry.names("backend"):
        pytest.skip("the qpsolvers backend is not installed")
    built = _built(go_around_scene(), "indicator")
    outcome = registry.get("backend", "scip")().solve(built.model, SolveOptions(time_limit=TIME_LIMIT))
    assert outcome.status is Status.OPTIMAL
    fixed = fix_binaries(built.model, outcome.x)
    assert not fixed.has_indicators and fixed.n_binaries == 0
    group = built.model.row_groups["indicator_separation"]
    rows = np.arange(group.start, group.start + group.count)
    on = np.round(outcome.x[built.model.row_indicator[rows]]) == 1
    assert np.all(np.isfinite(fixed.row_lower[rows[on]])) and np.all(np.isneginf(fixed.row_lower[rows[~on]]))
    qp = registry.get("backend", "qpsolvers")().solve(fixed, SolveOptions(time_limit=TIME_LIMIT))
    assert qp.status is Status.OPTIMAL
    assert built.model.max_violation(qp.x) <= 1e-5
    assert abs(built.model.objective_value(qp.x) - outcome.objective) <= REL * abs(outcome.objective)


@pytest.mark.solver
def test_scip_reports_its_root_bound() -> None:
    result = solved("go_around", "bigm")
    root = result.extra["anytime"]["root_bound"]
    assert root is not None and root <= result.objective + 1e-6


# ---- segment --------------------------------------------------------------------------------------


def test_segment_transitions() -> None:
    from modcore.encodings import transitions

    start, end, isolated = transitions(np.array([0, 1, 2, 5, 7, 8]))
    assert start.tolist() == [0, 1, 7] and end.tolist() == [1, 2, 8] and isolated.tolist() == [5]


def test_segment_counts() -> None:
    built = _built(go_around_scene(), "segment")
    report, model = built.encoding_report, built.model
    assert report.binaries == model.n_binaries == model.blocks["segment_side"].size
    assert report.details["transitions"] == go_around_scene().horizon - 1  # one obstacle
    assert model.row_groups["segment_separation"].count <= 2 * report.binaries + 2 * report.details["transitions"]


@pytest.mark.solver
@pytest.mark.parametrize("scene_name", sorted(SMALL_SCENES))
def test_segment_cuts_no_corner(scene_name: str) -> None:
    """No negative clearance between steps, and an optimum no lower than bigm's (a stricter problem)."""
    reference, result = solved(scene_name, "bigm"), solved(scene_name, "segment")
    assert result.status is Status.OPTIMAL and result.verification["ok"], result.verification
    assert result.verification["min_clearance_between_steps"] >= -1e-6, result.verification["worst_between_steps"]
    assert result.objective >= reference.objective * (1 - REL)


@pytest.mark.solver
def test_bigm_cuts_corners_where_segment_does_not() -> None:
    """The scenes above are ones where the paper's form does cut corners (else the test would prove little)."""
    cutting = [name for name in sorted(SMALL_SCENES)
               if solved(name, "bigm").verification["min_clearance_between_steps"] < -0.01]
    assert len(cutting) >= 3, cutting
    for name in cutting:
        assert solved(name, "segment").verification["min_clearance_between_steps"] >= -1e-6


@pytest.mark.solver
def test_segment_segment_clearance_by_dense_sampling() -> None:
    """Independent of the verifier's 20 samples: 1000 samples per step on one solution."""
    scene = SMALL_SCENES["random_14"]()
    result = solved("random_14", "segment")
    robot = np.asarray(result.robot)[:, :2]
    t = np.linspace(0.0, 1.0, 1001)[:, None]
    worst = np.inf
    for i, obstacle in enumerate(scene.obstacles):
        o = np.asarray(result.obstacles[obstacle.name])[:, :2]
        for k in range(scene.horizon - 1):
            d = (robot[k] - o[k]) + t * ((robot[k + 1] - o[k + 1]) - (robot[k] - o[k]))
            worst = min(worst, float(np.min(np.max(np.abs(d), axis=1))) - scene.separation(obstacle))
    assert worst >= -1e-6


def test_exactness_declarations() -> None:
    """segment changes the problem (stricter) and says so; log2 and indicator keep it."""
    registry = _registry()
    assert registry.get("encoding", "segment").exact is False
    assert all(registry.get("encoding", name).exact for name in EXACT_ENCODINGS)
