"""Every limit on input, in one place: file size and kind, nesting, lengths, magnitudes and model size.

A scene or config is refused here, before anything is allocated, when it is
larger, deeper or bigger in magnitude than any real scene: a number whose
square or product could overflow, whose big-M would be huge or which a
solver would read as infinite (SCIP takes 1e20 as infinity and stops with
"error in input data" beyond), a model whose estimated size would not fit
in memory.  Every refusal is one line naming the file and the key; a value
is never echoed whole (:func:`clip`).  The figures are documented in
``docs/scene-format.md`` ("Limits").

Public names: the limits (``MAX_*``, ``*_LIMIT``, :data:`TAU_RANGE`), :func:`clip`,
:func:`read_limited_text`, :func:`check_toml_nesting`, :func:`check_data_nesting`,
:func:`check_scene_limits`, :class:`ModelSizeEstimate`, :func:`estimate_model_size`,
:func:`check_model_size`, :func:`estimated_build_seconds`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import reprlib
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from modcore.errors import SceneError

__all__ = [
    "COORDINATE_LIMIT",
    "DEFAULT_MAX_MODEL_SIZE",
    "MAX_ARRAY_LENGTH",
    "MAX_CONTACT_PAIRS",
    "MAX_FILE_BYTES",
    "MAX_HORIZON",
    "MAX_NAME_LENGTH",
    "MAX_NESTING",
    "OBJECTIVE_LIMIT",
    "REACH_LIMIT",
    "SPEED_LIMIT",
    "TAU_RANGE",
    "WEIGHT_LIMIT",
    "ModelSizeEstimate",
    "check_data_nesting",
    "check_model_size",
    "check_scene_limits",
    "check_toml_nesting",
    "clip",
    "estimate_model_size",
    "estimated_build_seconds",
    "read_limited_text",
]

MAX_FILE_BYTES = 4 * 1024 * 1024
"""A scene or config file larger than this (4 MiB) is refused unread; the bundled scenes are below 14 kB."""

MAX_NESTING = 16
"""Arrays and tables within one another, at most this deep (a scene needs 3: obstacles, bounds, interval)."""

MAX_ARRAY_LENGTH = 100_000
"""Items of one array (the obstacles included; the model-size limit usually binds first)."""

MAX_NAME_LENGTH = 1_000
"""Characters of a name (scene, obstacle, model); ``description`` may be as long as the file."""

COORDINATE_LIMIT = 1e6
"""``|value| <= 1e6`` (metres, radians) for positions, goals, bounds, radii, angles and any other length."""

SPEED_LIMIT = 1e4
"""``|value| <= 1e4`` for ``u_max``, ``v_max``, ``s_max`` and ``s_bounds`` (m/s, or m/s^2 for accelerations)."""

WEIGHT_LIMIT = 1e6
"""``alpha_r``, ``alpha_o``, ``alpha_re`` and each obstacle's ``weight`` at most 1e6 (the paper's largest is 100)."""

TAU_RANGE = (1e-6, 1e4)
"""``tau`` in [1e-6, 1e4] seconds."""

MAX_HORIZON = 1_000_000
"""``horizon`` at most 10^6 states (the model-size limit, 300,000 variables by default, binds well before)."""

REACH_LIMIT = 1e7
"""How far the robot or an obstacle can travel over the horizon (``(T-1) tau speed``), at most 1e7 m."""

OBJECTIVE_LIMIT = 1e16
"""The largest objective term the weights can make (``alpha_r alpha_re extent^2``, ...), at most 1e16
(four orders below SCIP's infinity, 1e20)."""

MAX_CONTACT_PAIRS = 100_000
"""With ``obstacle_contacts`` every pair of obstacles is checked at the start: at most 100,000 pairs (447 obstacles)."""

DEFAULT_MAX_MODEL_SIZE = 300_000
"""The default limit on a model's estimated variables (ROBOT-74 has 37,222; SCIP took ~0.8 GB for 118,000)."""

_SPEED_KEYS = frozenset({"u_max", "v_max", "s_max", "s_bounds"})
_WEIGHT_KEYS = frozenset({"weight"})
_UNCHECKED_KEYS = frozenset({"description"})

_CLIP = reprlib.Repr()
_CLIP.maxlevel, _CLIP.maxstring, _CLIP.maxother, _CLIP.maxlong = 3, 40, 40, 24
_CLIP.maxlist = _CLIP.maxtuple = _CLIP.maxdict = _CLIP.maxset = 4


def clip(value: Any) -> str:
    """A short repr of ``value`` for a message: strings, arrays, tables and big ints cut (never echoed whole)."""
    try:
        text = _CLIP.repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails is named by its type
        text = f"<{type(value).__name__}>"
    if len(text) > 80:
        text = text[:60] + "..."
    if isinstance(value, (str, list, tuple, dict)) and len(value) > 40:
        text += f" ({len(value):,} {'characters' if isinstance(value, str) else 'items'})"
    return text


# ---- files ------------------------------------------------------------------------------
def read_limited_text(path: str | Path, fail: Callable[[str], Exception], limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file no larger than ``limit``; anything else raises ``fail(reason)``.

    A directory, FIFO, device (``/dev/zero``) or socket is refused from
    ``os.stat`` before it is opened, a file above the limit from its size;
    at most ``limit + 1`` bytes are read, so a file that grows is refused too.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise fail("no such file") from None
    except (OSError, ValueError) as exc:
        raise fail(f"cannot read: {exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise fail("cannot read: a directory, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise fail(f"cannot read: not a regular file (a {_file_kind(info.st_mode)}); give a TOML file")
    if info.st_size > limit:
        raise fail(f"cannot read: file too large ({info.st_size:,} bytes; the limit is {limit:,})")
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as exc:
        raise fail(f"cannot read: {exc}") from None
    if len(data) > limit:
        raise fail(f"cannot read: file too large (more than {limit:,} bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f"cannot read: not UTF-8 text (byte {exc.start})") from None


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "FIFO"), (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"),
                       (stat.S_ISSOCK, "socket")):
        if test(mode):
            return name
    return "special file"


_TOML_TOKENS = re.compile(r'"""|\'\'\'|"|\'|#|[\[\]{}]')


def check_toml_nesting(text: str, fail: Callable[[str], Exception], limit: int = MAX_NESTING) -> None:
    """Refuse TOML text whose arrays and inline tables nest deeper than ``limit``, before it is parsed.

    A lexical scan (strings and comments skipped) that never undercounts:
    Python's parser recurses per level and fails with RecursionError near 1000.
    """
    depth, position, line = 0, 0, 1
    while True:
        match = _TOML_TOKENS.search(text, position)
        if match is None:
            return
        token = match.group()
        position = match.end()
        if token in "[{":
            depth += 1
            if depth > limit:
                line = text.count("\n", 0, match.start()) + 1
                raise fail(f"nesting deeper than {limit} arrays/tables (line {line})")
        elif token in "]}":
            depth = max(0, depth - 1)
        elif token == "#":
            end = text.find("\n", position)
            position = len(text) if end < 0 else end
        elif len(token) == 3:
            end = text.find(token, position)
            position = len(text) if end < 0 else end + 3
        elif token == "'":
            end = text.find("'", position)
            position = len(text) if end < 0 else end + 1
        else:  # a basic string: skip escaped characters
            while True:
                end = text.find('"', position)
                if end < 0:
                    position = len(text)
                    break
                backslashes = len(text[position:end]) - len(text[position:end].rstrip("\\"))
                position = end + 1
                if backslashes % 2 == 0:
                    break


def check_data_nesting(data: Any, fail: Callable[[str, str], Exception], limit: int = MAX_NESTING,
                       prefix: str = "") -> None:
    """Refuse nested tables/arrays deeper than ``limit`` or longer than :data:`MAX_ARRAY_LENGTH`.

    Iterative (no recursion), so a 100,000-deep structure built in Python is
    refused cleanly; ``fail(key, reason)`` makes the exception.
    """
    stack: list[tuple[Any, str, int]] = [(data, prefix, 0)]
    while stack:
        value, key, depth = stack.pop()
        if isinstance(value, Mapping):
            items = [(f"{key}.{k}" if key else str(k), v) for k, v in value.items()]
        elif isinstance(value, (list, tuple)):
            if len(value) > MAX_ARRAY_LENGTH:
                raise fail(key, f"array too long: {len(value):,} items, the limit is {MAX_ARRAY_LENGTH:,}")
            items = [(f"{key}[{i}]", v) for i, v in enumerate(value)]
        else:
            continue
        if depth >= limit:
            raise fail(key, f"nested deeper than {limit} arrays/tables")
        stack.extend((v, _short_key(k), depth + 1) for k, v in items if isinstance(v, (Mapping, list, tuple)))


def _short_key(key: str) -> str:
    return key if len(key) <= 120 else key[:60] + "..." + key[-40:]


# ---- magnitudes ---------------------------------------------------------------------------
def check_scene_limits(scene: Any) -> None:
    """Refuse a scene whose sizes or magnitudes exceed the stated limits, naming the key.

    Tolerant of types (the Scene's own checks name a wrong type): only a
    number beyond its limit, a name too long, a structure too deep or too
    long, and the derived reach and objective scale are refused here.  Every
    field of the robot and of each obstacle is walked, so a key added later
    (a length, by default) is held to :data:`COORDINATE_LIMIT` too.
    """

    def fail(key: str, message: str) -> SceneError:
        return SceneError(message, source=scene.source, key=key)

    horizon, tau = scene.horizon, scene.tau
    if isinstance(horizon, int) and horizon > MAX_HORIZON:
        raise fail("horizon", f"must be <= {MAX_HORIZON:,} states, got {clip(horizon)}")
    if _is_number(tau) and tau > 0 and not TAU_RANGE[0] <= tau <= TAU_RANGE[1]:
        raise fail("tau", f"must be in [{TAU_RANGE[0]:g}, {TAU_RANGE[1]:g}] seconds, got {clip(tau)}")
    _walk(scene.name, "name", COORDINATE_LIMIT, fail)
    for name in ("alpha_r", "alpha_o", "alpha_re"):
        _check_value(getattr(scene.weights, name, None), WEIGHT_LIMIT, f"weights.{name}", fail)
    _check_fields(scene.robot, "robot", fail)
    obstacles = scene.obstacles
    if not isinstance(obstacles, (list, tuple)):
        return
    if len(obstacles) > MAX_ARRAY_LENGTH:
        raise fail("obstacles", f"too many: {len(obstacles):,}, the limit is {MAX_ARRAY_LENGTH:,}")
    pairs = len(obstacles) * (len(obstacles) - 1) // 2
    if getattr(scene, "obstacle_contacts", False) is True and pairs > MAX_CONTACT_PAIRS:
        raise fail("obstacle_contacts", f"{len(obstacles):,} obstacles make {pairs:,} contact pairs, the limit is "
                                        f"{MAX_CONTACT_PAIRS:,}")
    for index, obstacle in enumerate(obstacles):
        obstacle_name = getattr(obstacle, "name", None)
        label = f"obstacles[{index}]" + (f" ({clip(obstacle_name)[1:-1]})" if isinstance(obstacle_name, str) else "")
        _check_fields(obstacle, label, fail)
    if isinstance(horizon, int) and horizon >= 2 and _is_number(tau) and tau > 0:
        _check_derived(scene, fail)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and _finite(value)


def _finite(value: int | float) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return True


def _check_value(value: Any, limit: float, key: str, fail: Callable[[str, str], SceneError]) -> None:
    if _is_number(value) and abs(value) > limit:
        raise fail(key, f"|value| must be <= {limit:g}, got {clip(value)}")


def _field_limit(name: str) -> float:
    if name in _SPEED_KEYS:
        return SPEED_LIMIT
    if name in _WEIGHT_KEYS:
        return WEIGHT_LIMIT
    return COORDINATE_LIMIT


def _check_fields(spec: Any, prefix: str, fail: Callable[[str, str], SceneError]) -> None:
    """Walk every field of a robot or obstacle spec: numbers within their limit, names and arrays short."""
    if not dataclasses.is_dataclass(spec):
        _walk(spec, prefix, COORDINATE_LIMIT, fail)
        return
    # radius last: a shape's radius is derived from its half_extents or vertices, which the user wrote
    for item in sorted(dataclasses.fields(spec), key=lambda f: f.name == "radius"):
        if item.name not in _UNCHECKED_KEYS:
            _walk(getattr(spec, item.name, None), f"{prefix}.{item.name}", _field_limit(item.name), fail)


def _walk(value: Any, key: str, limit: float, fail: Callable[[str, str], SceneError]) -> None:
    """One value of any shape: strings short, arrays short and shallow, every number within ``limit``."""
    stack: list[tuple[Any, str, int]] = [(value, key, 0)]
    while stack:
        current, where, depth = stack.pop()
        if isinstance(current, str):
            if len(current) > MAX_NAME_LENGTH:
                raise fail(where, f"too long: {len(current):,} characters, the limit is {MAX_NAME_LENGTH:,}")
            continue
        if hasattr(current, "tolist") and not isinstance(current, (int, float)):
            current = current.tolist()
        if isinstance(current, Mapping):
            children = [(f"{where}.{_short_key(str(k))}", v) for k, v in current.items()]
        elif isinstance(current, (list, tuple)):
            if len(current) > MAX_ARRAY_LENGTH:
                raise fail(where, f"array too long: {len(current):,} items, the limit is {MAX_ARRAY_LENGTH:,}")
            children = [(where, v) for v in current]
        else:
            _check_value(current, limit, where, fail)
            continue
        if depth >= MAX_NESTING:
            raise fail(where, f"nested deeper than {MAX_NESTING} arrays/tables")
        stack.extend((v, k, depth + 1) for k, v in children)


def _number(value: Any, default: float = 0.0) -> float:
    return float(value) if _is_number(value) else default


def _largest(*values: Any) -> float:
    """The largest magnitude among numbers and (nested one level) sequences/tables of numbers."""
    best = 0.0
    for value in values:
        parts = value.values() if isinstance(value, Mapping) else [value]
        for part in parts:
            items = part if isinstance(part, (list, tuple)) else [part]
            best = max([best] + [abs(float(v)) for v in items if _is_number(v)])
    return best


def _check_derived(scene: Any, fail: Callable[[str, str], SceneError]) -> None:
    """The reach over the horizon and the largest objective term, each within its limit."""
    duration = (scene.horizon - 1) * float(scene.tau)
    robot = scene.robot
    u_max, v_max = _number(getattr(robot, "u_max", 0.0)), _number(getattr(robot, "v_max", None))
    if getattr(robot, "model", "") == "double_integrator":
        reach = max(0.5 * duration**2 * u_max, duration * v_max) if v_max else 0.5 * duration**2 * u_max
        law = "(T-1)^2 tau^2 u_max / 2"
    else:
        reach, law = duration * u_max, "(T-1) tau u_max"
    if reach > REACH_LIMIT:
        raise fail("horizon", f"the robot could travel {reach:.3g} m ({law}, from horizon, tau and robot.u_max); "
                              f"the limit is {REACH_LIMIT:g} m")
    extent = _largest(getattr(robot, "start", ()), getattr(robot, "goal", ()), getattr(robot, "bounds", None) or {})
    extent = max(extent, *(_largest(getattr(o, "position", ())) for o in scene.obstacles), 0.0) + reach
    weights = scene.weights
    alpha_r, alpha_o = _number(weights.alpha_r), _number(weights.alpha_o)
    goal_term = alpha_r * _number(weights.alpha_re) * extent**2
    if goal_term > OBJECTIVE_LIMIT:
        raise fail("weights.alpha_re", f"the goal term alpha_r alpha_re |p_T - goal|^2 could reach {goal_term:.3g} "
                                       f"(extent {extent:.3g} m); the limit is {OBJECTIVE_LIMIT:g}")
    path_term = alpha_r * reach * reach
    if path_term > OBJECTIVE_LIMIT:
        raise fail("weights.alpha_r", f"the path term could reach {path_term:.3g}; the limit is {OBJECTIVE_LIMIT:g}")
    for index, obstacle in enumerate(scene.obstacles):
        speed = max(_largest(getattr(obstacle, "s_max", 0.0)), _largest(getattr(obstacle, "s_bounds", None) or {}))
        travel = duration * speed
        key = f"obstacles[{index}]"
        if travel > REACH_LIMIT:
            raise fail(f"{key}.s_max", f"the obstacle could travel {travel:.3g} m ((T-1) tau s_max); "
                                       f"the limit is {REACH_LIMIT:g} m")
        term = alpha_o * _number(getattr(obstacle, "weight", 1.0), 1.0) * float(scene.tau) * speed**2 * scene.horizon
        if term > OBJECTIVE_LIMIT:
            raise fail(f"{key}.weight", f"its displacement cost alpha_o w tau s^2 T could reach {term:.3g}; "
                                        f"the limit is {OBJECTIVE_LIMIT:g}")


# ---- model size -----------------------------------------------------------------------------
@dataclass(frozen=True)
class ModelSizeEstimate:
    """A model's size estimated from the scene alone (no array allocated): an upper bound for the built-ins.

    Measured on ROBOT-74 the built-in encodings make 7.6-10.1 variables, 1.5-4
    binaries and 6-9.7 rows per (step, obstacle) pair, and CORRIDOR about 8.3
    robot variables per step; the estimate takes 11, 4 and 10 per pair, plus
    12 variables and 8 rows per step for the robot.
    """

    variables: int
    binaries: int
    rows: int
    key: str
    """The scene key that drives the size (``horizon`` or ``obstacles``)."""

    def describe(self) -> str:
        """``an estimated 1,234 variables (400 binaries, 1,000 rows)``."""
        return f"an estimated {self.variables:,} variables ({self.binaries:,} binaries, {self.rows:,} rows)"


def estimate_model_size(scene: Any) -> ModelSizeEstimate:
    """The model size of ``scene`` from its horizon and obstacle count, before anything is built.

    Parameters
    ----------
    scene
        A :class:`~modcore.scene.Scene`.

    Returns
    -------
    ModelSizeEstimate
        Variables, binaries and rows, and the key that drives them.
    """
    steps, count = int(scene.horizon), len(scene.obstacles)
    # A polygon's separation has up to (its edges + 4) sides, not 4: it counts as that many quarter pairs.
    sides = sum(len(v) + 4 if isinstance(v := getattr(o, "vertices", None), (list, tuple)) else 4
                for o in scene.obstacles)
    contacts = count * (count - 1) // 2 if getattr(scene, "obstacle_contacts", False) is True else 0
    pairs = steps * (-(-sides // 4) + contacts)
    key = "obstacles" if count > steps else "horizon"
    safety = 2 if getattr(scene, "continuous_safety", False) is True else 1  # rows between steps too
    return ModelSizeEstimate(variables=11 * pairs + 12 * steps, binaries=4 * safety * pairs,
                             rows=10 * safety * pairs + 8 * steps, key=key)


def check_model_size(scene: Any, limit: int | None) -> ModelSizeEstimate:
    """Refuse ``scene`` when its estimated variables exceed ``limit`` (None or 0: no limit).

    The message gives the estimate, the horizon and obstacle count, the key
    that drives it and how to lift the limit (``--max-model-size N``,
    ``--no-size-limit``, ``SolveConfig(max_model_size=0)``).
    """
    estimate = estimate_model_size(scene)
    if limit and estimate.variables > limit:
        raise SceneError(
            f"model too large: {estimate.describe()} from horizon {scene.horizon:,} x {len(scene.obstacles):,} "
            f"obstacles exceeds the limit of {limit:,} variables (max_model_size; lift it with "
            f"--max-model-size N or --no-size-limit if you have the memory)",
            source=scene.source, key=estimate.key)
    return estimate


BUILD_SECONDS_PER_STEP = 1e-5
"""The least time the model build takes per horizon step (measured ~55 us on a loaded machine)."""

BUILD_SECONDS_PER_VARIABLE = 5e-8
"""The least time per variable (measured ~2.3e-7 s on a loaded machine)."""


def estimated_build_seconds(scene: Any) -> float:
    """A lower bound on the seconds building ``scene``'s model takes (a model that cannot be built in the limit is refused)."""
    estimate = estimate_model_size(scene)
    return BUILD_SECONDS_PER_STEP * int(scene.horizon) + BUILD_SECONDS_PER_VARIABLE * estimate.variables
