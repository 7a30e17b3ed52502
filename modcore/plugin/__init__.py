"""Plugin hooks, the registry and entry-point loading."""

from modcore.plugin.manager import build_registry, default_registry
from modcore.plugin.registry import PluginEntry, PluginRegistry
from modcore.plugin.spec import hookimpl

__all__ = ["PluginEntry", "PluginRegistry", "build_registry", "default_registry", "hookimpl"]
