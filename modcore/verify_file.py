"""A whole result file checked against its scene: nothing in it passes unread, nothing not understood passes.

Order of the checks, each failure one line naming the key.  A file that is
no result file raises :class:`~modcore.errors.ResultError` (the CLI's exit
2, "unreadable"); a well-formed file that is false for the scene gives a
failed :class:`~modcore.verify.Verification` (exit 1):

1. reading, within limits (:mod:`modcore.json_limits`): missing, not a
   regular file, too large, nested too deep, not JSON;
2. every number finite (``NaN``, ``Infinity``, ``1e400`` are not);
3. the status against the content: no arrays under ``infeasible``,
   ``no_solution`` or ``error``; arrays and costs under ``optimal`` and
   ``feasible``;
4. the JSON Schema (:mod:`modcore.result_schema`): required keys, types (no
   strings or bools where numbers belong), non-negative gap and times;
5. the scene's name (another scene's file is the wrong input, exit 2);
   then, false for this scene: ``tau``, ``robot_model``, the
   obstacle names, every array's shape, ``displacements`` equal to each
   obstacle's last state minus its first, ``slicing`` lengths adding up to
   ``T - 1``;
6. the keys by which a file explains itself, when present (older files
   lack them): ``columns`` equal to the robot model's state and control
   names and ``x, y, theta``; ``config`` naming the file's ``backend`` and
   ``encoding`` (or the file listing them in ``versions.plugins`` as used)
   and its ``slicing``; ``seed`` equal to ``config.seed``; ``bound_source``
   ``none`` exactly when ``mip_gap`` is null;
7. ``optimal`` with a gap above the requested one (the file's ``config`` or
   the caller's, else 0, plus :data:`OPTIMAL_GAP_SLACK`) is not optimal, and
   a ``best_bound`` above the objective is not a bound;
8. the solution itself, by :func:`modcore.verify.verify` (start, dynamics,
   bounds, separation, the costs recomputed and compared to
   :data:`FILE_COST_TOLERANCE`: the writer recomputes them from the same
   arrays, so a file's costs agree with the arrays to round-off).

Public API
----------
:func:`verify_file`, :func:`verify_data`, :data:`OPTIMAL_GAP_SLACK`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from modcore.dynamics import RobotDynamics
from modcore.errors import ResultError
from modcore.json_limits import read_json_file
from modcore.result import Result
from modcore.result_provenance import result_columns
from modcore.result_schema import schema_failures
from modcore.scene import Scene
from modcore.status import Status
from modcore.verify import DEFAULT_TOLERANCE, Verification, reference_dynamics, verify

__all__ = ["FILE_COST_TOLERANCE", "OPTIMAL_GAP_SLACK", "check_result_form", "verify_data", "verify_file"]

OPTIMAL_GAP_SLACK = 1e-4
"""How far above the requested gap an ``optimal`` result's gap may be (a solver's own optimality tolerance)."""

FILE_COST_TOLERANCE = 1e-9
"""Relative slack on a file's costs: the writer recomputes them from the same arrays, so they agree to round-off."""

SOLUTION_KEYS = ("robot", "controls", "obstacles", "displacements")
"""The keys that hold a solution: present exactly when the status is optimal or feasible."""


