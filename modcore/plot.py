"""A result drawn as in the paper's figures: obstacles at start (grey) and end (cyan), the robot's path.

Squares are drawn at the obstacle's radius (the separation the encoding
enforces is ``r_robot + r_i`` in the square norm); the robot's footprint is
shown at every step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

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
    from matplotlib.patches import Circle, FancyArrowPatch, Rectangle

    bounds = scene.robot.bounds or {}
    if "x" in bounds and "y" in bounds:
        (x0, x1), (y0, y1) = bounds["x"], bounds["y"]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", lw=0.8, ec="magenta"))
    moved = set(result.moved_obstacles()) if result.has_solution else set()
    for obstacle in scene.obstacles:
        x, y = obstacle.position
        r = obstacle.radius
        fixed = obstacle.is_fixed
        ax.add_patch(Rectangle((x - r, y - r), 2 * r, 2 * r, fc="dimgrey" if fixed else "lightgrey",
                               ec="black", lw=0.6, alpha=0.9, zorder=2))
        ax.text(x, y, obstacle.name, ha="center", va="center", fontsize=7, zorder=5)
        if result.obstacles is not None and obstacle.name in moved:
            end = np.asarray(result.obstacles[obstacle.name])[-1]
            ax.add_patch(Rectangle((end[0] - r, end[1] - r), 2 * r, 2 * r, fc="cyan", ec="teal",
                                   lw=0.6, alpha=0.6, zorder=3))
            ax.add_patch(FancyArrowPatch((x, y), (end[0], end[1]), arrowstyle="-|>", mutation_scale=10,
                                         color="teal", lw=1.0, zorder=4))
    if result.robot is not None:
        path_xy = np.asarray(result.robot)[:, :2]
        for px, py in path_xy:
            ax.add_patch(Circle((px, py), scene.robot.radius, fill=False, ec="royalblue", lw=0.4, alpha=0.5, zorder=4))
        ax.plot(path_xy[:, 0], path_xy[:, 1], "-o", color="royalblue", ms=2.5, lw=1.2, zorder=5, label="robot path")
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
