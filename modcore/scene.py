"""The MOD scene: robot, movable obstacles, horizon and weights (spec section 2).

A :class:`Scene` is plain data, validated when it is built, so a scene made in
Python is held to the same rules as one loaded from TOML.  Every fault raises a
:class:`~modcore.errors.SceneError` that names the key and what is wrong.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterable, Mapping, NoReturn

from modcore.errors import SceneError
from modcore.input_limits import check_scene_limits
from modcore.shapes import AREA_TOLERANCE, bounding_half_size, inside_depth, is_strictly_convex, rectangle_outline
from modcore.shapes import separation_sides, signed_area

if TYPE_CHECKING:
    import numpy as np

AXES = ("x", "y", "theta")
"""Names of the obstacle state components (eq. obs_dyn)."""

Interval = tuple[float, float]

SCENE_TOLERANCE = 1e-5
"""Slack allowed when checking a start against bounds and obstacles (solver tolerance)."""

SHAPES = ("square", "rectangle", "polygon")
"""The obstacle shapes: ``radius`` alone, ``half_extents`` (axis-aligned) and ``vertices`` (convex, fixed only)."""


@dataclass(frozen=True)
class Weights:
    """Objective weights of ``J = alpha_r J_r + alpha_o J_o``; defaults are the paper's."""

    alpha_r: float = 0.5
    alpha_o: float = 100.0
    alpha_re: float = 10.0


@dataclass(frozen=True)
class RobotSpec:
    """The robot: dynamics model name, size, start, goal and limits.

    ``start_state`` optionally gives the full initial state (pose and, for the
    double integrator, velocity); slicing uses it to start a slice where the
    previous one ended.  Without it theta and velocity start at 0.
    """

    model: str
    radius: float
    start: tuple[float, float]
    goal: tuple[float, float]
    u_max: float
    bounds: Mapping[str, Interval] | None = None
    v_max: float | None = None
    start_state: tuple[float, ...] | None = None


@dataclass(frozen=True)
class ObstacleSpec:
    """One movable (or, with zero velocity bounds, fixed) obstacle.

    ``velocity_bounds`` holds the resolved per-axis bounds on ``s`` (from
    ``s_max`` and ``s_bounds``); ``bounds`` the optional box on its position.
    """

    name: str
    position: tuple[float, float]
    radius: float | None
    s_max: float
    s_bounds: Mapping[str, Interval] = field(default_factory=dict)
    bounds: Mapping[str, Interval] = field(default_factory=dict)
    weight: float = 1.0
    theta: float = 0.0
    half_extents: tuple[float, float] | None = None
    vertices: tuple[tuple[float, float], ...] | None = None
    group: str | None = None

    def __post_init__(self) -> None:
        """Normalise the shape: tuples, vertices counter-clockwise, ``radius`` None -> the bounding square's half-size.

        Malformed values are left as they are, for :func:`validate_scene` to refuse with the key named.
        """
        if self.half_extents is not None and _is_sequence(self.half_extents, 2) and _all_finite(self.half_extents):
            object.__setattr__(self, "half_extents", (float(self.half_extents[0]), float(self.half_extents[1])))
        if self.vertices is not None and _is_sequence(self.vertices) and len(self.vertices) >= 3 and all(
            _is_sequence(v, 2) and _all_finite(v) for v in self.vertices
        ):
            vertices = tuple((float(v[0]), float(v[1])) for v in self.vertices)
            if signed_area(vertices) < 0:
                vertices = vertices[::-1]
            object.__setattr__(self, "vertices", vertices)
        if self.radius is None and self.shape != "square" and self._shape_well_formed():
            object.__setattr__(self, "radius", bounding_half_size(self.outline))

    def _shape_well_formed(self) -> bool:
        if self.vertices is not None:
            return isinstance(self.vertices, tuple) and all(isinstance(v, tuple) for v in self.vertices)
        return isinstance(self.half_extents, tuple) and _all_finite(self.half_extents)

    @property
    def shape(self) -> str:
        """``"polygon"`` with ``vertices``, ``"rectangle"`` with ``half_extents``, else ``"square"`` (of ``radius``)."""
        if self.vertices is not None:
            return "polygon"
        if self.half_extents is not None:
            return "rectangle"
        return "square"

    @property
    def extents(self) -> tuple[float, float]:
        """Half-extents ``(hx, hy)`` of the axis-aligned box centred on the position that holds the shape.

        ``(radius, radius)`` for a square, ``half_extents`` for a rectangle,
        the largest ``|x|`` and ``|y|`` of the vertices for a polygon.
        """
        if self.vertices is not None:
            return (max(abs(v[0]) for v in self.vertices), max(abs(v[1]) for v in self.vertices))
        if self.half_extents is not None:
            return (float(self.half_extents[0]), float(self.half_extents[1]))
        return (float(self.radius), float(self.radius))  # type: ignore[arg-type]

    @property
    def outline(self) -> tuple[tuple[float, float], ...]:
        """The shape's vertex offsets from the position, counter-clockwise (four corners for a square or rectangle)."""
        if self.vertices is not None:
            return tuple(self.vertices)
        return rectangle_outline(*self.extents)

    @property
    def start_state(self) -> tuple[float, float, float]:
        """The obstacle's state (x, y, theta) at step 1."""
        return (self.position[0], self.position[1], self.theta)

    def velocity_bound(self, axis: str) -> Interval:
        """Bounds on the obstacle's velocity component ``axis`` (s_bounds over s_max)."""
        return tuple(self.s_bounds.get(axis, (-self.s_max, self.s_max)))  # type: ignore[return-value]

    @property
    def is_fixed(self) -> bool:
        """True when no velocity component may be non-zero."""
        return all(self.velocity_bound(a) == (0.0, 0.0) for a in ("x", "y"))


