"""The bench matrix: scenes x backends x encodings x slicings x m x robot models (x alpha_o) x repeats.

A matrix comes from a TOML file (paths relative to it) or from flags::

    name = "table1"
    scenes = ["../examples/scenes/square.toml", "../examples/scenes/robot.toml"]
    backends = ["scip"]
    encodings = ["bigm"]
    slicings = ["uniform"]
    slices = [1, 2, 3, 4, 5]
    robot_models = ["single_integrator", "double_integrator"]   # default: each scene's own
    alpha_o = [10.0, 1000.0]                                    # default: each scene's own
    time_limit = 60          # seconds per run (a sliced run shares it among its slices)
    repeats = 1
    mip_gap = 1e-4           # optional; also seed, threads
    workers = 1              # local process pool size (solvers are single-threaded)
    kill_after = 120         # optional; default time_limit x 1.5 + 30 s

    [backend_options.scip]   # options of one backend plugin
    parameters = { "limits/nodes" = 100000 }

    [slicing_options.warmstart]   # options of one slicing plugin
    warm_share = 0.25

    [robot_overrides.double_integrator]   # applied when an axis swaps a scene's model in
    u_max = 1.0
    v_max = 2.0

Each :class:`Cell` is one run; its :attr:`Cell.key` hashes everything that
decides the run (the scene by its content), so a re-run of the same matrix
finds the cells it has already finished.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from modcore.errors import ConfigError
from modcore.scene import Scene

ROBOT_OVERRIDE_KEYS = ("u_max", "v_max", "radius")
"""Robot fields a matrix may set per robot model."""

@dataclass(frozen=True)
class Cell:
    """One run of the matrix: a scene under one configuration, one repeat."""

    scene_file: str
    scene_name: str
    scene_hash: str
    backend: str
    encoding: str
    slicing: str
    slices: int
    robot_model: str | None
    alpha_o: float | None
    time_limit: float | None
    repeat: int = 0
    mip_gap: float | None = None
    seed: int | None = None
    threads: int | None = None
    backend_options: Mapping[str, Any] = field(default_factory=dict)
    robot_overrides: Mapping[str, Any] = field(default_factory=dict)
    kill_after: float | None = None
    slicing_options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """Hash of everything that decides the run (not the file's path, nor the kill timeout)."""
        data = self.to_dict()
        for name in ("scene_file", "kill_after"):
            data.pop(name)
        if not data["slicing_options"]:
            data.pop("slicing_options")  # keys stay those of stores written before the field existed
        text = json.dumps(data, sort_keys=True, default=str)
        return hashlib.sha1(text.encode()).hexdigest()[:16]

    @property
    def domain(self) -> str:
        """Row label of the report: the scene's name, with alpha_o when the matrix sets it."""
        return self.scene_name if self.alpha_o is None else f"{self.scene_name} a_o={self.alpha_o:g}"

    @property
    def group(self) -> tuple[Any, ...]:
        """Cells of one group share ``J*``: same scene, backend, encoding, model, weights."""
        return (self.scene_hash, self.backend, self.encoding, self.robot_model, self.alpha_o,
                json.dumps(dict(self.robot_overrides), sort_keys=True))

    def label(self) -> str:
        """Short human-readable name of the cell for progress lines."""
        model = self.robot_model or "scene model"
        rep = f" #{self.repeat + 1}" if self.repeat else ""
        return f"{self.domain} {self.backend}/{self.encoding}/{self.slicing} m={self.slices} {model}{rep}"

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-able) of the cell."""
        data = dataclasses.asdict(self)
        data["backend_options"] = dict(self.backend_options)
        data["robot_overrides"] = dict(self.robot_overrides)
        data["slicing_options"] = dict(self.slicing_options)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Cell":
        """The inverse of :meth:`to_dict`."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def kill_timeout(self) -> float | None:
        """Seconds after which a run's process is killed: ``kill_after`` or time limit x 1.5 + 30."""
        if self.kill_after is not None:
            return self.kill_after
        return None if self.time_limit is None else self.time_limit * 1.5 + 30.0


