"""What a result file says about itself: its arrays' columns, the versions and config that made it, its gap's meaning.

The keys ``columns``, ``versions``, ``config``, ``seed``, ``bound_source``
and ``gap_meaning`` of a result file (issue 17.4) are built here, so that a
reader needs nothing but the file and its schema (``modcore schema result``).
They are additions to the spec's keys; a file without them still loads.

Public API
----------
:func:`result_columns`, :func:`plugin_version`, :func:`result_versions`,
:func:`config_record`, :func:`gap_statement`, :data:`OBSTACLE_COLUMNS`,
:data:`INCUMBENT_COLUMNS`, :data:`BOUND_SOURCES`.
"""

from __future__ import annotations

import functools
import importlib.metadata
import platform
from typing import Any, Iterable, Mapping

__all__ = ["BOUND_SOURCES", "INCUMBENT_COLUMNS", "OBSTACLE_COLUMNS", "config_record", "gap_statement",
           "plugin_version", "result_columns", "result_versions"]

OBSTACLE_COLUMNS = ("x", "y", "theta")
"""The columns of an obstacle's state and displacement (spec, eq. obs_dyn)."""

INCUMBENT_COLUMNS = ("seconds", "objective")
"""The columns of ``extra.anytime.incumbents``: seconds since the window's solve began, the incumbent's J."""

BOUND_SOURCES = {
    "solver": "(objective - best_bound) / |objective|, best_bound being the backend solver's own proven lower "
              "bound on the model's optimum (branch and bound); the objective is at most this share above the "
              "optimum of the model",
    "continuous_relaxation": "(objective - best_bound) / |objective|, best_bound being the optimum of the model's "
                             "continuous relaxation (binaries in [0, 1], one convex QP), a valid lower bound on "
                             "the optimum but a weak one (with big-M collision rows relaxed it is near the "
                             "obstacle-free cost): the objective is at most this share above the optimum and may "
                             "be far closer; a large gap here means optimality is not proven, not that the plan "
                             "is that far from the optimum",
    "backend": "(objective - best_bound) / |objective|, best_bound as an approximate backend (capabilities.exact "
               "false) reported it without saying where it comes from: not proven by modcore",
    "free_path": "(objective - best_bound) / |objective|, best_bound being the robot's cost alone: its cheapest "
                 "path with no obstacle in the way (alpha_r alpha_re D^2 / (1 + alpha_re (T - 1)), D the start-goal "
                 "distance; J_o >= 0), a proven lower bound on the optimum but a weak one, stated when no solver "
                 "bound is known (the fast first plan whose exact solve was skipped): a large gap here means "
                 "optimality is not proven, not that the plan is that far from the optimum",
    "none": "no bound of the whole problem, so no gap",
}
"""Each ``bound_source`` value and what the file's ``mip_gap`` then means (its ``gap_meaning``)."""

_CONFIG_KEYS = ("backend", "encoding", "slicing", "slices", "time_limit", "mip_gap", "threads", "seed",
                "polish", "polish_backend", "objective_cap", "probe", "probe_share", "obstacle_model",
                "max_model_size", "continuous_safety", "compare_exact", "reference_objective")
"""The config keys a result file records (besides each plugin's resolved options)."""


def result_columns(state_names: Iterable[str], control_names: Iterable[str]) -> dict[str, list[str]]:
    """The column names of every array of a result file, the robot's from its dynamics plugin.

    Parameters
    ----------
    state_names, control_names
        The robot dynamics plugin's ``state_names`` and ``control_names``.

    Returns
    -------
    dict
        ``robot``, ``controls``, ``obstacles`` (each obstacle's rows),
        ``displacements`` and ``incumbents`` (``extra.anytime.incumbents``).
    """
    return {"robot": list(state_names), "controls": list(control_names), "obstacles": list(OBSTACLE_COLUMNS),
            "displacements": list(OBSTACLE_COLUMNS), "incumbents": list(INCUMBENT_COLUMNS)}


@functools.cache
def _packages() -> Mapping[str, list[str]]:
    """Top-level package -> the distributions that ship it (read once: it scans every installed one)."""
    return importlib.metadata.packages_distributions()