@dataclass(frozen=True)
class Scene:
    """A whole MOD problem instance: ``horizon`` states of ``tau`` seconds each."""

    name: str
    horizon: int
    tau: float
    robot: RobotSpec
    obstacles: tuple[ObstacleSpec, ...] = ()
    weights: Weights = field(default_factory=Weights)
    source: str | None = field(default=None, compare=False)
    obstacle_contacts: bool = False
    continuous_safety: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        validate_scene(self)

    @property
    def obstacle_names(self) -> list[str]:
        """Obstacle names in scene order."""
        return [o.name for o in self.obstacles]

    def replace(self, **changes: Any) -> "Scene":
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)

    def separation(self, obstacle: ObstacleSpec) -> float:
        """Required square separation ``r_robot + r_i`` for one obstacle (of its bounding square, for a shape)."""
        return self.robot.radius + obstacle.radius  # type: ignore[operator]  # validated: every obstacle has one

    def separation_sides(self, obstacle: ObstacleSpec) -> tuple["np.ndarray", "np.ndarray"]:
        """The sides ``n_j . (p - o) >= c_j`` keeping the robot's square clear of ``obstacle`` (one per edge of the sum).

        A square or rectangle gives the four axis sides (right of, left of,
        above, below) with ``c = r_robot + hx`` or ``r_robot + hy``; a polygon
        one side per edge of its Minkowski sum with the robot's square.
        """
        r = self.robot.radius
        if obstacle.shape == "polygon":
            return separation_sides((r, r), second_outline=obstacle.outline)
        return separation_sides((r, r), obstacle.extents)

    def contact_pairs(self) -> list[tuple[int, int]]:
        """Obstacle pairs ``(a, b)`` kept apart when ``obstacle_contacts`` is on, ``a`` never a polygon.

        Every pair but those of one rigid ``group`` and those of two fixed
        obstacles (which cannot move); empty with the key off.
        """
        if not self.obstacle_contacts:
            return []
        pairs = []
        for b, second in enumerate(self.obstacles):
            for a in range(b):
                first = self.obstacles[a]
                if first.group is not None and first.group == second.group:
                    continue
                if first.is_fixed and second.is_fixed:
                    continue
                pairs.append((b, a) if first.shape == "polygon" else (a, b))
        return pairs

    def contact_sides(self, a: int, b: int) -> tuple["np.ndarray", "np.ndarray"]:
        """The sides ``n_j . (o_a - o_b) >= c_j`` keeping obstacle ``a`` (not a polygon) clear of obstacle ``b``."""
        first, second = self.obstacles[a], self.obstacles[b]
        if second.shape == "polygon":
            return separation_sides(first.extents, second_outline=second.outline)
        return separation_sides(first.extents, second.extents)


