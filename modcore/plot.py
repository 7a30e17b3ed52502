"""A result drawn so that it reads without a caption: every mark named in the legend, time shown by colour.

Each obstacle is drawn with its own shape (square of its radius, rectangle of
its half-extents, polygon of its vertices): where it starts (light grey; a
fixed obstacle dark grey) and, when displaced by more than the moved
threshold (1 cm by default: below it is solver noise), where it ends (cyan)
with an arrow from start to end.  Time is one colour scale (a colour bar of
the step ``k``, time ``k * tau``) shared by the robot's steps and the
outlines of each moving obstacle at the steps it moves, so one sees *when* an
obstacle moved relative to the robot passing; each moved obstacle is
labelled with the steps it moves in.  The robot's footprint (the square of
its radius) is drawn at every step; the bounds box dashed; a slice boundary
of a sliced plan as a black diamond on the path.  What the geometric
verifier (:mod:`modcore.geometry_check`) finds is marked in red: a corner cut
(the straight motion between two steps passing into an obstacle) as a red
segment of the path with a cross at its deepest point, and obstacles pushed
into each other as red outlines at the step where they overlap most.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from modcore.config import DEFAULT_MOVED_THRESHOLD
from modcore.geometry_check import GeometryReport, check_geometry, footprint_outline, obstacle_outline
from modcore.result import Result
from modcore.scene import Scene

__all__ = ["TIME_COLOURS", "plot_result", "plot_results", "draw_result", "add_legend", "add_time_colorbar",
           "motion_steps", "slice_boundaries"]

TIME_COLOURS = "viridis"
"""The colour map of time (step 1 dark blue ... step T yellow), shared by the robot's steps and obstacle snapshots."""

COLOURS = {"start": "lightgrey", "fixed": "dimgrey", "end": "cyan", "end_edge": "teal", "path": "royalblue",
           "bounds": "magenta"}


def plot_result(scene: Scene, result: Result, path: str | Path, title: str | None = None,
                moved_threshold: float = DEFAULT_MOVED_THRESHOLD) -> None:
    """Write a figure of ``result`` on ``scene`` to ``path`` (legend and time colour bar beside the panel)."""
    plot_results(scene, [result], path, [title] if title else None, moved_threshold)


