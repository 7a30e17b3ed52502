"""The entry point of the plugin: the hook that registers the encoding with modcore."""

from __future__ import annotations

from modcore.plugin import PluginRegistry, hookimpl

from modcore_tight_bigm.encoding import TightBigMEncoding


@hookimpl
def modcore_register_encodings(registry: PluginRegistry) -> None:
    """Register the tight big-M encoding as ``tight_bigm``."""
    registry.add_encoding(TightBigMEncoding)