def _fail(scene: Scene, key: str, message: str) -> NoReturn:
    raise SceneError(message, source=scene.source, key=key)


def is_finite_number(value: int | float) -> bool:
    """``math.isfinite`` that calls an int too large for a float not finite (instead of raising)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _check_finite(scene: Scene, key: str, value: object) -> None:
    """One finite number (a sequence of them is checked by :func:`_check_finite_all`)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(scene, key, f"must be a number, got {value!r}")
    if not is_finite_number(value):  # type: ignore[arg-type]
        _fail(scene, key, f"must be finite, got {value!r}")


def _check_finite_all(scene: Scene, key: str, values: Iterable[object]) -> None:
    for v in values:
        _check_finite(scene, key, v)


def _all_finite(values: Iterable[object]) -> bool:
    """True when every value is a finite real number (not a bool)."""
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and is_finite_number(v) for v in values)


def _check_nonnegative(scene: Scene, key: str, value: float) -> None:
    _check_finite(scene, key, value)
    if value < 0:
        _fail(scene, key, f"must be >= 0, got {value!r}")


def _is_sequence(value: object, length: int | None = None) -> bool:
    """True for a sized sequence (tuple, list, 1-d array), not a string or table, of ``length`` items."""
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__getitem__"):
        return False
    try:
        size = len(value)  # type: ignore[arg-type]
    except TypeError:
        return False
    return length is None or size == length


def _check_interval(scene: Scene, key: str, interval: Interval) -> None:
    if not _is_sequence(interval, 2):
        _fail(scene, key, f"must be [low, high], got {interval!r}")
    _check_finite_all(scene, key, interval)
    if interval[0] > interval[1]:
        _fail(scene, key, f"low {interval[0]!r} is above high {interval[1]!r}")


def _check_point(scene: Scene, key: str, point: tuple[float, ...]) -> None:
    if not _is_sequence(point, 2):
        _fail(scene, key, f"must be [x, y], got {point!r}")
    _check_finite_all(scene, key, point)


def _check_box(scene: Scene, key: str, box: Mapping[str, Interval], allowed: tuple[str, ...]) -> None:
    if not isinstance(box, Mapping):
        _fail(scene, key, f"must be a table of axis -> [low, high], got {box!r}")
    for axis, interval in box.items():
        if axis not in allowed:
            _fail(scene, f"{key}.{axis}", f"unknown axis; expected one of {', '.join(allowed)}")
        _check_interval(scene, f"{key}.{axis}", interval)


def _inside(box: Mapping[str, Interval], point: Mapping[str, float]) -> str | None:
    """The first axis on which ``point`` lies outside ``box``, or None."""
    for axis, (low, high) in box.items():
        if axis in point and not (low - SCENE_TOLERANCE <= point[axis] <= high + SCENE_TOLERANCE):
            return axis
    return None


