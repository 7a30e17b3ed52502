"""The paper's big-M encoding: its counts, its M, and its optimum against an independent enumeration."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

import modcore
from conftest import (
    SOLVER_TIME_LIMIT,
    go_around_scene,
    make_obstacle,
    make_robot,
    make_scene,
    push_scene,
    straight_line_result,
)
from modcore.errors import ConfigError
from modcore.formulation import build_model
from modcore.plugin import default_registry
from modcore.result import Result
from modcore.scene import Scene


def _build(scene: Scene, **options: object):  # type: ignore[no-untyped-def]
    registry = default_registry()
    encoding = registry.get("encoding", "bigm")(**options)
    return build_model(scene, registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")(), encoding)


# ---- counts and M -----------------------------------------------------------------------


@pytest.mark.parametrize(("n_obstacles", "horizon"), [(1, 5), (2, 6), (3, 9)])
def test_binary_and_row_counts(n_obstacles: int, horizon: int) -> None:
    obstacles = tuple(make_obstacle(f"O{i}", (1.0, -0.6 + 0.6 * i), radius=0.1) for i in range(n_obstacles))
    built = _build(make_scene(horizon=horizon, obstacles=obstacles))
    report, model = built.encoding_report, built.model
    per_pair = n_obstacles * horizon  # every obstacle, every step (steps 1..T)
    assert report.binaries == 4 * per_pair
    assert report.rows == 5 * per_pair
    assert model.blocks["bigm_side"].shape == (n_obstacles, horizon, 4)
    assert model.n_binaries == 4 * per_pair
    assert model.row_groups["bigm_separation"].count == 4 * per_pair
    assert model.row_groups["bigm_one_side"].count == per_pair
    one_side = model.row_groups["bigm_one_side"]
    rows = slice(one_side.start, one_side.start + one_side.count)
    assert np.all(model.row_upper[rows] == 3.0)  # at most three sides relaxed
    assert np.all(np.isneginf(model.row_lower[rows]))


def test_no_obstacles_no_binaries() -> None:
    built = _build(make_scene(obstacles=()))
    assert built.encoding_report.binaries == 0 and built.encoding_report.rows == 0
    assert built.model.n_binaries == 0
    assert built.encoding_report.details["M"] == 0.0


def test_derived_m_by_hand() -> None:
    """Robot x in [-0.5, 2.5], y in [-1, 1] (bounds, reachable in 5 steps of 0.5 m).

    Obstacle A at (1, 0) moves at most 0.5 m a step for 5 steps: x in [-1.5, 3.5],
    y in [-2.5, 2.5]; B is fixed at (1, 0.8).  max R = 0.2 + 0.2 = 0.4;
    x: max(2.5 - (-1.5), 3.5 - (-0.5)) = 4; y: max(1 - (-2.5), 2.5 - (-1)) = 3.5;
    M = 0.4 + 4 = 4.4.
    """
    scene = make_scene(obstacles=(make_obstacle(), make_obstacle("B", (1.0, 0.8), radius=0.1, s_max=0.0)))
    built = _build(scene)
    assert built.encoding_report.details["M"] == pytest.approx(4.4)
    sides = built.model.blocks["bigm_side"].reshape(-1)
    group = built.model.row_groups["bigm_separation"]
    a = built.model.A[group.start : group.start + group.count].tocsc()
    coefficients = a[:, sides].data
    np.testing.assert_allclose(coefficients, 4.4)
    assert a[:, sides].nnz == sides.size  # one binary per separation row


def test_derived_m_never_cuts_a_point_inside_the_bounds() -> None:
    """With ``xi_j = 1`` each row reads ``±(p - o) + M >= R``; it must hold on the whole box of bounds."""
    scene = make_scene(obstacles=(make_obstacle(), make_obstacle("B", (1.0, 0.8), radius=0.1, s_max=0.0)))
    built = _build(scene)
    model, m = built.model, built.encoding_report.details["M"]
    robot = model.blocks["robot_state"][:, :2]
    obstacle = model.blocks["obstacle_state"][:, :, :2]
    worst = np.inf
    for axis in (0, 1):
        r_lo, r_hi = model.lb[robot[:, axis]].min(), model.ub[robot[:, axis]].max()
        o_lo, o_hi = model.lb[obstacle[..., axis]].min(), model.ub[obstacle[..., axis]].max()
        worst = min(worst, (r_lo - o_hi) + m, (o_lo - r_hi) + m)  # smallest left-hand side of a relaxed row
    assert worst >= 0.4 - 1e-12


def test_big_m_option_overrides_and_is_checked() -> None:
    built = _build(make_scene(), big_m=10.0)
    assert built.encoding_report.details["M"] == 10.0
    group = built.model.row_groups["bigm_separation"]
    a = built.model.A[group.start : group.start + group.count].tocsc()
    assert np.all(a[:, built.model.blocks["bigm_side"].reshape(-1)].data == 10.0)
    encoding = default_registry().get("encoding", "bigm")
    for bad in ("large", -1.0, 0.0, float("nan"), float("inf"), True):
        with pytest.raises(ConfigError, match="big_m"):
            encoding(big_m=bad)
    with pytest.raises(ConfigError, match="unknown option 'M'"):
        encoding(M=3.0)


def test_a_colliding_step_violates_the_rows_for_every_side_choice() -> None:
    scene = go_around_scene()
    built = _build(scene)
    model = built.model
    result = straight_line_result(scene, through=True)  # step 3 is at (0.8, 0), inside A's square
    x = np.zeros(model.n_variables)
    x[model.blocks["robot_state"]] = result.robot
    x[model.blocks["obstacle_state"]] = result.obstacle_array(scene)
    group = model.row_groups["bigm_separation"]
    rows = slice(group.start, group.start + group.count)
    sides = model.blocks["bigm_side"]
    for free in range(4):
        x[sides] = 1.0
        x[sides[0, 2, free]] = 0.0  # enforce side ``free`` at step 3
        assert np.min(model.A[rows] @ x - model.row_lower[rows]) < -0.1
    x[sides] = 1.0  # all four relaxed: the separation rows hold, the "at most three" row does not
    assert np.min(model.A[rows] @ x - model.row_lower[rows]) >= 0
    one_side = model.row_groups["bigm_one_side"]
    assert np.all(model.A[one_side.start : one_side.start + one_side.count] @ x == 4.0)


# ---- the optimum against an independent enumeration ----------------------------------------------


@dataclass
class Reference:
    """The enumerated optimum: objective, positions of robot and obstacle at steps 1..T, side per step."""

    objective: float
    robot_xy: np.ndarray
    obstacle_xy: np.ndarray
    sides: tuple[int, ...]


SIDES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))


def enumerated_optimum(scene: Scene) -> Reference:
    """The MOD optimum of a one-obstacle single-integrator scene, by enumerating side choices.

    Derivation.  Write ``N = T - 1`` and the unknowns
    ``z = (px_2..px_T, py_2..py_T, ox_2..ox_T, oy_2..oy_T)``; step 1 is fixed
    (robot at its start, obstacle at its position).  The single integrator's
    control is ``u_k = (p_{k+1} - p_k) / tau`` and the obstacle's velocity
    ``s_k = (o_{k+1} - o_k) / tau``, so controls are eliminated:
    ``|u_k| <= u_max`` becomes ``|p_{k+1} - p_k| <= tau u_max`` and
    ``|s_k| <= s_max`` becomes ``|o_{k+1} - o_k| <= tau s_max`` (per axis).
    The headings theta (robot and obstacle) start at 0, appear only in their
    own squared differences and are unconstrained otherwise, so their optimum
    is 0 everywhere and they drop out.  The objective is a weighted sum of
    squares of affine functions of ``z``:

        alpha_r [ sum_k |p_{k+1} - p_k|^2 + alpha_re |p_T - goal|^2 ]
        + alpha_o w / tau sum_k |o_{k+1} - o_k|^2      (tau |s|^2 = |o_{k+1} - o_k|^2 / tau)

    i.e. ``f(z) = sum_i w_i (C z - d)_i^2 = 0.5 z'Pz + q'z + c`` with
    ``P = 2 C'WC``, ``q = -2 C'W d``, ``c = d'W d``.  The collision rule
    ``max(|x_k - ox_k|, |y_k - oy_k|) >= R`` at step k is the union of the four
    half-planes ``s (p_a,k - o_a,k) >= R`` (side right/left/above/below); the
    start satisfies it (the scene is valid), so the feasible set is the union,
    over the 4^N choices of one side per step 2..T, of convex polyhedra, and
    the optimum is the least of the 4^N convex QPs (infeasible ones skipped).
    Each is solved here by Clarabel on these matrices; nothing of modcore's
    model or encoding is used.
    """
    assert len(scene.obstacles) == 1 and scene.robot.model == "single_integrator"
    obstacle, robot, weights, tau = scene.obstacles[0], scene.robot, scene.weights, scene.tau
    assert not obstacle.s_bounds and not obstacle.bounds, "the reference handles s_max only"
    N = scene.horizon - 1
    R = robot.radius + obstacle.radius
    first = np.array([robot.start[0], robot.start[1], obstacle.position[0], obstacle.position[1]])
    D = np.eye(N) - np.eye(N, k=-1)  # (D v)_k - v_1 e_0 = v_{k+1} - v_k
    e0 = np.eye(N)[0]

    def on(block: int, matrix: np.ndarray) -> np.ndarray:
        out = np.zeros((matrix.shape[0], 4 * N))
        out[:, block * N : (block + 1) * N] = matrix
        return out

    C, d, w = [], [], []
    last = np.eye(N)[-1:]
    for b in (0, 1):
        C += [on(b, D), on(b, last)]
        d += [first[b] * e0, [robot.goal[b]]]
        w += [np.full(N, weights.alpha_r), [weights.alpha_r * weights.alpha_re]]
    for b in (2, 3):
        C.append(on(b, D))
        d.append(first[b] * e0)
        w.append(np.full(N, weights.alpha_o * obstacle.weight / tau))
    C, d, w = np.vstack(C), np.concatenate(d), np.concatenate(w)
    P = 2.0 * C.T @ (w[:, None] * C)
    q = -2.0 * C.T @ (w * d)
    c = float(d @ (w * d))

    G, h = [], []  # G z <= h
    for b, step in ((0, tau * robot.u_max), (1, tau * robot.u_max), (2, tau * obstacle.s_max), (3, tau * obstacle.s_max)):
        G += [on(b, D), on(b, -D)]
        h += [step + first[b] * e0, step - first[b] * e0]
    for b, axis in ((0, "x"), (1, "y")):
        if robot.bounds and axis in robot.bounds:
            low, high = robot.bounds[axis]
            G += [on(b, np.eye(N)), on(b, -np.eye(N))]
            h += [np.full(N, high), np.full(N, -low)]
    G, h = np.vstack(G), np.concatenate(h)

    P_upper = sp.csc_matrix(np.triu(P))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-10
    best: Reference | None = None
    for choice in itertools.product(range(4), repeat=N):
        side_rows = np.zeros((N, 4 * N))
        for k, j in enumerate(choice):  # -s (p_a - o_a) <= -R
            axis, sign = SIDES[j]
            side_rows[k, axis * N + k] = -sign
            side_rows[k, (2 + axis) * N + k] = sign
        A = sp.csc_matrix(np.vstack([G, side_rows]))
        b = np.concatenate([h, np.full(N, -R)])
        solution = clarabel.DefaultSolver(P_upper, q, A, b, [clarabel.NonnegativeConeT(len(b))], settings).solve()
        if solution.status != clarabel.SolverStatus.Solved:
            continue
        z = np.asarray(solution.x)
        value = float(0.5 * z @ P @ z + q @ z + c)
        if best is None or value < best.objective:
            blocks = z.reshape(4, N)
            robot_xy = np.vstack([first[:2], blocks[:2].T])
            obstacle_xy = np.vstack([first[2:], blocks[2:].T])
            best = Reference(value, robot_xy, obstacle_xy, choice)
    assert best is not None, "no side choice is feasible"
    return best


def _as_result(scene: Scene, reference: Reference) -> Result:
    """The reference's trajectory as a modcore Result (theta 0), to check it with the verifier."""
    T = scene.horizon
    robot = np.zeros((T, 3))
    robot[:, :2] = reference.robot_xy
    obstacle = np.zeros((T, 3))
    obstacle[:, :2] = reference.obstacle_xy
    result = Result(
        scene=scene.name,
        status=modcore.Status.OPTIMAL,
        backend="enumeration",
        encoding="none",
        slicing={},
        tau=scene.tau,
        solve_seconds=0.0,
        robot=robot,
        controls=np.diff(robot, axis=0) / scene.tau,
        obstacles={scene.obstacles[0].name: obstacle},
    )
    return result


