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

    [encoding_options.lazy]   # options of one encoding plugin
    base = "bigm-tight"

    [[configs]]              # optional: named configurations instead of a full product
    name = "warmstart+hull"  # a label, unique; every other key is a solve config key
    encoding = "hull"        # (modcore/config.py) except time_limit, mip_gap, seed,
    slicing = "warmstart"    # threads and verbose, which are the matrix's
    slices = 2
    slicing_options = { cap = false }

With ``configs``, each configuration is one value of a "config" axis: the
axes it sets (backend, encoding, slicing, slices) are its own, the others
expand as usual, its option tables go over the matrix's, and any other key
(``polish``, ``probe``, ...) is passed to the run's :class:`~modcore.config.SolveConfig`.
Runs come in the order of the configurations.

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

from modcore.config import SolveConfig, config_from_dict
from modcore.errors import ConfigError
from modcore.options import COMMON_SOLVE_OPTIONS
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
    config_name: str = ""
    encoding_options: Mapping[str, Any] = field(default_factory=dict)
    solve_options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """Hash of everything that decides the run (not the file's path, nor the kill timeout)."""
        data = self.to_dict()
        for name in ("scene_file", "kill_after"):
            data.pop(name)
        for name in _LATER_FIELDS:
            if not data[name]:
                data.pop(name)  # keys stay those of stores written before the field existed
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
        name = f"{self.config_name} " if self.config_name else ""
        return f"{self.domain} {name}{self.backend}/{self.encoding}/{self.slicing} m={self.slices} {model}{rep}"

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-able) of the cell."""
        data = dataclasses.asdict(self)
        for name in ("backend_options", "robot_overrides", "slicing_options", "encoding_options", "solve_options"):
            data[name] = dict(getattr(self, name))
        return data

    def solve_config(self) -> SolveConfig:
        """The run's :class:`~modcore.config.SolveConfig` (the cell's plugins, limits and options)."""
        return SolveConfig(
            backend=self.backend, encoding=self.encoding, slicing=self.slicing, slices=self.slices,
            time_limit=self.time_limit, mip_gap=self.mip_gap, seed=self.seed, threads=self.threads,
            backend_options=dict(self.backend_options), slicing_options=dict(self.slicing_options),
            encoding_options=dict(self.encoding_options), **dict(self.solve_options),
        )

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
    encoding_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    configs: tuple[Mapping[str, Any], ...] = ()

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
        for key in ("time_limit", "mip_gap", "seed", "threads"):  # the domains of modcore solve's (one source)
            value = getattr(self, key)
            try:
                COMMON_SOLVE_OPTIONS[key].check(value)
            except ValueError as exc:
                shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:30] + "..."
                raise ConfigError(f"bench: {key}: must be {exc}, got {shown}") from None
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) or self.repeats < 1:
            raise ConfigError(f"bench: repeats: must be an integer >= 1, got {self.repeats!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ConfigError(f"bench: workers: must be an integer >= 1, got {self.workers!r}")
        for model, values in self.robot_overrides.items():
            unknown = set(values) - set(ROBOT_OVERRIDE_KEYS)
            if unknown:
                raise ConfigError(f"bench: robot_overrides.{model}: unknown key(s) {', '.join(sorted(unknown))}; "
                                  f"allowed: {', '.join(ROBOT_OVERRIDE_KEYS)}")
        check_configs(self.configs)

    def cells(self) -> list[Cell]:
        """Every run; without ``configs`` m = 1 of each group first (its objective is the ``J*`` of the others)."""
        hashes = {path: scene_hash(path) for path in self.scenes}
        names = {path: scene_name(path) for path in self.scenes}
        cells = []
        for path in self.scenes:
            for config in self.configs or ({},):
                cells += self._config_cells(str(path), names[path], hashes[path], config)
        return cells

    def _config_cells(self, path: str, name: str, digest: str, config: Mapping[str, Any]) -> list[Cell]:
        """The cells of one scene under one named configuration (``{}``: the plain product of the axes)."""
        def axis(key: str, values: tuple[Any, ...]) -> tuple[Any, ...]:
            return (config[key],) if key in config else values

        extra = {k: v for k, v in config.items() if k not in _CONFIG_OWN_KEYS}
        cells = []
        for backend, encoding, slicing, model, alpha_o, m, repeat in itertools.product(
            axis("backend", self.backends), axis("encoding", self.encodings), axis("slicing", self.slicings),
            self.robot_models, self.alpha_o, sorted(axis("slices", self.slices)), range(self.repeats),
        ):
            cells.append(Cell(
                scene_file=path, scene_name=name, scene_hash=digest, backend=backend,
                encoding=encoding, slicing=slicing, slices=m, robot_model=model, alpha_o=alpha_o,
                time_limit=self.time_limit, repeat=repeat, mip_gap=self.mip_gap, seed=self.seed,
                threads=self.threads, robot_overrides=dict(self.robot_overrides.get(model, {})) if model else {},
                backend_options={**self.backend_options.get(backend, {}), **config.get("backend_options", {})},
                kill_after=self.kill_after,
                slicing_options={**self.slicing_options.get(slicing, {}), **config.get("slicing_options", {})},
                encoding_options={**self.encoding_options.get(encoding, {}), **config.get("encoding_options", {})},
                config_name=config.get("name", ""), solve_options=extra,
            ))
        return cells

    def select_configs(self, names: Sequence[str]) -> "Matrix":
        """A copy with only the named configurations, in the order given; ConfigError naming an unknown one."""
        known = {c["name"]: c for c in self.configs}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ConfigError(f"bench: unknown configuration(s) {', '.join(unknown)}; known: {', '.join(known)}")
        return dataclasses.replace(self, configs=tuple(known[n] for n in names))


_CELL_KEYS = frozenset({"time_limit", "mip_gap", "seed", "threads", "verbose"})
"""Solve config keys a configuration may not set: the matrix sets them for every run."""
_CONFIG_OWN_KEYS = frozenset({"name", "backend", "encoding", "slicing", "slices", "backend_options",
                              "slicing_options", "encoding_options"})
"""Keys of a configuration that become the cell's own fields; the rest go to ``Cell.solve_options``."""
_LATER_FIELDS = ("slicing_options", "config_name", "encoding_options", "solve_options")
"""Cell fields added after the first stores were written: left out of the key when empty."""