def validate_scene(scene: Scene) -> None:
    """Refuse a scene that breaks any rule of the spec, naming the key at fault."""
    check_scene_limits(scene)  # sizes and magnitudes first (modcore.input_limits): nothing below can overflow
    if not isinstance(scene.name, str):
        _fail(scene, "name", f"must be a string, got {scene.name!r}")
    if isinstance(scene.horizon, bool) or not isinstance(scene.horizon, int):
        _fail(scene, "horizon", f"must be an integer, got {scene.horizon!r}")
    if scene.horizon < 2:
        _fail(scene, "horizon", f"must be >= 2 (number of states), got {scene.horizon}")
    _check_finite(scene, "tau", scene.tau)
    if scene.tau <= 0:
        _fail(scene, "tau", f"must be > 0, got {scene.tau!r}")
    for wname in ("alpha_r", "alpha_o", "alpha_re"):
        _check_nonnegative(scene, f"weights.{wname}", getattr(scene.weights, wname))
    _validate_robot(scene)
    for key in ("obstacle_contacts", "continuous_safety"):
        if not isinstance(getattr(scene, key), bool):
            _fail(scene, key, f"must be true or false, got {getattr(scene, key)!r}")
    seen: dict[str, int] = {}
    for index, obstacle in enumerate(scene.obstacles):
        _validate_obstacle(scene, index, obstacle, seen)
    _validate_contacts(scene)


def _validate_contacts(scene: Scene) -> None:
    """Refuse obstacles that already overlap at the start when contacts are on (not of one group, not both fixed)."""
    for a, b in scene.contact_pairs():
        first, second = scene.obstacles[a], scene.obstacles[b]
        normals, offsets = scene.contact_sides(a, b)
        offset = (first.position[0] - second.position[0], first.position[1] - second.position[1])
        depth = inside_depth(offset, normals, offsets)
        if depth > SCENE_TOLERANCE:
            _fail(
                scene,
                "obstacle_contacts",
                f"obstacles {first.name!r} and {second.name!r} overlap at the start (by {depth:g}); "
                "move them apart or give them one group to move as one rigid body",
            )


def _validate_robot(scene: Scene) -> None:
    robot = scene.robot
    if not isinstance(robot.model, str) or not robot.model:
        _fail(scene, "robot.model", f"must be a model name, got {robot.model!r}")
    _check_nonnegative(scene, "robot.radius", robot.radius)
    _check_point(scene, "robot.start", robot.start)
    _check_point(scene, "robot.goal", robot.goal)
    _check_nonnegative(scene, "robot.u_max", robot.u_max)
    if robot.v_max is not None:
        _check_nonnegative(scene, "robot.v_max", robot.v_max)
    if robot.start_state is not None:
        if not _is_sequence(robot.start_state):
            _fail(scene, "robot.start_state", f"must be a sequence of numbers, got {robot.start_state!r}")
        _check_finite_all(scene, "robot.start_state", robot.start_state)
        if tuple(robot.start_state[:2]) != tuple(robot.start):
            _fail(scene, "robot.start_state", "its position must equal robot.start")
    if robot.bounds is not None:
        _check_box(scene, "robot.bounds", robot.bounds, ("x", "y"))
        axis = _inside(robot.bounds, {"x": robot.start[0], "y": robot.start[1]})
        if axis is not None:
            _fail(scene, "robot.start", f"lies outside robot.bounds.{axis} {list(robot.bounds[axis])}")


