"""An exact MOD solver written apart from the code it checks: side choices, one convex QP each.

The reference optima of the conformance suite must not come from the code
under test, so this module builds the MOD problem (spec section 1) again from
the spec alone -- its own variable layout, its own copy of the spec's robot
models, its own objective -- and never imports ``modcore.formulation``,
``modcore.model`` or any plugin.  Only the scene dataclasses are shared.

The square separation ``max(|x - o_x|, |y - o_y|) >= R`` of one obstacle at one
step is the disjunction of four half-planes (right, left, above, below).  Fix
a side for every (obstacle, step) pair and what is left is a convex QP, solved
here with Clarabel.  Enumerating every assignment (``4^(n T)`` QPs) is exact
but hopeless, so the enumeration is ordered as a best-first search over
partial assignments:

* a node fixes the side of some pairs and drops the separation of the rest;
  dropping constraints relaxes the problem, so the node's QP optimum is a
  lower bound on every completion of the node;
* the node with the lowest bound is taken first; if its QP solution already
  separates every pair it is a feasible point whose cost equals the lowest
  bound of every open node, hence the global optimum;
* otherwise the most overlapping pair is fixed to each of its four sides in
  turn (four children whose union is exactly the node's feasible set).

No assignment is ever skipped without a bound proving it cannot be better,
so the result is the optimum of the full enumeration.  The search stops with
an error, never with a guess, when it exceeds ``max_nodes``.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from modcore.scene import AXES, Scene

SEPARATION_TOLERANCE = 1e-6
"""Overlap (metres) below which a QP solution counts as separated."""

SIDES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))
"""(axis, sign) of the half-plane ``sign * (robot - obstacle)[axis] >= R``: right, left, above, below."""


@dataclass(frozen=True)
class SpecModel:
    """A robot model of the spec, written out again here (eqs. robot_model1, robot_model2)."""

    a: np.ndarray
    b: np.ndarray
    pose: tuple[int, ...]
    position: tuple[int, int] = (0, 1)


def spec_robot_model(model: str, tau: float) -> SpecModel:
    """The spec's matrices of ``single_integrator`` or ``double_integrator`` for a step of ``tau``."""
    if model == "single_integrator":
        return SpecModel(np.eye(3), tau * np.eye(3), (0, 1, 2))
    if model == "double_integrator":
        a = np.array([[1, 0, tau, 0], [0, 1, 0, tau], [0, 0, 1, 0], [0, 0, 0, 1]], float)
        b = np.array([[tau**2 / 2, 0], [0, tau**2 / 2], [tau, 0], [0, tau]], float)
        return SpecModel(a, b, (0, 1))
    raise ValueError(f"the spec defines no robot model {model!r}; known: single_integrator, double_integrator")


