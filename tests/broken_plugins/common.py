"""Plugins whose declaration is wrong: each must fail ``check_declaration``, whatever its kind.

The faults are the ones a first plugin has: a name that is not one word, an
empty description, help for an option that does not exist (a typo), modules
given as a string, an ``__init__`` that forgets ``super().__init__`` or wants
an argument the options cannot give, an option whose default lies outside the
domain it declares.
"""

from __future__ import annotations

from typing import Any

from modcore.options import Option
from modcore_plugins.encodings.bigm import BigMEncoding
from modcore_plugins.backends.scip import ScipBackend
from modcore_plugins.dynamics.single_integrator import SingleIntegrator
from modcore_plugins.strategies.sliced.uniform import UniformSlicing


class SpacedNameSlicing(UniformSlicing):
    """Uniform slicing registered as ``"broken uniform"``: a config cannot name it as one word.

    Must fail ``check_declaration`` (the name is the registry key).
    """

    name = "broken uniform"
    description = "broken on purpose: a name with a space"
    must_fail = "check_declaration"


class BlankDescriptionEncoding(BigMEncoding):
    """Big-M with a description of blanks: ``modcore plugins`` shows nothing for it.

    Must fail ``check_declaration``.
    """

    name = "broken_blank_description"
    description = "   "
    must_fail = "check_declaration"


class MisspeltOptionHelpEncoding(BigMEncoding):
    """Big-M whose ``option_help`` documents ``bigM``, an option that does not exist (it is ``big_m``).

    Must fail ``check_declaration``: help for an option the plugin does not take.
    """

    name = "broken_misspelt_option_help"
    description = "broken on purpose: help for a misspelt option"
    option_help = {"big_m": "override the derived M", "bigM": "the same, misspelt"}
    must_fail = "check_declaration"


class DefaultOutsideDomainEncoding(BigMEncoding):
    """Big-M declaring ``big_m`` as a number > 0 whose default is 0.0, meant as "derive M".

    The core checks only the values a config gives, so the default goes through
    unchecked and the encoding writes its rows with M = 0, which cuts off
    feasible points (the encoding checks see that after a solve).  Must fail
    ``check_declaration``, before any solve: the default is outside the option's
    own domain.
    """

    name = "broken_default_outside_domain"
    description = "broken on purpose: the default of big_m is 0, outside its domain > 0"
    option_spec = {"big_m": Option(float, 0.0, above=0, help="override the derived M (0: derive it)")}
    must_fail = "check_declaration"


class ModulesAsStringBackend(ScipBackend):
    """SCIP declaring ``requires_modules = "pyscipopt"``: a string, so each letter is looked up as a module.

    Must fail ``check_declaration``.
    """

    name = "broken_modules_as_string"
    description = "broken on purpose: requires_modules is a str"
    requires_modules = "pyscipopt"  # type: ignore[assignment]
    must_fail = "check_declaration"


class ForgetsSuperInitBackend(ScipBackend):
    """SCIP with an ``__init__`` that keeps its own setting and never calls ``super().__init__``.

    The instance has no ``options``; a config's ``[backend_options]`` is lost.
    Must fail ``check_declaration``.
    """

    name = "broken_forgets_super_init"
    description = "broken on purpose: __init__ skips the base class"
    must_fail = "check_declaration"

    def __init__(self, **options: Any) -> None:  # noqa: D107 - the fault is here
        self.presolve = options.get("presolve", True)


class NeedsArgumentEncoding(BigMEncoding):
    """Big-M whose constructor needs a positional ``margin``: it cannot be made from a config's options.

    Must fail ``check_declaration``.
    """

    name = "broken_needs_argument"
    description = "broken on purpose: the constructor needs an argument"
    must_fail = "check_declaration"

    def __init__(self, margin: float, **options: Any) -> None:
        super().__init__(**options)
        self.margin = margin


class UndescribedDynamics(SingleIntegrator):
    """A single integrator registered without a description (it inherits none it can show as its own).

    Must fail ``check_declaration``.
    """

    name = "broken_undescribed"
    description = ""
    must_fail = "check_declaration"
