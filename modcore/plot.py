"""A result drawn as in the paper's figures: obstacles at start (grey) and end (cyan), the robot's path.

Each obstacle is drawn with its own shape (square of its radius, rectangle of
its half-extents, polygon of its vertices); the robot's footprint, the square
of its radius, is shown at every step.  What the geometric verifier
(:mod:`modcore.geometry_check`) finds is marked in red: a corner cut (the
straight motion between two steps passing into an obstacle) as a red segment
of the path with a cross at its deepest point, and obstacles pushed into each
other as red outlines at the step where they overlap most.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from modcore.geometry_check import GeometryReport, check_geometry, footprint_outline, obstacle_outline
from modcore.result import Result
from modcore.scene import Scene


def plot_result(scene: Scene, result: Result, path: str | Path, title: str | None = None) -> None:
    """Write a PNG of ``result`` on ``scene`` to ``path``."""
    plot_results(scene, [result], path, [title] if title else None)


def plot_results(
    scene: Scene, results: list[Result], path: str | Path, titles: list[str] | None = None
) -> None:
    """Write a PNG with one panel per result, side by side, to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 5), dpi=120, squeeze=False)
    for index, (ax, result) in enumerate(zip(axes[0], results)):
        draw_result(ax, scene, result, titles[index] if titles else None)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def draw_result(ax, scene: Scene, result: Result, title: str | None = None) -> None:  # type: ignore[no-untyped-def]
    """Draw ``result`` on matplotlib axes ``ax``."""
    from matplotlib.patches import FancyArrowPatch, Polygon, Rectangle

    bounds = scene.robot.bounds or {}
    if "x" in bounds and "y" in bounds:
        (x0, x1), (y0, y1) = bounds["x"], bounds["y"]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", lw=0.8, ec="magenta"))
    moved = set(result.moved_obstacles()) if result.has_solution else set()
    for obstacle in scene.obstacles:
        x, y = obstacle.position
        outline = obstacle_outline(obstacle)
        fixed = obstacle.is_fixed
        ax.add_patch(Polygon(outline + (x, y), closed=True, fc="dimgrey" if fixed else "lightgrey",
                             ec="black", lw=0.6, alpha=0.9, zorder=2))
        ax.text(x, y, obstacle.name, ha="center", va="center", fontsize=7, zorder=5)
        if result.obstacles is not None and obstacle.name in moved:
            end = np.asarray(result.obstacles[obstacle.name])[-1]
            ax.add_patch(Polygon(outline + end[:2], closed=True, fc="cyan", ec="teal", lw=0.6, alpha=0.6, zorder=3))
            ax.add_patch(FancyArrowPatch((x, y), (end[0], end[1]), arrowstyle="-|>", mutation_scale=10,
                                         color="teal", lw=1.0, zorder=4))
    if result.robot is not None:
        path_xy = np.asarray(result.robot)[:, :2]
        footprint = footprint_outline(scene)
        for point in path_xy:
            ax.add_patch(Polygon(footprint + point, closed=True, fill=False, ec="royalblue", lw=0.4, alpha=0.5,
                                 zorder=4))
        ax.plot(path_xy[:, 0], path_xy[:, 1], "-o", color="royalblue", ms=2.5, lw=1.2, zorder=5, label="robot path")
        draw_geometry_findings(ax, scene, result, check_geometry(scene, result))
    sx, sy = scene.robot.start
    gx, gy = scene.robot.goal
    ax.plot([sx], [sy], "s", color="green", ms=8, zorder=6, label="start")
    ax.plot([gx], [gy], "*", color="red", ms=12, zorder=6, label="goal")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.margins(0.05)
    status = result.status.value
    costs = f"J={result.objective:.4g}, J_r={result.J_r:.4g}, J_o={result.J_o:.4g}" if result.has_solution else ""
    m = result.slicing.get("m", 1)
    ax.set_title(title or f"{scene.name}: {status}, m={m}  {costs}", fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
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
            xy = np.asarray(result.obstacles[name])[k, :2]
            ax.add_patch(Polygon(obstacle_outline(names[name]) + xy, closed=True, fill=False, ec="red", lw=1.2,
                                 ls="--", zorder=6, label="obstacles overlapping" if index == 0 and name == overlap.first
                                 else None))
