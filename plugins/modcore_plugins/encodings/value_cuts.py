"""Value cuts (``value-cuts``): a base encoding's model plus bounds from solved one-obstacle (and cluster) sub-problems.

The base encoding (``bigm-tight`` by default; any registered encoding) writes
its binaries and rows; then, for every group of :func:`modcore.value_cuts.value_cut_groups`
(each movable obstacle the free path meets, each cluster of obstacles that
block together) and every robot-cost share ``w``, the sub-problem with only
that group's obstacles (and the fixed ones) and ``alpha_r`` scaled by ``w``
is solved with ``backend`` under ``sub_time_limit``, and the row

    w * alpha_r * J_r + alpha_o * sum_{i in group} J_o^i >= (1 - slack) * v(w)

is added, ``v(w)`` the sub-solve's proven dual bound (never its incumbent).
Each row holds at every feasible point (the whole problem's solution
restricted to the group solves the sub-problem at that cost), so the
problem is unchanged; with shares summing to at most 1 over disjoint groups
the rows add up to the decomposition bound ``J >= sum v_g(w_g)``, which the
relaxation finds among the rows it is given (see :mod:`modcore.value_cuts`
for the argument).  ``slack`` keeps a margin for a sub-solve's optimality
tolerance (SCIP has reported "optimal" 0.24 % above the optimum on this
model; docs/plugins.md).

Rows are objective rows (:meth:`modcore.model.MIQPModel.add_objective_rows`):
only a backend with ``Capabilities.cuts`` (SCIP) reads them.  The
sub-solves run while the model is built (``details.sub_seconds``); with
``workers > 1`` in a process pool; each is cached per sub-scene content
(``cache``); with ``skip_implied`` (default) sub-solves whose rows would add nothing are left out
(:meth:`ValueCutsEncoding.solve_tasks`).  ``presolve = true`` also adds :mod:`modcore.presolve`'s rows on
the base's side binaries.
"""

from __future__ import annotations

import time

import numpy as np

from modcore.cost_bounds import free_path_cost
from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.errors import ConfigError, PluginError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.scene import Scene
from modcore.presolve import add_presolve_rows, side_binaries_from_rows
from modcore.value_cuts import (BoundCache, SubBound, SubProblem, add_value_cut_rows, path_meets, solve_bounds, sub_scene,
                                value_cut_groups)


SUB_SCIP_PARAMETERS = {"heuristics/subnlp/freq": -1, "heuristics/mpec/freq": -1, "heuristics/nlpdiving/freq": -1,
                       "separating/maxroundsroot": 5}
"""SCIP's settings for a sub-solve, which needs only its dual bound: one-obstacle sub-problem of the one-way
corridor (T = 30, w = 0.2), 2 loaded cores: 5.1 s with SCIP's defaults, 1.6 s with these (same bound)."""


