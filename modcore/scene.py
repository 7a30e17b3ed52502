"""The MOD scene: robot, movable obstacles, horizon and weights (spec section 2).

A :class:`Scene` is plain data, validated when it is built, so a scene made in
Python is held to the same rules as one loaded from TOML.  Every fault raises a
:class:`~modcore.errors.SceneError` that names the key and what is wrong.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping

from modcore.errors import SceneError

AXES = ("x", "y", "theta")
"""Names of the obstacle state components (eq. obs_dyn)."""

Interval = tuple[float, float]

SCENE_TOLERANCE = 1e-5
"""Slack allowed when checking a start against bounds and obstacles (solver tolerance)."""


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
    radius: float
    s_max: float
    s_bounds: Mapping[str, Interval] = field(default_factory=dict)
    bounds: Mapping[str, Interval] = field(default_factory=dict)
    weight: float = 1.0
    theta: float = 0.0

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

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        validate_scene(self)

    @property
    def obstacle_names(self) -> list[str]:
        """Obstacle names in scene order."""
        return [o.name for o in self.obstacles]

    def replace(self, **changes: object) -> "Scene":
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)

    def separation(self, obstacle: ObstacleSpec) -> float:
        """Required square separation ``r_robot + r_i`` for one obstacle."""
        return self.robot.radius + obstacle.radius


def _fail(scene: Scene, key: str, message: str) -> None:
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
    seen: dict[str, int] = {}
    for index, obstacle in enumerate(scene.obstacles):
        _validate_obstacle(scene, index, obstacle, seen)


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
    _check_nonnegative(scene, f"{key}.radius", obstacle.radius)
    _check_nonnegative(scene, f"{key}.s_max", obstacle.s_max)
    _check_nonnegative(scene, f"{key}.weight", obstacle.weight)
    _check_box(scene, f"{key}.s_bounds", obstacle.s_bounds, AXES)
    _check_box(scene, f"{key}.bounds", obstacle.bounds, AXES)
    for axis, (low, high) in obstacle.s_bounds.items():
        if low > 0 or high < 0:
            _fail(scene, f"{key}.s_bounds.{axis}", f"must contain 0 (standing still), got {[low, high]}")
    state = dict(zip(AXES, obstacle.start_state))
    axis = _inside(obstacle.bounds, state)
    if axis is not None:
        _fail(scene, f"{key}.position", f"lies outside its bounds.{axis} {list(obstacle.bounds[axis])}")
    gap = max(abs(scene.robot.start[0] - obstacle.position[0]), abs(scene.robot.start[1] - obstacle.position[1]))
    needed = scene.separation(obstacle)
    if gap < needed - SCENE_TOLERANCE:
        _fail(
            scene,
            "robot.start",
            f"lies inside obstacle {obstacle.name!r}'s square (distance {gap:g} < r_robot + r_i = {needed:g})",
        )
