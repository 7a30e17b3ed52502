"""A plan as an animation: robot and obstacles moving step by step (``--animate OUT.gif|OUT.mp4``).

One frame per step ``k = 1..T``: the bounds box, fixed obstacles, every
obstacle's start outline (dashed) and where it stands at step ``k`` (cyan once
it has moved by more than the moved threshold, grey before), the robot's
footprint at ``k`` and its path so far, start and goal, and the step and time
in the title; the legend names each mark.  A GIF is written with pillow
(matplotlib's own dependency); an MP4 with ffmpeg, the system's or the one the
``imageio-ffmpeg`` package ships (``pip install "modcore[video]"``).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from modcore.atomic_write import OutputRefused, check_output_path
from modcore.config import DEFAULT_MOVED_THRESHOLD
from modcore.geometry_check import footprint_outline, obstacle_outline
from modcore.result import Result
from modcore.scene import Scene

__all__ = ["ANIMATION_SUFFIXES", "animation_path", "ffmpeg_path", "write_animation", "write_frame",
           "AnimationFrames"]

ANIMATION_SUFFIXES = (".gif", ".mp4")
"""What ``--animate`` writes: a GIF (pillow) or an MP4 (ffmpeg)."""


def ffmpeg_path() -> str | None:
    """The ffmpeg program: on the PATH, else the one ``imageio-ffmpeg`` ships; None without either."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg  # type: ignore[import-untyped]
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except (RuntimeError, OSError):
        return None


def animation_path(target: str | None, flag: str = "--animate", reading: Iterable[str | None] = ()) -> Path | None:
    """The path ``flag`` will write, refused before any work: suffix .gif or .mp4 (with ffmpeg), a writable place.

    Raises
    ------
    modcore.atomic_write.OutputRefused
        One line naming the flag, the path and the fault (exit 2).
    """
    if target is None:
        return None
    suffix = Path(target).suffix.lower()
    if suffix not in ANIMATION_SUFFIXES:
        got = f"suffix {Path(target).suffix!r}" if suffix else "no suffix"
        raise OutputRefused(f"{flag} {target}: {got}; an animation is written as {' or '.join(ANIMATION_SUFFIXES)}")
    if suffix == ".mp4" and ffmpeg_path() is None:
        raise OutputRefused(f"{flag} {target}: an MP4 needs ffmpeg, neither on the PATH nor installed with "
                            f"imageio-ffmpeg (pip install \"modcore[video]\"); or write a .gif")
    return check_output_path(target, flag, tuple(reading), ANIMATION_SUFFIXES)


