"""The registry that plugins add their classes to, by kind and by unique name.

One name per plugin: a class registers ``name`` (e.g. ``bigm-tight``); its
module and entry point are :func:`plugin_id` of it (``bigm_tight``), the one
place where ``-`` and ``_`` are mapped.  Lookups accept either spelling, and
the names a class lists in ``aliases`` (old names kept so that existing
configs keep working, e.g. ``warmstart`` for ``capped``).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from typing import Any

from modcore.errors import PluginError

KINDS = ("backend", "encoding", "slicing", "dynamics")


def plugin_id(name: str) -> str:
    """The module and entry-point form of a registered name: ``-`` as ``_`` (``bigm-tight`` -> ``bigm_tight``).

    Parameters
    ----------
    name
        A registered plugin name, an alias, or an entry-point name (either spelling).

    Returns
    -------
    str
        The name with every ``-`` replaced by ``_``; two names with the same id name the same plugin.
    """
    return name.strip().replace("-", "_")


@dataclass(frozen=True)
class PluginEntry:
    """One registered class, the plugin (entry point) that added it, and its availability."""

    kind: str
    name: str
    cls: type
    source: str

    def availability(self) -> tuple[bool, str]:
        """``(True, "")`` when every module the class needs can be imported, else the reason and its fix.

        The reason names the missing modules and the pip command that installs them
        (:func:`modcore.plugin.install.install_command`), e.g.
        ``not installed: ortools; pip install "modcore[cpsat]"``.
        """
        missing = [m for m in getattr(self.cls, "requires_modules", ()) if not _module_installed(m)]
        if missing:
            from modcore.plugin.install import install_command

            return False, f"not installed: {', '.join(missing)}; {install_command(self.cls, missing)}"
        return True, ""

    @property
    def available(self) -> bool:
        """True when the class can be used here."""
        return self.availability()[0]


def _aliases(cls: type) -> tuple[str, ...]:
    """The old names a plugin class answers to: ``aliases`` set on the class itself (a subclass does not inherit them)."""
    aliases = vars(cls).get("aliases", ())
    return tuple(aliases) if isinstance(aliases, (tuple, list)) else ()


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
        abstract = getattr(cls, "__abstractmethods__", None)
        if abstract:
            missing = ", ".join(sorted(abstract))
            raise PluginError(f"plugin {self.source!r}: {kind} {name!r} does not implement {missing}")
        aliases = vars(cls).get("aliases", ())
        if isinstance(aliases, str) or not all(isinstance(a, str) and a for a in aliases):
            raise PluginError(f"plugin {self.source!r}: {kind} {name!r} has aliases {aliases!r}, not a tuple of names")
        for spelling in (name, *aliases):
            held = self.canonical(kind, spelling)
            if held is not None:
                taken = self.entries[kind][held]
                raise PluginError(
                    f"{kind} name {spelling!r} is taken twice: by plugin {taken.source!r} ({taken.cls.__module__}."
                    f"{taken.cls.__qualname__}, {held!r}) and by plugin {self.source!r} "
                    f"({cls.__module__}.{cls.__qualname__}, {name!r})"
                )
        self.entries[kind][name] = PluginEntry(kind, name, cls, self.source)

    def canonical(self, kind: str, name: str) -> str | None:
        """The registered name that ``name`` (either spelling, or an alias) stands for; None when none."""
        if name in self.entries[kind]:
            return name
        wanted = plugin_id(name)
        for registered, entry in self.entries[kind].items():
            if wanted in {plugin_id(s) for s in (registered, *_aliases(entry.cls))}:
                return registered
        return None

    def find(self, kind: str, name: str) -> PluginEntry | None:
        """The entry ``name`` (either spelling, or an alias) stands for, available or not; None when none."""
        registered = self.canonical(kind, name)
        return None if registered is None else self.entries[kind][registered]

    def remove(self, names: set[str]) -> list[PluginEntry]:
        """Drop every entry whose name or an alias has the :func:`plugin_id` of one of ``names``; those dropped."""
        ids = {plugin_id(n) for n in names}
        dropped = []
        for kind in KINDS:
            for registered, entry in list(self.entries[kind].items()):
                if ids & {plugin_id(s) for s in (registered, *_aliases(entry.cls))}:
                    dropped.append(self.entries[kind].pop(registered))
        return dropped

    def names(self, kind: str, available_only: bool = False) -> list[str]:
        """Registered names of one kind, sorted."""
        return sorted(n for n, e in self.entries[kind].items() if e.available or not available_only)

    def get(self, kind: str, name: str) -> type:
        """The class registered as ``name``; PluginError naming the alternatives otherwise."""
        entry = self.find(kind, name)
        if entry is None:
            installed = ", ".join(self.names(kind)) or "none"
            raise PluginError(f"{kind} {name!r} not found; installed: {installed}")
        ok, why = entry.availability()
        if not ok:
            others = ", ".join(n for n in self.names(kind, available_only=True) if n != entry.name) or "none"
            raise PluginError(f"{kind} {name!r} is unavailable ({why}); available: {others}")
        return entry.cls

    def all_entries(self) -> list[PluginEntry]:
        """Every entry, by kind then name."""
        return [self.entries[k][n] for k in KINDS for n in sorted(self.entries[k])]
