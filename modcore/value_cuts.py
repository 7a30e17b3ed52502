"""Value cuts from solved sub-problems: the decomposition-by-obstacle bound as rows of the model.

For a group ``G`` of movable obstacles (one obstacle, or a cluster that
blocks together) and a robot-cost share ``w`` in ``(0, 1]``, the
*sub-problem* ``S_G(w)`` is the scene with only ``G``'s obstacles (and, if
wanted, every fixed obstacle), the robot's weight ``alpha_r`` scaled by
``w`` and everything else unchanged.  Its objective is
``w * alpha_r * J_r + alpha_o * sum_{i in G} J_o^i``.  The cut is

    w * alpha_r * J_r + alpha_o * sum_{i in G} J_o^i  >=  v_G(w)

with ``v_G(w)`` a *proven lower bound* of ``S_G(w)``'s optimum (the
backend's dual bound, valid when the sub-solve stops at its time limit; never
its incumbent).

**Why every cut is valid.**  Take any feasible point of the whole problem.
Dropping the obstacles outside ``G`` (and keeping the fixed ones, or not)
only removes separation rows and cost terms, so the same robot path and
``G``'s obstacle paths are feasible for ``S_G(w)``; there they cost exactly
the left-hand side.  That is ``>=`` the optimum of ``S_G(w)``, which is
``>= v_G(w)``.  So the row holds at every feasible point, for any ``w >= 0``
taken alone: it changes the relaxation, never the problem.

**The bound they add up to.**  With groups ``G_1..G_m`` disjoint and shares
``w_1 + ... + w_m <= 1`` (the robot's cost split among its copies), adding
the rows gives ``sum_g w_g alpha_r J_r + alpha_o sum_{i in some G} J_o^i <=
alpha_r J_r + alpha_o J_o = J`` (every term is ``>= 0``), hence
``J >= sum_g v_g(w_g)``: the decomposition bound.  The relaxation finds the
best such split among the rows it is given on its own (its ``J_r`` is one
variable shared by every row), so each group gets rows at a few shares.
The share split is what makes the sum valid: ``sum_g v_g(1)`` (every copy
paying the whole robot cost) counts the robot ``m`` times and is no bound.

A sub-problem is small (one or a few obstacles), so it is solved exactly
(or to a good bound) in seconds.  Groups: every movable obstacle that the
free path meets at rest (:func:`relevant_obstacles`; without such a meeting
the free path is feasible for its sub-problem and the cut is implied by
``J_r >= J_free``), and clusters of obstacles whose separation squares at
rest overlap (:func:`blocking_clusters`: the robot cannot pass between
them, so pushing one alone does not open a way).  Sub-solves are independent:
:func:`solve_bounds` runs them in this process or in a process pool and
caches each per sub-scene content (:class:`BoundCache`, in memory or on
disk).  The ``value-cuts`` encoding plugin composes all this over any base
encoding.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from modcore.encoding import CollisionContext, CostView
from modcore.encodings import path_bound, side_reach
from modcore.model import MIQPModel
from modcore.scene import Scene

__all__ = [
    "SubProblem",
    "SubBound",
    "BoundCache",
    "free_path_meets",
    "path_meets",
    "relevant_obstacles",
    "blocking_clusters",
    "value_cut_groups",
    "sub_scene",
    "solve_sub_problem",
    "solve_bounds",
    "add_value_cut_rows",
    "cache_directory",
]

CUT_GROUP = "value_cut"
"""The objective-row group name of the value cuts."""


@dataclass(frozen=True)
class SubProblem:
    """One sub-solve: the group's obstacles (indices into the whole scene), the share, the sub-scene and how to solve it.

    ``config`` is a :class:`~modcore.config.SolveConfig` keyword mapping
    (backend, encoding, their options, time limit), picklable for a pool.
    """

    members: tuple[int, ...]
    share: float
    scene: Scene
    config: Mapping[str, Any]

    def key(self) -> str:
        """A content hash of the sub-scene and the solve's settings (the cache key)."""
        scene = dataclasses.replace(self.scene, name="sub", source=None)
        text = repr((scene, sorted((k, repr(v)) for k, v in self.config.items())))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


