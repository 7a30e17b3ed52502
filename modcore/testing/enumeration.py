"""An exact MOD solver written apart from the code it checks: side choices, one convex QP each.

The reference optima of the conformance suite must not come from the code
under test, so this module builds the MOD problem (spec section 1) again from
the spec alone -- its own variable layout, its own copy of the spec's robot
models, its own objective -- and never imports ``modcore.formulation``,
``modcore.model`` or any plugin.  Only the scene dataclasses are shared.

The square separation ``max(|x - o_x|, |y - o_y|) >= R`` of one obstacle at one
step is the disjunction of four half-planes (right, left, above, below).  Fix
a side for every (obstacle, step) pair and what is left is a convex QP, solved
here with Clarabel.

The scene's extensions are written out here again too, from
docs/scene-format.md alone: a rectangle has the four half-planes with
``r + hx`` and ``r + hy``; a polygon one half-plane per edge of its
Minkowski sum with the robot's square, computed here by a convex hull of
its own (:func:`minkowski_sides`, no shapely, no ``modcore.shapes``); with
``obstacle_contacts`` every two obstacles (not both fixed, not of one
``group``) are a pair too, on the sum of their shapes; obstacles of one
group get equal velocities; with ``continuous_safety`` a side is chosen
per pair and *transition* and must hold at both of its ends.  Enumerating every assignment (``4^(n T)`` QPs) is exact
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


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-d points, counter-clockwise, collinear points dropped (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, float), 12))))
    if len(pts) < 3:
        return np.asarray(pts, float)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-14:
            lower.pop()
        lower.append(p)
    upper: list[tuple] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-14:
            upper.pop()
        upper.append(p)
    return np.asarray(lower[:-1] + upper[:-1], float)


def minkowski_sides(half_extents: tuple[float, float], vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals and offsets of the edges of ``polygon ⊕ [-hx, hx] x [-hy, hy]``.

    The sum of a convex polygon and a box is the hull of the polygon's
    vertices moved to the box's corners; a point ``d`` is outside it (or on
    it) when ``n_j . d >= c_j`` for some edge ``j``.
    """
    hx, hy = half_extents
    corners = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)])
    hull = convex_hull((np.asarray(vertices, float)[:, None, :] + corners[None]).reshape(-1, 2))
    edge = np.roll(hull, -1, axis=0) - hull
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return normal, np.einsum("ij,ij->i", normal, hull)


def _half_extents(obstacle) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """``(hx, hy)`` of a square (``radius``) or rectangle (``half_extents``) obstacle."""
    if obstacle.half_extents is not None:
        return float(obstacle.half_extents[0]), float(obstacle.half_extents[1])
    return float(obstacle.radius), float(obstacle.radius)


def _sides_against(first: tuple[float, float], obstacle) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """Half-planes ``n . (p_first - o) >= c`` keeping a box of half-extents ``first`` clear of ``obstacle``."""
    if obstacle.vertices is not None:
        return minkowski_sides(first, np.asarray(obstacle.vertices, float))
    hx, hy = _half_extents(obstacle)
    normals = np.array([(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)])
    return normals, np.array([first[0] + hx, first[0] + hx, first[1] + hy, first[1] + hy])


@dataclass(frozen=True)
class _Pair:
    """Two bodies to keep apart: ``first`` (-1: the robot, else an obstacle, never a polygon) and obstacle ``second``."""

    first: int
    second: int
    normals: np.ndarray
    offsets: np.ndarray


def _is_fixed(obstacle) -> bool:  # type: ignore[no-untyped-def]
    return all(tuple(obstacle.velocity_bound(a)) == (0.0, 0.0) for a in ("x", "y"))


