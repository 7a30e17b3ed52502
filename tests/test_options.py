"""Plugin options: declared with type, default, domain and help (``modcore.options.Option``), checked by the core, shown by ``modcore plugins``."""

from __future__ import annotations

import contextlib
import io
import math

import pytest

from modcore.cli import main
from modcore.errors import ConfigError
from modcore.options import Configurable, Option, declaration_problems, declared_options


class Declared(Configurable):
    """A plugin declaring one option of each sort."""

    name = "declared"
    option_spec = {
        "share": Option(float, 0.25, above=0, below=1, help="share of the time limit"),
        "rounds": Option(int, 8, low=1, help="at most this many rounds"),
        "limit": Option(float | None, None, above=0, help="a bound, or none"),
        "source": Option(str, "uniform", choices=("uniform", "cpsat", "both"), help="where it comes from"),
        "cap": Option(bool, True, help="cut the model"),
        "table": Option(dict, {}, help="raw parameters"),
        "recap": Option(float, 0.3, low=0, below=1, help="restart share"),
    }


class OldStyle(Configurable):
    """A plugin declaring its options the older way, by defaults only."""

    name = "old_style"
    option_defaults = {"grid": 0.05, "workers": None, "mode": "fast", "params": {}}
    option_help = {"grid": "grid step"}


def test_defaults_and_help_are_derived_from_the_declarations() -> None:
    assert Declared.option_defaults == {"share": 0.25, "rounds": 8, "limit": None, "source": "uniform", "cap": True,
                                        "table": {}, "recap": 0.3}
    assert Declared.option_help["rounds"] == "at most this many rounds"
    assert Declared().options == Declared.option_defaults
    assert declaration_problems(Declared) == []


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [("rounds", 3, 3), ("limit", 2, 2.0), ("limit", None, None), ("source", "both", "both"), ("recap", 0, 0.0),
     ("share", 0.5, 0.5)],
    ids=["int", "int-as-float", "none", "choice", "low-inclusive", "inside"],
)
def test_values_in_the_domain_are_taken(key: str, value: object, expected: object) -> None:
    taken = Declared(**{key: value}).options[key]
    assert taken == expected and type(taken) is type(expected)


@pytest.mark.parametrize(
    ("key", "value", "domain"),
    [
        ("share", 0.0, "a finite float in (0, 1)"),
        ("share", 1.0, "a finite float in (0, 1)"),
        ("share", math.nan, "a finite float in (0, 1)"),
        ("share", "half", "a finite float in (0, 1)"),
        ("share", True, "a finite float in (0, 1)"),
        ("rounds", 0, "an int >= 1"),
        ("rounds", 2.0, "an int >= 1"),
        ("limit", -1.0, "a finite float > 0 or None"),
        ("limit", math.inf, "a finite float > 0 or None"),
        ("source", "cpast", "one of 'uniform', 'cpsat', 'both'"),
        ("cap", 1, "a bool"),
        ("cap", None, "a bool"),
        ("table", [1], "a dict"),
        ("recap", 1.0, "a finite float in [0, 1)"),
        ("recap", -0.1, "a finite float in [0, 1)"),
    ],
)
def test_a_value_outside_the_domain_is_refused_in_one_message(key: str, value: object, domain: str) -> None:
    with pytest.raises(ConfigError) as info:
        Declared(**{key: value})
    message = str(info.value)
    assert message.startswith(f"plugin 'declared': option {key!r} must be {domain}, got {value!r}"), message
    assert "'modcore plugins declared' lists the options" in message and "\n" not in message


def test_an_unknown_option_is_refused_naming_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="unknown option 'shares'; known options: cap, limit, recap"):
        Declared(shares=0.5)


def test_a_table_default_is_not_shared_between_instances() -> None:
    first, second = Declared(), Declared()
    first.options["table"]["x"] = 1
    assert second.options["table"] == {} and Declared.option_defaults["table"] == {}


def test_the_older_form_keeps_working_typed_by_its_defaults() -> None:
    options = declared_options(OldStyle)
    assert list(options) == ["grid", "workers", "mode", "params"]
    assert options["grid"].type_name() == "float | None" and options["grid"].help == "grid step"
    assert options["workers"].type_name() == "any"
    assert OldStyle(grid=1).options["grid"] == 1.0
    assert OldStyle(workers="anything").options["workers"] == "anything"
    assert OldStyle(grid=math.inf).options["grid"] == math.inf  # no domain declared: none checked
    with pytest.raises(ConfigError, match="option 'mode' must be a str or None, got 3"):
        OldStyle(mode=3)
    assert declaration_problems(OldStyle) == []


