"""Error types of modcore: one root, one subclass per kind of fault."""

from __future__ import annotations


class ModcoreError(Exception):
    """Root of every error modcore raises on purpose; its message is meant for the user."""


class SceneError(ModcoreError):
    """A scene file or scene object is malformed; the message names file, key and fault."""

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None) -> None:
        message = _one_line(message, 600)  # a value is never echoed whole (issue 16)
        key = None if key is None else _one_line(key, 200)
        self.source = source
        self.key = key
        self.reason = message
        where = ": ".join(part for part in (source, key) if part)
        super().__init__(f"{where}: {message}" if where else message)


def _one_line(text: str, limit: int) -> str:
    """``text`` on one line, cut to ``limit`` characters (the end kept short) so that no message is huge."""
    text = str(text).replace("\n", " ")
    return text if len(text) <= limit else f"{text[:limit - 40]} ... ({len(text):,} characters)"


class ConfigError(ModcoreError):
    """A solve configuration (file or flags) is malformed or names an unknown option."""


class PluginError(ModcoreError):
    """A plugin is unknown, unavailable, misbehaving, or registers a name twice."""


class CapabilityError(ModcoreError):
    """A backend was handed a model it declares it cannot solve."""


class ResultError(ModcoreError):
    """A result file is malformed or does not belong to the scene it is checked against."""
