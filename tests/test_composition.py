"""Composition through the Planner: a plugin that uses another finds it in the Planner's registry.

``lazy`` (over its base encoding), ``cpsat`` (over its polish backend) and
``capped`` (over ``uniform`` and ``cpsat``) are bound to the registry the
Planner was given (:meth:`modcore.options.Configurable.bind`); a plugin
missing or disabled there is refused at once, never taken from the
process-wide registry.  An encoding's ``requires`` and a strategy's need of
warm starts are checked in ``Planner.__init__``, before any model is built.
"""

from __future__ import annotations

import pytest

import modcore
import modcore.planner
from modcore.backend import Capabilities
from modcore.errors import CapabilityError, ConfigError
from modcore.plugin import hookimpl
from modcore.plugin.manager import build_registry
from modcore.plugin.registry import PluginRegistry


def _without(*names: str) -> PluginRegistry:
    """The installed plugins less ``names`` (a test registry, not the process-wide one)."""
    registry = build_registry()
    assert registry.remove(set(names)), f"none of {names} is installed"
    return registry


@pytest.fixture
def no_build(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if the Planner builds a model."""
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a model was built before the refusal")

    monkeypatch.setattr(modcore.planner, "build_model", refuse)


def test_lazy_refuses_a_base_missing_from_the_planners_registry() -> None:
    registry = _without("bigm-tight")
    assert modcore.plugin.default_registry().find("encoding", "bigm-tight") is not None  # the global one has it
    with pytest.raises(ConfigError, match=r"encoding 'lazy': option 'base' = 'bigm-tight': encoding 'bigm-tight' "
                                          r"not found; installed: .*bigm") as info:
        modcore.Planner(modcore.SolveConfig(encoding="lazy"), registry)
    installed = str(info.value).split("installed: ")[1].split(", ")
    assert "bigm-tight" not in installed and "bigm" in installed


def test_lazy_takes_its_base_from_the_planners_registry() -> None:
    registry = build_registry()
    bigm = registry.get("encoding", "bigm")
    substitute = type("SubstituteTight", (bigm,), {"name": "bigm-tight", "__module__": __name__})
    registry.remove({"bigm-tight"})
    registry.add_encoding(substitute)
    planner = modcore.Planner(modcore.SolveConfig(encoding="lazy"), registry)
    assert type(planner.encoding.base) is substitute
    assert planner.encoding.registry is registry


def test_a_disabled_plugin_is_not_used_by_a_composing_one(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MODCORE_DISABLE_PLUGINS", "bigm_tight,qpsolvers,uniform")
    registry = build_registry()
    with pytest.raises(ConfigError, match="option 'base' = 'bigm-tight'"):
        modcore.Planner(modcore.SolveConfig(encoding="lazy", slicing="receding"), registry)
    with pytest.raises(ConfigError, match="backend 'cpsat' needs the 'qpsolvers' backend plugin.*not found"):
        modcore.Planner(modcore.SolveConfig(backend="cpsat", encoding="bigm", slicing="receding"), registry)
    with pytest.raises(ConfigError, match="slicing 'capped': option 'incumbent' = 'uniform' needs slicing 'uniform'"):
        modcore.Planner(modcore.SolveConfig(slicing="capped", encoding="bigm"), registry)
    assert modcore.Planner(modcore.SolveConfig(backend="cpsat", encoding="bigm", slicing="receding",
                                               backend_options={"polish": False}), registry)


def test_capped_refuses_a_missing_cpsat_incumbent_at_once() -> None:
    with pytest.raises(ConfigError, match="option 'incumbent' = 'cpsat' needs backend 'cpsat'"):
        modcore.Planner(modcore.SolveConfig(slicing="capped", slicing_options={"incumbent": "cpsat"}),
                        _without("cpsat"))


class _NoIndicators(modcore.backend.Backend):
    """A backend without indicator rows or warm starts (never solves: the refusal comes first)."""

    name = "no_indicators"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=False, indicator=False)

    def solve(self, model, options):  # type: ignore[no-untyped-def]
        raise AssertionError("the refusal should have come before any solve")


class _Plugin:
    @hookimpl
    def modcore_register_backends(self, registry) -> None:  # type: ignore[no-untyped-def]
        registry.add_backend(_NoIndicators)


def _capable(message: str) -> list[str]:
    return message.split("installed backends that do: ")[1].split(", ")


def test_an_encodings_requirement_is_refused_before_any_build(no_build: None) -> None:
    registry = build_registry(extra_plugins=[("no-indicators", _Plugin())])
    with pytest.raises(CapabilityError, match="encoding 'indicator' needs indicator rows, which backend "
                                              "'no_indicators' does not declare; installed backends that do: ") as info:
        modcore.Planner(modcore.SolveConfig(backend="no_indicators", encoding="indicator"), registry)
    capable = _capable(str(info.value))
    assert "scip" in capable and "no_indicators" not in capable
    assert all(registry.get("backend", name).capabilities.indicator for name in capable)


def test_lazy_inherits_its_bases_requirement(no_build: None) -> None:
    registry = build_registry(extra_plugins=[("no-indicators", _Plugin())])
    with pytest.raises(CapabilityError, match="encoding 'lazy' needs indicator rows.*that do: .*scip"):
        modcore.Planner(modcore.SolveConfig(backend="no_indicators", encoding="lazy",
                                            encoding_options={"base": "indicator"}), registry)


def test_cvxpy_with_indicator_is_refused_at_once(no_build: None) -> None:
    registry = build_registry()
    if not registry.find("backend", "cvxpy") or not registry.find("backend", "cvxpy").available:
        pytest.skip("cvxpy is not installed")
    with pytest.raises(CapabilityError, match="encoding 'indicator' needs indicator rows, which backend 'cvxpy' "
                                              "does not declare; installed backends that do: .*scip"):
        modcore.Planner(modcore.SolveConfig(backend="cvxpy", encoding="indicator"), registry)


def test_a_strategy_that_needs_warm_starts_is_refused_before_any_build(no_build: None) -> None:
    registry = build_registry(extra_plugins=[("no-indicators", _Plugin())])
    with pytest.raises(CapabilityError, match="slicing 'capped' needs warm starts, which backend 'no_indicators' "
                                              "does not declare; installed backends that do: ") as info:
        modcore.Planner(modcore.SolveConfig(backend="no_indicators", slicing="capped"), registry)
    capable = _capable(str(info.value))
    assert "scip" in capable
    assert all(registry.get("backend", name).capabilities.warm_start for name in capable)
