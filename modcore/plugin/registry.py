"""The registry that plugins add their classes to, by kind and by unique name."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from typing import Any

from modcore.errors import PluginError

KINDS = ("backend", "encoding", "slicing", "dynamics")


@dataclass(frozen=True)
class PluginEntry:
    """One registered class, the plugin (entry point) that added it, and its availability."""

    kind: str
    name: str
    cls: type
    source: str

    def availability(self) -> tuple[bool, str]:
        """``(True, "")`` when every module the class needs can be imported, else the reason."""
        missing = [m for m in getattr(self.cls, "requires_modules", ()) if not _module_installed(m)]
        if missing:
            return False, f"not installed: {', '.join(missing)}"
        return True, ""

    @property
    def available(self) -> bool:
        """True when the class can be used here."""
        return self.availability()[0]


def _module_installed(module: str) -> bool:
    """Detect a module without importing it; only a missing module means "not installed"."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


@dataclass
class BrokenPlugin:
    """A plugin that could not be loaded or whose hook raised; kept to report, not to use."""

    name: str
    reason: str


@dataclass
class PluginRegistry:
    """All plugin classes by kind and name; ``source`` is who is registering now."""

    entries: dict[str, dict[str, PluginEntry]] = field(default_factory=lambda: {k: {} for k in KINDS})
    broken: list[BrokenPlugin] = field(default_factory=list)
    source: str = "<direct>"

    def add_backend(self, cls: type) -> None:
        """Register a :class:`~modcore.backend.Backend` subclass."""
        from modcore.backend import Backend

        self._add("backend", cls, Backend)

    def add_encoding(self, cls: type) -> None:
        """Register a :class:`~modcore.encoding.CollisionEncoding` subclass."""
        from modcore.encoding import CollisionEncoding

        self._add("encoding", cls, CollisionEncoding)

    def add_slicing(self, cls: type) -> None:
        """Register a :class:`~modcore.slicing.SlicingStrategy` subclass."""
        from modcore.slicing import SlicingStrategy

        self._add("slicing", cls, SlicingStrategy)

    def add_dynamics(self, cls: type) -> None:
        """Register a :class:`~modcore.dynamics.LinearDynamics` subclass."""
        from modcore.dynamics import LinearDynamics

        self._add("dynamics", cls, LinearDynamics)

    def _add(self, kind: str, cls: Any, base: type) -> None:
        if not isinstance(cls, type) or not issubclass(cls, base):
            raise PluginError(
                f"plugin {self.source!r} registered {cls!r} as a {kind}, which is not a subclass of {base.__name__}"
            )
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name:
            raise PluginError(f"plugin {self.source!r} registered {cls.__name__} as a {kind} without a name")
        if getattr(cls, "__abstractmethods__", None):
            missing = ", ".join(sorted(cls.__abstractmethods__))
            raise PluginError(f"plugin {self.source!r}: {kind} {name!r} does not implement {missing}")
        taken = self.entries[kind].get(name)
        if taken is not None:
            raise PluginError(
                f"{kind} name {name!r} is taken twice: by plugin {taken.source!r} ({taken.cls.__module__}."
                f"{taken.cls.__qualname__}) and by plugin {self.source!r} ({cls.__module__}.{cls.__qualname__})"
            )
        self.entries[kind][name] = PluginEntry(kind, name, cls, self.source)

    def names(self, kind: str, available_only: bool = False) -> list[str]:
        """Registered names of one kind, sorted."""
        return sorted(n for n, e in self.entries[kind].items() if e.available or not available_only)

    def get(self, kind: str, name: str) -> type:
        """The class registered as ``name``; PluginError naming the alternatives otherwise."""
        entry = self.entries[kind].get(name)
        if entry is None:
            installed = ", ".join(self.names(kind)) or "none"
            raise PluginError(f"{kind} {name!r} not found; installed: {installed}")
        ok, why = entry.availability()
        if not ok:
            others = ", ".join(n for n in self.names(kind, available_only=True) if n != name) or "none"
            raise PluginError(f"{kind} {name!r} is unavailable ({why}); available: {others}")
        return entry.cls

    def all_entries(self) -> list[PluginEntry]:
        """Every entry, by kind then name."""
        return [self.entries[k][n] for k in KINDS for n in sorted(self.entries[k])]