@dataclass(frozen=True)
class Matrix:
    """The axes of a sweep; :meth:`cells` expands them."""

    scenes: tuple[str, ...]
    backends: tuple[str, ...] = ("scip",)
    encodings: tuple[str, ...] = ("bigm",)
    slicings: tuple[str, ...] = ("uniform",)
    slices: tuple[int, ...] = (1,)
    robot_models: tuple[str | None, ...] = (None,)
    alpha_o: tuple[float | None, ...] = (None,)
    time_limit: float | None = 60.0
    repeats: int = 1
    mip_gap: float | None = None
    seed: int | None = None
    threads: int | None = None
    workers: int = 1
    kill_after: float | None = None
    backend_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    slicing_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    robot_overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    name: str = "bench"

    def __post_init__(self) -> None:
        if not self.scenes:
            raise ConfigError("bench: no scenes; give scene files (or 'scenes = [...]' in the matrix file)")
        for axis in ("backends", "encodings", "slicings", "slices", "robot_models", "alpha_o"):
            if not getattr(self, axis):
                raise ConfigError(f"bench: axis {axis!r} is empty")
        for m in self.slices:
            if isinstance(m, bool) or not isinstance(m, int) or m < 1:
                raise ConfigError(f"bench: slices: each m must be an integer >= 1, got {m!r}")
        for a in self.alpha_o:
            if a is not None and (isinstance(a, bool) or not isinstance(a, (int, float)) or a < 0):
                raise ConfigError(f"bench: alpha_o: each value must be a number >= 0, got {a!r}")
        if self.time_limit is not None and (isinstance(self.time_limit, bool) or not self.time_limit > 0):
            raise ConfigError(f"bench: time_limit: must be > 0 seconds, got {self.time_limit!r}")
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) or self.repeats < 1:
            raise ConfigError(f"bench: repeats: must be an integer >= 1, got {self.repeats!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ConfigError(f"bench: workers: must be an integer >= 1, got {self.workers!r}")
        for model, values in self.robot_overrides.items():
            unknown = set(values) - set(ROBOT_OVERRIDE_KEYS)
            if unknown:
                raise ConfigError(f"bench: robot_overrides.{model}: unknown key(s) {', '.join(sorted(unknown))}; "
                                  f"allowed: {', '.join(ROBOT_OVERRIDE_KEYS)}")

    def cells(self) -> list[Cell]:
        """Every run, m = 1 of each group first (its objective is the ``J*`` of the others)."""
        hashes = {path: scene_hash(path) for path in self.scenes}
        names = {path: scene_name(path) for path in self.scenes}
        cells = []
        for path, backend, encoding, slicing, model, alpha_o, m, repeat in itertools.product(
            self.scenes, self.backends, self.encodings, self.slicings, self.robot_models, self.alpha_o,
            sorted(self.slices), range(self.repeats),
        ):
            cells.append(Cell(
                scene_file=str(path), scene_name=names[path], scene_hash=hashes[path], backend=backend,
                encoding=encoding, slicing=slicing, slices=m, robot_model=model, alpha_o=alpha_o,
                time_limit=self.time_limit, repeat=repeat, mip_gap=self.mip_gap, seed=self.seed,
                threads=self.threads, backend_options=dict(self.backend_options.get(backend, {})),
                robot_overrides=dict(self.robot_overrides.get(model, {})) if model else {},
                kill_after=self.kill_after, slicing_options=dict(self.slicing_options.get(slicing, {})),
            ))
        return cells


def scene_hash(path: str | Path) -> str:
    """Hash of a scene file's bytes (a changed scene makes new cells)."""
    try:
        return hashlib.sha1(Path(path).read_bytes()).hexdigest()[:12]
    except OSError as exc:
        raise ConfigError(f"bench: cannot read scene {path}: {exc}") from None


def scene_name(path: str | Path) -> str:
    """The ``name`` of a scene file (the file's stem if it has none)."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"bench: cannot read scene {path}: {exc}") from None
    name = data.get("name")
    return name if isinstance(name, str) and name else Path(path).stem


def apply_axes(scene: Scene, robot_model: str | None, alpha_o: float | None,
               overrides: Mapping[str, Any] | None = None) -> Scene:
    """``scene`` with the matrix's robot model, its robot overrides and ``alpha_o`` swapped in.

    A scene switched to the double integrator without a ``v_max`` gets
    ``v_max = u_max`` (its top speed stays the single integrator's) unless the
    overrides set one.
    """
    robot = scene.robot
    if robot_model is not None and robot_model != robot.model:
        robot = dataclasses.replace(robot, model=robot_model, start_state=None)
        if robot_model == "double_integrator" and robot.v_max is None:
            robot = dataclasses.replace(robot, v_max=robot.u_max)
    if overrides:
        robot = dataclasses.replace(robot, **{k: float(v) for k, v in overrides.items()})
    changes: dict[str, Any] = {}
    if robot is not scene.robot:
        changes["robot"] = robot
    if alpha_o is not None:
        changes["weights"] = dataclasses.replace(scene.weights, alpha_o=float(alpha_o))
    return scene.replace(**changes) if changes else scene


def load_cell_scene(cell: Cell) -> Scene:
    """The cell's scene file, loaded and validated, with the cell's axes applied."""
    from modcore.dynamics import RobotDynamics
    from modcore.plugin import default_registry
    from modcore.scene_io import load_scene

    registry = default_registry()
    models = [n for n in registry.names("dynamics") if issubclass(registry.entries["dynamics"][n].cls, RobotDynamics)]
    scene = load_scene(cell.scene_file, known_models=models)
    return apply_axes(scene, cell.robot_model, cell.alpha_o, cell.robot_overrides)


_LIST_KEYS = {"scenes", "backends", "encodings", "slicings", "slices", "robot_models", "alpha_o"}
_SCALAR_KEYS = {"time_limit", "repeats", "mip_gap", "seed", "threads", "workers", "kill_after", "name"}
_TABLE_KEYS = {"backend_options", "slicing_options", "robot_overrides"}


def matrix_from_dict(data: Mapping[str, Any], base: Path | None = None, source: str = "matrix") -> Matrix:
    """A Matrix from parsed TOML; scene paths are relative to ``base``; unknown keys are refused."""
    values: dict[str, Any] = {}
    known = _LIST_KEYS | _SCALAR_KEYS | _TABLE_KEYS
    for raw_key, value in data.items():
        key = raw_key.replace("-", "_")
        if key not in known:
            raise ConfigError(f"{source}: {raw_key}: unknown key; known keys: {', '.join(sorted(known))}")
        if key in _LIST_KEYS:
            value = [value] if not isinstance(value, list) else value
            values[key] = tuple(value)
        elif key in _TABLE_KEYS:
            if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
                raise ConfigError(f"{source}: {raw_key}: must be tables, one per plugin / model name")
            values[key] = {k: dict(v) for k, v in value.items()}
        else:
            values[key] = value
    if "scenes" in values:
        root = base or Path(".")
        values["scenes"] = tuple(str((root / s).resolve()) if not Path(s).is_absolute() else s
                                 for s in values["scenes"])
    try:
        return Matrix(**values)
    except TypeError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def load_matrix(path: str | Path) -> Matrix:
    """Read a matrix TOML file."""
    source = str(path)
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{source}: not a readable TOML file: {exc}") from None
    return matrix_from_dict(data, Path(path).resolve().parent, source)


def with_overrides(matrix: Matrix, **overrides: Any) -> Matrix:
    """A copy with every non-None override applied (flags over the file)."""
    changes = {k: v for k, v in overrides.items() if v is not None}
    return dataclasses.replace(matrix, **changes) if changes else matrix


def parse_list(text: str, kind: type = str) -> tuple[Any, ...]:
    """``"1,2,3"`` or ``"1-5"`` (integers) into a tuple of ``kind``."""
    items: list[Any] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        if kind is int and "-" in part[1:]:
            low, high = part.split("-", 1)
            items.extend(range(int(low), int(high) + 1))
        else:
            items.append(kind(part))
    return tuple(items)


def describe(cells: Sequence[Cell]) -> str:
    """One line: how many runs over how many scenes and configurations."""
    scenes = {c.scene_name for c in cells}
    return f"{len(cells)} runs over {len(scenes)} scene(s)"

