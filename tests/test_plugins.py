"""Plugins: the registry, loading and breaking, light imports, and misbehaving backends."""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
import types
from typing import Any, Callable

import numpy as np
import pytest

import modcore
from conftest import MODCORE_SCRIPT, go_around_scene, straight_line_result
from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status
from modcore.config import SolveConfig
from modcore.dynamics import RobotDynamics
from modcore.encoding import CollisionEncoding
from modcore.errors import CapabilityError, PluginError
from modcore.model import MIQPModel
from modcore.planner import Planner
from modcore.plugin import PluginRegistry, build_registry, hookimpl
from modcore.plugin import spec as hookspecs

SOLVER_MODULES = ("pyscipopt", "ortools", "cvxpy", "qpsolvers", "modcore_plugins")


def plugin_object(**hooks: Callable[..., None]) -> types.ModuleType:
    """A plugin module made of hook functions, as a third party's would be (hooks take ``registry``)."""
    module = types.ModuleType("modcore_test_plugin")
    for name, fn in hooks.items():
        setattr(module, name, hookimpl(fn))
    return module


def make_backend(name: str, solve: Callable[[MIQPModel, SolveOptions], Any], **capabilities: Any) -> type[Backend]:
    """A Backend subclass named ``name`` whose solve is ``solve``."""

    def solve_method(self: Backend, model: MIQPModel, options: SolveOptions) -> Any:
        return solve(model, options)

    return type(
        f"Backend_{name}",
        (Backend,),
        {"name": name, "capabilities": Capabilities(**capabilities), "solve": solve_method, "description": "test"},
    )


def registry_with_backend(backend: type[Backend]) -> PluginRegistry:
    """The installed plugins plus one test plugin that registers ``backend``."""
    registry = build_registry(extra_plugins=[("test_backend", plugin_object(modcore_register_backends=lambda registry: registry.add_backend(backend)))])
    assert not registry.broken, registry.broken
    return registry


def _python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env={**os.environ, **env}
    )


# ---- the registry ----------------------------------------------------------------------


def test_registry_refuses_a_name_taken_twice() -> None:
    registry = PluginRegistry()
    first = make_backend("twin", lambda m, o: BackendResult(Status.NO_SOLUTION))
    second = make_backend("twin", lambda m, o: BackendResult(Status.NO_SOLUTION))
    registry.source = "one"
    registry.add_backend(first)
    registry.source = "two"
    with pytest.raises(PluginError) as info:
        registry.add_backend(second)
    message = str(info.value)
    assert "backend name 'twin' is taken twice" in message
    assert "'one'" in message and "'two'" in message
    assert registry.get("backend", "twin") is first
    # the same name in another kind is no clash
    encoding = type("Enc", (CollisionEncoding,), {"name": "twin", "encode": lambda self, m, c: None})
    registry.add_encoding(encoding)
    assert registry.get("encoding", "twin") is encoding


def test_a_plugin_reusing_a_built_in_name_is_broken_and_the_built_in_stays() -> None:
    impostor = make_backend("scip", lambda m, o: BackendResult(Status.NO_SOLUTION))
    registry = build_registry(
        extra_plugins=[("impostor", plugin_object(modcore_register_backends=lambda registry: registry.add_backend(impostor)))]
    )
    broken = {b.name: b.reason for b in registry.broken}
    assert "impostor" in broken
    assert "backend name 'scip' is taken twice" in broken["impostor"]
    assert registry.entries["backend"]["scip"].source == "scip"
    assert registry.get("backend", "scip") is not impostor


