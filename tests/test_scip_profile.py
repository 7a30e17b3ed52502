"""The ``scip`` backend's option ``profile``: its table reaches SCIP, raw ``parameters`` override it, a bad name is refused."""

from __future__ import annotations

import pytest

import modcore
from conftest import SOLVER_TIME_LIMIT
from modcore.backend import SolveOptions
from modcore.errors import ConfigError
from modcore.plugin import default_registry
from modcore.testing.references import reference_problem

pyscipopt = pytest.importorskip("pyscipopt")

from modcore_plugins.backends.scip.profiles import MOD_PROFILE, PROFILES  # noqa: E402


def _scip_after_parameters(**options: object):  # type: ignore[no-untyped-def]
    """A fresh SCIP model after the backend (made with ``options``) has set its parameters on it."""
    backend = default_registry().get("backend", "scip")(**options)
    scip = pyscipopt.Model()
    scip.hideOutput()
    backend._set_parameters(scip, SolveOptions(), 0.0)
    return scip


def test_mod_profile_sets_every_parameter_of_its_table() -> None:
    defaults = _scip_after_parameters()
    scip = _scip_after_parameters(profile="mod")
    assert MOD_PROFILE, "the mod profile sets no parameter"
    for key, value in MOD_PROFILE.items():
        assert scip.getParam(key) == value, key
        assert defaults.getParam(key) != value, f"{key}: the default profile must leave SCIP's own value"


def test_default_profile_sets_nothing_and_is_the_default() -> None:
    assert PROFILES["default"] == {}
    assert default_registry().get("backend", "scip")().options["profile"] == "default"


def test_raw_parameters_override_the_profile() -> None:
    key, value = next(iter(MOD_PROFILE.items()))
    other = pyscipopt.Model().getParam(key)  # SCIP's own value, different from the profile's
    assert other != value
    scip = _scip_after_parameters(profile="mod", parameters={key: other})
    assert scip.getParam(key) == other
    for rest, kept in list(MOD_PROFILE.items())[1:]:
        assert scip.getParam(rest) == kept, rest


def test_unknown_profile_is_refused_in_one_line_naming_the_option_and_the_choices() -> None:
    with pytest.raises(ConfigError) as refused:
        default_registry().get("backend", "scip")(profile="fast")
    message = str(refused.value)
    assert "\n" not in message
    assert "'profile'" in message and "'default'" in message and "'mod'" in message and "'fast'" in message


@pytest.mark.solver
def test_mod_profile_proves_the_known_optimum_of_corridor_small() -> None:
    problem = reference_problem("corridor_small")
    result = modcore.solve(problem.scene, backend="scip", backend_options={"profile": "mod"},
                           time_limit=SOLVER_TIME_LIMIT, threads=1)
    assert result.status is modcore.Status.OPTIMAL, result.message
    assert result.objective == pytest.approx(problem.objective, rel=1e-4)
    check = modcore.verify(problem.scene, result)
    assert check.ok, check.failures