def test_a_subclass_overriding_defaults_the_older_way_keeps_the_domain() -> None:
    class Child(Declared):
        name = "child"
        option_defaults = {**Declared.option_defaults, "rounds": 2}

    assert declared_options(Child)["rounds"] == Option(int, 2, low=1, help="at most this many rounds")
    with pytest.raises(ConfigError, match="an int >= 1"):
        Child(rounds=0)


@pytest.mark.parametrize(
    ("option", "fault"),
    [
        (Option(float, 0.0, above=0, help="x"), "the default 0.0 is not in its own domain"),
        (Option(int | None, 0, low=1, help="x"), "the default 0 is not in its own domain"),
        (Option(str, "a", choices=("b", "c"), help="x"), "the default 'a' is not in its own domain"),
        (Option(str, "a", low=0, help="x"), "a range is given but the type str is not a number"),
        (Option(float, 0.5, low=1, high=0, help="x"), "holds no value"),
        (Option(float, 0.5, low=0, above=0, help="x"), "one lower bound"),
        (Option(str, "a", choices=(), help="x"), "choices must be a non-empty tuple"),
        (Option("float", 0.5, help="x"), "is not a class"),
        (Option(float, 0.5), "help must be one non-empty line"),
        (Option(float, 0.5, help="two\nlines"), "help must be one non-empty line"),
        (0.5, "declare it as modcore.options.Option"),
    ],
    ids=["default-outside-range", "default-below-low", "default-not-a-choice", "range-on-str", "empty-range",
         "two-lower-bounds", "no-choices", "type-as-string", "no-help", "help-two-lines", "not-an-option"],
)
def test_declaration_problems_name_each_fault(option: object, fault: str) -> None:
    cls = type("Faulty", (Configurable,), {"name": "faulty", "option_spec": {"x": option}})
    problems = declaration_problems(cls)
    assert any(fault in p for p in problems), problems


# ---- modcore plugins ---------------------------------------------------------------------------------


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_plugins_name_shows_kind_status_description_and_options() -> None:
    code, out, err = _run(["plugins", "bigm", "--kind", "encoding"])
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].split() == ["kind", "encoding"] and lines[1].split() == ["name", "bigm"]
    assert any(line.startswith("status") and "available" in line for line in lines)
    assert any(line.startswith("description") and "big-M" in line for line in lines)
    header = next(i for i, line in enumerate(lines) if line.split()[:5] == ["option", "type", "default", "domain", "help"])
    assert lines[header + 1].split()[0] == "big_m"


def test_plugins_name_takes_either_spelling_and_an_alias() -> None:
    for spelling, registered in (("bigm_tight", "bigm-tight"), ("warmstart", "capped")):
        code, out, err = _run(["plugins", spelling])
        assert code == 0, err
        assert out.splitlines()[1].split() == ["name", registered]


def test_plugins_name_of_a_plugin_without_options_says_so() -> None:
    code, out, _ = _run(["plugins", "single_integrator"])
    assert code == 0
    assert any(line.split() == ["options", "none"] for line in out.splitlines())


def test_plugins_of_an_unknown_name_exits_2_listing_the_installed() -> None:
    code, out, err = _run(["plugins", "nonesuch"])
    assert code == 2 and out == ""
    assert err.startswith("modcore: error: no plugin named 'nonesuch'; installed: ") and "scip" in err
    assert len(err.strip().splitlines()) == 1


def test_plugins_options_adds_each_plugins_options_to_the_listing() -> None:
    code, plain, _ = _run(["plugins"])
    code_options, listed, _ = _run(["plugins", "--options"])
    assert code == code_options == 0
    assert listed.splitlines()[0] == plain.splitlines()[0]
    assert len(listed.splitlines()) > len(plain.splitlines())
    scip_row = next(i for i, line in enumerate(listed.splitlines()) if line.split()[:2] == ["backend", "scip"])
    assert listed.splitlines()[scip_row + 1].split()[:2] == ["option", "type"]