@pytest.mark.parametrize(
    ("register", "fragment"),
    [
        (lambda r: r.add_backend(type("NoSolve", (Backend,), {"name": "nosolve", "capabilities": Capabilities()})), "does not implement solve"),
        (lambda r: r.add_backend(type("Unnamed", (Backend,), {"solve": lambda s, m, o: None, "capabilities": Capabilities()})), "without a name"),
        (lambda r: r.add_backend(type("Empty", (Backend,), {"name": "", "solve": lambda s, m, o: None})), "without a name"),
        (lambda r: r.add_backend(type("Plain", (), {"name": "plain", "solve": lambda s, m, o: None})), "not a subclass of Backend"),
        (lambda r: r.add_backend(make_backend("instance", lambda m, o: None)()), "not a subclass of Backend"),
        (lambda r: r.add_encoding(make_backend("wrongkind", lambda m, o: None)), "not a subclass of CollisionEncoding"),
        (lambda r: r.add_dynamics(type("NoMatrices", (RobotDynamics,), {"name": "nomatrices"})), "does not implement"),
    ],
    ids=["abstract", "unnamed", "empty-name", "not-a-subclass", "an-instance", "wrong-kind", "abstract-dynamics"],
)
def test_bad_registrations_are_refused(register: Callable[[PluginRegistry], None], fragment: str) -> None:
    with pytest.raises(PluginError, match=fragment):
        register(PluginRegistry())
    # through a hook: the plugin is listed as broken, with the reason, and the rest loads
    registry = build_registry(extra_plugins=[("bad", plugin_object(modcore_register_backends=lambda registry: register(registry)))])
    reasons = [b.reason for b in registry.broken if b.name == "bad"]
    assert reasons and fragment in reasons[0]
    assert "scip" in registry.names("backend") and "bigm" in registry.names("encoding")


def test_a_plugin_whose_hook_raises_is_broken_and_the_others_load() -> None:
    def explode(registry: PluginRegistry) -> None:
        raise RuntimeError("boom")

    registry = build_registry(extra_plugins=[("exploding", plugin_object(modcore_register_encodings=explode))])
    broken = {b.name: b.reason for b in registry.broken}
    assert broken == {"exploding": "hook modcore_register_encodings raised RuntimeError: boom"}
    assert "scip" in registry.names("backend")
    assert "bigm" in registry.names("encoding")
    assert {"single_integrator", "double_integrator", "obstacle"} <= set(registry.names("dynamics"))


def test_a_plugin_with_a_malformed_hook_is_broken_and_the_others_load() -> None:
    # pluggy refuses a hookimpl whose arguments the hookspec does not have (PluginValidationError)
    bad = plugin_object(modcore_register_backends=lambda reg: None)
    registry = build_registry(extra_plugins=[("malformed", bad)])
    broken = {b.name: b.reason for b in registry.broken}
    assert "malformed" in broken and "reg" in broken["malformed"]
    assert "scip" in registry.names("backend")


