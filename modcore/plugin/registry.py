"""The registry that plugins add their classes to, by kind and by unique name.

One name per plugin: a class registers ``name`` (e.g. ``bigm-tight``); its
module and entry point are :func:`plugin_id` of it (``bigm_tight``), the one
place where ``-`` and ``_`` are mapped.  Lookups accept either spelling, and
the names a class lists in ``aliases`` (old names kept so that existing
configs keep working, e.g. ``warmstart`` for ``capped``).

Lazy loading: a registry may hold a *loader* (the entry points not yet
imported, :func:`modcore.plugin.manager.build_registry` with ``lazy=True``).
A lookup of one name (:meth:`PluginRegistry.find`, ``get``, ``canonical``,
``registered``) first loads only the entry point whose id is the name's
:func:`plugin_id` (the house convention above), and loads every other one
when the name is not found there (an alias such as ``warmstart``, or a
plugin that registers a name other than its own).  Everything that lists
(``entries``, ``broken``, ``names``, ``all_entries``, an error naming the
alternatives) loads everything first, so that it sees what an eager
registry would, duplicates refused included.
"""

from __future__ import annotations

import importlib.util
import threading
from dataclasses import dataclass
from typing import Any, Iterator, Protocol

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


class PluginLoader(Protocol):
    """What a lazy :class:`PluginRegistry` asks for more plugins (:mod:`modcore.plugin.manager` makes one)."""

    disabled: set[str]
    """The :func:`plugin_id` of every disabled name: entries of those names stay hidden until :meth:`load_all` drops them."""

    def load(self, registry: "PluginRegistry", wanted: str) -> None:
        """Load into ``registry`` the not yet loaded entry points whose :func:`plugin_id` is ``wanted``."""

    def load_all(self, registry: "PluginRegistry") -> None:
        """Load into ``registry`` every entry point (and extra plugin) not loaded yet, then drop the disabled names."""