def check_configs(configs: Sequence[Mapping[str, Any]]) -> None:
    """Refuse a named configuration without a unique name, with a matrix-level key or a bad solve config key."""
    seen: set[str] = set()
    for i, config in enumerate(configs):
        where = f"bench: configs[{i}]"
        if not isinstance(config, Mapping):
            raise ConfigError(f"{where}: must be a table (name = ..., encoding = ..., ...)")
        name = config.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{where}: name: every configuration needs a name (a non-empty string)")
        if name in seen:
            raise ConfigError(f"{where}: name: {name!r} is used twice")
        seen.add(name)
        where = f"bench: configs.{name}"
        fixed = sorted(_CELL_KEYS & set(config))
        if fixed:
            raise ConfigError(f"{where}: {fixed[0]}: set by the matrix for every run, not per configuration")
        config_from_dict({k: v for k, v in config.items() if k != "name"}, where)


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
        numbers: dict[str, Any] = {k: float(v) for k, v in overrides.items()}
        robot = dataclasses.replace(robot, **numbers)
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


_LIST_KEYS = {"scenes", "backends", "encodings", "slicings", "slices", "robot_models", "alpha_o", "configs"}
_SCALAR_KEYS = {"time_limit", "repeats", "mip_gap", "seed", "threads", "workers", "kill_after", "name"}
_TABLE_KEYS = {"backend_options", "slicing_options", "robot_overrides", "encoding_options"}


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