def test_a_plugin_that_fails_to_import_is_broken_and_the_others_load(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.metadata.entry_points
    ghost = importlib.metadata.EntryPoint(name="ghost", value="modcore_test_no_such_module", group="modcore")

    def entry_points(**selection: Any) -> Any:
        found = list(real(**selection))
        return found + [ghost] if selection.get("group") == "modcore" else found

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    registry = build_registry()
    broken = {b.name: b.reason for b in registry.broken}
    assert "ghost" in broken
    assert broken["ghost"].startswith("cannot be loaded: ModuleNotFoundError")
    assert "scip" in registry.names("backend") and "uniform" in registry.names("slicing")


def test_disabling_one_plugin_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MODCORE_DISABLE_PLUGINS", "scip, uniform")
    registry = build_registry()
    assert "scip" not in registry.names("backend")
    assert "uniform" not in registry.names("slicing")
    assert "bigm" in registry.names("encoding")
    with pytest.raises(PluginError, match="backend 'scip' not found"):
        registry.get("backend", "scip")


@pytest.mark.parametrize("spelling", ["bigm-tight", "bigm_tight", "scip, bigm-tight "])
def test_disabling_takes_the_registered_name_in_either_spelling(monkeypatch: pytest.MonkeyPatch, spelling: str) -> None:
    monkeypatch.setenv("MODCORE_DISABLE_PLUGINS", spelling)
    registry = build_registry()
    assert "bigm-tight" not in registry.names("encoding")
    assert "bigm" in registry.names("encoding") and "hull" in registry.names("encoding")


def test_disabling_an_old_alias_disables_the_plugin(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MODCORE_DISABLE_PLUGINS", "warmstart")
    registry = build_registry()
    assert "capped" not in registry.names("slicing") and "uniform" in registry.names("slicing")
    with pytest.raises(PluginError, match="slicing 'warmstart' not found"):
        registry.get("slicing", "warmstart")


def test_disabling_a_name_registered_under_another_entry_point(monkeypatch: pytest.MonkeyPatch) -> None:
    # a third-party plugin (entry point "pack") registering two backends: one of them is disabled by its name
    one = make_backend("pack-one", lambda m, o: BackendResult(Status.NO_SOLUTION))
    two = make_backend("pack-two", lambda m, o: BackendResult(Status.NO_SOLUTION))

    def register(registry: PluginRegistry) -> None:
        registry.add_backend(one)
        registry.add_backend(two)

    monkeypatch.setenv("MODCORE_DISABLE_PLUGINS", "pack_one")
    registry = build_registry(extra_plugins=[("pack", plugin_object(modcore_register_backends=register))])
    assert "pack-one" not in registry.names("backend") and "pack-two" in registry.names("backend")


def test_a_registered_name_is_found_in_either_spelling_and_by_its_alias() -> None:
    registry = build_registry()
    assert registry.get("encoding", "bigm_tight") is registry.get("encoding", "bigm-tight")
    capped = registry.get("slicing", "capped")
    assert registry.get("slicing", "warmstart") is capped
    assert registry.canonical("slicing", "warmstart") == "capped"
    assert "warmstart" not in registry.names("slicing")


def test_an_alias_or_spelling_taken_twice_is_refused() -> None:
    registry = PluginRegistry()
    registry.source = "one"
    old = make_backend("fresh", lambda m, o: BackendResult(Status.NO_SOLUTION))
    old.aliases = ("stale",)
    registry.add_backend(old)
    registry.source = "two"
    for name in ("stale", "fresh"):
        with pytest.raises(PluginError, match=f"backend name '{name}' is taken twice"):
            registry.add_backend(make_backend(name, lambda m, o: None))
    hyphen = make_backend("my-backend", lambda m, o: None)
    registry.add_backend(hyphen)
    with pytest.raises(PluginError, match="backend name 'my_backend' is taken twice"):
        registry.add_backend(make_backend("my_backend", lambda m, o: None))
    # aliases are the class's own: a subclass under a new name does not inherit them
    registry.add_backend(type("Child", (old,), {"name": "child"}))
    assert registry.canonical("backend", "stale") == "fresh"
    with pytest.raises(PluginError, match="not a tuple of names"):
        registry.add_backend(type("Bad", (old,), {"name": "bad", "aliases": "stale"}))


def test_one_name_per_built_in_plugin() -> None:
    """Module (or subpackage) = entry point = registered name, ``-`` as ``_``: helpers live inside a backend's package."""
    from pathlib import Path

    from modcore.plugin.registry import plugin_id

    root = Path(__file__).resolve().parents[1] / "plugins" / "modcore_plugins"
    points = {ep.name: ep.value for ep in importlib.metadata.entry_points(group="modcore")
              if ep.value.startswith("modcore_plugins.")}
    registry = build_registry()
    for entry in registry.all_entries():
        if entry.cls.__module__.startswith("modcore_plugins."):
            assert entry.source == plugin_id(entry.name), (entry.kind, entry.name, entry.source)
            assert points[entry.source].rsplit(".", 1)[-1] == entry.source, points[entry.source]
    modules = {path.stem for folder in ("backends", "encodings", "strategies/sliced", "strategies/exact", "dynamics")
               for path in (root / folder).glob("*.py") if path.stem != "__init__"}
    packages = {path.parent.name for path in (root / "backends").glob("*/__init__.py")}
    assert modules | packages == set(points), "every module by kind is one plugin with an entry point of its name"
    assert [p.name for p in root.glob("*.py")] == ["__init__.py"], "no plugin outside the folders by kind"


def test_a_plugin_needing_a_missing_module_is_listed_unavailable() -> None:
    needy = make_backend("needy", lambda m, o: BackendResult(Status.NO_SOLUTION))
    needy.requires_modules = ("modcore_test_module_not_installed",)
    registry = registry_with_backend(needy)
    entry = registry.entries["backend"]["needy"]
    # no extra of any distribution requires the module: the command names it
    assert entry.availability() == (False, "not installed: modcore_test_module_not_installed; "
                                           "pip install modcore_test_module_not_installed")
    assert "needy" in registry.names("backend") and "needy" not in registry.names("backend", available_only=True)
    with pytest.raises(PluginError, match=r"backend 'needy' is unavailable \(not installed: modcore_test_module_not_installed; "
                                          r"pip install modcore_test_module_not_installed\); available: .*scip"):
        registry.get("backend", "needy")


@pytest.mark.parametrize(
    ("missing", "command"),
    [
        (("ortools",), 'pip install "modcore[cpsat]"'),
        (("ortools", "qpsolvers"), 'pip install "modcore[cpsat]"'),
        (("qpsolvers",), 'pip install "modcore[qp]"'),
        (("pyscipopt",), 'pip install "modcore[scip]"'),
        (("cvxpy",), 'pip install "modcore[cvxpy]"'),
        (("cvxpy", "ortools"), 'pip install "modcore[all]"'),
    ],
)
def test_a_missing_solver_is_reported_with_the_extra_that_installs_it(
    monkeypatch: pytest.MonkeyPatch, missing: tuple[str, ...], command: str
) -> None:
    """A plugin of the modcore distribution whose solver is missing names the smallest extra that has it."""
    from modcore.plugin import registry as registry_module

    needy = make_backend("needy", lambda m, o: BackendResult(Status.NO_SOLUTION))
    needy.requires_modules = missing
    needy.__module__ = "modcore_plugins.backends.needy"  # shipped by the modcore distribution, as the built-ins
    monkeypatch.setattr(registry_module, "_module_installed", lambda module: module not in missing)
    ok, why = registry_module.PluginEntry("backend", "needy", needy, "needy").availability()
    assert not ok and why == f"not installed: {', '.join(missing)}; {command}"


def test_modcore_plugins_lists_a_missing_solver_with_its_pip_command(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The listing a user sees when OR-Tools is not installed: cpsat unavailable, with the command; scip available."""
    from modcore.cli import main
    from modcore.plugin import registry as registry_module

    monkeypatch.setattr(registry_module, "_module_installed", lambda module: module != "ortools")
    assert main(["plugins"]) == 0
    lines = {line.split()[1]: line for line in capsys.readouterr().out.splitlines()[1:] if line.startswith("backend")}
    assert 'unavailable (not installed: ortools; pip install "modcore[cpsat]")' in lines["cpsat"], lines["cpsat"]
    assert " available " in lines["scip"] and " available " in lines["qpsolvers"]


def test_every_solver_is_an_extra_and_the_core_needs_none() -> None:
    """pyproject.toml: no solver among the core's dependencies; each built-in's modules come with an extra."""
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    core = {dep.split(">")[0].split("[")[0].strip() for dep in project["dependencies"]}
    assert not core & {"pyscipopt", "ortools", "cvxpy", "qpsolvers", "osqp"}, core
    assert {"scip", "cpsat", "cvxpy", "qp", "all"} <= set(project["optional-dependencies"])
    for entry in build_registry().all_entries():
        if entry.cls.__module__.startswith("modcore_plugins.") and entry.cls.requires_modules:
            from modcore.plugin.install import install_command

            assert install_command(entry.cls, list(entry.cls.requires_modules)).startswith('pip install "modcore['), entry.name


def test_every_hook_is_prefixed_documented_and_in_the_architecture_doc() -> None:
    from pathlib import Path

    doc = (Path(__file__).parents[1] / "docs" / "architecture.md").read_text()
    hooks = [name for name in dir(hookspecs) if name.startswith("modcore_")]
    assert len(hooks) == 4
    for name in hooks:
        assert getattr(hookspecs, name).__doc__, f"hook {name} has no docstring"
        assert name in doc, f"hook {name} is missing from docs/architecture.md"


# ---- light imports, in fresh interpreters ----------------------------------------------------------


def test_import_modcore_imports_no_solver_and_no_plugin() -> None:
    code = f"import json, sys, modcore; print(json.dumps(sorted(m for m in {SOLVER_MODULES + ('matplotlib',)!r} if m in sys.modules)))"
    done = _python(code)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == []


def test_listing_the_plugins_imports_no_solver() -> None:
    code = (
        "import json, sys\n"
        "from modcore.plugin import default_registry\n"
        "entries = default_registry().all_entries()\n"
        "[e.availability() for e in entries]\n"
        f"print(json.dumps(sorted(m for m in {SOLVER_MODULES[:-1]!r} if m in sys.modules)))"
    )
    done = _python(code)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == []


def test_everything_disabled_still_imports_and_lists() -> None:
    done = _python(
        "import modcore\nfrom modcore.plugin import default_registry\nprint(len(default_registry().all_entries()))",
        MODCORE_DISABLE_PLUGINS="*",
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "0"
    env = {**os.environ, "MODCORE_DISABLE_PLUGINS": "*"}
    done = subprocess.run([str(MODCORE_SCRIPT), "plugins"], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0].split()[:2] == ["kind", "name"]
    assert "scip" not in done.stdout and "bigm" not in done.stdout


# ---- misbehaving backends through the planner ------------------------------------------------------


def _solve_with(backend: type[Backend]) -> modcore.Result:
    return Planner(SolveConfig(backend=backend.name), registry_with_backend(backend)).solve(go_around_scene())


def _raise(model: MIQPModel, options: SolveOptions) -> BackendResult:
    raise RuntimeError("solver exploded")


@pytest.mark.parametrize(
    ("solve", "fragment"),
    [
        (_raise, "backend 'bad' failed: RuntimeError: solver exploded"),
        (lambda m, o: None, "backend 'bad' returned NoneType, not a BackendResult"),
        (lambda m, o: {"status": "optimal"}, "returned dict, not a BackendResult"),
        (lambda m, o: BackendResult(Status.OPTIMAL), "reported optimal without a solution vector"),
        (lambda m, o: BackendResult(Status.FEASIBLE, x=np.zeros(3)), "reported feasible without a solution vector"),
        (lambda m, o: BackendResult(Status.OPTIMAL, x=np.full(m.n_variables, np.nan)), "non-finite"),
        (lambda m, o: BackendResult(Status.OPTIMAL, x=np.zeros(m.n_variables)), "rejected by the verifier"),
    ],
    ids=["raises", "returns-none", "returns-dict", "no-vector", "wrong-length", "nan-vector", "zeros"],
)
def test_a_misbehaving_backend_becomes_an_error_result(solve, fragment: str) -> None:  # type: ignore[no-untyped-def]
    result = _solve_with(make_backend("bad", solve))
    assert result.status is Status.ERROR
    assert fragment in result.message, result.message
    assert not result.has_solution and result.objective is None
    assert json.loads(result.to_json())["status"] == "error"


def _vector_of(model: MIQPModel, through: bool, objective: float | None = None) -> BackendResult:
    """A backend's answer: the straight-line trajectory (through the obstacle or around it) as a model vector."""
    scene = go_around_scene()
    hand = straight_line_result(scene, through=through)
    x = np.zeros(model.n_variables)
    x[model.blocks["robot_state"]] = hand.robot
    x[model.blocks["robot_control"]] = hand.controls
    x[model.blocks["robot_step"]] = np.diff(hand.robot, axis=0)
    x[model.blocks["obstacle_state"]] = hand.obstacle_array(scene)
    x[model.blocks["obstacle_velocity"]] = 0.0
    x[model.blocks["bigm_side"]] = 1.0
    x[model.blocks["bigm_side"][..., 0]] = 0.0  # claims, falsely, a side for every step
    return BackendResult(Status.OPTIMAL, x=x, objective=objective, best_bound=objective, gap=0.0)


def test_a_backend_returning_a_colliding_solution_is_reported_as_error() -> None:
    result = _solve_with(make_backend("liar", lambda m, o: _vector_of(m, through=True)))
    assert result.status is Status.ERROR
    assert "solution rejected by the verifier" in result.message
    assert "overlaps obstacle 'A'" in result.message
    assert result.robot is None and result.obstacles is None and result.objective is None
    assert result.verification["ok"] is False
    assert result.verification["separation_violation"] == pytest.approx(0.2)


def test_a_backend_objective_is_never_copied_into_the_result() -> None:
    result = _solve_with(make_backend("boaster", lambda m, o: _vector_of(m, through=False, objective=-5.0)))
    assert result.status is Status.OPTIMAL, result.message  # the trajectory itself is valid
    scene = go_around_scene()
    expected = straight_line_result(scene, through=False).objective
    assert result.objective == pytest.approx(expected)
    assert result.extra["backend_objective"] == -5.0
    assert result.verification["ok"]


def test_capabilities_are_checked_before_dispatch() -> None:
    calls: list[int] = []

    def solve(model: MIQPModel, options: SolveOptions) -> BackendResult:
        calls.append(1)
        return BackendResult(Status.NO_SOLUTION)

    continuous = make_backend("continuous", solve, binary=False)
    with pytest.raises(CapabilityError, match="backend 'continuous' cannot take binary variables"):
        _solve_with(continuous)
    linear = make_backend("linear", solve, quadratic_objective=False)
    with pytest.raises(CapabilityError, match="a quadratic objective"):
        _solve_with(linear)
    assert calls == []
