"""Loading plugins from entry points (group ``modcore``) into a registry with pluggy.

Built-in plugins load exactly like third-party ones.  A plugin that fails to
import, or whose hook raises, is recorded as broken and the rest go on.
``MODCORE_DISABLE_PLUGINS`` (comma-separated registered names, either
spelling -- ``bigm-tight`` or ``bigm_tight`` -- an old alias, or ``*``) keeps
plugins out: an entry point of that name (:func:`~modcore.plugin.registry.plugin_id`)
is not even imported, and a class registered under that name by any other
plugin is dropped.

:func:`default_registry` is lazy (:mod:`modcore.plugin.registry`): a solve
that names its plugins imports those (``cplex``, ``bigm``, ``uniform``, the
dynamics) and not the other twenty; a listing imports them all.  Entry points
are read from the installed metadata once, when the first one is needed.
"""

from __future__ import annotations

import importlib.metadata
import os
from typing import Iterable

import pluggy

from modcore.errors import PluginError
from modcore.plugin import spec
from modcore.plugin.registry import PluginRegistry, plugin_id

ENTRY_POINT_GROUP = "modcore"
DISABLE_ENV = "MODCORE_DISABLE_PLUGINS"
_HOOKS = (
    "modcore_register_dynamics",
    "modcore_register_backends",
    "modcore_register_encodings",
    "modcore_register_slicings",
)

_default: PluginRegistry | None = None


def disabled_plugins() -> set[str]:
    """The plugins disabled through ``MODCORE_DISABLE_PLUGINS``, as :func:`plugin_id` (``*``: all)."""
    raw = os.environ.get(DISABLE_ENV, "")
    return {plugin_id(part) for part in raw.split(",") if part.strip()}


def make_plugin_manager() -> pluggy.PluginManager:
    """A pluggy manager that knows every modcore hook."""
    manager = pluggy.PluginManager(spec.PROJECT)
    manager.add_hookspecs(spec)
    return manager


def build_registry(extra_plugins: Iterable[tuple[str, object]] = (), load_entry_points: bool = True,
                   lazy: bool = False) -> PluginRegistry:
    """A registry filled by every enabled entry-point plugin and by ``extra_plugins``.

    ``extra_plugins`` are ``(name, module_or_object)`` pairs registered as if
    they came through an entry point, after them (tests use it).  With ``lazy``
    nothing is imported yet: each lookup loads the entry point of its name, and
    all the others when the name is not there; listing loads everything
    (:mod:`modcore.plugin.registry`).  Either way every plugin that loads is
    registered in entry-point name order, then the extras.
    """
    loader = _EntryPointLoader(list(extra_plugins), load_entry_points)
    registry = PluginRegistry(loader=loader)
    if not lazy:
        registry.load_all()
    return registry


class _EntryPointLoader:
    """The plugins a lazy registry has not loaded yet: entry points (read on first need), then the extras."""

    def __init__(self, extra_plugins: list[tuple[str, object]], load_entry_points: bool) -> None:
        self.manager = make_plugin_manager()
        self.extra_plugins = extra_plugins
        all_disabled = disabled_plugins()
        self.load_entry_points = load_entry_points and "*" not in all_disabled
        self.drop = all_disabled if self.load_entry_points else set()
        self.disabled = set(self.drop)
        self._points: list[importlib.metadata.EntryPoint] | None = None
        self._loaded_names: set[str] = set()

    def points(self) -> list[importlib.metadata.EntryPoint]:
        """The enabled entry points not loaded yet, by name (the first of a name; a disabled one never)."""
        if self._points is None:
            points: list[importlib.metadata.EntryPoint] = []
            if self.load_entry_points:
                seen: set[str] = set()
                for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
                    if plugin_id(ep.name) in self.disabled or ep.name in seen:
                        continue
                    seen.add(ep.name)
                    points.append(ep)
            self._points = points
        return self._points

    def load(self, registry: PluginRegistry, wanted: str) -> None:
        """Load the pending entry points whose :func:`plugin_id` is ``wanted`` (none: nothing happens)."""
        matching = [ep for ep in self.points() if plugin_id(ep.name) == wanted]
        for ep in matching:
            self.points().remove(ep)
            self._load_point(registry, ep)

    def load_all(self, registry: PluginRegistry) -> None:
        """Load every pending entry point by name, then the extra plugins; then drop the disabled names."""
        for ep in list(self.points()):
            self.points().remove(ep)
            self._load_point(registry, ep)
        extras, self.extra_plugins = self.extra_plugins, []
        for name, plugin in extras:
            self._register(registry, name, plugin)
        if self.drop:
            registry.remove(self.drop)  # a name registered by a plugin whose entry point is named otherwise
        self.disabled = set()

    def _load_point(self, registry: PluginRegistry, ep: importlib.metadata.EntryPoint) -> None:
        """Import one entry point and register it; a failure is recorded as broken."""
        try:
            plugin = ep.load()
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not break the rest
            registry.add_broken(ep.name, f"cannot be loaded: {type(exc).__name__}: {exc}")
            return
        self._register(registry, ep.name, plugin)

    def _register(self, registry: PluginRegistry, name: str, plugin: object) -> None:
        """Register ``plugin`` with pluggy as ``name`` and run its hooks (only its own) into ``registry``."""
        try:
            self.manager.register(plugin, name=name)
        except (ValueError, pluggy.PluginValidationError) as exc:
            registry.add_broken(name, f"cannot be registered: {exc}")
            return
        others = [p for p in self.manager.get_plugins() if p is not plugin]
        registry.source = name
        try:
            for hook in _HOOKS:
                caller = self.manager.subset_hook_caller(hook, remove_plugins=others)
                try:
                    caller(registry=registry)
                except PluginError as exc:
                    registry.add_broken(name, str(exc))
                except Exception as exc:  # noqa: BLE001
                    registry.add_broken(name, f"hook {hook} raised {type(exc).__name__}: {exc}")
        finally:
            registry.source = "<direct>"


def default_registry(refresh: bool = False) -> PluginRegistry:
    """The process-wide registry, made on first use; lazy: plugins load as they are looked up (listing loads all)."""
    global _default
    if _default is None or refresh:
        _default = build_registry(lazy=True)
    return _default
