"""The entry point of the plugin: the hook that registers the encoding with modcore."""

from __future__ import annotations

from modcore.plugin import PluginRegistry, hookimpl

from modcore_clearance.encoding import ClearanceEncoding


@hookimpl
def modcore_register_encodings(registry: PluginRegistry) -> None:
    """Register the clearance encoding as ``clearance``."""
    registry.add_encoding(ClearanceEncoding)
