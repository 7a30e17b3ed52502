"""Loading plugins from entry points (group ``modcore``) into a registry with pluggy.

Built-in plugins load exactly like third-party ones.  A plugin that fails to
import, or whose hook raises, is recorded as broken and the rest go on.
``MODCORE_DISABLE_PLUGINS`` (comma-separated registered names, either
spelling -- ``bigm-tight`` or ``bigm_tight`` -- an old alias, or ``*``) keeps
plugins out: an entry point of that name (:func:`~modcore.plugin.registry.plugin_id`)
is not even imported, and a class registered under that name by any other
plugin is dropped.
"""

from __future__ import annotations

import importlib.metadata
import os
from typing import Iterable

import pluggy

from modcore.errors import PluginError
from modcore.plugin import spec
from modcore.plugin.registry import BrokenPlugin, PluginRegistry, plugin_id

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


def build_registry(extra_plugins: Iterable[tuple[str, object]] = (), load_entry_points: bool = True) -> PluginRegistry:
    """A registry filled by every enabled entry-point plugin and by ``extra_plugins``.

    ``extra_plugins`` are ``(name, module_or_object)`` pairs registered as if
    they came through an entry point (tests use it).
    """
    manager = make_plugin_manager()
    registry = PluginRegistry()
    disabled = disabled_plugins()
    plugins: list[tuple[str, object]] = []
    if load_entry_points and "*" not in disabled:
        for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
            if plugin_id(ep.name) in disabled or any(name == ep.name for name, _ in plugins):
                continue
            try:
                plugins.append((ep.name, ep.load()))
            except Exception as exc:  # noqa: BLE001 - a broken plugin must not break the rest
                registry.broken.append(BrokenPlugin(ep.name, f"cannot be loaded: {type(exc).__name__}: {exc}"))
    plugins.extend(extra_plugins)
    for name, plugin in plugins:
        try:
            manager.register(plugin, name=name)
        except (ValueError, pluggy.PluginValidationError) as exc:
            registry.broken.append(BrokenPlugin(name, f"cannot be registered: {exc}"))
    for name, plugin in plugins:
        if not manager.is_registered(plugin):
            continue
        others = [p for p in manager.get_plugins() if p is not plugin]
        registry.source = name
        for hook in _HOOKS:
            caller = manager.subset_hook_caller(hook, remove_plugins=others)
            try:
                caller(registry=registry)
            except PluginError as exc:
                registry.broken.append(BrokenPlugin(name, str(exc)))
            except Exception as exc:  # noqa: BLE001
                registry.broken.append(BrokenPlugin(name, f"hook {hook} raised {type(exc).__name__}: {exc}"))
    registry.source = "<direct>"
    if load_entry_points and disabled and "*" not in disabled:
        registry.remove(disabled)  # a name registered by a plugin whose entry point is named otherwise
    return registry


def default_registry(refresh: bool = False) -> PluginRegistry:
    """The process-wide registry, built on first use."""
    global _default
    if _default is None or refresh:
        _default = build_registry()
    return _default