def plot_results(scene: Scene, results: Sequence[Result], path: str | Path, titles: Sequence[str] | None = None,
                 moved_threshold: float = DEFAULT_MOVED_THRESHOLD) -> None:
    """Write a figure with one panel per result side by side (shared axes, one legend, one time bar) to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = results_figure(scene, results, titles, moved_threshold)
    figure.savefig(path)
    plt.close(figure)


def results_figure(scene: Scene, results: Sequence[Result], titles: Sequence[str] | None = None,
                   moved_threshold: float = DEFAULT_MOVED_THRESHOLD) -> Any:
    """The matplotlib figure of :func:`plot_results` (for tests and callers that add to it)."""
    import matplotlib.pyplot as plt

    count = len(results)
    figure, axes = plt.subplots(1, count, figsize=(5.2 * count + 1.4, 5.0), dpi=120, squeeze=False,
                                sharex=True, sharey=True, layout="constrained")
    for index, (ax, result) in enumerate(zip(axes[0], results)):
        draw_result(ax, scene, result, titles[index] if titles else None, moved_threshold=moved_threshold)
    add_time_colorbar(figure, list(axes[0]), scene, results[0].tau if results else 1.0)
    legend = add_legend(figure, list(axes[0]))
    (x0, x1), (y0, y1) = axes[0][0].get_xlim(), axes[0][0].get_ylim()
    ratio = min(max((y1 - y0) / max(x1 - x0, 1e-9), 0.3), 2.0)
    panel = 4.6 if count > 1 else 6.0
    rows = -(-len(legend.get_texts()) // 4)
    figure.set_size_inches(panel * count + 1.4, panel * ratio + 0.9 + 0.2 * rows)
    return figure


def add_legend(figure: Any, axes: Sequence[Any], extra: Sequence[tuple[Any, str]] = (), **where: Any) -> Any:
    """One legend for ``axes`` (every label once, in drawing order, then ``extra``'s) below them; the legend."""
    handles: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    for handle, label in extra:
        handles.setdefault(label, handle)
    options = {"loc": "outside lower center", "fontsize": 7, "frameon": True, "ncols": min(4, max(len(handles), 1))}
    options.update(where)
    return figure.legend(list(handles.values()), list(handles.keys()), **options)


def add_time_colorbar(figure: Any, axes: Sequence[Any], scene: Scene, tau: float) -> Any:
    """The colour bar of time shared by ``axes``: step ``k`` (1-based) and its time ``(k - 1) tau`` in seconds."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    steps = max(scene.horizon, 2)
    mappable = ScalarMappable(Normalize(1, steps), colormaps[TIME_COLOURS])
    bar = figure.colorbar(mappable, ax=list(axes), location="right", shrink=0.55, pad=0.01, aspect=25)
    bar.set_label(f"step k (time (k-1)*tau, tau = {tau:g} s): robot dots, moving obstacles", fontsize=7)
    bar.ax.tick_params(labelsize=7)
    return bar


def motion_steps(states: np.ndarray, threshold: float) -> tuple[int, int] | None:
    """The first and last 1-based steps in which an obstacle moves, or None if it moves less than ``threshold``.

    A step ``k`` counts when the obstacle's position at ``k`` differs from the
    one at ``k - 1`` by more than a hundredth of ``threshold`` (noise below).
    """
    xy = np.asarray(states, float)[:, :2]
    if len(xy) < 2 or float(np.hypot(*(xy[-1] - xy[0]))) <= threshold:
        return None
    steps = np.flatnonzero(np.hypot(*(np.diff(xy, axis=0).T)) > threshold / 100.0)
    if not len(steps):
        return None
    return int(steps[0]) + 2, int(steps[-1]) + 2


def slice_boundaries(result: Result) -> list[int]:
    """0-based state indices where a new slice (window) of a sliced plan starts."""
    lengths = result.slicing.get("lengths") or []
    if len(lengths) < 2:
        return []
    return [int(k) for k in np.cumsum(lengths)[:-1]]


def draw_result(ax, scene: Scene, result: Result, title: str | None = None, *,  # type: ignore[no-untyped-def]
                moved_threshold: float = DEFAULT_MOVED_THRESHOLD, snapshots: bool = True,
                legend: bool = False, names: bool = True) -> None:
    """Draw ``result`` on matplotlib axes ``ax``, each kind of mark labelled once for a legend.

    ``snapshots`` draws each moving obstacle's outline at the steps it moves,
    coloured by time; ``legend`` adds a legend inside ``ax`` (the figure
    functions put one beside the panels instead); ``names`` writes each
    obstacle's name and the steps it moves in (off for crowded small panels).
    """
    from matplotlib import colormaps
    from matplotlib.patches import FancyArrowPatch, Polygon, Rectangle

    colours = colormaps[TIME_COLOURS]
    steps = max(scene.horizon, 2)

    def time_colour(k: int) -> Any:  # k is 0-based
        return colours(k / (steps - 1))

    labelled: set[str] = set()

    def once(label: str) -> str | None:
        if label in labelled:
            return None
        labelled.add(label)
        return label

    bounds = scene.robot.bounds or {}
    if "x" in bounds and "y" in bounds:
        (x0, x1), (y0, y1) = bounds["x"], bounds["y"]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", lw=0.8, ec=COLOURS["bounds"],
                               label="robot bounds box"))
    threshold_text = f"{moved_threshold * 100:g} cm" if moved_threshold < 1 else f"{moved_threshold:g} m"
    for obstacle in scene.obstacles:
        x, y = obstacle.position
        outline = obstacle_outline(obstacle)
        fixed = obstacle.is_fixed
        ax.add_patch(Polygon(outline + (x, y), closed=True, fc=COLOURS["fixed"] if fixed else COLOURS["start"],
                             ec="black", lw=0.6, alpha=0.9, zorder=2,
                             label=once("fixed obstacle" if fixed else "obstacle at start")))
        if names:
            ax.text(x, y, obstacle.name, ha="center", va="center", fontsize=7, zorder=8,
                    color="white" if fixed else "black")
        if result.obstacles is None or obstacle.name not in result.obstacles:
            continue
        states = np.asarray(result.obstacles[obstacle.name], float)
        moving = motion_steps(states, moved_threshold)
        if moving is None:
            continue
        end = states[-1, :2]
        if snapshots:
            drawn = states[0, :2]
            spacing = max(moved_threshold, 0.12 * float(np.ptp(outline[:, 0])))
            for k in range(1, len(states) - 1):
                here = states[k, :2]
                if float(np.hypot(*(here - drawn))) >= spacing and float(np.hypot(*(end - here))) >= spacing:
                    ax.add_patch(Polygon(outline + here, closed=True, fill=False, ec=time_colour(k), lw=1.4,
                                         alpha=0.9, zorder=3.5, label=once("obstacle while moving (colour: step)")))
                    drawn = here
        ax.add_patch(Polygon(outline + end, closed=True, fc=COLOURS["end"], ec=COLOURS["end_edge"], lw=0.6, alpha=0.6,
                             zorder=3, label=once(f"obstacle at end (moved > {threshold_text})")))
        ax.add_patch(FancyArrowPatch((x, y), (end[0], end[1]), arrowstyle="-|>", mutation_scale=10,
                                     color=COLOURS["end_edge"], lw=1.0, zorder=4, label=once("displacement")))
        first, last = moving
        if names:
            when = f"steps {first}-{last}" if first != last else f"step {first}"
            ax.text(end[0], end[1], f"{obstacle.name}\n{when}", ha="center", va="center", fontsize=6, zorder=8)
    if result.robot is not None:
        path_xy = np.asarray(result.robot)[:, :2]
        footprint = footprint_outline(scene)
        for index, point in enumerate(path_xy):
            ax.add_patch(Polygon(footprint + point, closed=True, fill=False, ec=COLOURS["path"], lw=0.4, alpha=0.5,
                                 zorder=4, label="robot footprint at each step" if index == 0 else None))
        ax.plot(path_xy[:, 0], path_xy[:, 1], "-", color=COLOURS["path"], lw=1.2, zorder=5, label="robot path")
        ax.scatter(path_xy[:, 0], path_xy[:, 1], c=[time_colour(k) for k in range(len(path_xy))], s=14,
                   edgecolors="none", zorder=6, label="robot at step k (colour: step)")
        boundaries = slice_boundaries(result)
        if boundaries:
            points = path_xy[[k for k in boundaries if k < len(path_xy)]]
            ax.plot(points[:, 0], points[:, 1], "D", mfc="none", mec="black", ms=7, mew=1.2, zorder=7,
                    ls="none", label=f"slice boundary (steps {', '.join(str(k + 1) for k in boundaries)})")
        draw_geometry_findings(ax, scene, result, check_geometry(scene, result))
    sx, sy = scene.robot.start
    gx, gy = scene.robot.goal
    ax.plot([sx], [sy], "s", color="green", ms=8, zorder=6, ls="none", label="start")
    ax.plot([gx], [gy], "*", color="red", ms=12, zorder=6, ls="none", label="goal")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.margins(0.05)
    status = result.status.value
    costs = f"J={result.objective:.4g}, J_r={result.J_r:.4g}, J_o={result.J_o:.4g}" if result.has_solution else ""
    m = result.slicing.get("m", 1)
    ax.set_title(title or f"{scene.name}: {status}, m={m}  {costs}", fontsize=9)
    if legend:
        ax.legend(loc="upper right", fontsize=6)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_geometry_findings(ax, scene: Scene, result: Result, report: GeometryReport) -> None:  # type: ignore[no-untyped-def]
    """Mark the corner cuts (red path segment, cross at the deepest point) and obstacles pushed into each other."""
    from matplotlib.patches import Polygon

    path_xy = np.asarray(result.robot)[:, :2]
    for index, cut in enumerate(report.corner_cuts):
        k = cut.step - 1
        ax.plot(path_xy[k:k + 2, 0], path_xy[k:k + 2, 1], "-", color="red", lw=2.4, zorder=6,
                label="corner cut" if index == 0 else None)
        if cut.point is not None:
            ax.plot([cut.point[0]], [cut.point[1]], "x", color="red", ms=9, mew=2, zorder=7)
            ax.annotate(f"{cut.depth:.2f} m into {cut.second}", cut.point, xytext=(6, -10),
                        textcoords="offset points", color="red", fontsize=7, zorder=7)
    names = {o.name: o for o in scene.obstacles}
    for index, overlap in enumerate(report.new_obstacle_overlaps):
        k = overlap.worst_step - 1
        for name in (overlap.first, overlap.second):
            xy = np.asarray(result.obstacles[name])[k, :2]  # type: ignore[index]  # findings come with a plan
            ax.add_patch(Polygon(obstacle_outline(names[name]) + xy, closed=True, fill=False, ec="red", lw=1.2,
                                 ls="--", zorder=6, label="obstacles overlapping" if index == 0 and name == overlap.first
                                 else None))