class ValueCutsEncoding(CollisionEncoding):
    """The base encoding's rows plus value cuts from sub-problems solved exactly (their proven bounds)."""

    name = "value-cuts"
    description = ("a base encoding plus value cuts: w alpha_r J_r + alpha_o J_o^i >= v_i(w), the proven bound of "
                   "each one-obstacle (or cluster) sub-problem, solved at build time")
    option_spec = {
        "base": Option(str, "bigm-tight", help="the encoding whose rows are written (any registered encoding)"),
        "base_options": Option(dict, {}, help="options of the base encoding"),
        "backend": Option(str, "scip", help="the backend that solves the sub-problems"),
        "backend_options": Option(dict, {}, help="options of the sub-problems' backend; {} with scip: its NLP "
                                                 "heuristics off, 5 root separation rounds (a bound is all they need)"),
        "sub_encoding": Option(str, "bigm", help="the encoding of the sub-problems; '' = the base"),
        "obstacle_model": Option(str, "obstacle", help="the obstacle model of the sub-problems: the solve's own "
                                                       "(the Planner's obstacle_model)"),
        "sub_time_limit": Option(float, 5.0, above=0.0, help="seconds per sub-problem (its bound is used if it stops)"),
        "shares": Option(list, [], help="robot-cost shares w in (0, 1] of every group; [] = m/k for m in "
                                        "share_steps (k single-obstacle groups; capped at 1)"),
        "share_steps": Option(list, [1, 2], help="with shares = []: the multiples m of 1/k solved per group"),
        "skip_implied": Option(bool, True, help="solve a group's first share first; when its sub-solve moved "
                                                "nothing (cost at the robot's floor), skip its other shares: "
                                                "their rows are implied"),
        "clusters": Option(bool, True, help="also cut clusters of obstacles that block together"),
        "max_cluster": Option(int, 3, low=2, help="most movable obstacles in one cluster sub-problem"),
        "cluster_margin": Option(float, 0.0, low=0.0, help="squares closer than this (m) also block together"),
        "keep_fixed": Option(bool, True, help="keep the fixed obstacles in every sub-problem"),
        "max_subproblems": Option(int, 24, low=1, help="at most this many sub-solves (groups in order)"),
        "slack": Option(float, 0.005, low=0.0, below=0.5,
                        help="each bound is lowered by this share (room for a sub-solve's tolerance)"),
        "workers": Option(int, 1, low=1, help="1: sub-solves in this process; more: a process pool of that many"),
        "cache": Option(str, "memory", choices=("memory", "disk", "none"),
                        help="sub-solve bounds cached per sub-scene: in memory, on disk too, or not"),
        "value": Option(bool, True, help="the value cuts (false: only the base, with presolve if asked)"),
        "presolve": Option(bool, False, help="also the presolve rows of modcore.presolve on the base's side binaries"),
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        for key in ("base", "sub_encoding"):
            if self.options[key] == self.name:
                raise ConfigError(f"encoding 'value-cuts': option {key!r} cannot be 'value-cuts' itself")
        name = str(self.options["base"])
        try:
            cls = self.plugin_class("encoding", name)
        except PluginError as exc:
            raise ConfigError(f"encoding 'value-cuts': option 'base' = {name!r}: {exc}") from None
        self.base: CollisionEncoding = cls(registry=self.registry, **dict(self.options["base_options"]))
        self.requires = self.base.requires
        self.exact = self.base.exact
        # the obstacle shapes and contacts the base separates (dropping obstacles keeps every row valid)
        for feature in ("shapes", "contacts"):
            if hasattr(self.base, feature):
                setattr(self, feature, getattr(self.base, feature))
        for share in self.options["shares"]:
            if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0 < share <= 1:
                raise ConfigError(f"encoding 'value-cuts': option 'shares' must hold numbers in (0, 1], "
                                  f"got {share!r}")
        for step in self.options["share_steps"]:
            if isinstance(step, bool) or not isinstance(step, int) or step < 1:
                raise ConfigError(f"encoding 'value-cuts': option 'share_steps' must hold integers >= 1, "
                                  f"got {step!r}")
        if not self.options["share_steps"]:
            raise ConfigError("encoding 'value-cuts': option 'share_steps' must not be empty")

    def shares(self, groups: int) -> list[float]:
        """The robot-cost shares every group is solved at."""
        given = [float(s) for s in self.options["shares"]]
        if given:
            return sorted(set(given))
        k = max(groups, 1)
        return sorted({min(1.0, float(m) / k) for m in self.options["share_steps"]})

    def sub_problem_scene(self, scene: Scene, group: tuple[int, ...], share: float, keep_fixed: bool) -> Scene:
        """The sub-problem of ``group`` at robot-cost share ``share`` (:func:`modcore.value_cuts.sub_scene`)."""
        return sub_scene(scene, group, share, keep_fixed)

    def proven_value(self, bound: SubBound) -> float | None:
        """What a sub-solve proved: its dual bound (never its incumbent, an upper bound); None: no cut."""
        return bound.bound

    def sub_config(self) -> dict[str, object]:
        """The SolveConfig keywords of every sub-solve."""
        sub_encoding = str(self.options["sub_encoding"]) or str(self.options["base"])
        backend = str(self.options["backend"])
        backend_options = dict(self.options["backend_options"])
        if not backend_options and backend == "scip":
            backend_options = {"parameters": dict(SUB_SCIP_PARAMETERS)}
        return {
            "backend": backend,
            "backend_options": backend_options,
            "encoding": sub_encoding,
            "encoding_options": dict(self.options["base_options"]) if sub_encoding == self.options["base"] else {},
            "time_limit": float(self.options["sub_time_limit"]),
            "obstacle_model": str(self.options["obstacle_model"]),
            "threads": 1,
        }

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        rows_before = model.n_rows
        first_variable = model.n_variables
        report = self.base.encode(model, context)
        details = {**report.details, "base": self.base.name}
        if self.options["presolve"]:
            side_binary = side_binaries_from_rows(model, context, rows_before, first_variable)
            details["presolve"] = add_presolve_rows(model, context, side_binary).as_dict()
        if self.options["value"]:
            details.update(self.add_value_cuts(model, context))
        return EncodingReport(report.binaries, model.n_rows - rows_before, details)

    def add_value_cuts(self, model: MIQPModel, context: CollisionContext) -> dict[str, object]:
        """Solve the sub-problems and add their rows; the figures for the report."""
        costs = context.costs
        if costs is None or context.n_obstacles == 0:
            return {"value_cuts": 0, "sub_problems": 0}
        start = time.perf_counter()
        groups = value_cut_groups(context, bool(self.options["clusters"]), int(self.options["max_cluster"]),
                                  float(self.options["cluster_margin"]), model)
        shares = self.shares(sum(1 for g in groups if len(g) == 1))
        config = self.sub_config()
        keep_fixed = bool(self.options["keep_fixed"])
        tasks = [SubProblem(g, w, self.sub_problem_scene(context.scene, g, w, keep_fixed), config)
                 for g in groups for w in ((1.0,) if not g else shares) if g or keep_fixed]
        tasks = tasks[: int(self.options["max_subproblems"])]
        bounds, skipped = self.solve_tasks(tasks, context.scene, bool(self.options["skip_implied"]))
        slack = float(self.options["slack"])
        rows, values = [], []
        for task, bound in zip(tasks, bounds):
            proven = None if bound is None else self.proven_value(bound)
            if bound is None or proven is None:
                continue
            value = (1.0 - slack) * proven
            values.append({"group": [context.scene.obstacles[i].name for i in task.members], "share": task.share,
                           "bound": proven, "status": bound.status, "seconds": round(bound.seconds, 3),
                           "cached": bound.cached})
            rows.append((task.members, task.share, value))
        count = add_value_cut_rows(model, costs, rows)
        return {
            "value_cuts": count,
            "sub_problems": len(tasks),
            "groups": [[context.scene.obstacles[i].name for i in g] for g in groups],
            "shares": shares,
            "sub_seconds": round(time.perf_counter() - start, 3),
            "sub_bounds": values,
            "skipped": [{"group": [context.scene.obstacles[i].name for i in t.members], "share": t.share}
                        for t in skipped],
            "decomposition_bound": decomposition_bound(rows, float(np.float64(0.0))),
        }


    def solve_tasks(self, tasks: list[SubProblem], scene: Scene,
                    skip_implied: bool) -> tuple[list[SubBound | None], list[SubProblem]]:
        """Every task's bound (None: skipped) and the skipped tasks.

        With ``skip_implied``: the fixed obstacles' sub-problem ``()`` is
        solved first, then each group's first share, then the rest.  A group
        none of whose obstacles the ``()`` solution's robot path meets at rest
        is skipped whole (that path, nothing pushed, is feasible for its
        sub-problem at the ``()`` cost, so its rows add nothing to the ``()``
        row).  A group whose first-share sub-solve found a point at the
        robot's floor ``w F`` (``F``: the free path's cost, or the ``()``
        bound, both lower bounds of ``alpha_r J_r`` in every sub-problem)
        moved nothing; that point costs ``w' F`` at every other share ``w'``,
        so those rows are implied by ``alpha_r J_r >= F`` and are skipped.
        Skipping a row never cuts off a solution; it only saves its solve.
        """
        workers, cache = int(self.options["workers"]), BoundCache(str(self.options["cache"]))
        if not skip_implied:
            return list(solve_bounds(tasks, workers, cache, registry=self.registry)), []
        out: list[SubBound | None] = [None] * len(tasks)

        def solve(indices: list[int]) -> None:
            for k, bound in zip(indices, solve_bounds([tasks[k] for k in indices], workers, cache,
                                                      registry=self.registry)):
                out[k] = bound

        fixed = [k for k, task in enumerate(tasks) if not task.members]
        solve(fixed)
        floor = free_path_cost(scene)
        clear: set[tuple[int, ...]] = set()
        for k in fixed:
            done = out[k]
            if done is not None and done.bound is not None:  # a proven bound of alpha_r J_r with the fixed ones
                floor = max(floor, float(done.bound))
            if done is not None and done.robot_path is not None:
                clear = {t.members for t in tasks if t.members and not path_meets(scene, done.robot_path, t.members)}
        first: dict[tuple[int, ...], int] = {}
        for k, task in enumerate(tasks):
            if task.members and task.members not in clear:
                first.setdefault(task.members, k)
        solve(sorted(first.values()))
        implied = clear | {m for m, k in first.items() if _at_floor(out[k], tasks[k].share, floor)}
        solve([k for k, task in enumerate(tasks) if out[k] is None and task.members and task.members not in implied])
        skipped = [tasks[k] for k in range(len(tasks)) if out[k] is None and tasks[k].members]
        return out, skipped


def _at_floor(bound: SubBound | None, share: float, floor: float, tolerance: float = 1e-4) -> bool:
    """Whether a sub-solve found a point costing no more than ``share * floor`` (to ``tolerance``, relative)."""
    if bound is None or bound.objective is None or not np.isfinite(bound.objective):
        return False
    return float(bound.objective) <= share * floor * (1.0 + tolerance) + 1e-12


def decomposition_bound(rows: list[tuple[tuple[int, ...], float, float]], floor: float) -> float:
    """The best ``sum v_g(w_g)`` over disjoint single-obstacle rows with shares summing to at most 1 (equal shares).

    For the report only (the relaxation finds its own split): per share
    ``w`` the singles' best values at ``w`` summed over at most ``1/w``
    groups.
    """
    best = floor
    for share in sorted({w for _, w, _ in rows}):
        values = sorted((v for g, w, v in rows if w == share and len(g) == 1), reverse=True)
        best = max(best, float(sum(values[: int(np.floor(1.0 / share + 1e-9))])))
    return best


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the value-cuts encoding."""
    registry.add_encoding(ValueCutsEncoding)
