"""Scene generators: random clutter, obstacle grids and letters drawn with squares; TOML writer.

These build the paper's evaluation domains (``benchmarks/make_domains.py``)
and scenes of any size for sweeps (``modcore scene random|grid|letters``).
Every generator is deterministic: the same arguments (and ``seed``) give the
same scene.  The robot always moves from left to right, the start and the
goal lie outside every obstacle's square (``r_robot + r_i`` in the max norm,
as the collision constraint of eq. cost_fn7 is linearised), and the robot's
position is boxed so that a big-M exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from modcore.scene import ObstacleSpec, RobotSpec, Scene, Weights

TRANSLATION_ONLY = {"theta": (0.0, 0.0)}
"""``s_bounds`` of an obstacle that may translate but not rotate (the paper's domains)."""


@dataclass(frozen=True)
class RobotSetup:
    """What every generator needs to know about the robot besides its start and goal."""

    model: str = "single_integrator"
    radius: float = 0.3
    u_max: float = 2.0
    v_max: float | None = None


# ---- glyphs -------------------------------------------------------------------------------

FONT_5X6: dict[str, tuple[str, ...]] = {
    "A": (".###.", "#...#", "#...#", "#####", "#...#", "#...#"),
    "B": ("####.", "#...#", "####.", "#...#", "#...#", "####."),
    "C": (".####", "#....", "#....", "#....", "#....", ".####"),
    "I": ("#####", "..#..", "..#..", "..#..", "..#..", "#####"),
    "O": (".###.", "#...#", "#...#", "#...#", "#...#", ".###."),
    "R": ("####.", "#...#", "#...#", "####.", "#..#.", "#...#"),
    "T": ("#####", "..#..", "..#..", "..#..", "..#..", ".###."),
}
"""A 5-wide, 6-tall pixel font (top row first); ``ROBOT`` in it has 74 pixels, the paper's count."""


def glyph_pixels(text: str, font: dict[str, tuple[str, ...]] = FONT_5X6, spacing: int = 1) -> list[tuple[int, int]]:
    """Pixel (column, row) of every ``#`` of ``text`` in ``font``, row 0 at the bottom.

    Letters are ``spacing`` empty columns apart; a space is one letter wide.
    """
    pixels: list[tuple[int, int]] = []
    column = 0
    for char in text.upper():
        if char == " ":
            column += 5 + spacing
            continue
        if char not in font:
            raise ValueError(f"letter {char!r} is not in the font; it has {''.join(sorted(font))}")
        rows = font[char]
        width = max(len(r) for r in rows)
        for top_index, row in enumerate(rows):
            for c, mark in enumerate(row):
                if mark == "#":
                    pixels.append((column + c, len(rows) - 1 - top_index))
        column += width + spacing
    return pixels


# ---- generators ---------------------------------------------------------------------------


def _robot(setup: RobotSetup, start: tuple[float, float], goal: tuple[float, float],
           bounds: dict[str, tuple[float, float]]) -> RobotSpec:
    return RobotSpec(setup.model, setup.radius, start, goal, setup.u_max, bounds=bounds, v_max=setup.v_max)


def _obstacles(centres: Iterable[tuple[float, float]], radius: float | Sequence[float], s_max: float,
               prefix: str = "O", translation_only: bool = True) -> tuple[ObstacleSpec, ...]:
    centres = list(centres)
    radii = [radius] * len(centres) if isinstance(radius, (int, float)) else list(radius)
    width = len(str(max(len(centres) - 1, 0)))
    return tuple(
        ObstacleSpec(f"{prefix}{i:0{width}d}", (round(float(x), 4), round(float(y), 4)), round(float(r), 4), s_max,
                     s_bounds=dict(TRANSLATION_ONLY) if translation_only else {})
        for i, ((x, y), r) in enumerate(zip(centres, radii))
    )


def _outside(point: Sequence[float], centre: Sequence[float], half_size: float) -> bool:
    return max(abs(point[0] - centre[0]), abs(point[1] - centre[1])) >= half_size


def random_scene(
    n_obstacles: int,
    seed: int,
    width: float = 24.0,
    height: float = 24.0,
    horizon: int = 16,
    tau: float = 1.0,
    radius: tuple[float, float] = (0.3, 0.6),
    s_max: float = 1.0,
    robot: RobotSetup = RobotSetup(),
    margin: float = 1.0,
    clearance: float = 0.5,
    name: str | None = None,
    weights: Weights = Weights(),
) -> Scene:
    """``n_obstacles`` squares of random size at random places in a ``width`` x ``height`` workspace.

    The robot starts at the middle of the left edge and its goal is the middle
    of the right edge (``margin`` inside).  Centres are drawn uniformly with
    ``numpy.random.default_rng(seed)``; a draw is rejected when its square
    (grown by ``clearance``) would cover the start or the goal, so both stay
    outside every obstacle's separation square.  Obstacles may overlap each
    other (the paper's model has no obstacle-obstacle constraint).
    """
    if n_obstacles < 0:
        raise ValueError(f"n_obstacles must be >= 0, got {n_obstacles}")
    rng = np.random.default_rng(seed)
    start = (margin, height / 2)
    goal = (width - margin, height / 2)
    centres: list[tuple[float, float]] = []
    radii: list[float] = []
    attempts = 0
    while len(centres) < n_obstacles:
        attempts += 1
        if attempts > 1000 * (n_obstacles + 1):
            raise ValueError(f"could not place {n_obstacles} obstacles clear of the start and goal in "
                             f"{width} x {height}; use fewer or smaller obstacles")
        r = float(rng.uniform(*radius))
        centre = (float(rng.uniform(0.0, width)), float(rng.uniform(0.0, height)))
        keep_out = robot.radius + r + clearance
        if _outside(start, centre, keep_out) and _outside(goal, centre, keep_out):
            centres.append(centre)
            radii.append(r)
    bounds = {"x": (0.0, width), "y": (0.0, height)}
    return Scene(
        name=name or f"random{n_obstacles}_s{seed}",
        horizon=horizon,
        tau=tau,
        robot=_robot(robot, start, goal, bounds),
        obstacles=_obstacles(centres, radii, s_max),
        weights=weights,
    )


def grid_scene(
    rows: int,
    columns: int,
    pitch: float,
    radius: float,
    length: float = 24.0,
    half_height: float = 5.5,
    horizon: int = 16,
    tau: float = 1.0,
    s_max: float = 1.0,
    robot: RobotSetup = RobotSetup(),
    name: str | None = None,
    weights: Weights = Weights(),
) -> Scene:
    """A ``rows`` x ``columns`` block of squares ``pitch`` apart, centred between start and goal.

    The start is ``(0, 0)``, the goal ``(length, 0)``, and the robot is held to
    ``|y| <= half_height``.  With ``pitch < 2 (r_robot + radius)`` no lane
    between the squares is wide enough, so the robot must push them apart.
    """
    xs = length / 2 + (np.arange(columns) - (columns - 1) / 2) * pitch
    ys = (np.arange(rows) - (rows - 1) / 2) * pitch
    centres = [(x, y) for x in xs for y in ys]
    bounds = {"x": (-1.0, length + 1.0), "y": (-half_height, half_height)}
    return Scene(
        name=name or f"grid{rows}x{columns}",
        horizon=horizon,
        tau=tau,
        robot=_robot(robot, (0.0, 0.0), (length, 0.0), bounds),
        obstacles=_obstacles(centres, radius, s_max),
        weights=weights,
    )


def letters_scene(
    text: str,
    pitch: float,
    radius: float,
    width: float,
    height: float,
    horizon: int,
    tau: float = 1.0,
    s_max: float = 1.0,
    robot: RobotSetup = RobotSetup(),
    font: dict[str, tuple[str, ...]] = FONT_5X6,
    name: str | None = None,
    weights: Weights = Weights(),
    start_x: float = 1.0,
    strokes: str = "squares",
) -> Scene:
    """``text`` drawn with squares ``pitch`` apart, centred in a ``width`` x ``height`` workspace.

    The robot crosses from ``(start_x, height / 2)`` to ``(width - start_x, height / 2)``.
    ``strokes`` says how the pixels become obstacles: ``"squares"`` (one
    square each, the paper's), ``"rectangles"`` (each stroke of
    :func:`glyph_strokes` one rectangle covering its squares, gaps between
    them included, weighing its number of squares) or ``"groups"`` (the
    squares, each stroke one rigid ``group``: with ``pitch - 2 radius`` below
    the robot's width the robot meets the same obstacle as with rectangles).
    """
    if strokes not in ("squares", "rectangles", "groups"):
        raise ValueError(f"strokes must be squares, rectangles or groups, got {strokes!r}")
    if strokes != "squares":
        return _stroke_scene(text, pitch, radius, width, height, horizon, tau, s_max, robot, font, name, weights,
                             start_x, strokes)
    pixels = glyph_pixels(text, font)
    if not pixels:
        raise ValueError("text has no pixels")
    cols = np.array([p[0] for p in pixels], float)
    rows = np.array([p[1] for p in pixels], float)
    xs = width / 2 + (cols - (cols.max() + cols.min()) / 2) * pitch
    ys = height / 2 + (rows - (rows.max() + rows.min()) / 2) * pitch
    start, goal = (start_x, height / 2), (width - start_x, height / 2)
    centres = list(zip(xs, ys))
    for c in centres:
        for point in (start, goal):
            if not _outside(point, c, robot.radius + radius):
                raise ValueError(f"the letters cover {point}; widen the workspace or shrink the pitch")
    return Scene(
        name=name or text.lower(),
        horizon=horizon,
        tau=tau,
        robot=_robot(robot, start, goal, {"x": (0.0, width), "y": (0.0, height)}),
        obstacles=_obstacles(centres, radius, s_max),
        weights=weights,
    )


def glyph_strokes(text: str, font: dict[str, tuple[str, ...]] = FONT_5X6,
                  spacing: int = 1) -> list[tuple[int, int, int, int]]:
    """The pixels of ``text`` as few rectangles ``(column0, row0, column1, row1)`` (inclusive), letter by letter.

    Greedy and deterministic: the largest all-pixel rectangle left (ties: the
    lowest row, then the leftmost column, then the wider) is taken until every
    pixel is covered once; ``ROBOT`` in :data:`FONT_5X6` gives 25 strokes.
    """
    strokes: list[tuple[int, int, int, int]] = []
    column = 0
    for char in text.upper():
        if char == " ":
            column += 5 + spacing
            continue
        letter = set(glyph_pixels(char, font))
        while letter:
            best = None
            for (c0, r0) in letter:
                for c1 in range(c0, c0 + 6):
                    for r1 in range(r0, r0 + 7):
                        cells = {(c, r) for c in range(c0, c1 + 1) for r in range(r0, r1 + 1)}
                        if not cells <= letter:
                            continue
                        key = (len(cells), -r0, -c0, c1 - c0)
                        if best is None or key > best[0]:
                            best = (key, (c0, r0, c1, r1), cells)
            assert best is not None
            c0, r0, c1, r1 = best[1]
            strokes.append((c0 + column, r0, c1 + column, r1))
            letter -= best[2]
        column += max(len(r) for r in font[char]) + spacing
    return strokes


def _stroke_scene(text: str, pitch: float, radius: float, width: float, height: float, horizon: int, tau: float,
                  s_max: float, robot: RobotSetup, font: dict[str, tuple[str, ...]], name: str | None,
                  weights: Weights, start_x: float, strokes: str) -> Scene:
    """:func:`letters_scene` with each stroke one rectangle, or its squares one rigid group."""
    pixels = glyph_pixels(text, font)
    cols = np.array([p[0] for p in pixels], float)
    rows = np.array([p[1] for p in pixels], float)
    x_mid, y_mid = (cols.max() + cols.min()) / 2, (rows.max() + rows.min()) / 2

    def place(c: float, r: float) -> tuple[float, float]:
        return (round(float(width / 2 + (c - x_mid) * pitch), 4), round(float(height / 2 + (r - y_mid) * pitch), 4))

    obstacles = []
    for index, (c0, r0, c1, r1) in enumerate(glyph_strokes(text, font)):
        if strokes == "rectangles":
            half = (round((c1 - c0) * pitch / 2 + radius, 4), round((r1 - r0) * pitch / 2 + radius, 4))
            obstacles.append(ObstacleSpec(f"S{index:02d}", place((c0 + c1) / 2, (r0 + r1) / 2), None, s_max,
                                          s_bounds=dict(TRANSLATION_ONLY), half_extents=half,
                                          weight=float((c1 - c0 + 1) * (r1 - r0 + 1))))
        else:
            for c in range(c0, c1 + 1):
                for r in range(r0, r1 + 1):
                    obstacles.append(ObstacleSpec(f"S{index:02d}_{c - c0}{r - r0}", place(c, r), radius, s_max,
                                                  s_bounds=dict(TRANSLATION_ONLY), group=f"S{index:02d}"))
    start, goal = (start_x, height / 2), (width - start_x, height / 2)
    return Scene(
        name=name or f"{text.lower()}_{strokes}",
        horizon=horizon,
        tau=tau,
        robot=_robot(robot, start, goal, {"x": (0.0, width), "y": (0.0, height)}),
        obstacles=tuple(obstacles),
        weights=weights,
    )


# ---- writing ------------------------------------------------------------------------------


def _fmt(value: float) -> str:
    value = float(value)
    if value.is_integer() and abs(value) < 1e15:
        return f"{value:.1f}"
    return repr(round(value, 6))


def _pair(values: Sequence[float]) -> str:
    return "[" + ", ".join(_fmt(v) for v in values) + "]"


def _box(box: dict[str, tuple[float, float]]) -> str:
    return "{ " + ", ".join(f"{axis} = {_pair(interval)}" for axis, interval in box.items()) + " }"


def scene_to_toml(scene: Scene, comment: str = "") -> str:
    """The scene as TOML text in the spec's format, ``comment`` lines first (each prefixed ``# ``)."""
    lines = [f"# {line}".rstrip() for line in comment.strip("\n").splitlines()] if comment else []
    lines += [f"name = {scene.name!r}".replace("'", '"'), f"horizon = {scene.horizon}", f"tau = {_fmt(scene.tau)}"]
    lines += [f"{key} = true" for key in ("obstacle_contacts", "continuous_safety") if getattr(scene, key)] + [""]
    w = scene.weights
    lines += ["[weights]", f"alpha_r = {_fmt(w.alpha_r)}", f"alpha_o = {_fmt(w.alpha_o)}",
              f"alpha_re = {_fmt(w.alpha_re)}", ""]
    r = scene.robot
    lines += ["[robot]", f'model = "{r.model}"', f"radius = {_fmt(r.radius)}", f"start = {_pair(r.start)}",
              f"goal = {_pair(r.goal)}", f"u_max = {_fmt(r.u_max)}"]
    if r.v_max is not None:
        lines.append(f"v_max = {_fmt(r.v_max)}")
    if r.bounds:
        lines += ["", "[robot.bounds]"] + [f"{axis} = {_pair(iv)}" for axis, iv in r.bounds.items()]
    for o in scene.obstacles:
        lines += ["", "[[obstacles]]", f'name = "{o.name}"', f"position = {_pair(o.position)}"]
        if o.vertices is not None:
            lines.append("vertices = [" + ", ".join(_pair(v) for v in o.vertices) + "]")
        elif o.half_extents is not None:
            lines.append(f"half_extents = {_pair(o.half_extents)}")
        else:
            lines.append(f"radius = {_fmt(o.radius)}")  # type: ignore[arg-type]  # validated: a square has one
        lines.append(f"s_max = {_fmt(o.s_max)}")
        if o.group is not None:
            lines.append(f'group = "{o.group}"')
        if o.s_bounds:
            lines.append(f"s_bounds = {_box(dict(o.s_bounds))}")
        if o.bounds:
            lines.append(f"bounds = {_box(dict(o.bounds))}")
        if o.weight != 1.0:
            lines.append(f"weight = {_fmt(o.weight)}")
        if o.theta:
            lines.append(f"theta = {_fmt(o.theta)}")
    return "\n".join(lines) + "\n"


def straight_line_cost(scene: Scene) -> float:
    """``J_r`` of the straight, evenly timed path from start to goal: ``|g - s|^2 / (T - 1)``.

    With a path that reaches its goal, the paper's ``J_r`` is about this plus
    the cost of detours, which is how the domains' horizons were inferred.
    """
    d = math.dist(scene.robot.start, scene.robot.goal)
    return d * d / (scene.horizon - 1)