def verify_file(
    scene: Scene,
    path: str | Path,
    dynamics: RobotDynamics | None = None,
    requested_gap: float | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> Verification:
    """Read a result file within limits and check all of it against ``scene`` (see the module docstring).

    Parameters
    ----------
    scene
        The scene the file claims to solve.
    path
        The result file.
    dynamics
        The robot model, needed only for a model the spec does not define.
    requested_gap
        The relative gap the solve was asked for; None: the file's
        ``config.mip_gap`` if it has one, else 0.
    tolerance
        Absolute slack on residuals, bounds, separation and displacements.

    Returns
    -------
    Verification
        ``ok`` False with the failures for a false file.

    Raises
    ------
    ResultError
        The file cannot be read (missing, not a regular file, too large, too
        deeply nested, not JSON), is no result file (the schema, a non-finite
        number, arrays the status does not allow) or belongs to another scene.
    """
    data = read_json_file(path)
    return verify_data(scene, data, dynamics, requested_gap, tolerance, str(path))


def verify_data(
    scene: Scene,
    data: Any,
    dynamics: RobotDynamics | None = None,
    requested_gap: float | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    source: str = "<result>",
) -> Verification:
    """Check a parsed result file against ``scene``; :func:`verify_file` without the reading.

    Parameters
    ----------
    scene, dynamics, requested_gap, tolerance
        As for :func:`verify_file`.
    data
        The parsed JSON.
    source
        The file's name, for messages.

    Returns
    -------
    Verification
        ``ok`` False with the failures for a false file.

    Raises
    ------
    ResultError
        Data that is no result file (:func:`check_result_form`) or belongs to another scene.
    """
    check_result_form(data, source)
    if data["scene"] != scene.name:
        raise ResultError(f"{source}: belongs to scene {data['scene'][:60]!r}, not {scene.name!r}")
    dynamics = reference_dynamics(scene, dynamics)
    failures = _content_failures(scene, data, dynamics, requested_gap, tolerance)
    if failures:
        return Verification(ok=False, failures=failures, tolerance=tolerance)
    status = Status(data["status"])
    if not status.has_solution:
        return Verification(ok=True, tolerance=tolerance)
    result = Result(
        scene=data["scene"], status=status, backend=data["backend"], encoding=data["encoding"],
        slicing=data["slicing"], tau=data["tau"], solve_seconds=data["solve_seconds"],
        objective=data["objective"], J_r=data["J_r"], J_o=data["J_o"], mip_gap=data["mip_gap"],
        best_bound=data.get("best_bound"), robot_model=data.get("robot_model"),
        robot=np.asarray(data["robot"], float), controls=np.asarray(data["controls"], float),
        obstacles={name: np.asarray(data["obstacles"][name], float) for name in scene.obstacle_names},
    )
    return verify(scene, result, dynamics, tolerance=tolerance, cost_tolerance=FILE_COST_TOLERANCE)


def check_result_form(data: Any, source: str = "<result>") -> None:
    """Refuse data that is not a result file at all: not an object, a non-finite number, the schema broken.

    Parameters
    ----------
    data
        The parsed JSON.
    source
        The file's name, for the message.

    Raises
    ------
    ResultError
        One line: the file, the key and the fault (the CLI's exit 2).
    """
    if not isinstance(data, dict):
        raise ResultError(f"{source}: must hold a JSON object, got {_kind(data)}")
    bad = _first_non_finite(data, "")
    if bad:
        raise ResultError(f"{source}: {bad}: not a finite number")
    if "status" not in data:
        raise ResultError(f"{source}: status: missing required key")
    status = data["status"]
    if not isinstance(status, str) or status not in {s.value for s in Status}:
        raise ResultError(f"{source}: status: must be one of {', '.join(s.value for s in Status)}, "
                          f"got {str(status)[:40]!r}")
    if status in ("infeasible", "no_solution", "error"):
        present = [key for key in SOLUTION_KEYS if key in data]
        if present:
            raise ResultError(f"{source}: {present[0]}: present, but status {status!r} has no solution "
                              "(its arrays must be absent)")
    else:
        missing = [key for key in SOLUTION_KEYS if key not in data]
        if missing:
            raise ResultError(f"{source}: {missing[0]}: missing required key (status {status!r} carries a solution)")
    failures = schema_failures(data, limit=1)
    if failures:
        raise ResultError(f"{source}: {failures[0]}")


def _kind(value: Any) -> str:
    return {list: "an array", str: "a string", bool: "a bool", int: "a number", float: "a number",
            type(None): "null"}.get(type(value), type(value).__name__)


def _content_failures(
    scene: Scene, data: dict[str, Any], dynamics: RobotDynamics, requested_gap: float | None, tolerance: float
) -> list[str]:
    """What the scene and the request say is false in well-formed data: names, tau, shapes, gap, displacements."""
    if not math.isclose(data["tau"], scene.tau, rel_tol=1e-12):
        return [f"tau: {data['tau']!r} is not the scene's {scene.tau!r}"]
    if "robot_model" in data and data["robot_model"] != scene.robot.model:
        return [f"robot_model: {data['robot_model'][:60]!r} is not the scene's {scene.robot.model!r}"]
    failures = _gap_failures(data, requested_gap) + _description_failures(data, dynamics)
    if not Status(data["status"]).has_solution:
        return failures
    failures += _shape_failures(scene, data, dynamics)
    if failures:
        return failures
    failures += _slicing_failures(scene, data)
    failures += _displacement_failures(scene, data, tolerance)
    return failures


def _first_non_finite(value: Any, where: str) -> str | None:
    """The path of the first NaN or infinite number in ``value`` (depth is bounded by the reader)."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (where or "(the file)")
    if isinstance(value, dict):
        for key, item in value.items():
            found = _first_non_finite(item, f"{where}.{key}" if where else str(key))
            if found:
                return found
    elif isinstance(value, list):
        if value and all(type(item) is float for item in value):  # a row of numbers: test it at once
            row = np.asarray(value)
            if np.all(np.isfinite(row)):
                return None
            return f"{where}[{int(np.argmin(np.isfinite(row)))}]"
        for index, item in enumerate(value):
            found = _first_non_finite(item, f"{where}[{index}]")
            if found:
                return found
    return None


def _gap_failures(data: dict[str, Any], requested_gap: float | None) -> list[str]:
    """An ``optimal`` above the requested gap; a bound above the objective."""
    failures = []
    gap, objective, bound = data["mip_gap"], data["objective"], data.get("best_bound")
    if data["status"] == "optimal":
        wanted = requested_gap if requested_gap is not None else _configured_gap(data)
        if gap > wanted + OPTIMAL_GAP_SLACK:
            failures.append(f"mip_gap: {gap:.6g} is above the requested gap {wanted:g}, so status 'optimal' is false")
    if objective is not None and bound is not None and bound > objective + 1e-6 * max(1.0, abs(objective)):
        failures.append(f"best_bound: {bound:.8g} is above the objective {objective:.8g} (a lower bound cannot be)")
    return failures


def _description_failures(data: dict[str, Any], dynamics: RobotDynamics) -> list[str]:
    """The keys by which a file explains itself, when present: columns, config and seed, the gap's source."""
    failures = []
    columns = data.get("columns")
    if columns is not None:
        wanted = result_columns(dynamics.state_names, dynamics.control_names)
        for key, names in wanted.items():
            if key in columns and list(columns[key]) != names:
                failures.append(f"columns.{key}: {_short_list(columns[key])} are not the columns {names} "
                                f"(model {dynamics.name!r})")
    config = data.get("config")
    if config is not None:
        plugins = (data.get("versions") or {}).get("plugins") or {}
        for key in ("backend", "encoding"):  # another plugin only if the file lists it as used
            if key in config and data[key] != config[key] and f"{key}:{data[key]}" not in plugins:
                failures.append(f"config.{key}: {config[key][:60]!r}, but the file's {key} is {data[key][:60]!r} "
                                f"and versions.plugins lists no {key}:{data[key][:60]}")
        for key, field in (("slicing", "strategy"), ("slices", "m")):
            if key in config and config[key] != data["slicing"][field]:
                failures.append(f"config.{key}: {config[key]!r} is not slicing.{field} {data['slicing'][field]!r}")
        if "seed" in data and "seed" in config and data["seed"] != config["seed"]:
            failures.append(f"seed: {data['seed']!r} is not config.seed {config['seed']!r}")
    source = data.get("bound_source")
    if source is not None and (source == "none") != (data["mip_gap"] is None):
        failures.append(f"bound_source: {source!r} with mip_gap {data['mip_gap']!r} (a gap needs a bound, "
                        "and 'none' has no gap)")
    return failures


def _short_list(value: Any) -> str:
    text = repr(list(value))
    return text if len(text) <= 60 else text[:57] + "..."


def _configured_gap(data: dict[str, Any]) -> float:
    """The gap the file says was requested (``config.mip_gap`` at the top or under ``extra``), else 0."""
    for holder in (data.get("config"), (data.get("extra") or {}).get("config")):
        if isinstance(holder, dict):
            value = holder.get("mip_gap")
            if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0:
                return float(value)
    return 0.0


def _shape_failures(scene: Scene, data: dict[str, Any], dynamics: RobotDynamics) -> list[str]:
    """Obstacle names equal to the scene's, and every array of the shape the scene and model give."""
    T = scene.horizon
    names = set(scene.obstacle_names)
    for key in ("obstacles", "displacements"):
        given = set(data[key])
        if given != names:
            missing, unknown = sorted(names - given), sorted(given - names)
            return [f"{key}: names do not match the scene's (missing {_few(missing)}, unknown {_few(unknown)})"]
    arrays = [("robot", data["robot"], T, dynamics.state_dim), ("controls", data["controls"], T - 1, dynamics.control_dim)]
    arrays += [(f"obstacles.{n}", data["obstacles"][n], T, 3) for n in scene.obstacle_names]
    for label, rows, length, width in arrays:
        if len(rows) != length:
            return [f"{label}: must have {length} rows (T = {T}), got {len(rows)}"]
        widths = {len(row) for row in rows}
        if widths != {width}:
            got = ", ".join(str(w) for w in sorted(widths)[:3])
            return [f"{label}: every row must have {width} numbers (model {dynamics.name!r}), got rows of {got}"]
    return []


def _few(names: list[str]) -> str:
    shown = [n[:30] for n in names[:3]]
    return repr(shown)[:-1] + (f", ... {len(names) - 3} more]" if len(names) > 3 else "]")


def _slicing_failures(scene: Scene, data: dict[str, Any]) -> list[str]:
    """``slicing.lengths``, when given: ``m`` of them, adding up to the ``T - 1`` transitions."""
    slicing = data["slicing"]
    lengths = slicing.get("lengths")
    if lengths is None:
        return []
    if len(lengths) != slicing["m"] or sum(lengths) != scene.horizon - 1:
        return [f"slicing.lengths: {len(lengths)} slices of {sum(lengths)} transitions, not m = {slicing['m']} "
                f"of T - 1 = {scene.horizon - 1}"]
    return []


def _displacement_failures(scene: Scene, data: dict[str, Any], tolerance: float) -> list[str]:
    """Each ``displacements`` entry equal to the obstacle's state at step T minus its state at step 1."""
    for name in scene.obstacle_names:
        states = np.asarray(data["obstacles"][name], float)
        claimed = np.asarray(data["displacements"][name], float)
        actual = states[-1] - states[0]
        off = float(np.max(np.abs(claimed - actual)))
        if off > tolerance:
            return [f"displacements.{name}: {np.round(claimed, 6).tolist()} is not the obstacle's last state minus "
                    f"its first, {np.round(actual, 6).tolist()} (off by {off:.3g})"]
    return []