@dataclass(frozen=True)
class SubBound:
    """What a sub-solve proved: its dual ``bound`` (None: nothing proven), status, incumbent and seconds.

    ``robot_path`` is the incumbent's robot positions ``(T, 2)`` when the
    solve in this process found one (not kept in the disk cache); it only
    decides which later sub-solves to skip, never a row's value.
    """

    bound: float | None
    status: str
    objective: float | None
    seconds: float
    cached: bool = False
    robot_path: tuple[tuple[float, float], ...] | None = None


def cache_directory() -> Path:
    """Where disk-cached sub-solve bounds live: ``$MODCORE_CACHE_DIR`` or ``$XDG_CACHE_HOME/modcore`` (``~/.cache``)."""
    root = os.environ.get("MODCORE_CACHE_DIR")
    if root:
        return Path(root) / "value-cuts"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "modcore" / "value-cuts"


_MEMORY: dict[str, SubBound] = {}
"""The process's in-memory cache of sub-solve bounds, by :meth:`SubProblem.key`."""


class BoundCache:
    """Sub-solve bounds by content hash: ``"memory"`` (this process), ``"disk"`` (JSON files, and memory) or ``"none"``."""

    def __init__(self, mode: str = "memory", directory: Path | None = None) -> None:
        if mode not in ("memory", "disk", "none"):
            raise ValueError(f"cache mode must be 'memory', 'disk' or 'none', got {mode!r}")
        self.mode = mode
        self.directory = directory or cache_directory()

    def get(self, key: str) -> SubBound | None:
        """The cached bound of ``key``, or None."""
        if self.mode == "none":
            return None
        hit = _MEMORY.get(key)
        if hit is None and self.mode == "disk":
            path = self.directory / f"{key}.json"
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
                hit = SubBound(data["bound"], data["status"], data["objective"], data["seconds"])
            except (OSError, ValueError, KeyError, TypeError):
                return None
            _MEMORY[key] = hit
        return None if hit is None else dataclasses.replace(hit, cached=True)

    def put(self, key: str, value: SubBound) -> None:
        """Remember ``value`` under ``key``."""
        if self.mode == "none":
            return
        _MEMORY[key] = dataclasses.replace(value, cached=False)
        if self.mode == "disk":
            try:
                self.directory.mkdir(parents=True, exist_ok=True)
                record = {"bound": value.bound, "status": value.status, "objective": value.objective,
                          "seconds": value.seconds}
                (self.directory / f"{key}.json").write_text(json.dumps(record), encoding="utf-8")
            except OSError:
                pass  # a cache that cannot be written is only slower


def free_path_meets(context: CollisionContext) -> np.ndarray:
    """``(n,)`` mask: obstacles (fixed or not) that the free path meets at rest at some step.

    The free path is the cheapest robot path with no obstacle
    (:func:`modcore.encodings.path_bound`'s centres ``f_k``).
    """
    scene, costs = context.scene, context.costs
    n = context.n_obstacles
    if n == 0 or costs is None:
        return np.zeros(n, bool)
    T = scene.horizon
    steps = np.arange(1, T)
    path = path_bound(costs.robot_start, costs.goal, costs.path_weight, costs.goal_weight, T, steps)
    gap = np.abs(path.centre[None, :, :] - costs.obstacle_start[:, None, :]).max(axis=2)  # (n, T-1)
    return np.asarray((gap < context.separation[:, None]).any(axis=1))


def path_meets(scene: Scene, path: Sequence[Sequence[float]], members: Iterable[int]) -> bool:
    """Whether the robot ``path`` ``(T, 2)`` comes inside the separation square of any of ``members`` at rest."""
    points = np.asarray(path, float)
    for i in members:
        obstacle = scene.obstacles[i]
        gap = np.abs(points - np.asarray(obstacle.position, float)[None, :]).max(axis=1)
        if (gap < scene.separation(obstacle)).any():
            return True
    return False