class PluginRegistry:
    """All plugin classes by kind and name; ``source`` is who is registering now.

    Made empty (``PluginRegistry()``) it is filled by direct ``add_*`` calls; made by
    :func:`~modcore.plugin.manager.build_registry` with ``lazy=True`` it loads plugins as they are looked up
    (see the module's docstring).
    """

    def __init__(self, entries: dict[str, dict[str, PluginEntry]] | None = None,
                 broken: list[BrokenPlugin] | None = None, source: str = "<direct>",
                 loader: PluginLoader | None = None) -> None:
        self._entries: dict[str, dict[str, PluginEntry]] = entries if entries is not None else {k: {} for k in KINDS}
        self._broken: list[BrokenPlugin] = broken if broken is not None else []
        self.source = source
        self._loader = loader
        self._lock = threading.RLock()
        self._loading = False

    def __getstate__(self) -> dict[str, Any]:
        """What pickling keeps: every entry (all loaded first), not the loader or the lock."""
        self.load_all()
        state = dict(self.__dict__)
        del state["_lock"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.RLock()

    def __repr__(self) -> str:
        counts = ", ".join(f"{kind}: {len(self._entries[kind])}" for kind in KINDS)
        return f"PluginRegistry({counts}, broken: {len(self._broken)}, fully loaded: {self.fully_loaded})"

    # ---- lazy loading ---------------------------------------------------------------
    @property
    def fully_loaded(self) -> bool:
        """True when no entry point is left to load (always for a registry filled directly)."""
        return self._loader is None

    @property
    def entries(self) -> dict[str, dict[str, PluginEntry]]:
        """Every entry by kind and registered name (loads every plugin first)."""
        self.load_all()
        return self._entries

    @property
    def broken(self) -> list[BrokenPlugin]:
        """Every plugin that could not be loaded or registered (loads every plugin first)."""
        self.load_all()
        return self._broken

    def add_broken(self, plugin: str, reason: str) -> None:
        """Record that ``plugin`` could not be loaded or registered, and why (the loader's report)."""
        self._broken.append(BrokenPlugin(plugin, reason))

    def load_all(self) -> None:
        """Load every entry point not loaded yet (nothing to do for an eager or direct registry)."""
        if self._loader is None:
            return
        with self._lock:  # another thread waits here until the load is done; the same thread (a hook) returns
            loader = self._loader
            if loader is None or self._loading:
                return
            self._loading = True
            try:
                loader.load_all(self)
            finally:
                self._loading = False
                self._loader = None

    def _load_for(self, name: str) -> None:
        """Load the entry point whose id is ``name``'s (a lazy registry's first try for a lookup)."""
        if self._loader is None:
            return
        with self._lock:
            loader = self._loader
            if loader is None or self._loading:
                return
            self._loading = True
            try:
                loader.load(self, plugin_id(name))
            finally:
                self._loading = False

    def _lazy_lookup(self, kind: str, name: str, exact: bool) -> str | None:
        """The registered name ``name`` stands for, loading plugins as needed: its own entry point, then all."""
        found = self._canonical(kind, name, exact)
        if found is not None or self._loader is None:
            return found
        self._load_for(name)
        found = self._canonical(kind, name, exact)
        if found is None:
            self.load_all()
            found = self._canonical(kind, name, exact)
        return found

    def _canonical(self, kind: str, name: str, exact: bool = False) -> str | None:
        """:meth:`canonical` among the plugins loaded so far; a disabled name stays hidden until all are loaded."""
        found: str | None = None
        if name in self._entries[kind]:
            found = name
        elif not exact:
            wanted = plugin_id(name)
            for registered, entry in tuple(self._entries[kind].items()):  # a copy: another thread may be loading
                if wanted in {plugin_id(s) for s in (registered, *_aliases(entry.cls))}:
                    found = registered
                    break
        loader = self._loader
        if found is not None and loader is not None and loader.disabled:
            entry = self._entries[kind][found]
            if loader.disabled & {plugin_id(s) for s in (found, *_aliases(entry.cls))}:
                return None
        return found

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
            held = self._held(kind, spelling)
            if held is not None:
                taken = self._entries[kind][held]
                raise PluginError(
                    f"{kind} name {spelling!r} is taken twice: by plugin {taken.source!r} ({taken.cls.__module__}."
                    f"{taken.cls.__qualname__}, {held!r}) and by plugin {self.source!r} "
                    f"({cls.__module__}.{cls.__qualname__}, {name!r})"
                )
        self._entries[kind][name] = PluginEntry(kind, name, cls, self.source)

    def _held(self, kind: str, spelling: str) -> str | None:
        """The loaded entry holding ``spelling`` (either spelling, or an alias), disabled ones included: a clash is one."""
        if spelling in self._entries[kind]:
            return spelling
        wanted = plugin_id(spelling)
        for registered, entry in self._entries[kind].items():
            if wanted in {plugin_id(s) for s in (registered, *_aliases(entry.cls))}:
                return registered
        return None

    def canonical(self, kind: str, name: str) -> str | None:
        """The registered name that ``name`` (either spelling, or an alias) stands for; None when none."""
        return self._lazy_lookup(kind, name, exact=False)

    def find(self, kind: str, name: str) -> PluginEntry | None:
        """The entry ``name`` (either spelling, or an alias) stands for, available or not; None when none."""
        registered = self.canonical(kind, name)
        return None if registered is None else self._entries[kind][registered]

    def registered(self, kind: str, name: str) -> PluginEntry | None:
        """The entry registered under exactly ``name`` (no other spelling, no alias); None when none.

        Parameters
        ----------
        kind
            ``"backend"``, ``"encoding"``, ``"slicing"`` or ``"dynamics"``.
        name
            A registered name, as registered.

        Returns
        -------
        PluginEntry or None
            The entry; a lazy registry loads the entry point of that name first and every other only when
            the name is not there.
        """
        registered = self._lazy_lookup(kind, name, exact=True)
        return None if registered is None else self._entries[kind][registered]

    def remove(self, names: set[str]) -> list[PluginEntry]:
        """Drop every entry whose name or an alias has the :func:`plugin_id` of one of ``names``; those dropped."""
        ids = {plugin_id(n) for n in names}
        dropped = []
        for kind in KINDS:
            for registered, entry in list(self._entries[kind].items()):
                if ids & {plugin_id(s) for s in (registered, *_aliases(entry.cls))}:
                    dropped.append(self._entries[kind].pop(registered))
        return dropped

    def names(self, kind: str, available_only: bool = False) -> list[str]:
        """Registered names of one kind, sorted (loads every plugin first)."""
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
        """Every entry, by kind then name (loads every plugin first)."""
        return [self.entries[k][n] for k in KINDS for n in sorted(self.entries[k])]


class RegisteredNames:
    """The registered names of one kind whose class is a subclass of ``base``, as a collection that loads lazily.

    ``name in names`` looks up that one name (:meth:`PluginRegistry.registered`: exactly as registered, its
    plugin loaded alone when the registry is lazy); iterating or ``len`` lists them all (every plugin loaded).
    A scene reader takes it as its known robot models without the listing's cost.
    """

    def __init__(self, registry: PluginRegistry, kind: str, base: type) -> None:
        self.registry, self.kind, self.base = registry, kind, base

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        entry = self.registry.registered(self.kind, name)
        return entry is not None and issubclass(entry.cls, self.base)

    def _all(self) -> list[str]:
        return [n for n in self.registry.names(self.kind) if issubclass(self.registry.entries[self.kind][n].cls, self.base)]

    def __iter__(self) -> Iterator[str]:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())
