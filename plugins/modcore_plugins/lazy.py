"""Lazy separation (``lazy``): a base encoding's model with its separation rows marked lazy.

The encoding writes exactly the binaries and rows of its ``base`` (``bigm-tight``
by default, or ``bigm``, or another registered encoding that names its plain
separation rows ``<prefix>_separation``) and marks the separation rows
``lazy=True`` (:meth:`modcore.model.MIQPModel.add_rows`).  The model is the
base's, so every backend solves the same problem: one without lazy support
adds all rows up front; the SCIP backend hands the lazy rows to a constraint
handler (:mod:`modcore_plugins.scip_lazy`) that adds only those the current
solution violates, inside one branch and bound.

The at-least-one-side rows (``sum xi <= c - 1``) stay eager: one short row
per pair and step, and what keeps the LP from relaxing every side of a pair
once that pair's separation rows have arrived.

Measured (SCIP 10, 2 shared cores, medians of 3): on small scenes (T 8-15,
1-4 obstacles) ``lazy`` proved the optimum 1.3-3.9x faster than ``bigm``
(1.1-3.9x than ``bigm-tight``), adding 35-72 % of the separation rows; on
the Fig. 2 scene (T = 30) it was 2.6x slower than ``bigm`` (79 s vs 30 s):
it ends up adding 82 % of the rows, and the nodes explored before they
arrive have a weaker relaxation (4180 nodes vs 942), as the outer loop of
re-solves was.

``eager_steps = e >= 1`` makes the separation rows of a pair (obstacle ``i``,
step ``k``) eager when the straight start-goal line at constant speed, with
the obstacles at their starts, overlaps obstacle ``i``'s square at a step
``k'`` with ``|k - k'| < e``: rows the first solution would violate anyway.
``0`` (the default) keeps every separation row lazy.  Those rows are moved
to a group ``<prefix>_separation_eager`` after the others; the set of rows
is unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.errors import ConfigError, ModcoreError, PluginError
from modcore.model import MIQPModel, RowGroup
from modcore.plugin import hookimpl

SEPARATION_SUFFIX = "_separation"
"""Row groups of the base whose name ends so are the separation rows made lazy."""
EAGER_SUFFIX = "_eager"


def _base_class(name: str) -> type[CollisionEncoding]:
    """The encoding class of ``base``: the two big-M forms directly, any other from the registry."""
    from modcore_plugins.bigm import BigMEncoding
    from modcore_plugins.bigm_tight import TightBigMEncoding

    built_in: dict[str, type[CollisionEncoding]] = {"bigm": BigMEncoding, "bigm-tight": TightBigMEncoding}
    if name in built_in:
        return built_in[name]
    if name == LazyEncoding.name:
        raise ConfigError("encoding 'lazy': option 'base' cannot be 'lazy' itself; use 'bigm-tight' or 'bigm'")
    from modcore.plugin import default_registry

    try:
        return default_registry().get("encoding", name)  # type: ignore[no-any-return]
    except PluginError as exc:
        raise ConfigError(f"encoding 'lazy': option 'base' = {name!r}: {exc}") from None


def straight_line_collisions(context: CollisionContext) -> np.ndarray:
    """``(n, T)``: does the straight start-goal line at constant speed overlap obstacle ``i`` at step ``k``?

    The robot at step ``k`` (0-based) is at ``start + k / (T - 1) (goal - start)``,
    the obstacles at their start positions; square separation as in the spec.
    """
    scene = context.scene
    T = scene.horizon
    start, goal = np.asarray(scene.robot.start, float), np.asarray(scene.robot.goal, float)
    path = start + np.linspace(0.0, 1.0, T)[:, None] * (goal - start)  # (T, 2)
    centres = np.array([o.position for o in scene.obstacles], float).reshape(-1, 2)  # (n, 2)
    gap = np.abs(path[None, :, :] - centres[:, None, :]).max(axis=2)  # (n, T)
    return gap < context.separation[:, None]


def _dilate(mask: np.ndarray, width: int) -> np.ndarray:
    """``mask`` along axis 1 widened by ``width`` steps on either side."""
    out = mask.copy()
    for shift in range(1, width + 1):
        out[:, shift:] |= mask[:, :-shift]
        out[:, :-shift] |= mask[:, shift:]
    return out


class _LazyRowsView:
    """The model as the base encoding sees it: ``add_rows`` marks its separation rows lazy.

    Everything else is the model's own.  With ``eager_pair`` (a mask over the
    model's variables: the obstacle-position variables of the pairs to keep
    eager), separation rows touching such a variable are held back and added
    by :meth:`flush_eager` as one eager group after the base has finished.
    """

    def __init__(self, model: MIQPModel, eager_var: np.ndarray | None) -> None:
        self._model = model
        self._eager_var = eager_var
        self._held: list[tuple[str, list[tuple[np.ndarray, np.ndarray]], np.ndarray, np.ndarray]] = []
        self.lazy_groups: list[str] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)

    def add_rows(self, name: str, terms: Any, lower: Any = -np.inf, upper: Any = np.inf, *,
                 lazy: bool = False, indicator: Any = None) -> RowGroup:
        if not name.endswith(SEPARATION_SUFFIX) or indicator is not None:
            return self._model.add_rows(name, terms, lower, upper, lazy=lazy, indicator=indicator)
        if name not in self.lazy_groups:
            self.lazy_groups.append(name)
        if self._eager_var is None:
            return self._model.add_rows(name, terms, lower, upper, lazy=True)
        terms = [(np.asarray(c, float), np.asarray(i)) for c, i in terms]
        shape = np.broadcast_shapes(*[np.broadcast(c, i).shape for c, i in terms], np.shape(lower), np.shape(upper))
        flat = [(np.broadcast_to(c, shape).reshape(-1), np.broadcast_to(i, shape).reshape(-1)) for c, i in terms]
        low = np.broadcast_to(np.asarray(lower, float), shape).reshape(-1)
        high = np.broadcast_to(np.asarray(upper, float), shape).reshape(-1)
        eager = np.zeros(low.size, bool)
        known = self._eager_var.size  # variables the base adds (its binaries) are never obstacle positions
        for coef, index in flat:
            index = index.astype(np.int64)
            inside = index < known
            hit = np.zeros(index.size, bool)
            hit[inside] = self._eager_var[index[inside]]
            eager |= (coef != 0) & hit
        self._held.append((name + EAGER_SUFFIX, [(c[eager], i[eager]) for c, i in flat], low[eager], high[eager]))
        keep = ~eager
        return self._model.add_rows(name, [(c[keep], i[keep]) for c, i in flat], low[keep], high[keep], lazy=True)

    def flush_eager(self) -> int:
        """Add the held-back eager separation rows; returns how many."""
        count = 0
        for name, terms, low, high in self._held:
            count += self._model.add_rows(name, terms, low, high).count
        self._held.clear()
        return count


class LazyEncoding(CollisionEncoding):
    """The base encoding's binaries and rows, its separation rows marked lazy (added on demand by SCIP)."""

    name = "lazy"
    description = "a base encoding (bigm-tight or bigm) with its separation rows lazy: SCIP adds them where the solution collides"
    option_defaults = {"base": "bigm-tight", "base_options": {}, "eager_steps": 0}
    option_help = {
        "base": "the encoding whose rows are written ('bigm-tight' or 'bigm')",
        "base_options": "options of the base encoding, e.g. {big_m = 50} for 'bigm'",
        "eager_steps": "e >= 1: rows of pairs the straight start-goal line hits within e steps stay eager; 0: all lazy",
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        if int(self.options["eager_steps"]) < 0:
            raise ConfigError(
                f"encoding 'lazy': option 'eager_steps' must be >= 0 (0 keeps every separation row lazy), "
                f"got {self.options['eager_steps']!r}"
            )
        self.base: CollisionEncoding = _base_class(str(self.options["base"]))(**dict(self.options["base_options"]))
        self.requires = self.base.requires

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        eager_var = None
        steps = int(self.options["eager_steps"])
        if steps > 0 and context.n_obstacles:
            pairs = _dilate(straight_line_collisions(context), steps - 1)  # (n, T)
            eager_var = np.zeros(model.n_variables, bool)
            eager_var[context.obstacle_position[pairs].reshape(-1)] = True
        rows_before = model.n_rows
        view = _LazyRowsView(model, eager_var)
        report = self.base.encode(view, context)  # type: ignore[arg-type]
        eager_rows = view.flush_eager()
        if context.n_obstacles and len(context.steps) and not view.lazy_groups and report.rows:
            raise ModcoreError(
                f"encoding 'lazy': base {self.base.name!r} wrote no plain (non-indicator) row group named "
                f"'*{SEPARATION_SUFFIX}', so there is nothing to make lazy; use base 'bigm-tight' or 'bigm'"
            )
        lazy_rows = sum(model.row_groups[g].count for g in view.lazy_groups)
        details = dict(report.details)
        details.update({"base": self.base.name, "lazy_rows": int(lazy_rows), "eager_separation_rows": eager_rows})
        return EncodingReport(report.binaries, model.n_rows - rows_before, details)


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the lazy encoding."""
    registry.add_encoding(LazyEncoding)
