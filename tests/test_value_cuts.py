"""Value cuts from sub-problems (modcore.value_cuts, the value-cuts encoding) and the presolve rows (modcore.presolve)."""

from __future__ import annotations

import numpy as np
import pytest

from modcore import Planner, SolveConfig
from modcore.errors import ConfigError
from modcore.formulation import build_model
from modcore.presolve import add_presolve_rows, side_binaries_from_rows
from modcore.scene import ObstacleSpec, RobotSpec, Scene
from modcore.testing.checks_encoding import check_exact_on_reference
from modcore.testing.harness import Subject
from modcore.testing.references import reference_problem
from modcore.value_cuts import (
    BoundCache,
    SubBound,
    SubProblem,
    blocking_clusters,
    relevant_obstacles,
    solve_bounds,
    sub_scene,
    value_cut_groups,
)
from modcore_plugins.encodings.value_cuts import ValueCutsEncoding
from broken_plugins.value_cuts import ForgetsShareSplitEncoding, IncumbentNotBoundEncoding

CORRIDOR_SHARES = [1 / 3, 2 / 3]


def _context(scene: Scene):  # type: ignore[no-untyped-def]
    """The encoding context build_model hands an encoding (captured by a probe encoding)."""
    seen = {}

    class Probe(ValueCutsEncoding):
        def encode(self, model, context):  # type: ignore[no-untyped-def]
            seen["model"], seen["context"] = model, context
            return self.base.encode(model, context)

    planner = Planner(SolveConfig(encoding="bigm-tight"))
    build_model(scene, planner.robot_dynamics(scene), planner.obstacle_dynamics, Probe(value=False))
    return seen["model"], seen["context"]


def _gap_scene(offset: float) -> Scene:
    """Two movable obstacles flanking the line y = 0 at x = 2, ``offset`` above and below it."""
    robot = RobotSpec(model="single_integrator", radius=0.2, start=(0.0, 0.0), goal=(4.0, 0.0), u_max=1.0,
                      bounds={"y": (-2.0, 2.0)})
    obstacles = (ObstacleSpec("up", (2.0, offset), 0.3, 0.5), ObstacleSpec("down", (2.0, -offset), 0.3, 0.5))
    return Scene("gap", 9, 0.5, robot, obstacles)


def test_sub_scene_keeps_the_group_and_the_fixed_ones_and_scales_the_robot_weight() -> None:
    scene = reference_problem("fig2_small").scene
    fixed = [o.name for o in scene.obstacles if o.is_fixed]
    index = scene.obstacle_names.index("C")
    sub = sub_scene(scene, (index,), 0.25)
    assert sorted(o.name for o in sub.obstacles) == sorted(["C", *fixed])
    assert sub.weights.alpha_r == pytest.approx(0.25 * scene.weights.alpha_r)
    assert (sub.weights.alpha_o, sub.weights.alpha_re, sub.horizon) == (
        scene.weights.alpha_o, scene.weights.alpha_re, scene.horizon)
    assert [o.name for o in sub_scene(scene, (index,), 0.25, keep_fixed=False).obstacles] == ["C"]


def test_the_cache_key_is_the_content_not_the_name() -> None:
    scene = reference_problem("one_obstacle").scene
    a = SubProblem((0,), 0.5, sub_scene(scene, (0,), 0.5), {"backend": "scip"})
    b = SubProblem((0,), 0.5, sub_scene(scene.replace(name="renamed"), (0,), 0.5), {"backend": "scip"})
    c = SubProblem((0,), 0.5, sub_scene(scene, (0,), 0.25), {"backend": "scip"})
    assert a.key() == b.key() != c.key()


def test_bounds_come_from_the_cache_and_a_failing_solve_gives_no_bound(tmp_path) -> None:  # type: ignore[no-untyped-def]
    scene = reference_problem("one_obstacle").scene
    tasks = [SubProblem((0,), w, sub_scene(scene, (0,), w), {"x": 1}) for w in (0.5, 1.0)]
    calls = []

    def fake(task: SubProblem) -> SubBound:
        calls.append(task.share)
        if task.share == 1.0:
            raise RuntimeError("solver died")
        return SubBound(0.7, "optimal", 0.7, 0.1)

    cache = BoundCache("disk", tmp_path)
    first = solve_bounds(tasks, cache=cache, solve=fake)
    assert [b.bound for b in first] == [0.7, None] and first[1].status == "error"
    again = solve_bounds(tasks, cache=BoundCache("disk", tmp_path), solve=fake)
    assert again[0].cached and again[0].bound == 0.7 and calls == [0.5, 1.0, 1.0]  # the error is not cached


def test_groups_are_the_obstacles_the_free_path_meets_and_the_flanking_pair() -> None:
    model, context = _context(reference_problem("corridor_small").scene)
    assert relevant_obstacles(context).all()
    assert value_cut_groups(context) == [(0,), (1,), (2,)]  # a corridor's chain: no squares overlap
    flank = _gap_scene(0.4)  # squares 0.5 tall each side: they overlap across the line
    _, ctx = _context(flank)
    assert list(relevant_obstacles(ctx)) == [True, True]
    assert blocking_clusters(flank, relevant_obstacles(ctx), 3) == [(0, 1)]
    assert blocking_clusters(_gap_scene(1.2), np.array([True, True]), 3) == []  # a gap the robot passes


