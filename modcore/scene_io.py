"""Reading scene TOML files (spec section 2) into :class:`~modcore.scene.Scene`.

Types, missing keys and unknown keys are checked here; value rules (signs,
bounds, the start outside every obstacle) are checked by the Scene itself.
Every fault is one :class:`~modcore.errors.SceneError` naming file and key.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Collection, Mapping, overload

from modcore.errors import SceneError
from modcore.input_limits import check_data_nesting, check_toml_nesting, clip, read_limited_text
from modcore.scene import AXES, ObstacleSpec, RobotSpec, Scene, Weights, is_finite_number

_TOP_KEYS = {"name", "horizon", "tau", "weights", "robot", "obstacles", "description", "obstacle_contacts",
             "continuous_safety"}
_WEIGHT_KEYS = {"alpha_r", "alpha_o", "alpha_re"}
_ROBOT_KEYS = {"model", "radius", "start", "goal", "u_max", "v_max", "bounds", "start_state"}
_OBSTACLE_KEYS = {"name", "position", "radius", "s_max", "s_bounds", "bounds", "weight", "theta", "half_extents",
                  "vertices", "group"}

_MISSING = object()


class _Reader:
    """Typed access to one TOML table, raising SceneError with the key path."""

    def __init__(self, source: str, table: Mapping[str, Any], prefix: str, allowed: set[str]) -> None:
        self.source = source
        self.table = table
        self.prefix = prefix
        for key in table:
            if key not in allowed:
                raise SceneError(
                    f"unknown key; expected one of {', '.join(sorted(allowed))}", source=source, key=self._key(key)
                )

    def _key(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def fail(self, key: str, message: str) -> SceneError:
        return SceneError(message, source=self.source, key=self._key(key))

    def get(self, key: str, default: Any = _MISSING) -> Any:
        if key in self.table:
            return self.table[key]
        if default is _MISSING:
            raise self.fail(key, "missing required key")
        return default

    @overload
    def number(self, key: str, default: float = ...) -> float: ...
    @overload
    def number(self, key: str, default: None) -> float | None: ...

    def number(self, key: str, default: Any = _MISSING) -> float | None:
        value = self.get(key, default)
        if value is None:
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {type(value).__name__} {clip(value)}")
        if not is_finite_number(value):
            raise self.fail(key, f"must be finite, got {clip(value)}")
        return float(value)

    def integer(self, key: str) -> int:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {type(value).__name__} {clip(value)}")
        return value

    def string(self, key: str, default: Any = _MISSING) -> str:
        value = self.get(key, default)
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {type(value).__name__} {clip(value)}")
        return value

    def vector(self, key: str, length: int | None = 2, default: Any = _MISSING) -> tuple[float, ...] | None:
        value = self.get(key, default)
        if value is None:
            return None
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of numbers, got {type(value).__name__} {clip(value)}")
        if length is not None and len(value) != length:
            raise self.fail(key, f"must have {length} numbers, got {len(value)}")
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise self.fail(key, f"must hold numbers only, got {clip(item)}")
            if not is_finite_number(item):
                raise self.fail(key, f"must be finite, got {clip(item)}")
        return tuple(float(v) for v in value)

    def boolean(self, key: str, default: Any = _MISSING) -> bool:
        value = self.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(key, f"must be true or false, got {type(value).__name__} {clip(value)}")
        return value

    def points(self, key: str) -> tuple[tuple[float, ...], ...] | None:
        """An optional array of [x, y] points (polygon vertices)."""
        value = self.get(key, None)
        if value is None:
            return None
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of [x, y] points, got {type(value).__name__} {clip(value)}")
        points = []
        for index, item in enumerate(value):
            label = f"{key}[{index}]"
            points.append(_Reader(self.source, {label: item}, self.prefix, {label}).vector(label))
        return tuple(points)  # type: ignore[arg-type]

    def shape_radius(self) -> float | None:
        """``radius``: required for a square; left out for a rectangle or polygon (it is then derived)."""
        shaped = [k for k in ("half_extents", "vertices") if k in self.table]
        if not shaped:
            return self.number("radius")
        if "radius" in self.table:
            raise self.fail("radius", f"give radius (a square) or {shaped[0]}, not both")
        return None

    def table_of(self, key: str, allowed: set[str]) -> "_Reader":
        value = self.get(key, {})
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {type(value).__name__} {clip(value)}")
        return _Reader(self.source, value, self._key(key), allowed)

    def box(self, key: str, axes: Collection[str]) -> dict[str, tuple[float, float]]:
        reader = self.table_of(key, set(axes))
        return {axis: reader.vector(axis, 2) for axis in reader.table}  # type: ignore[misc]


def scene_from_dict(data: Mapping[str, Any], source: str = "<scene>", known_models: Collection[str] | None = None) -> Scene:
    """Build a Scene from parsed TOML data; ``source`` names it in messages."""
    if not isinstance(data, Mapping):
        raise SceneError(f"must be a table of scene keys, got {type(data).__name__}", source=source)
    check_data_nesting(data, lambda key, reason: SceneError(reason, source=source, key=key or None))
    top = _Reader(source, data, "", _TOP_KEYS)
    if "description" in data:
        top.string("description")  # free text: a table or array there is refused, not ignored
    weights_reader = top.table_of("weights", _WEIGHT_KEYS)
    defaults = Weights()
    weights = Weights(**{k: weights_reader.number(k, getattr(defaults, k)) for k in sorted(_WEIGHT_KEYS)})

    if "robot" not in data:
        raise top.fail("robot", "missing required table [robot]")
    robot_reader = top.table_of("robot", _ROBOT_KEYS)
    model = robot_reader.string("model")
    if known_models is not None and model not in known_models:
        raise robot_reader.fail(
            "model", f"unknown model {clip(model)}; installed: {', '.join(sorted(known_models)) or 'none'}"
        )
    robot = RobotSpec(
        model=model,
        radius=robot_reader.number("radius"),
        start=robot_reader.vector("start"),  # type: ignore[arg-type]
        goal=robot_reader.vector("goal"),  # type: ignore[arg-type]
        u_max=robot_reader.number("u_max"),
        v_max=robot_reader.number("v_max", None),
        bounds=robot_reader.box("bounds", ("x", "y")) if "bounds" in robot_reader.table else None,
        start_state=robot_reader.vector("start_state", None, None),
    )

    raw_obstacles = top.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise top.fail("obstacles", "must be an array of tables ([[obstacles]])")
    obstacles = []
    for index, raw in enumerate(raw_obstacles):
        if not isinstance(raw, dict):
            raise top.fail(f"obstacles[{index}]", "must be a table ([[obstacles]])")
        label = f"obstacles[{index}]"
        if isinstance(raw.get("name"), str):
            label += f" ({raw['name']})"
        reader = _Reader(source, raw, label, _OBSTACLE_KEYS)
        obstacles.append(
            ObstacleSpec(
                name=reader.string("name"),
                position=reader.vector("position"),  # type: ignore[arg-type]
                radius=reader.shape_radius(),
                s_max=reader.number("s_max"),
                s_bounds=reader.box("s_bounds", AXES),
                bounds=reader.box("bounds", AXES),
                weight=reader.number("weight", 1.0),
                theta=reader.number("theta", 0.0),
                half_extents=reader.vector("half_extents", 2, None),  # type: ignore[arg-type]
                vertices=reader.points("vertices"),  # type: ignore[arg-type]
                group=reader.string("group", None) if "group" in reader.table else None,
            )
        )
    return Scene(
        name=top.string("name"),
        horizon=top.integer("horizon"),
        tau=top.number("tau"),
        weights=weights,
        robot=robot,
        obstacles=tuple(obstacles),
        source=source,
        obstacle_contacts=top.boolean("obstacle_contacts", False),
        continuous_safety=top.boolean("continuous_safety", False),
    )


def load_scene(path: str | Path, known_models: Collection[str] | None = None) -> Scene:
    """Load and validate a scene TOML file.

    ``known_models`` are the robot model names to accept (the installed
    dynamics plugins); ``None`` skips that check.
    """
    source = str(path)

    def refuse(reason: str) -> SceneError:
        return SceneError(reason, source=source)

    text = read_limited_text(path, refuse)  # a directory, device, FIFO or huge file is refused unread
    check_toml_nesting(text, refuse)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"not valid TOML: {exc}", source=source) from None
    except RecursionError:
        raise SceneError("not valid TOML: nested too deep", source=source) from None
    return scene_from_dict(data, source=source, known_models=known_models)
