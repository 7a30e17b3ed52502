"""Solve configuration: which backend, encoding and slicing, and their options.

A config file is TOML with the same keys as the ``modcore solve`` flags
(``time_limit`` or ``time-limit`` alike) and one options table per plugin
kind::

    backend = "scip"
    encoding = "bigm"
    slicing = "uniform"
    slices = 1
    time_limit = 60
    mip_gap = 1e-4
    threads = 1
    seed = 0
    verbose = false
    compare_exact = false   # also solve unsliced and report epsilon against it
    reference_objective = 12.3   # or give the known optimum J* (optional)
    polish = false          # re-solve the QP with the backend's binaries fixed
    polish_backend = "qpsolvers"    # the convex-QP backend of polish and probing
    objective_cap = 130.0   # optional: the cost of a known solution; the model is cut to
                            # what can do at least as well (same optimum, tighter M)
    probe = false           # with a cap: fix the binaries the capped relaxation rules out
    probe_share = 0.2       # share of the time limit probing may take
    obstacle_model = "obstacle"   # the ObstacleDynamics plugin that moves every obstacle
    max_model_size = 300000 # refuse a scene whose model is estimated above this many variables; 0: no limit
    continuous_safety = true   # optional: override the scene's key (separation along every step, no corner cut)
    moved_threshold = 0.01  # metres: the summary and figures name an obstacle as moved only above this

    [backend_options]       # passed to the backend plugin, e.g. SCIP parameters
    [polish_options]        # passed to the polish backend, e.g. solver = "highs"
    [encoding_options]
    [slicing_options]

Flags given on the command line win over the file.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping

from modcore.errors import ConfigError
from modcore.input_limits import DEFAULT_MAX_MODEL_SIZE, check_data_nesting, check_toml_nesting, read_limited_text
from modcore.options import COMMON_SOLVE_OPTIONS

DEFAULT_MOVED_THRESHOLD = 0.01
"""Metres (1 cm): a displacement below it is solver noise in a summary, well above the solvers' tolerances."""


@dataclass(frozen=True)
class SolveConfig:
    """Everything a solve needs besides the scene; defaults solve exactly with SCIP."""

    backend: str = "scip"
    encoding: str = "bigm"
    slicing: str = "uniform"
    slices: int = 1
    time_limit: float | None = None
    mip_gap: float | None = None
    threads: int | None = None
    seed: int | None = None
    verbose: bool = False
    backend_options: Mapping[str, Any] = field(default_factory=dict)
    encoding_options: Mapping[str, Any] = field(default_factory=dict)
    slicing_options: Mapping[str, Any] = field(default_factory=dict)
    compare_exact: bool = False
    reference_objective: float | None = None
    polish: bool = False
    polish_backend: str = "qpsolvers"
    polish_options: Mapping[str, Any] = field(default_factory=dict)
    objective_cap: float | None = None
    probe: bool = False
    probe_share: float = 0.2
    obstacle_model: str = "obstacle"  # modcore.dynamics.OBSTACLE_MODEL, the built-in eq. obs_dyn
    max_model_size: int = DEFAULT_MAX_MODEL_SIZE
    """Refuse a scene whose model is estimated above this many variables (:mod:`modcore.input_limits`); 0: no limit."""
    continuous_safety: bool | None = None
    """Override the scene's ``continuous_safety`` (segment-safe rows beside the encoding's); None: the scene's."""
    moved_threshold: float = DEFAULT_MOVED_THRESHOLD
    """Metres: the summary and figures name an obstacle as moved only when displaced by more (solver noise below)."""

    def __post_init__(self) -> None:
        validate_config(self)

    def merged(self, **overrides: Any) -> "SolveConfig":
        """A copy with every non-None override applied (flags over file)."""
        return replace(self, **{k: v for k, v in overrides.items() if v is not None})


_OPTION_TABLES = ("backend_options", "encoding_options", "slicing_options", "polish_options")


