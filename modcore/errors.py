"""Error types of modcore: one root, one subclass per kind of fault."""

from __future__ import annotations


class ModcoreError(Exception):
    """Root of every error modcore raises on purpose; its message is meant for the user."""


class SceneError(ModcoreError):
    """A scene file or scene object is malformed; the message names file, key and fault."""

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None) -> None:
        self.source = source
        self.key = key
        self.reason = message
        where = ": ".join(part for part in (source, key) if part)
        super().__init__(f"{where}: {message}" if where else message)


class ConfigError(ModcoreError):
    """A solve configuration (file or flags) is malformed or names an unknown option."""


class PluginError(ModcoreError):
    """A plugin is unknown, unavailable, misbehaving, or registers a name twice."""


class CapabilityError(ModcoreError):
    """A backend was handed a model it declares it cannot solve."""


class ResultError(ModcoreError):
    """A result file is malformed or does not belong to the scene it is checked against."""