def separation_pairs(scene: Scene) -> list[_Pair]:
    """The robot against every obstacle, then (with ``obstacle_contacts``) every two obstacles that may meet."""
    r = scene.robot.radius
    pairs = [_Pair(-1, i, *_sides_against((r, r), o)) for i, o in enumerate(scene.obstacles)]
    if getattr(scene, "obstacle_contacts", False):
        obstacles = scene.obstacles
        for a in range(len(obstacles)):
            for b in range(a + 1, len(obstacles)):
                oa, ob = obstacles[a], obstacles[b]
                if (oa.group is not None and oa.group == ob.group) or (_is_fixed(oa) and _is_fixed(ob)):
                    continue
                first, second = (b, a) if oa.vertices is not None else (a, b)
                pairs.append(_Pair(first, second, *_sides_against(_half_extents(obstacles[first]), obstacles[second])))
    return pairs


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
        self.separation = np.array([scene.separation(o) for o in scene.obstacles], float)
        self.pairs = separation_pairs(scene)
        self.continuous = bool(getattr(scene, "continuous_safety", False))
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
        self._groups()
        self._bounds()

    def _groups(self) -> None:
        """Equal velocities for the members of one rigid group."""
        lay = self.layout
        first_of: dict[str, int] = {}
        for i, obstacle in enumerate(self.scene.obstacles):
            if obstacle.group is None:
                continue
            leader = first_of.setdefault(obstacle.group, i)
            if leader != i:
                for j, l in zip(lay.velocities[i].reshape(-1), lay.velocities[leader].reshape(-1)):
                    self.eq_rows.append(({j: 1.0, l: -1.0}, 0.0))

    def _objective(self) -> tuple[sp.csc_matrix, np.ndarray, float]:
        scene, lay, w = self.scene, self.layout, self.scene.weights
        rows, cols, vals = [], [], []
        q = np.zeros(lay.size)

        def square_of_difference(i: int, j: int, weight: float) -> None:  # weight * (x_i - x_j)^2
            for r, c, v in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
                rows.append(r)
                cols.append(c)
                vals.append(2 * weight * v)

        for k in range(scene.horizon - 1):
            for c in self.model.pose:
                square_of_difference(lay.robot[k + 1, c], lay.robot[k, c], w.alpha_r)
        goal_weight = w.alpha_r * w.alpha_re
        for c, g in zip(self.model.position, scene.robot.goal):
            j = lay.robot[-1, c]
            rows.append(j)
            cols.append(j)
            vals.append(2 * goal_weight)
            q[j] -= 2 * goal_weight * g
        constant = goal_weight * float(np.sum(np.square(scene.robot.goal)))
        for i, obstacle in enumerate(scene.obstacles):
            for j in lay.velocities[i].reshape(-1):
                rows.append(j)
                cols.append(j)
                vals.append(2 * w.alpha_o * obstacle.weight * scene.tau)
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

    def _columns(self, body: int, k: int) -> tuple[int, int]:
        """Columns of the (x, y) of ``body`` (-1: the robot) at step ``k``."""
        lay = self.layout
        if body < 0:
            return tuple(int(lay.robot[k, c]) for c in self.model.position)  # type: ignore[return-value]
        return int(lay.obstacles[body, k, 0]), int(lay.obstacles[body, k, 1])

    def side_row(self, i: int, k: int, side: int) -> tuple[dict[int, float], float]:
        """Side ``side`` of pair ``i`` at step ``k``, ``n . (first - second) >= c``, written as a ``<=`` row."""
        pair = self.pairs[i]
        normal, offset = pair.normals[side], pair.offsets[side]
        row: dict[int, float] = {}
        for sign, body in ((-1.0, pair.first), (1.0, pair.second)):
            for column, n in zip(self._columns(body, k), normal):
                if n != 0:
                    row[column] = row.get(column, 0.0) + sign * n
        return row, -float(offset)

    def choice_rows(self, i: int, k: int, side: int) -> list[tuple[dict[int, float], float]]:
        """The rows of choosing ``side`` for pair ``i`` at step ``k`` (or, continuous, at both ends of transition ``k``)."""
        if self.continuous:
            return [self.side_row(i, k, side), self.side_row(i, k + 1, side)]
        return [self.side_row(i, k, side)]

    def solve(self, sides: dict[tuple[int, int], int]) -> tuple[float, np.ndarray] | None:
        """The QP with ``sides`` fixed: ``(objective, x)``, or None when infeasible."""
        import clarabel

        le = self.le_rows + [row for (i, k), s in sides.items() for row in self.choice_rows(i, k, s)]
        rows = self.eq_rows + le
        data, ri, ci, rhs = [], [], [], np.empty(len(rows))
        for r, (coef, value) in enumerate(rows):
            for c, v in coef.items():
                ri.append(r)
                ci.append(c)
                data.append(v)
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
        """Largest overlap ``min_j (c_j - n_j . d)`` over all pairs and steps (or transitions), and where."""
        if not self.pairs:
            return 0.0, None
        lay = self.layout
        robot = x[lay.robot[:, list(self.model.position)]]  # (T, 2)
        obstacles = x[lay.obstacles[:, :, :2]]  # (n, T, 2)
        worst, where = -np.inf, None
        for i, pair in enumerate(self.pairs):
            first = robot if pair.first < 0 else obstacles[pair.first]
            d = first - obstacles[pair.second]  # (T, 2)
            short = pair.offsets[None, :] - d @ pair.normals.T  # (T, m): how far each side is from holding
            if self.continuous:  # a side must hold at both ends of a transition
                short = np.maximum(short[:-1], short[1:])
            overlap = short.min(axis=1)
            k = int(np.argmax(overlap))
            if overlap[k] > worst:
                worst, where = float(overlap[k]), (i, k)
        return worst, where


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
        for side in range(len(problem.pairs[pair[0]].offsets)):
            push({**sides, pair: side})
    return EnumerationResult("infeasible", nodes=nodes)
