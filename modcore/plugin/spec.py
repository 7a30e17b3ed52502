"""Every hook of modcore, in one module (pluggy hookspecs, all prefixed ``modcore_``).

A plugin is a module (or object) with ``@hookimpl`` functions of these names,
announced through an entry point of the group ``modcore``.  Each hook gets a
registry and adds its classes to it; the registry refuses a name taken twice.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    from modcore.plugin.registry import PluginRegistry

PROJECT = "modcore"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def modcore_register_backends(registry: "PluginRegistry") -> None:
    """Add MIQP backends: call ``registry.add_backend(BackendSubclass)`` for each."""


@hookspec
def modcore_register_encodings(registry: "PluginRegistry") -> None:
    """Add collision encodings: call ``registry.add_encoding(CollisionEncodingSubclass)``."""


@hookspec
def modcore_register_slicings(registry: "PluginRegistry") -> None:
    """Add horizon-slicing strategies: call ``registry.add_slicing(SlicingStrategySubclass)``."""


@hookspec
def modcore_register_dynamics(registry: "PluginRegistry") -> None:
    """Add robot or obstacle dynamics: call ``registry.add_dynamics(LinearDynamicsSubclass)``."""
