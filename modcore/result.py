"""The result of a solve, and its JSON file (spec section 3).

Costs in a result are always recomputed from its arrays
(:func:`modcore.costs.compute_costs`), never copied from a solver.  Keys
beyond the spec's (``best_bound``, ``model``, ``verification``, ``slices``,
``columns``, ``versions``, ``config``, ``seed``, ``bound_source``,
``gap_meaning``, ...) are additions; the spec's keys keep their meaning.
Every key is described in the package's JSON Schema (``modcore schema
result``, :mod:`modcore.result_schema`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from modcore.status import Status
from modcore.costs import compute_costs
from modcore.dynamics import RobotDynamics
from modcore.errors import ResultError
from modcore.scene import Scene


@dataclass
class Result:
    """One solve's outcome; arrays are None when there is no solution."""

    scene: str
    status: Status
    backend: str
    encoding: str
    slicing: dict[str, Any]
    tau: float
    solve_seconds: float
    objective: float | None = None
    J_r: float | None = None
    J_o: float | None = None
    mip_gap: float | None = None
    best_bound: float | None = None
    robot: np.ndarray | None = None
    controls: np.ndarray | None = None
    obstacles: dict[str, np.ndarray] | None = None
    message: str = ""
    robot_model: str | None = None
    model: dict[str, Any] = field(default_factory=dict)
    verification: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    columns: dict[str, list[str]] | None = None
    """Column names of every array (:func:`modcore.result_provenance.result_columns`); None: not recorded."""
    versions: dict[str, Any] | None = None
    """modcore's, Python's and every used plugin's version (:func:`modcore.result_provenance.result_versions`)."""
    config: dict[str, Any] | None = None
    """The resolved config of the solve (:func:`modcore.result_provenance.config_record`)."""
    seed: int | None = None
    """The seed passed to the solver (None: the solver's own default)."""
    bound_source: str | None = None
    """Where ``best_bound`` comes from (:data:`modcore.result_provenance.BOUND_SOURCES`); None: not recorded."""
    gap_meaning: str | None = None
    """What ``mip_gap`` says, in words, given ``bound_source``."""

    @property
    def has_solution(self) -> bool:
        """True when the result carries a trajectory (optimal or feasible)."""
        return self.robot is not None

    @property
    def displacements(self) -> dict[str, np.ndarray]:
        """Each obstacle's total displacement ``o_T - o_1`` (x, y, theta)."""
        if self.obstacles is None:
            return {}
        return {name: states[-1] - states[0] for name, states in self.obstacles.items()}

    def moved_obstacles(self, threshold: float = 1e-3) -> list[str]:
        """Names of the obstacles displaced by more than ``threshold`` (x, y distance)."""
        return [n for n, d in self.displacements.items() if float(np.hypot(d[0], d[1])) > threshold]

    def obstacle_array(self, scene: Scene) -> np.ndarray:
        """Obstacle states as one array ``(n, T, 3)`` in the scene's obstacle order."""
        assert self.obstacles is not None
        if not scene.obstacles:
            return np.zeros((0, len(self.robot) if self.robot is not None else 0, 3))
        return np.stack([np.asarray(self.obstacles[name], float) for name in scene.obstacle_names])

    def recompute_costs(self, scene: Scene, dynamics: RobotDynamics) -> None:
        """Set ``objective``, ``J_r``, ``J_o`` from the arrays."""
        if self.robot is None:
            self.objective = self.J_r = self.J_o = None
            return
        costs = compute_costs(
            scene, self.robot, self.obstacle_array(scene), dynamics.pose_indices, dynamics.position_indices
        )
        self.objective, self.J_r, self.J_o = costs.objective, costs.J_r, costs.J_o

    def drop_solution(self) -> None:
        """Remove the arrays and costs (a solution that must not be reported)."""
        self.robot = self.controls = self.obstacles = None
        self.objective = self.J_r = self.J_o = None

    # ---- JSON ------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The spec's JSON object (plus modcore's additional keys)."""
        out: dict[str, Any] = {
            "scene": self.scene,
            "status": self.status.value,
            "objective": _number(self.objective),
            "J_r": _number(self.J_r),
            "J_o": _number(self.J_o),
            "mip_gap": _number(self.mip_gap),
            "best_bound": _number(self.best_bound),
            "backend": self.backend,
            "encoding": self.encoding,
            "slicing": self.slicing,
            "solve_seconds": round(float(self.solve_seconds), 6),
            "tau": self.tau,
        }
        if self.robot_model:
            out["robot_model"] = self.robot_model
        if self.has_solution:
            out["robot"] = np.asarray(self.robot).tolist()
            out["controls"] = np.asarray(self.controls).tolist()
            out["obstacles"] = {n: np.asarray(v).tolist() for n, v in (self.obstacles or {}).items()}
            out["displacements"] = {n: d.tolist() for n, d in self.displacements.items()}
        if self.message:
            out["message"] = self.message
        for key in _SELF_DESCRIBING_KEYS:  # the seed is written as null (solver default) beside a config
            value = getattr(self, key)
            if value is not None or (key == "seed" and self.config is not None):
                out[key] = _finite_only(value)
        for key in ("model", "verification", "extra"):
            value = getattr(self, key)
            if value:
                out[key] = _finite_only(value)
        return out

    def to_json(self, indent: int | None = 1) -> str:
        """The result as JSON text (strict JSON: a non-finite number in the extras is written as null)."""
        return json.dumps(self.to_dict(), indent=indent, default=_json_default)

    def write_json(self, path: str | Path) -> None:
        """Write :meth:`to_json` to ``path`` atomically: a temporary file in its folder, then renamed.

        A crash mid-write leaves the old file or the new one, never half of
        one (:func:`modcore.atomic_write.atomic_write_text`).
        """
        from modcore.atomic_write import atomic_write_text

        atomic_write_text(path, self.to_json() + "\n")

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<result>") -> "Result":
        """Parse a result object; ResultError names the key at fault."""
        if not isinstance(data, dict):
            raise ResultError(f"{source}: must hold a JSON object")
        try:
            status = Status(data["status"])
        except KeyError:
            raise ResultError(f"{source}: status: missing required key") from None
        except ValueError:
            allowed = ", ".join(s.value for s in Status)
            raise ResultError(f"{source}: status: {data['status']!r} is not one of {allowed}") from None
        for key in ("scene", "tau"):
            if key not in data:
                raise ResultError(f"{source}: {key}: missing required key")
        if not isinstance(data["scene"], str):
            raise ResultError(f"{source}: scene: must be a string, got {data['scene']!r}")
        for key in ("tau", "solve_seconds", "objective", "J_r", "J_o", "mip_gap", "best_bound"):
            value = data.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise ResultError(f"{source}: {key}: must be a number or null, got {value!r}")
        for key in ("slicing", "model", "verification", "extra", "columns", "versions", "config"):
            if key in data and not isinstance(data[key], dict):
                raise ResultError(f"{source}: {key}: must be an object, got {type(data[key]).__name__}")
        for key in ("bound_source", "gap_meaning"):
            if data.get(key) is not None and not isinstance(data[key], str):
                raise ResultError(f"{source}: {key}: must be a string, got {data[key]!r}")
        seed = data.get("seed")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise ResultError(f"{source}: seed: must be an integer or null, got {seed!r}")
        result = cls(
            scene=data["scene"],
            status=status,
            backend=data.get("backend", ""),
            encoding=data.get("encoding", ""),
            slicing=data.get("slicing", {}),
            tau=data["tau"],
            solve_seconds=data.get("solve_seconds", 0.0),
            objective=data.get("objective"),
            J_r=data.get("J_r"),
            J_o=data.get("J_o"),
            mip_gap=data.get("mip_gap"),
            best_bound=data.get("best_bound"),
            message=data.get("message", ""),
            robot_model=data.get("robot_model"),
            model=data.get("model", {}),
            verification=data.get("verification", {}),
            extra=data.get("extra", {}),
            **{key: data.get(key) for key in _SELF_DESCRIBING_KEYS},
        )
        if "robot" in data:
            result.robot = _array(data, "robot", source, 2)
            result.controls = _array(data, "controls", source, 2)
            raw = data.get("obstacles")
            if not isinstance(raw, dict):
                raise ResultError(f"{source}: obstacles: must be an object of name -> positions")
            result.obstacles = {name: _array(raw, name, f"{source}: obstacles", 2) for name in raw}
        return result

    @classmethod
    def read_json(cls, path: str | Path) -> "Result":
        """Read a result file within the size and depth limits (:func:`modcore.json_limits.read_json_file`)."""
        from modcore.json_limits import read_json_file

        return cls.from_dict(read_json_file(path), str(path))


_SELF_DESCRIBING_KEYS = ("columns", "versions", "config", "seed", "bound_source", "gap_meaning")
"""The keys by which a file explains itself (issue 17.4); a file without them (older) still loads."""


def _array(data: dict[str, Any], key: str, source: str, ndim: int) -> np.ndarray:
    if key not in data:
        raise ResultError(f"{source}: {key}: missing required key")
    try:
        value = np.asarray(data[key], dtype=float)
    except (TypeError, ValueError):
        raise ResultError(f"{source}: {key}: must be an array of numbers") from None
    if value.ndim != ndim and value.size:
        raise ResultError(f"{source}: {key}: must be a {ndim}-d array, got shape {value.shape}")
    if not np.all(np.isfinite(value)):
        raise ResultError(f"{source}: {key}: holds a non-finite number")
    return value


def _finite_only(value: Any) -> Any:
    """``value`` with every non-finite float (and numpy float) replaced by None, so the file is strict JSON."""
    if isinstance(value, dict):
        return {key: _finite_only(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_only(item) for item in value]
    if isinstance(value, np.ndarray):
        return _finite_only(value.tolist())
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _number(value: float | None) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Status):
        return value.value
    raise TypeError(f"cannot write {type(value).__name__} to JSON")