def spec_obstacle_model(tau: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the obstacle model of the spec (eq. obs_dyn): ``o_{k+1} = o_k + tau s_k``."""
    return np.eye(3), tau * np.eye(3)


@dataclass
class EnumerationResult:
    """The optimum found by :func:`enumerate_optimum` (``objective`` None when infeasible)."""

    status: str  # "optimal" or "infeasible"
    objective: float | None = None
    robot: np.ndarray | None = None  # (T, nx)
    controls: np.ndarray | None = None  # (T-1, nu)
    obstacles: np.ndarray | None = None  # (n, T, 3)
    sides: dict[tuple[int, int], int] = field(default_factory=dict)
    nodes: int = 0

    def moved(self, scene: Scene, threshold: float = 1e-3) -> frozenset[str]:
        """Names of the obstacles displaced by more than ``threshold`` (x, y)."""
        if self.obstacles is None:
            return frozenset()
        shift = np.hypot(*(self.obstacles[:, -1, :2] - self.obstacles[:, 0, :2]).T)
        return frozenset(o.name for o, d in zip(scene.obstacles, shift) if d > threshold)


class _Layout:
    """Column indices of every variable of the QP, in this module's own order."""

    def __init__(self, scene: Scene, model: SpecModel) -> None:
        T, n = scene.horizon, len(scene.obstacles)
        nx, nu = model.a.shape[0], model.b.shape[1]
        counter = itertools.count()
        self.robot = np.array([next(counter) for _ in range(T * nx)]).reshape(T, nx)
        self.controls = np.array([next(counter) for _ in range((T - 1) * nu)], int).reshape(T - 1, nu)
        self.obstacles = np.array([next(counter) for _ in range(n * T * 3)], int).reshape(n, T, 3)
        self.velocities = np.array([next(counter) for _ in range(n * (T - 1) * 3)], int).reshape(n, T - 1, 3)
        self.size = next(counter)


class _Problem:
    """The convex part of the MOD problem: objective, equalities and bound rows."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.model = spec_robot_model(scene.robot.model, scene.tau)
        self.layout = lay = _Layout(scene, self.model)
        self.separation = np.array([scene.robot.radius + o.radius for o in scene.obstacles], float)
        self.P, self.q, self.constant = self._objective()
        self.eq_rows: list[tuple[dict[int, float], float]] = []
        self.le_rows: list[tuple[dict[int, float], float]] = []
        nx = self.model.a.shape[0]
        start = np.zeros(nx)
        if scene.robot.start_state is not None:
            start = np.asarray(scene.robot.start_state, float)
        else:
            start[list(self.model.position)] = scene.robot.start
        for c in range(nx):
            self.eq_rows.append(({lay.robot[0, c]: 1.0}, start[c]))
        self._dynamics(lay.robot, lay.controls, self.model.a, self.model.b)
        a_o, b_o = spec_obstacle_model(scene.tau)
        for i, obstacle in enumerate(scene.obstacles):
            for c in range(3):
                self.eq_rows.append(({lay.obstacles[i, 0, c]: 1.0}, obstacle.start_state[c]))
            self._dynamics(lay.obstacles[i], lay.velocities[i], a_o, b_o)
        self._bounds()

    def _objective(self) -> tuple[sp.csc_matrix, np.ndarray, float]:
        scene, lay, w = self.scene, self.layout, self.scene.weights
        rows, cols, vals = [], [], []
        q = np.zeros(lay.size)

        def square_of_difference(i: int, j: int, weight: float) -> None:  # weight * (x_i - x_j)^2
            for r, c, v in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
                rows.append(r), cols.append(c), vals.append(2 * weight * v)

        for k in range(scene.horizon - 1):
            for c in self.model.pose:
                square_of_difference(lay.robot[k + 1, c], lay.robot[k, c], w.alpha_r)
        goal_weight = w.alpha_r * w.alpha_re
        for c, g in zip(self.model.position, scene.robot.goal):
            j = lay.robot[-1, c]
            rows.append(j), cols.append(j), vals.append(2 * goal_weight)
            q[j] -= 2 * goal_weight * g
        constant = goal_weight * float(np.sum(np.square(scene.robot.goal)))
        for i, obstacle in enumerate(scene.obstacles):
            for j in lay.velocities[i].reshape(-1):
                rows.append(j), cols.append(j), vals.append(2 * w.alpha_o * obstacle.weight * scene.tau)
        P = sp.csc_matrix((vals, (rows, cols)), shape=(lay.size, lay.size))
        return P, q, constant

    def _dynamics(self, state: np.ndarray, control: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
        for k in range(state.shape[0] - 1):
            for r in range(a.shape[0]):
                row = {state[k + 1, r]: 1.0}
                for c in range(a.shape[1]):
                    if a[r, c]:
                        row[state[k, c]] = row.get(state[k, c], 0.0) - a[r, c]
                for c in range(b.shape[1]):
                    if b[r, c]:
                        row[control[k, c]] = -b[r, c]
                self.eq_rows.append((row, 0.0))

    def _box(self, index: int, low: float, high: float) -> None:
        if np.isfinite(high):
            self.le_rows.append(({index: 1.0}, high))
        if np.isfinite(low):
            self.le_rows.append(({index: -1.0}, -low))

    def _bounds(self) -> None:
        scene, lay, robot = self.scene, self.layout, self.scene.robot
        box = robot.bounds or {}
        for c, axis in zip(self.model.position, ("x", "y")):
            low, high = box.get(axis, (-np.inf, np.inf))
            for k in range(scene.horizon):
                self._box(lay.robot[k, c], low, high)
        if robot.v_max is not None and robot.model == "double_integrator":
            for k in range(scene.horizon):
                for c in (2, 3):
                    self._box(lay.robot[k, c], -robot.v_max, robot.v_max)
        for j in lay.controls.reshape(-1):
            self._box(j, -robot.u_max, robot.u_max)
        for i, obstacle in enumerate(scene.obstacles):
            for c, axis in enumerate(AXES):
                low, high = obstacle.bounds.get(axis, (-np.inf, np.inf))
                for k in range(scene.horizon):
                    self._box(lay.obstacles[i, k, c], low, high)
                s_low, s_high = obstacle.velocity_bound(axis)
                for k in range(scene.horizon - 1):
                    self._box(lay.velocities[i, k, c], s_low, s_high)

    def side_row(self, i: int, k: int, side: int) -> tuple[dict[int, float], float]:
        """``sign * (robot - obstacle)[axis] >= R`` written as ``<=`` row."""
        axis, sign = SIDES[side]
        lay = self.layout
        c = self.model.position[axis]
        return {lay.robot[k, c]: -sign, lay.obstacles[i, k, axis]: sign}, -self.separation[i]

    def solve(self, sides: dict[tuple[int, int], int]) -> tuple[float, np.ndarray] | None:
        """The QP with ``sides`` fixed: ``(objective, x)``, or None when infeasible."""
        import clarabel

        le = self.le_rows + [self.side_row(i, k, s) for (i, k), s in sides.items()]
        rows = self.eq_rows + le
        data, ri, ci, rhs = [], [], [], np.empty(len(rows))
        for r, (coef, value) in enumerate(rows):
            for c, v in coef.items():
                ri.append(r), ci.append(c), data.append(v)
            rhs[r] = value
        A = sp.csc_matrix((data, (ri, ci)), shape=(len(rows), self.layout.size))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        cones = [clarabel.ZeroConeT(len(self.eq_rows)), clarabel.NonnegativeConeT(len(le))]
        solver = clarabel.DefaultSolver(sp.triu(self.P, format="csc"), self.q, A, rhs, cones, settings)
        solution = solver.solve()
        status = str(solution.status)
        if "Infeasible" in status:
            return None
        if status not in ("Solved", "AlmostSolved"):
            raise RuntimeError(f"Clarabel ended {status} on an enumeration QP of scene {self.scene.name!r}")
        x = np.asarray(solution.x, float)
        return float(solution.obj_val) + self.constant, x

    def worst_overlap(self, x: np.ndarray) -> tuple[float, tuple[int, int] | None]:
        """Largest ``R - max(|dx|, |dy|)`` over all pairs, and the pair."""
        if not len(self.scene.obstacles):
            return 0.0, None
        lay = self.layout
        robot = x[lay.robot[:, list(self.model.position)]]  # (T, 2)
        obstacles = x[lay.obstacles[:, :, :2]]  # (n, T, 2)
        gap = np.max(np.abs(robot[None] - obstacles), axis=-1)  # (n, T)
        overlap = self.separation[:, None] - gap
        i, k = np.unravel_index(int(np.argmax(overlap)), overlap.shape)
        return float(overlap[i, k]), (int(i), int(k))


def enumerate_optimum(scene: Scene, max_nodes: int = 20000) -> EnumerationResult:
    """The exact optimum of ``scene`` by ordered enumeration of side choices (module docstring).

    Raises RuntimeError when more than ``max_nodes`` QPs would be needed.
    """
    problem = _Problem(scene)
    tie = itertools.count()
    heap: list[tuple[float, int, dict[tuple[int, int], int], np.ndarray]] = []
    nodes = 0

    def push(sides: dict[tuple[int, int], int]) -> None:
        nonlocal nodes
        nodes += 1
        solved = problem.solve(sides)
        if solved is not None:
            heapq.heappush(heap, (solved[0], next(tie), sides, solved[1]))

    push({})
    while heap:
        if nodes > max_nodes:
            raise RuntimeError(f"enumeration of scene {scene.name!r} needs more than {max_nodes} QPs; make it smaller")
        bound, _, sides, x = heapq.heappop(heap)
        overlap, pair = problem.worst_overlap(x)
        if overlap <= SEPARATION_TOLERANCE:
            lay = problem.layout
            return EnumerationResult(
                "optimal", bound, x[lay.robot], x[lay.controls], x[lay.obstacles], dict(sides), nodes
            )
        assert pair is not None
        for side in range(4):
            push({**sides, pair: side})
    return EnumerationResult("infeasible", nodes=nodes)
