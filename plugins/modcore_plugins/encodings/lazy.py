"""Lazy separation (``lazy``): a base encoding's model with its separation rows marked lazy.

The encoding lets its ``base`` (``bigm-tight`` by default, or ``bigm``, or
another registered encoding that names its plain separation rows
``<prefix>_separation``) write exactly its binaries and rows into the model,
then flags the separation rows lazy through the model's public builder
(:meth:`modcore.model.MIQPModel.set_lazy`).  The model is the
base's, so every backend solves the same problem: one without lazy support
adds all rows up front; the SCIP backend hands the lazy rows to a constraint
handler (:mod:`modcore_plugins.backends.scip.lazy_rows`) that adds only those the current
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
``0`` (the default) keeps every separation row lazy.  Those rows stay where
the base wrote them, in its ``<prefix>_separation`` group, not flagged lazy
(the group's own ``lazy`` is then False; ``model.row_lazy`` says which rows
are); the rows are exactly the base's, in the base's order.
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.errors import ConfigError, ModcoreError, PluginError
from modcore.model import MIQPModel
from modcore.options import Option
from modcore.plugin import hookimpl

SEPARATION_SUFFIX = "_separation"
"""Row groups of the base whose name ends so are the separation rows made lazy."""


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


def separation_rows(model: MIQPModel, first_row: int) -> tuple[list[str], np.ndarray]:
    """The plain row groups named ``*_separation`` that start at or after ``first_row``, and their rows' mask."""
    groups = [g for g in model.row_groups.values()
              if g.start >= first_row and g.name.endswith(SEPARATION_SUFFIX) and not g.indicator]
    mask = model.row_mask([g.name for g in groups]) if groups else np.zeros(model.n_rows, bool)
    return [g.name for g in groups], mask


def rows_touching(model: MIQPModel, rows: np.ndarray, variables: np.ndarray) -> np.ndarray:
    """Mask over the rows: those of ``rows`` with a non-zero coefficient on a variable of the mask ``variables``.

    ``variables`` may be shorter than the model (variables added after it are not in it).
    """
    marked = np.zeros(model.n_variables)
    marked[: variables.size] = variables
    return rows & (np.asarray(abs(model.A) @ marked).reshape(-1) > 0)


class LazyEncoding(CollisionEncoding):
    """The base encoding's binaries and rows, its separation rows marked lazy (added on demand by SCIP)."""

    name = "lazy"
    description = "a base encoding (bigm-tight or bigm) with its separation rows lazy: SCIP adds them where the solution collides"
    shapes = frozenset({"square", "rectangle", "polygon"})  # the default base's; an instance takes its base's
    contacts = True
    option_spec = {
        "base": Option(str, "bigm-tight", help="the encoding whose rows are written ('bigm-tight' or 'bigm')"),
        "base_options": Option(dict, {}, help="options of the base encoding, e.g. {big_m = 50} for 'bigm'"),
        "eager_steps": Option(int, 0, low=0, help="e >= 1: rows of pairs the straight start-goal line hits "
                                                   "within e steps stay eager; 0: all lazy"),
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        if self.options["base"] == self.name:
            raise ConfigError("encoding 'lazy': option 'base' cannot be 'lazy' itself; use 'bigm-tight' or 'bigm'")
        name = str(self.options["base"])
        try:
            cls = self.plugin_class("encoding", name)  # the Planner's registry, not the process-wide one
        except PluginError as exc:
            raise ConfigError(f"encoding 'lazy': option 'base' = {name!r}: {exc}") from None
        self.base: CollisionEncoding = cls(registry=self.registry, **dict(self.options["base_options"]))
        self.requires = self.base.requires
        self.shapes = self.base.shapes
        self.contacts = self.base.contacts
        self.segment_safe = self.base.segment_safe

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        eager_var = None
        steps = int(self.options["eager_steps"])
        if steps > 0 and context.n_obstacles:
            pairs = _dilate(straight_line_collisions(context), steps - 1)  # (n, T)
            eager_var = np.zeros(model.n_variables, bool)
            eager_var[context.obstacle_position[pairs].reshape(-1)] = True
        rows_before = model.n_rows
        report = self.base.encode(model, context)
        groups, separation = separation_rows(model, rows_before)
        if context.n_obstacles and len(context.steps) and not groups and report.rows:
            raise ModcoreError(
                f"encoding 'lazy': base {self.base.name!r} wrote no plain (non-indicator) row group named "
                f"'*{SEPARATION_SUFFIX}', so there is nothing to make lazy; use base 'bigm-tight' or 'bigm'"
            )
        eager = rows_touching(model, separation, eager_var) if eager_var is not None else np.zeros_like(separation)
        model.set_lazy(separation & ~eager)
        details = dict(report.details)
        details.update({"base": self.base.name, "lazy_rows": int((separation & ~eager).sum()),
                        "eager_separation_rows": int(eager.sum())})
        return EncodingReport(report.binaries, model.n_rows - rows_before, details)


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the lazy encoding."""
    registry.add_encoding(LazyEncoding)
