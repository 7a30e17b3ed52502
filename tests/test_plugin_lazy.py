"""The lazy registry: a lookup imports the entry point of its name only; anything else falls back to loading all."""

from __future__ import annotations

import importlib.metadata
import itertools
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest

from modcore.errors import PluginError
from modcore.plugin import build_registry, default_registry

_COUNTER = itertools.count()

PLUGIN_TEMPLATE = '''
from modcore.backend import Backend, BackendResult, Capabilities, Status
from modcore.plugin import hookimpl


def _make(name, aliases=()):
    def solve(self, model, options):
        return BackendResult(Status.NO_SOLUTION)

    return type("Backend_" + name.replace("-", "_"), (Backend,),
                {{"name": name, "aliases": tuple(aliases), "capabilities": Capabilities(), "solve": solve,
                  "description": "lazy-registry test", "__module__": __name__}})


CLASSES = [_make(name, aliases) for name, aliases in {backends!r}]
globals().update({{cls.__name__: cls for cls in CLASSES}})  # importable by name (pickle)


@hookimpl
def modcore_register_backends(registry):
    for cls in CLASSES:
        registry.add_backend(cls)
'''


class FakePlugins:
    """Plugin modules written to a folder on sys.path, offered as the only ``modcore`` entry points."""

    def __init__(self, folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        self.folder, self.prefix = folder, f"modcore_lazytest_{os.getpid()}_{next(_COUNTER)}"
        self.points: list[importlib.metadata.EntryPoint] = []
        monkeypatch.syspath_prepend(str(folder))
        real = importlib.metadata.entry_points

        def entry_points(**selection: Any) -> Any:
            return list(self.points) if selection.get("group") == "modcore" else real(**selection)

        monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)

    def add(self, entry_point: str, *backends: str | tuple[str, tuple[str, ...]]) -> str:
        """An entry point named ``entry_point`` whose module registers ``backends`` (a name, or a name and aliases)."""
        module = f"{self.prefix}_{entry_point}"
        pairs = [(b, ()) if isinstance(b, str) else b for b in backends]
        (self.folder / f"{module}.py").write_text(textwrap.dedent(PLUGIN_TEMPLATE.format(backends=pairs)))
        self.points.append(importlib.metadata.EntryPoint(name=entry_point, value=module, group="modcore"))
        return module

    def add_unimportable(self, entry_point: str) -> None:
        """An entry point whose module does not exist."""
        self.points.append(importlib.metadata.EntryPoint(name=entry_point, value=f"{self.prefix}_missing",
                                                         group="modcore"))

    def imported(self, module: str) -> bool:
        return module in sys.modules