def _validate_obstacle(scene: Scene, index: int, obstacle: ObstacleSpec, seen: dict[str, int]) -> None:
    key = f"obstacles[{index}]"
    if not isinstance(obstacle.name, str) or not obstacle.name:
        _fail(scene, f"{key}.name", f"must be a non-empty string, got {obstacle.name!r}")
    key = f"obstacles[{index}] ({obstacle.name})"
    if obstacle.name in seen:
        _fail(scene, f"{key}.name", f"duplicate name; obstacles[{seen[obstacle.name]}] is also {obstacle.name!r}")
    seen[obstacle.name] = index
    _check_point(scene, f"{key}.position", obstacle.position)
    _check_finite(scene, f"{key}.theta", obstacle.theta)
    _validate_shape(scene, key, obstacle)
    _check_nonnegative(scene, f"{key}.s_max", obstacle.s_max)
    _check_nonnegative(scene, f"{key}.weight", obstacle.weight)
    _check_box(scene, f"{key}.s_bounds", obstacle.s_bounds, AXES)
    _check_box(scene, f"{key}.bounds", obstacle.bounds, AXES)
    for axis, (low, high) in obstacle.s_bounds.items():
        if low > 0 or high < 0:
            _fail(scene, f"{key}.s_bounds.{axis}", f"must contain 0 (standing still), got {[low, high]}")
    state = dict(zip(AXES, obstacle.start_state))
    outside = _inside(obstacle.bounds, state)
    if outside is not None:
        _fail(scene, f"{key}.position", f"lies outside its bounds.{outside} {list(obstacle.bounds[outside])}")
    if obstacle.group is not None and (not isinstance(obstacle.group, str) or not obstacle.group):
        _fail(scene, f"{key}.group", f"must be a non-empty string, got {obstacle.group!r}")
    if obstacle.shape == "polygon" and not obstacle.is_fixed:
        _fail(scene, f"{key}.vertices", "a polygon must be fixed (s_max = 0, or s_bounds x and y = [0, 0])")
    if obstacle.shape == "square":
        gap = max(abs(scene.robot.start[0] - obstacle.position[0]), abs(scene.robot.start[1] - obstacle.position[1]))
        needed = scene.separation(obstacle)
        if gap < needed - SCENE_TOLERANCE:
            _fail(
                scene,
                "robot.start",
                f"lies inside obstacle {obstacle.name!r}'s square (distance {gap:g} < r_robot + r_i = {needed:g})",
            )
        return
    normals, offsets = scene.separation_sides(obstacle)
    offset = (scene.robot.start[0] - obstacle.position[0], scene.robot.start[1] - obstacle.position[1])
    depth = inside_depth(offset, normals, offsets)
    if depth > SCENE_TOLERANCE:
        _fail(scene, "robot.start", f"lies inside obstacle {obstacle.name!r}'s {obstacle.shape} (by {depth:g})")


def _validate_shape(scene: Scene, key: str, obstacle: ObstacleSpec) -> None:
    """The shape keys: one of radius / half_extents / vertices, well formed; radius the bounding half-size of a shape."""
    if obstacle.half_extents is not None and obstacle.vertices is not None:
        _fail(scene, f"{key}.vertices", "give half_extents (a rectangle) or vertices (a polygon), not both")
    if obstacle.half_extents is not None:
        if not _is_sequence(obstacle.half_extents, 2):
            _fail(scene, f"{key}.half_extents", f"must be [hx, hy], got {obstacle.half_extents!r}")
        for value in obstacle.half_extents:
            _check_nonnegative(scene, f"{key}.half_extents", value)
    if obstacle.vertices is not None:
        if not _is_sequence(obstacle.vertices) or len(obstacle.vertices) < 3:
            _fail(scene, f"{key}.vertices", f"must be at least 3 points [[x, y], ...], got {obstacle.vertices!r}")
        for vertex in obstacle.vertices:
            _check_point(scene, f"{key}.vertices", vertex)
        if abs(signed_area(obstacle.vertices)) <= AREA_TOLERANCE or not is_strictly_convex(obstacle.vertices):
            _fail(scene, f"{key}.vertices", "must be a convex polygon with no repeated, collinear or crossing "
                                            f"vertices, got {[list(v) for v in obstacle.vertices]}")
    if obstacle.radius is None:
        _fail(scene, f"{key}.radius", "missing: give radius (a square), half_extents or vertices")
    _check_nonnegative(scene, f"{key}.radius", obstacle.radius)
    if obstacle.shape != "square":
        bound = bounding_half_size(obstacle.outline)
        if abs(obstacle.radius - bound) > 1e-9 * max(1.0, bound):
            _fail(scene, f"{key}.radius", f"of a {obstacle.shape} is its bounding square's half-size {bound:g}, "
                                          f"got {obstacle.radius!r}; leave it out (None) to have it derived")