def test_bad_shares_are_refused_naming_the_option() -> None:
    with pytest.raises(ConfigError, match="option 'shares' must hold numbers in \\(0, 1\\]"):
        ValueCutsEncoding(shares=[0.5, 1.5])
    with pytest.raises(ConfigError, match="option 'base' cannot be 'value-cuts'"):
        ValueCutsEncoding(base="value-cuts")
    with pytest.raises(ConfigError, match="option 'share_steps' must hold integers >= 1, got 0"):
        ValueCutsEncoding(share_steps=[1, 0])
    assert ValueCutsEncoding(share_steps=[1]).shares(3) == [pytest.approx(1 / 3)]
    assert ValueCutsEncoding().shares(3) == [pytest.approx(1 / 3), pytest.approx(2 / 3)]


def test_a_group_that_moved_nothing_at_its_first_share_is_not_solved_at_the_others(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Skipped: the shares after the first of a group whose sub-solve stayed at the robot's floor ``w F``."""
    import modcore_plugins.encodings.value_cuts as plugin
    from modcore.cost_bounds import free_path_cost

    scene = reference_problem("corridor_small").scene
    floor = free_path_cost(scene)
    at_floor = {0: True, 1: False, 2: True}  # obstacle 0 and 2 moved nothing at w = 1/3 (as if), 1 did
    solved: list[tuple[tuple[int, ...], float]] = []

    def fake(tasks, workers=1, cache=None, registry=None, solve=None):  # type: ignore[no-untyped-def]
        out = []
        for t in tasks:
            solved.append((t.members, t.share))
            cost = t.share * floor * (1.0 if at_floor[t.members[0]] else 1.5)
            out.append(SubBound(cost, "optimal", cost, 0.0))
        return out

    monkeypatch.setattr(plugin, "solve_bounds", fake)
    encoding = ValueCutsEncoding(shares=CORRIDOR_SHARES)
    tasks = [SubProblem((i,), w, scene, {}) for i in range(3) for w in CORRIDOR_SHARES]
    bounds, skipped = encoding.solve_tasks(tasks, scene, skip_implied=True)
    assert [(t.members, t.share) for t in skipped] == [((0,), CORRIDOR_SHARES[1]), ((2,), CORRIDOR_SHARES[1])]
    assert [b is None for b in bounds] == [False, True, False, False, False, True]
    assert solved[:3] == [((0,), CORRIDOR_SHARES[0]), ((1,), CORRIDOR_SHARES[0]), ((2,), CORRIDOR_SHARES[0])]
    solved.clear()
    bounds, skipped = encoding.solve_tasks(tasks, scene, skip_implied=False)
    assert skipped == [] and len(solved) == 6 and all(b is not None for b in bounds)



def test_a_group_the_fixed_only_path_does_not_meet_is_not_solved(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The fixed obstacles' sub-problem goes first; a group its robot path stays clear of is skipped at every share."""
    import modcore_plugins.encodings.value_cuts as plugin

    scene = reference_problem("fig2_small").scene  # A, B above F, C below; F fixed
    names = scene.obstacle_names
    below = tuple((x, -0.75) for x in np.linspace(0.0, 5.0, scene.horizon))  # under F, through C's square
    solved: list[tuple[tuple[int, ...], float]] = []

    def fake(tasks, workers=1, cache=None, registry=None, solve=None):  # type: ignore[no-untyped-def]
        solved.extend((t.members, t.share) for t in tasks)
        return [SubBound(1.0, "optimal", 2.0, 0.0, robot_path=None if t.members else below) for t in tasks]

    monkeypatch.setattr(plugin, "solve_bounds", fake)
    a, b, c = (names.index(n) for n in "ABC")
    tasks = [SubProblem((), 1.0, scene, {})] + [SubProblem(g, w, scene, {}) for g in ((a,), (b,), (c,), (a, b, c))
                                                 for w in CORRIDOR_SHARES]
    bounds, skipped = ValueCutsEncoding().solve_tasks(tasks, scene, skip_implied=True)
    assert sorted({t.members for t in skipped}) == [(a,), (b,)]  # the path below F meets only C
    assert solved[0] == ((), 1.0) and {m for m, _ in solved[1:]} == {(c,), (a, b, c)}
    assert sum(b is not None for b in bounds) == 5


@pytest.mark.solver
def test_one_obstacle_root_bound_is_the_sub_problem_and_the_optimum_stays() -> None:
    ref = reference_problem("one_obstacle")
    result = Planner(SolveConfig(encoding="value-cuts", encoding_options={"shares": [1.0]}, threads=1,
                                 time_limit=60)).solve(ref.scene)
    assert result.status.value == "optimal" and result.verification["ok"]
    assert result.objective == pytest.approx(ref.objective, rel=1e-4)
    details = result.model["encoding"]
    assert details["value_cuts"] == 1 and details["sub_bounds"][0]["status"] == "optimal"
    assert details["sub_bounds"][0]["bound"] == pytest.approx(ref.objective, rel=1e-4)  # one obstacle: the problem
    assert result.extra["anytime"]["root_bound"] >= 0.99 * ref.objective  # bigm-tight's root: 0.66 J*


@pytest.mark.solver
def test_corridor_cuts_hold_at_the_optimum_and_lift_the_root_bound() -> None:
    ref = reference_problem("corridor_small")
    encoding = ValueCutsEncoding(shares=CORRIDOR_SHARES, presolve=True)
    planner = Planner(SolveConfig(encoding="bigm-tight", threads=1, time_limit=60))
    optimum = planner.solve(ref.scene)
    assert optimum.objective == pytest.approx(ref.objective, rel=1e-4)
    built = build_model(ref.scene, planner.robot_dynamics(ref.scene), planner.obstacle_dynamics, encoding)
    details = built.encoding_report.details
    assert details["value_cuts"] == 6 and details["presolve"]["no_jump_rows"] > 0
    x = built.vector(optimum)
    cuts = [rows for rows in built.model.objective_rows if rows.name == "value_cut"]
    assert len(cuts) == 6 and max(rows.violation(x, built.model) for rows in cuts) == 0.0
    # the decomposition bound, as the issue measured it on corridors: > 0.9 of J*
    assert 0.9 * ref.objective < details["decomposition_bound"] <= ref.objective
    # and with it SCIP keeps the optimum (SCIP reads the rows)
    assert check_exact_on_reference(Subject("encoding", ValueCutsEncoding, {"shares": CORRIDOR_SHARES}),
                                    "corridor_small").startswith("J = ")


@pytest.mark.solver
@pytest.mark.parametrize("mutant", [ForgetsShareSplitEncoding, IncumbentNotBoundEncoding])
def test_broken_value_cuts_cut_off_the_optimum_and_fail_exactness(mutant: type) -> None:
    with pytest.raises(AssertionError, match="corridor_small: expected J"):
        check_exact_on_reference(Subject("encoding", mutant, {"shares": CORRIDOR_SHARES}), "corridor_small")


@pytest.mark.solver
def test_presolve_rows_hold_at_feasible_points_and_keep_the_optimum() -> None:
    """Every presolve row and fixing holds at the optimum's sides and at standing still; the optimum stays."""
    ref = reference_problem("corridor_small")
    planner = Planner(SolveConfig(encoding="bigm-tight", threads=1, time_limit=60))
    optimum = planner.solve(ref.scene)
    built = build_model(ref.scene, planner.robot_dynamics(ref.scene), planner.obstacle_dynamics,
                        ValueCutsEncoding(value=False, presolve=True))
    model, report = built.model, built.encoding_report.details["presolve"]
    assert report["opposite_rows"] == 0 and report["no_jump_rows"] > 0 and report["pair_rows"] > 0
    standing = built.vector(optimum)  # the robot standing still at the start, nothing pushed: feasible
    for block in ("robot_state", "obstacle_state"):
        index = model.blocks[block]
        standing[index] = standing[index.take([0], axis=-2)]
    for block in ("robot_control", "robot_step", "obstacle_velocity"):
        standing[model.blocks[block]] = 0.0
    points = [built.vector(optimum), standing]
    _, context = _context(ref.scene)
    side = side_binaries_from_rows(model, context, 0)
    assert add_presolve_rows(model, context, side, name="all", opposite=True).opposite_rows > 0
    model_rows = [g for g in model.row_groups.values() if g.name.startswith(("presolve_", "all_"))]
    for x in points:
        robot = x[context.robot_position]
        offset = robot[None] - x[context.obstacle_position]
        holds = np.stack([offset[..., 0], -offset[..., 0], offset[..., 1], -offset[..., 1]], axis=-1) \
            >= context.separation[:, None, None] - 1e-7
        x[side[side >= 0]] = (~holds[side >= 0]).astype(float)
        assert model.max_violation(x) < 1e-6, "a separated point violates a row (presolve rows included)"
        for group in model_rows:
            rows = slice(group.start, group.start + group.count)
            assert np.all((model.A @ x)[rows] >= model.row_lower[rows] - 1e-9), group.name
    result = Planner(SolveConfig(encoding="value-cuts", encoding_options={"value": False, "presolve": True},
                                 threads=1, time_limit=60)).solve(ref.scene)
    assert result.objective == pytest.approx(ref.objective, rel=1e-4)


@pytest.mark.solver
def test_a_process_pool_solves_a_sub_problem_to_the_same_bound() -> None:
    """The pool path (pickled task, a worker with the installed plugins) proves what the in-process solve proves."""
    ref = reference_problem("one_obstacle")
    config = ValueCutsEncoding(sub_time_limit=30.0).sub_config()
    task = SubProblem((0,), 1.0, sub_scene(ref.scene, (0,), 1.0), config)
    (pooled,) = solve_bounds([task], workers=2)  # one task: a pool of one worker, one solver at a time
    assert pooled.status == "optimal" and not pooled.cached
    assert pooled.bound == pytest.approx(ref.objective, rel=1e-4)  # one obstacle, whole robot cost: the problem