def relevant_obstacles(context: CollisionContext, model: MIQPModel | None = None) -> np.ndarray:
    """``(n,)`` mask: the movable obstacles whose sub-problems can give a cut that is not implied.

    Those the free path meets at rest: for any other the free path solves its
    sub-problem, so the cut is implied by ``J_r >= J_free``.  When the free
    path meets a fixed obstacle, the robot's path bends and may meet any
    movable one: then (given ``model``) every movable obstacle that some
    step's reach boxes bring close (a pair that needs encoding) is relevant.
    """
    n = context.n_obstacles
    meets = free_path_meets(context)
    movable = np.array([not o.is_fixed for o in context.scene.obstacles], bool)
    relevant = meets & movable
    if model is not None and n and (meets & ~movable).any():
        relevant |= movable & side_reach(model, context).pair_needs_encoding.any(axis=1)
    return relevant


def blocking_clusters(scene: Scene, relevant: np.ndarray, max_size: int, margin: float = 0.0) -> list[tuple[int, ...]]:
    """Groups of 2..``max_size`` movable obstacles that block together, at least one of them relevant.

    Two obstacles block together when their separation squares at rest
    overlap (``|o_i - o_j|_inf < R_i + R_j + margin``): the robot cannot pass
    between them.  A connected group of such obstacles (fixed ones link them
    too) is one cluster when it has at most ``max_size`` movable members;
    a larger one gives its overlapping pairs of relevant obstacles instead.
    """
    n = len(scene.obstacles)
    if n < 2:
        return []
    centre = np.array([o.position for o in scene.obstacles], float)
    reach = np.array([scene.separation(o) for o in scene.obstacles], float)
    movable = np.array([not o.is_fixed for o in scene.obstacles])
    close = np.abs(centre[:, None, :] - centre[None, :, :]).max(axis=2) < reach[:, None] + reach[None, :] + margin
    np.fill_diagonal(close, False)
    label = -np.ones(n, int)
    for seed in range(n):
        if label[seed] >= 0:
            continue
        label[seed], stack = seed, [seed]
        while stack:
            i = stack.pop()
            for j in np.flatnonzero(close[i] & (label < 0)):
                label[j] = seed
                stack.append(int(j))
    clusters: set[tuple[int, ...]] = set()
    for component in set(label.tolist()):
        members = tuple(int(i) for i in np.flatnonzero((label == component) & movable))
        if len(members) < 2 or not relevant[list(members)].any():
            continue
        if len(members) <= max_size:
            clusters.add(members)
        else:
            for a_pos, a in enumerate(members):
                for b in members[a_pos + 1:]:
                    if close[a, b] and relevant[a] and relevant[b]:
                        clusters.add((a, b))
    return sorted(clusters, key=lambda c: (len(c), c))


def value_cut_groups(context: CollisionContext, clusters: bool = True, max_cluster: int = 3,
                     margin: float = 0.0, model: MIQPModel | None = None) -> list[tuple[int, ...]]:
    """The groups that get value cuts: ``()`` (the fixed obstacles alone) when the free path meets one, every
    relevant obstacle alone (:func:`relevant_obstacles`), then the blocking clusters."""
    relevant = relevant_obstacles(context, model)
    fixed = np.array([o.is_fixed for o in context.scene.obstacles], bool)
    groups: list[tuple[int, ...]] = [()] if (free_path_meets(context) & fixed).any() else []
    groups += [(int(i),) for i in np.flatnonzero(relevant)]
    if clusters:
        groups += blocking_clusters(context.scene, relevant, max_cluster, margin)
    return groups


def sub_scene(scene: Scene, members: Sequence[int], share: float, keep_fixed: bool = True) -> Scene:
    """The sub-problem's scene: only ``members`` (and the fixed obstacles if ``keep_fixed``), ``alpha_r`` times ``share``."""
    chosen = set(members)
    obstacles = tuple(o for i, o in enumerate(scene.obstacles) if i in chosen or (keep_fixed and o.is_fixed))
    weights = dataclasses.replace(scene.weights, alpha_r=scene.weights.alpha_r * share)
    label = "+".join(scene.obstacles[i].name for i in members) or "fixed"
    return dataclasses.replace(scene, name=f"{scene.name}[{label} w={share:g}]", obstacles=obstacles, weights=weights)