def _ships(distribution: str, package: str) -> bool:
    """True when the installed ``distribution`` ships top-level ``package`` (False when it is not installed)."""
    try:
        dist = importlib.metadata.distribution(distribution)
    except importlib.metadata.PackageNotFoundError:
        return False
    top = (dist.read_text("top_level.txt") or "").split()
    if not top and dist.files:
        top = [f.parts[0].removesuffix(".py") for f in dist.files]
    return package in top


@functools.lru_cache(maxsize=None)
def _distribution(package: str) -> tuple[str, str] | None:
    """The installed distribution that ships top-level ``package`` and its version; None when none does.

    The likely names (``package`` itself, its part before ``_``) are tried
    first; the scan of every installed distribution is the fallback.
    """
    for guess in dict.fromkeys((package, package.split("_", 1)[0])):
        if _ships(guess, package):
            return guess, importlib.metadata.version(guess)
    names = _packages().get(package) or []
    for name in names:
        try:
            return name, importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def _module_version(module: str) -> str:
    """The version of the distribution that ships ``module`` (``"unknown"`` when none says)."""
    found = _distribution(module.split(".", 1)[0])
    return found[1] if found else "unknown"


def plugin_version(kind: str, name: str, cls: type) -> dict[str, Any]:
    """Which package provided a plugin, at which version, and the versions of the modules it needs.

    Parameters
    ----------
    kind, name
        The plugin's kind (``backend``, ...) and registered name.
    cls
        The plugin class.

    Returns
    -------
    dict
        ``kind``, ``name``, ``class`` (module and name), ``distribution``,
        ``version`` (``"unknown"`` for a class from no installed
        distribution, e.g. a test's) and ``requires`` (module -> version).
    """
    found = _distribution(cls.__module__.split(".", 1)[0])
    record: dict[str, Any] = {
        "kind": kind, "name": name, "class": f"{cls.__module__}.{cls.__qualname__}",
        "distribution": found[0] if found else "unknown", "version": found[1] if found else "unknown",
    }
    requires = tuple(getattr(cls, "requires_modules", ()) or ())
    if requires:
        record["requires"] = {module: _module_version(module) for module in requires}
    return record


def result_versions(plugins: Iterable[tuple[str, str, type]]) -> dict[str, Any]:
    """The ``versions`` key: modcore's, Python's, and one record per plugin used (:func:`plugin_version`).

    Parameters
    ----------
    plugins
        ``(kind, name, class)`` of every plugin the solve used; repeats are dropped.
    """
    from modcore import __version__

    seen: dict[str, dict[str, Any]] = {}
    for kind, name, cls in plugins:
        seen.setdefault(f"{kind}:{name}", plugin_version(kind, name, cls))
    return {"modcore": str(__version__), "python": platform.python_version(), "plugins": seen}


def config_record(config: Any, options: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The ``config`` key: the solve's resolved config, each plugin's options with their defaults filled in.

    Parameters
    ----------
    config
        The :class:`~modcore.config.SolveConfig` of the solve.
    options
        ``backend_options``, ``encoding_options``, ``slicing_options`` (and
        ``polish_options``) as the plugins resolved them.
    """
    record = {key: getattr(config, key) for key in _CONFIG_KEYS}
    record.update({key: _plain(dict(value)) for key, value in options.items()})
    return record


def gap_statement(mip_gap: float | None, bound_source: str | None, reason: str | None = None,
                  exact: bool = True) -> tuple[str, str]:
    """``(bound_source, gap_meaning)`` of a result: where its bound comes from and what its gap then says.

    Parameters
    ----------
    mip_gap
        The result's gap (None: none).
    bound_source
        A key of :data:`BOUND_SOURCES` the backend stated in its details
        (None: ``solver`` for an exact backend, ``backend`` for another).
    reason
        Why there is no gap, when ``mip_gap`` is None.
    exact
        The backend's ``capabilities.exact``.
    """
    if mip_gap is None:
        return "none", BOUND_SOURCES["none"] + (f": {reason}" if reason else "")
    if bound_source not in BOUND_SOURCES or bound_source == "none":
        bound_source = "solver" if exact else "backend"
    return bound_source, BOUND_SOURCES[bound_source]


def _plain(value: Any) -> Any:
    """``value`` as JSON data: tuples and sets as lists, keys as strings, anything else unknown as its repr."""
    if isinstance(value, Mapping):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [_plain(item) for item in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if hasattr(value, "item") and callable(value.item):  # a numpy scalar
        return _plain(value.item())
    return repr(value)