def asymmetric_scene() -> Scene:
    """T = 5, a heavy obstacle a little above the path and a robot with room below: it passes below."""
    return make_scene(
        horizon=5,
        robot=make_robot(goal=(1.8, 0.0), u_max=1.2, bounds={"x": (-0.5, 2.5), "y": (-0.6, 1.0)}),
        obstacles=(make_obstacle(position=(0.9, 0.15), radius=0.25, s_max=0.6, weight=3.0),),
        name="asymmetric",
    )


@pytest.mark.solver
@pytest.mark.parametrize("build", [push_scene, go_around_scene, asymmetric_scene], ids=["push", "go_around", "asymmetric"])
def test_scip_bigm_optimum_equals_the_enumerated_optimum(build) -> None:  # type: ignore[no-untyped-def]
    scene = build()
    reference = enumerated_optimum(scene)
    # the reference is itself a valid MOD solution: the verifier agrees on feasibility and cost
    check = modcore.verify(scene, _as_result(scene, reference), tolerance=1e-6)
    assert check.ok, check.failures
    assert check.objective == pytest.approx(reference.objective, rel=1e-8)

    result = modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT, mip_gap=1e-9)
    assert result.status is modcore.Status.OPTIMAL, result.message
    assert result.objective == pytest.approx(reference.objective, rel=1e-4)
    assert result.verification["ok"]

    displacement = result.displacements["A"]
    if build is push_scene:
        # |y| <= 0.1 leaves no way around: the obstacle is pushed 0.3 m aside (0.1 + 0.3 = R)
        assert np.max(np.abs(result.robot[:, 1])) <= 0.1 + 1e-6
        assert abs(displacement[1]) == pytest.approx(0.3, abs=1e-3)
        assert abs(reference.obstacle_xy[-1, 1] - reference.obstacle_xy[0, 1]) == pytest.approx(0.3, abs=1e-3)
        assert scene.weights.alpha_o * result.J_o > 0.5 * result.objective
    elif build is go_around_scene:
        # room on both sides and alpha_o = 100: going around is cheaper than pushing
        assert scene.weights.alpha_o * result.J_o < 1e-2 * result.objective
        assert np.max(np.abs(result.robot[:, 1])) > 0.35
        assert result.moved_obstacles(threshold=0.01) == []
    else:
        # the obstacle sits above the path and is heavy: the robot passes below it, |dy| = R = 0.45
        assert np.min(result.robot[:, 1]) == pytest.approx(0.15 - 0.45, abs=1e-3)
        assert result.moved_obstacles(threshold=0.01) == []