def solve_sub_problem(task: SubProblem, registry: Any = None) -> SubBound:
    """Solve ``task``'s sub-scene with its config; its proven bound (a top-level function, so a pool can run it).

    The bound is the backend's ``best_bound`` when the solve ended without
    an error (optimal, or stopped with a dual bound); an infeasible
    sub-problem proves nothing useful here (the whole problem is then
    infeasible too) and gives None.
    """
    from modcore.config import SolveConfig
    from modcore.planner import Planner

    start = time.perf_counter()
    planner = Planner(SolveConfig(**dict(task.config)), registry=registry)
    result = planner.solve_window(task.scene)
    status = result.status.value
    bound = result.best_bound
    usable = status in ("optimal", "feasible", "time_limit", "no_solution")
    kept = float(bound) if usable and bound is not None and np.isfinite(bound) else None
    path = None
    if result.robot is not None:
        columns = list(planner.robot_dynamics(task.scene).position_indices)
        path = tuple((float(x), float(y)) for x, y in np.asarray(result.robot, float)[:, columns])
    return SubBound(kept, status, result.objective, time.perf_counter() - start, robot_path=path)


def _solve_in_pool(task: SubProblem) -> SubBound:
    """A pool worker's solve (the process-wide registry: a worker has only the installed plugins)."""
    return solve_sub_problem(task)


def solve_bounds(tasks: Sequence[SubProblem], workers: int = 1, cache: BoundCache | None = None,
                 registry: Any = None, solve: Callable[[SubProblem], SubBound] | None = None) -> list[SubBound]:
    """Every task's bound, from the cache or solved: in this process (``workers = 1``) or in a pool of ``workers``.

    A task whose solve raises or whose worker dies gives ``SubBound(None,
    "error", ...)``: no cut, never a crash (a native solver crash takes only
    its worker).  ``solve`` replaces the in-process solve (tests).
    """
    cache = cache or BoundCache("none")
    out: list[SubBound | None] = [cache.get(t.key()) for t in tasks]
    todo = [k for k, hit in enumerate(out) if hit is None]
    if todo and workers > 1 and solve is None:
        with ProcessPoolExecutor(max_workers=min(workers, len(todo))) as pool:
            futures = {k: pool.submit(_solve_in_pool, tasks[k]) for k in todo}
            for k, future in futures.items():
                try:
                    out[k] = future.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker must not end the build
                    out[k] = SubBound(None, "error", None, 0.0)
                    _ = exc
    else:
        for k in todo:
            try:
                out[k] = (solve or (lambda t: solve_sub_problem(t, registry)))(tasks[k])
            except Exception:  # noqa: BLE001 - a failing sub-solve only loses its cut
                out[k] = SubBound(None, "error", None, 0.0)
    for k in todo:
        value = out[k]
        if value is not None and value.status != "error":
            cache.put(tasks[k].key(), value)
    return [b for b in out if b is not None]


def add_value_cut_rows(model: MIQPModel, costs: CostView, rows: Iterable[tuple[Sequence[int], float, float]],
                       name: str = CUT_GROUP) -> int:
    """Objective rows ``share * robot cost + sum_{i in members} obstacle i's cost >= value``; returns how many.

    ``rows`` holds ``(members, share, value)``; ``value`` must be a proven
    lower bound of the sub-problem (members alone, robot weight times
    ``share``).  The robot's cost is its terms plus ``costs.robot_constant``,
    which moves to the right-hand side.
    """
    count = 0
    robot = costs.robot_parts
    for members, share, value in rows:
        parts = [(share, robot[t]) for t in range(robot.size)]
        for i in members:
            parts += [(1.0, costs.obstacle_parts[i, t]) for t in range(costs.obstacle_parts.shape[1])]
        model.add_objective_rows(name, parts, [], lower=np.array([value - share * costs.robot_constant]))
        count += 1
    return count