@pytest.fixture
def fake(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> FakePlugins:
    monkeypatch.delenv("MODCORE_DISABLE_PLUGINS", raising=False)
    return FakePlugins(tmp_path, monkeypatch)


def test_a_lookup_imports_only_the_entry_point_of_its_name(fake: FakePlugins) -> None:
    alpha = fake.add("alpha", "alpha")
    beta = fake.add("beta", "beta")
    tight = fake.add("alpha_tight", "alpha-tight")
    registry = build_registry(lazy=True)
    assert not fake.imported(alpha) and not fake.imported(beta)
    assert registry.get("backend", "alpha").__module__ == alpha
    assert fake.imported(alpha) and not fake.imported(beta) and not fake.imported(tight)
    assert registry.find("backend", "alpha-tight") is not None  # the other spelling finds the entry point alpha_tight
    assert fake.imported(tight) and not fake.imported(beta)
    assert not registry.fully_loaded
    # listing loads the rest
    assert registry.names("backend") == ["alpha", "alpha-tight", "beta"]
    assert fake.imported(beta) and registry.fully_loaded


def test_a_name_without_its_own_entry_point_falls_back_to_loading_all(fake: FakePlugins) -> None:
    fake.add("alpha", "alpha")
    pack = fake.add("pack", "pack-one", "pack-two")
    renamed = fake.add("fresh", ("fresh", ("stale",)))
    registry = build_registry(lazy=True)
    assert registry.get("backend", "pack-two").__module__ == pack  # no entry point pack_two: all are loaded
    assert registry.fully_loaded and fake.imported(renamed)
    registry = build_registry(lazy=True)
    assert registry.canonical("backend", "stale") == "fresh"  # an alias is found by the full load
    with pytest.raises(PluginError, match=r"backend 'nothing' not found; installed: alpha, fresh, pack-one, pack-two"):
        build_registry(lazy=True).get("backend", "nothing")


def test_a_lazy_registry_still_refuses_a_name_taken_twice(fake: FakePlugins) -> None:
    """The entry point of the name is loaded first and keeps it; loading the rest reports the other as broken."""
    owner = fake.add("alpha", "alpha")
    fake.add("aaa", "alpha", "aaa")
    registry = build_registry(lazy=True)
    assert registry.get("backend", "alpha").__module__ == owner
    broken = {b.name: b.reason for b in registry.broken}  # loads everything
    assert list(broken) == ["aaa"] and "backend name 'alpha' is taken twice" in broken["aaa"]
    assert registry.entries["backend"]["alpha"].source == "alpha"
    # eagerly the clash is reported too (in entry-point name order, the first registered keeps the name)
    eager = build_registry()
    assert [b.name for b in eager.broken] == ["alpha"] and "taken twice" in eager.broken[0].reason


def test_a_broken_plugin_is_not_imported_by_a_lookup_but_reported_by_listing(fake: FakePlugins) -> None:
    fake.add("alpha", "alpha")
    fake.add_unimportable("ghost")
    registry = build_registry(lazy=True)
    registry.get("backend", "alpha")
    assert not registry.fully_loaded
    broken = {b.name: b.reason for b in registry.broken}
    assert broken["ghost"].startswith("cannot be loaded: ModuleNotFoundError")
    assert registry.names("backend") == ["alpha"]


def test_disabled_plugins_stay_out_of_a_lazy_registry(fake: FakePlugins, monkeypatch: pytest.MonkeyPatch) -> None:
    alpha = fake.add("alpha", "alpha")
    fake.add("pack", "pack-one", "pack-two")
    fake.add("fresh", ("fresh", ("stale",)))
    monkeypatch.setenv("MODCORE_DISABLE_PLUGINS", "alpha, pack_one, stale")
    registry = build_registry(lazy=True)
    with pytest.raises(PluginError, match="backend 'alpha' not found"):
        registry.get("backend", "alpha")
    assert not fake.imported(alpha)  # a disabled entry point is never imported
    registry = build_registry(lazy=True)
    assert registry.find("backend", "fresh") is None and registry.find("backend", "pack-one") is None
    assert registry.names("backend") == ["pack-two"]


def test_a_plugin_lookup_inside_a_hook_does_not_recurse(fake: FakePlugins) -> None:
    """A hook that looks a name up while its registry is loading sees what is loaded so far, and loading goes on."""
    fake.add("alpha", "alpha")
    registry = build_registry(lazy=True)
    seen: list[object] = []
    from modcore.plugin import hookimpl

    class Curious:
        @hookimpl
        def modcore_register_backends(self, registry: Any) -> None:
            seen.append(registry.find("backend", "nothing-here"))

    lazy = build_registry(extra_plugins=[("curious", Curious())], lazy=True)
    assert lazy.names("backend") == ["alpha"] and seen == [None]
    assert registry.get("backend", "alpha") is not None


def test_the_planner_and_the_scene_reader_import_only_the_plugins_they_name() -> None:
    """In a fresh interpreter: a Planner for cplex/bigm and a scene read import 5 of the built-in plugins, not 22."""
    scene = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "square.toml"
    code = (
        "import json, sys\n"
        "from modcore.cli.common import load_scene\n"
        "from modcore.config import SolveConfig\n"
        "from modcore.planner import Planner\n"
        "from modcore.plugin import default_registry\n"
        f"scene = load_scene({str(scene)!r})\n"
        "planner = Planner(SolveConfig(backend='scip', encoding='bigm'))\n"
        "planner.robot_dynamics(scene)\n"
        "print(json.dumps([default_registry().fully_loaded,"
        " sorted(e.source for kind in default_registry()._entries.values() for e in kind.values())]))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "MODCORE_DISABLE_PLUGINS"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    fully_loaded, sources = json.loads(done.stdout.strip().splitlines()[-1])
    assert not fully_loaded
    assert sources == ["bigm", "obstacle", "scip", "single_integrator", "uniform"]


def test_the_default_registry_is_lazy_and_lists_what_an_eager_one_does() -> None:
    registry = default_registry(refresh=True)
    try:
        eager = build_registry()
        assert [(e.kind, e.name, e.source) for e in registry.all_entries()] == \
            [(e.kind, e.name, e.source) for e in eager.all_entries()]
        assert [(b.name, b.reason) for b in registry.broken] == [(b.name, b.reason) for b in eager.broken]
    finally:
        default_registry(refresh=True)


def test_a_lazy_registry_pickles_with_everything_loaded(fake: FakePlugins) -> None:
    import pickle

    fake.add("alpha", "alpha")
    fake.add("beta", "beta")
    registry = build_registry(lazy=True)
    registry.get("backend", "alpha")
    copy = pickle.loads(pickle.dumps(registry))
    assert copy.fully_loaded and copy.names("backend") == ["alpha", "beta"]
    assert copy.get("backend", "beta") is registry.get("backend", "beta")
