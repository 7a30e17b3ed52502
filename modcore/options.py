"""Named options of a plugin, declared as data and checked when it is made."""

from __future__ import annotations

from typing import Any, ClassVar, Mapping

from modcore.errors import ConfigError


class Configurable:
    """Base of every plugin class: ``option_defaults`` lists the options it takes.

    ``Plugin(**options)`` refuses an unknown option (naming the known ones) and
    an option whose type differs from its default's; ints pass where floats are
    expected.  The merged options are in ``self.options``.
    """

    name: ClassVar[str]
    option_defaults: ClassVar[Mapping[str, Any]] = {}
    option_help: ClassVar[Mapping[str, str]] = {}

    def __init__(self, **options: Any) -> None:
        merged = dict(self.option_defaults)
        for key, value in options.items():
            if key not in self.option_defaults:
                known = ", ".join(sorted(self.option_defaults)) or "none"
                raise ConfigError(f"{self.kind()} {self.name!r}: unknown option {key!r}; known options: {known}")
            merged[key] = _coerce(self, key, self.option_defaults[key], value)
        self.options: dict[str, Any] = merged

    @classmethod
    def kind(cls) -> str:
        """What sort of plugin this is, for messages ("backend", "encoding", ...)."""
        return "plugin"


def _coerce(plugin: Configurable, key: str, default: Any, value: Any) -> Any:
    if default is None or value is None:
        return value
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    else:
        ok = isinstance(value, type(default))
    if not ok:
        raise ConfigError(
            f"{plugin.kind()} {plugin.name!r}: option {key!r} must be {type(default).__name__}, got {value!r}"
        )
    return value