def validate_config(config: SolveConfig, source: str = "config") -> None:
    """Refuse values of the wrong type or range, naming the key."""
    for key in ("backend", "encoding", "slicing", "polish_backend", "obstacle_model"):
        value = getattr(config, key)
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{source}: {key}: must be a plugin name, got {value!r}")
    _integer(source, "slices", config.slices, 1)
    _integer(source, "max_model_size", config.max_model_size, 0)
    if config.threads is not None:
        _integer(source, "threads", config.threads, 1)
    if config.seed is not None:
        _integer(source, "seed", config.seed, 0)
    if config.time_limit is not None:
        _number(source, "time_limit", config.time_limit)
        if config.time_limit <= 0:
            raise ConfigError(f"{source}: time_limit: must be > 0 seconds, got {config.time_limit!r}")
    if config.mip_gap is not None:
        _number(source, "mip_gap", config.mip_gap)
        if config.mip_gap < 0:
            raise ConfigError(f"{source}: mip_gap: must be >= 0, got {config.mip_gap!r}")
    for key in ("threads", "seed", "time_limit", "mip_gap"):  # the upper ends of the common domains
        value, option = getattr(config, key), COMMON_SOLVE_OPTIONS[key]
        if value is not None:
            try:
                option.check(value)
            except ValueError as exc:
                raise ConfigError(f"{source}: {key}: must be {str(exc).removesuffix(' or None')}, got {value!r}") from None
    if config.reference_objective is not None:
        _number(source, "reference_objective", config.reference_objective)
        if config.reference_objective <= 0:
            raise ConfigError(f"{source}: reference_objective: must be > 0 (the optimum J*), got {config.reference_objective!r}")
    if config.objective_cap is not None:
        _number(source, "objective_cap", config.objective_cap)
        if config.objective_cap < 0:
            raise ConfigError(f"{source}: objective_cap: must be >= 0 (a cost), got {config.objective_cap!r}")
    _number(source, "moved_threshold", config.moved_threshold)
    if config.moved_threshold < 0:
        raise ConfigError(f"{source}: moved_threshold: must be >= 0 metres, got {config.moved_threshold!r}")
    _number(source, "probe_share", config.probe_share)
    if not 0 < config.probe_share < 1:
        raise ConfigError(f"{source}: probe_share: must be in (0, 1), got {config.probe_share!r}")
    for key in ("verbose", "polish", "compare_exact", "probe"):
        if not isinstance(getattr(config, key), bool):
            raise ConfigError(f"{source}: {key}: must be true or false, got {getattr(config, key)!r}")
    if config.continuous_safety is not None and not isinstance(config.continuous_safety, bool):
        raise ConfigError(f"{source}: continuous_safety: must be true or false, got {config.continuous_safety!r}")
    for key in _OPTION_TABLES:
        if not isinstance(getattr(config, key), Mapping):
            raise ConfigError(f"{source}: {key}: must be a table")
        check_data_nesting(getattr(config, key), lambda where, reason: ConfigError(f"{source}: {where}: {reason}"),
                           prefix=key)


def _integer(source: str, key: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{source}: {key}: must be an integer, got {value!r}")
    if value < minimum:
        raise ConfigError(f"{source}: {key}: must be >= {minimum}, got {value}")


def _number(source: str, key: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{source}: {key}: must be a finite number, got {value!r}")


def config_from_dict(data: Mapping[str, Any], source: str = "config") -> SolveConfig:
    """A SolveConfig from parsed TOML; unknown keys are refused with the known ones listed."""
    known = {f.name for f in fields(SolveConfig)}
    values: dict[str, Any] = {}
    for raw_key, value in data.items():
        key = raw_key.replace("-", "_")
        if key not in known:
            raise ConfigError(f"{source}: {raw_key}: unknown key; known keys: {', '.join(sorted(known))}")
        values[key] = value
    try:
        return SolveConfig(**values)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("config:", f"{source}:", 1)) from None


def load_config(path: str | Path) -> SolveConfig:
    """Read a config TOML file."""
    source = str(path)

    def refuse(reason: str) -> ConfigError:
        return ConfigError(f"{source}: {reason}")

    text = read_limited_text(path, refuse)  # a directory, device, FIFO or huge file is refused unread
    check_toml_nesting(text, refuse)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{source}: not valid TOML: nested too deep") from None
    return config_from_dict(data, source)