class AnimationFrames:
    """The figure of an animation and how to draw its frame ``k`` (0-based step); the artists reused each frame."""

    def __init__(self, scene: Scene, result: Result, moved_threshold: float = DEFAULT_MOVED_THRESHOLD,
                 dpi: int = 100) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.patches import Polygon, Rectangle

        if result.robot is None or result.obstacles is None:
            raise ValueError("an animation needs a result with a solution")
        self.scene, self.result, self.threshold = scene, result, moved_threshold
        self.robot_xy = np.asarray(result.robot, float)[:, :2]
        self.steps = len(self.robot_xy)
        self.figure, self.ax = plt.subplots(figsize=(8.0, 5.0), dpi=dpi, layout="constrained")
        ax = self.ax
        bounds = scene.robot.bounds or {}
        if "x" in bounds and "y" in bounds:
            (x0, x1), (y0, y1) = bounds["x"], bounds["y"]
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", lw=0.8, ec="magenta",
                                   label="robot bounds box"))
        self.obstacles: list[tuple[Any, np.ndarray, np.ndarray, Any, Any]] = []
        labelled: set[str] = set()

        def once(label: str) -> str | None:
            if label in labelled:
                return None
            labelled.add(label)
            return label

        for obstacle in scene.obstacles:
            outline = obstacle_outline(obstacle)
            states = np.asarray(result.obstacles[obstacle.name], float)[:, :2]
            x, y = obstacle.position
            if obstacle.is_fixed:
                ax.add_patch(Polygon(outline + (x, y), closed=True, fc="dimgrey", ec="black", lw=0.6, zorder=2,
                                     label=once("fixed obstacle")))
                ax.text(x, y, obstacle.name, ha="center", va="center", fontsize=7, color="white", zorder=8)
                continue
            ax.add_patch(Polygon(outline + (x, y), closed=True, fill=False, ec="grey", ls=":", lw=0.8, zorder=2,
                                 label=once("obstacle's start")))
            body = Polygon(outline + (x, y), closed=True, fc="lightgrey", ec="black", lw=0.6, alpha=0.9, zorder=3)
            ax.add_patch(body)
            name = ax.text(x, y, obstacle.name, ha="center", va="center", fontsize=7, zorder=8)
            self.obstacles.append((body, outline, states, name, np.asarray((x, y), float)))
        self.footprint = footprint_outline(scene)
        ax.plot(self.robot_xy[:, 0], self.robot_xy[:, 1], ":", color="royalblue", lw=0.6, alpha=0.5,
                label="planned path")
        (self.travelled,) = ax.plot([], [], "-o", color="royalblue", ms=2.5, lw=1.4, zorder=5,
                                    label="robot path so far")
        self.robot = Polygon(self.footprint + self.robot_xy[0], closed=True, fc="royalblue", ec="navy", alpha=0.7,
                             zorder=6, label="robot footprint")
        ax.add_patch(self.robot)
        sx, sy = scene.robot.start
        gx, gy = scene.robot.goal
        ax.plot([sx], [sy], "s", color="green", ms=8, zorder=7, ls="none", label="start")
        ax.plot([gx], [gy], "*", color="red", ms=12, zorder=7, ls="none", label="goal")
        ax.set_aspect("equal")
        points = [self.footprint[None, :, :] + self.robot_xy[:, None, :]]
        points += [outline[None, :, :] + states[:, None, :] for _, outline, states, _, _ in self.obstacles]
        points += [obstacle_outline(o) + o.position for o in scene.obstacles if o.is_fixed]
        if "x" in bounds and "y" in bounds:
            points.append(np.array([[bounds["x"][0], bounds["y"][0]], [bounds["x"][1], bounds["y"][1]]], float))
        everything = np.vstack([np.reshape(p, (-1, 2)) for p in points])
        pad = 0.5
        (x0, y0), (x1, y1) = everything.min(axis=0) - pad, everything.max(axis=0) + pad
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        panel = min(max(4.2 * (x1 - x0) / max(y1 - y0, 1e-9), 3.0), 9.0)  # the workspace's shape, 4.2 in high
        self.figure.set_size_inches(panel + 2.4, 5.0)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        from matplotlib.patches import Patch

        handles, labels = ax.get_legend_handles_labels()
        # the two colours a moving obstacle takes (its patch changes colour, so it carries no label itself)
        handles[1:1] = [Patch(fc="lightgrey", ec="black", lw=0.6), Patch(fc="cyan", ec="teal", lw=0.6)]
        labels[1:1] = ["obstacle, not moved yet", f"obstacle moved > {moved_threshold * 100:g} cm"]
        self.figure.legend(handles, labels, loc="outside right upper", fontsize=7)
        self.draw(0)
        for _ in range(2):  # lay out once (two passes settle it); the frames keep it (constrained layout is slow)
            self.figure.canvas.draw()
        self.figure.set_layout_engine("none")

    def draw(self, k: int) -> list[Any]:
        """Put robot and obstacles where they are at step ``k`` (0-based); the artists changed."""
        changed: list[Any] = [self.robot, self.travelled]
        self.robot.set_xy(self.footprint + self.robot_xy[k])
        self.travelled.set_data(self.robot_xy[:k + 1, 0], self.robot_xy[:k + 1, 1])
        for body, outline, states, name, start in self.obstacles:
            body.set_xy(outline + states[k])
            moved = float(np.hypot(*(states[k] - start))) > self.threshold
            body.set_facecolor("cyan" if moved else "lightgrey")
            body.set_edgecolor("teal" if moved else "black")
            name.set_position((states[k][0], states[k][1]))
            changed += [body, name]
        tau = self.result.tau
        m = self.result.slicing.get("m", 1)
        self.ax.set_title(f"{self.scene.name} (m = {m}): step {k + 1} of {self.steps}, t = {k * tau:.1f} s", fontsize=9)
        return changed

    def close(self) -> None:
        """Release the figure."""
        import matplotlib.pyplot as plt

        plt.close(self.figure)


def write_animation(scene: Scene, result: Result, path: str | Path, fps: int = 4,
                    moved_threshold: float = DEFAULT_MOVED_THRESHOLD, dpi: int = 100) -> int:
    """Write the animation of ``result`` (one frame per step, ``fps`` a second) to ``path`` (.gif or .mp4).

    Returns the number of frames written.
    """
    from matplotlib import rcParams
    from matplotlib.animation import FFMpegWriter, PillowWriter

    frames = AnimationFrames(scene, result, moved_threshold, dpi)
    try:
        if Path(path).suffix.lower() == ".mp4":
            program = ffmpeg_path()
            if program is None:
                raise OutputRefused(f"{path}: an MP4 needs ffmpeg (pip install \"modcore[video]\")")
            rcParams["animation.ffmpeg_path"] = program
            writer: Any = FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
        else:
            writer = PillowWriter(fps=fps)
        with writer.saving(frames.figure, str(path), frames.figure.dpi):
            for k in range(frames.steps):
                frames.draw(k)
                writer.grab_frame()
    finally:
        frames.close()
    return frames.steps


def write_frame(scene: Scene, result: Result, path: str | Path, step: int,
                moved_threshold: float = DEFAULT_MOVED_THRESHOLD) -> None:
    """Write the animation's frame at 1-based ``step`` as a still image (e.g. PNG for a README)."""
    frames = AnimationFrames(scene, result, moved_threshold, dpi=120)
    try:
        frames.draw(min(max(step, 1), frames.steps) - 1)
        frames.figure.savefig(path)
    finally:
        frames.close()
