"""Named options of a plugin, declared with their type, default, domain and help, checked when it is made.

A plugin declares its options in one place, ``option_spec``::

    option_spec = {
        "big_m": Option(float | None, None, above=0, help="override the M derived from the bounds"),
        "incumbent": Option(str, "uniform", choices=("uniform", "cpsat", "both"), help="where it comes from"),
        "max_rounds": Option(int, 8, low=1, help="at most this many capped solves"),
    }

``Plugin(**options)`` refuses an unknown option and a value of the wrong type
or outside its domain, in one :class:`~modcore.errors.ConfigError` naming the
plugin, the option, the domain and the value.  ``option_defaults`` and
``option_help`` are derived from the declarations; a plugin that declares
only those (the older form) keeps working: its options are typed by their
defaults and have no domain.  ``modcore plugins NAME`` prints the table.

Public names: :class:`Option`, :class:`Configurable` (with its ``registry`` and
:meth:`~Configurable.plugin_class`, how a plugin finds the plugins it uses),
:func:`declared_options`, :func:`declaration_problems`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import types
import typing
from dataclasses import KW_ONLY, dataclass
from typing import Any, ClassVar, Mapping

from modcore.errors import ConfigError

__all__ = ["COMMON_SOLVE_OPTIONS", "Configurable", "Option", "check_solve_options", "declaration_problems",
           "declared_options", "solve_option_spec"]

_NONE = type(None)
_NUMBERS = (int, float)


@dataclass(frozen=True)
class Option:
    """One option of a plugin: its type, default, domain (a range or choices) and one line of help.

    Parameters
    ----------
    type
        The accepted type: ``bool``, ``int``, ``float`` (an int is taken and made a float), ``str``,
        ``dict``, ``object`` (anything), or a union with ``None`` (``int | None``) when None is allowed.
    default
        The value when the option is not given; it must lie in the domain.
    low, high
        Inclusive bounds of a number: ``low <= value <= high``.
    above, below
        Exclusive bounds of a number: ``above < value < below``.
    choices
        The values allowed (for a ``str`` option, say), in the order they are listed.
    finite
        A float must be finite (no inf, no nan); False allows both.
    help
        One line saying what the option does (``modcore plugins NAME`` shows it).
    """

    type: Any
    default: Any = None
    _: KW_ONLY
    low: float | None = None
    high: float | None = None
    above: float | None = None
    below: float | None = None
    choices: tuple[Any, ...] | None = None
    finite: bool = True
    help: str = ""

    def types(self) -> tuple[type, ...]:
        """The accepted classes, None's class included when None is allowed."""
        declared = self.type
        if isinstance(declared, types.UnionType) or typing.get_origin(declared) is typing.Union:
            return tuple(typing.get_args(declared))
        if declared is None:
            return (_NONE,)
        return (declared,)

    @property
    def nullable(self) -> bool:
        """True when None is an accepted value."""
        return _NONE in self.types()

    def type_name(self) -> str:
        """The type as written in a declaration, e.g. ``int | None``."""
        names = {_NONE: "None", object: "any"}
        return " | ".join(names.get(t) or str(getattr(t, "__name__", repr(t))) for t in self.types())

    def domain(self) -> str:
        """The domain beyond the type: ``> 0``, ``in [0, 1)``, ``one of 'a', 'b'``; empty when any value of the type goes."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        low = (self.low, "[") if self.low is not None else (self.above, "(") if self.above is not None else None
        high = (self.high, "]") if self.high is not None else (self.below, ")") if self.below is not None else None
        if low is not None and high is not None:
            return f"in {low[1]}{_bound_text(low[0])}, {_bound_text(high[0])}{high[1]}"
        if low is not None:
            return f"{'>=' if low[1] == '[' else '>'} {_bound_text(low[0])}"
        if high is not None:
            return f"{'<=' if high[1] == ']' else '<'} {_bound_text(high[0])}"
        return ""

    def expected(self) -> str:
        """What a value must be, for a message: ``a finite float > 0 or None``, ``one of 'a', 'b'``."""
        named = [t for t in self.types() if t is not _NONE]
        if object in named:
            return "anything"
        if self.choices is not None:
            text = self.domain()
        else:
            kinds = " or ".join(("finite float" if self.finite else "float") if t is float else t.__name__
                                for t in named)
            article = "an " if kinds[:1] in ("a", "e", "i", "o", "u") else "a "
            text = f"{article}{kinds} {self.domain()}".rstrip() if named else ""
        return f"{text} or None" if self.nullable and text else text or "None"

    def check(self, value: Any) -> Any:
        """The value as the plugin gets it (an int made a float for a float option).

        Parameters
        ----------
        value
            The value given (from a config table or a keyword argument).

        Returns
        -------
        Any
            The value, converted where the type says so.

        Raises
        ------
        ValueError
            The value is not of the type or lies outside the domain; the message is :meth:`expected`.
        """
        if value is None:
            if self.nullable:
                return None
            raise ValueError(self.expected())
        for accepted in self.types():
            converted = _as_type(value, accepted, self.finite)
            if converted is not _REFUSED:
                break
        else:
            raise ValueError(self.expected())
        if not self._in_domain(converted):
            raise ValueError(self.expected())
        return converted

    def _in_domain(self, value: Any) -> bool:
        if self.choices is not None:
            return any(value == c and isinstance(value, bool) == isinstance(c, bool) for c in self.choices)
        if not isinstance(value, _NUMBERS) or isinstance(value, bool):
            return True
        return ((self.low is None or value >= self.low) and (self.high is None or value <= self.high)
                and (self.above is None or value > self.above) and (self.below is None or value < self.below))


_REFUSED = object()


def _bound_text(bound: float) -> str:
    """A bound as written: an int whole (2147483647), a float short (1e+09, 0.5)."""
    return str(bound) if isinstance(bound, int) and not isinstance(bound, bool) else f"{bound:g}"


def _as_type(value: Any, accepted: type, finite: bool) -> Any:
    """``value`` as an instance of ``accepted`` (ints pass as floats, bools never as numbers), else _REFUSED."""
    if accepted is object:
        return value
    if accepted is _NONE:
        return _REFUSED
    if accepted is bool:
        return value if isinstance(value, bool) else _REFUSED
    if accepted is int:
        return value if isinstance(value, int) and not isinstance(value, bool) else _REFUSED
    if accepted is float:
        if isinstance(value, bool) or not isinstance(value, _NUMBERS):
            return _REFUSED
        try:
            number = float(value)
        except OverflowError:
            return _REFUSED
        return number if math.isfinite(number) or not finite else _REFUSED
    return value if isinstance(value, accepted) else _REFUSED


def _inferred(default: Any, help: str) -> Option:
    """The Option of an old-style ``option_defaults`` entry: typed by its default, None always taken, no domain."""
    if default is None:
        return Option(object, None, finite=False, help=help)
    kind = float if isinstance(default, float) else type(default)
    return Option(kind | None, default, finite=False, help=help)


def declared_options(cls: type) -> dict[str, Option]:
    """The options of a plugin class, each as an :class:`Option`, in declaration order.

    Parameters
    ----------
    cls
        A plugin class (any class; one without options gives ``{}``).

    Returns
    -------
    dict[str, Option]
        ``option_spec``, with what a subclass set over it in the old form (``option_defaults``,
        ``option_help``) applied; an option declared only in ``option_defaults`` is typed by its default.
    """
    spec = getattr(cls, "option_spec", None)
    spec = spec if isinstance(spec, Mapping) else {}
    defaults = getattr(cls, "option_defaults", None)
    helps = getattr(cls, "option_help", None)
    defaults = defaults if isinstance(defaults, Mapping) else {}
    helps = helps if isinstance(helps, Mapping) else {}
    options = {}
    for key, default in defaults.items():
        option, text = spec.get(key), helps.get(key, "")
        if isinstance(option, Option):
            if not _same(option.default, default) or (text and text != option.help):
                option = dataclasses.replace(option, default=default, help=text or option.help)
        else:
            option = _inferred(default, text if isinstance(text, str) else "")
        options[key] = option
    return options


def _same(a: Any, b: Any) -> bool:
    try:
        return a is b or bool(a == b) and type(a) is type(b)
    except Exception:  # noqa: BLE001 - an odd default that cannot be compared is taken as changed
        return False


def declaration_problems(cls: type) -> list[str]:
    """What is wrong with a plugin class's ``option_spec`` (empty when it is sound).

    Parameters
    ----------
    cls
        A plugin class.

    Returns
    -------
    list[str]
        One sentence per fault: a value that is not an :class:`Option`, a type that cannot be checked,
        a range on a type that is not a number, an empty range or choice, a default outside its own
        domain, a help that is missing or not one line.
    """
    spec = cls.__dict__.get("option_spec", getattr(cls, "option_spec", {}))
    if not isinstance(spec, Mapping):
        return [f"`option_spec` must be a mapping of option name -> Option, got {type(spec).__name__}"]
    problems = []
    for key, option in spec.items():
        if not isinstance(key, str) or not key.isidentifier():
            problems.append(f"option name {key!r} must be an identifier (a TOML key)")
        if not isinstance(option, Option):
            problems.append(f"option {key!r}: declare it as modcore.options.Option(type, default, ...), got {option!r}")
            continue
        problems += [f"option {key!r}: {fault}" for fault in _option_faults(option)]
    return problems


def _option_faults(option: Option) -> list[str]:
    faults = []
    accepted = option.types()
    unknown = [t for t in accepted if not isinstance(t, type)]
    if unknown:
        return [f"type {option.type!r} is not a class or a union of classes"]
    ranged = [b for b in (option.low, option.high, option.above, option.below) if b is not None]
    if ranged and not any(t in _NUMBERS for t in accepted):
        faults.append(f"a range is given but the type {option.type_name()} is not a number")
    if option.low is not None and option.above is not None or option.high is not None and option.below is not None:
        faults.append("give one lower bound (low or above) and one upper bound (high or below)")
    if len(ranged) >= 2 and not faults and option.domain() and _empty_range(option):
        faults.append(f"the range {option.domain()} holds no value")
    if option.choices is not None and (not isinstance(option.choices, tuple) or not option.choices):
        faults.append(f"choices must be a non-empty tuple, got {option.choices!r}")
    elif not faults:
        try:
            option.check(option.default)
        except ValueError as exc:
            faults.append(f"the default {option.default!r} is not in its own domain: it must be {exc}")
    if not isinstance(option.help, str) or not option.help.strip() or "\n" in option.help:
        faults.append("help must be one non-empty line saying what the option does (modcore plugins shows it)")
    return faults


def _empty_range(option: Option) -> bool:
    low = option.low if option.low is not None else option.above
    high = option.high if option.high is not None else option.below
    if low is None or high is None:
        return False
    return low > high or (low == high and (option.above is not None or option.below is not None))


class Configurable:
    """Base of every plugin class: ``option_spec`` declares the options it takes.

    ``Plugin(**options)`` refuses an unknown option (naming the known ones) and a
    value of the wrong type or outside its domain (naming the plugin, the option,
    the domain and the value); ints pass where floats are expected.  The merged
    options are in ``self.options``.  ``option_defaults`` and ``option_help`` are
    derived from ``option_spec``; a plugin may still declare them instead (its
    options then have their defaults' types and no domain).

    ``Plugin(registry=..., **options)``: the :class:`~modcore.planner.Planner`
    passes its registry to every plugin it makes (an option cannot be named
    ``registry``).  A plugin that uses others -- an encoding over a base
    encoding, a backend with a polish backend, a strategy over another
    strategy -- looks them up with :meth:`plugin_class`, never in the
    process-wide registry, so a test's registry and ``MODCORE_DISABLE_PLUGINS``
    hold; a subclass's ``__init__`` takes ``**options`` and passes them on to
    ``super().__init__`` (the registry with them).
    """

    name: ClassVar[str]
    option_spec: ClassVar[Mapping[str, Option]] = {}
    option_defaults: ClassVar[Mapping[str, Any]] = {}
    option_help: ClassVar[Mapping[str, str]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Derive ``option_defaults`` and ``option_help`` from an ``option_spec`` the class declares."""
        super().__init_subclass__(**kwargs)
        spec = cls.__dict__.get("option_spec")
        if isinstance(spec, Mapping):
            declared = {k: o for k, o in spec.items() if isinstance(o, Option)}
            if "option_defaults" not in cls.__dict__:
                cls.option_defaults = {k: o.default for k, o in declared.items()}
            if "option_help" not in cls.__dict__:
                cls.option_help = {k: o.help for k, o in declared.items()}

    def __init__(self, *, registry: Any = None, **options: Any) -> None:
        self.registry = registry
        """The :class:`~modcore.plugin.PluginRegistry` of the Planner that made this plugin (None: made directly)."""
        spec = declared_options(type(self))
        merged = {key: _fresh(option.default) for key, option in spec.items()}
        for key, value in options.items():
            if key not in spec:
                known = ", ".join(sorted(spec)) or "none"
                raise ConfigError(f"{self.kind()} {self.name!r}: unknown option {key!r}; known options: {known}")
            try:
                merged[key] = spec[key].check(value)
            except ValueError as exc:
                raise ConfigError(f"{self.kind()} {self.name!r}: option {key!r} must be {exc}, got {value!r} "
                                  f"('modcore plugins {self.name}' lists the options)") from None
        self.options: dict[str, Any] = merged

    def plugin_class(self, kind: str, name: str) -> type:
        """The class registered as ``name`` (either spelling, or an alias) in the Planner's registry.

        A plugin made directly, without a registry (a unit test, the
        conformance harness), looks it up in the process-wide
        :func:`~modcore.plugin.default_registry`.

        Parameters
        ----------
        kind
            ``"backend"``, ``"encoding"``, ``"slicing"`` or ``"dynamics"``.
        name
            The plugin's registered name.

        Returns
        -------
        type
            The plugin class; :class:`~modcore.errors.PluginError` (naming the installed ones)
            when the registry has none available by that name.
        """
        registry = self.registry
        if registry is None:
            from modcore.plugin import default_registry

            registry = default_registry()
        return registry.get(kind, name)  # type: ignore[no-any-return]

    @classmethod
    def kind(cls) -> str:
        """What sort of plugin this is, for messages ("backend", "encoding", ...)."""
        return "plugin"


SEED_MAX = 2**31 - 1
"""The largest solver seed: SCIP's ``randomization/randomseedshift`` and CP-SAT's ``random_seed`` are 32-bit ints."""

COMMON_SOLVE_OPTIONS: Mapping[str, Option] = {
    "time_limit": Option(float | None, None, above=0, high=1e9,
                         help="seconds for the whole command (build, presolve, warm starts, every window); "
                              "at most 1e9 (31 years)"),
    "mip_gap": Option(float | None, None, low=0, high=1e20, help="relative gap at which to stop"),
    "threads": Option(int | None, None, low=1, high=1024, help="solver threads"),
    "seed": Option(int | None, None, low=0, high=SEED_MAX, help="solver random seed (a 32-bit int)"),
}
"""The domains of the options every backend takes (``SolveOptions``); a backend narrows them with
``solve_option_spec`` to what its solver accepts (SCIP: at most 64 threads)."""


def solve_option_spec(cls: type) -> dict[str, Option]:
    """The solve options' domains of a backend class: the common ones, narrowed by its ``solve_option_spec``.

    Parameters
    ----------
    cls
        A backend class.

    Returns
    -------
    dict[str, Option]
        ``time_limit``, ``mip_gap``, ``threads``, ``seed`` (and any more the backend declares).
    """
    own = getattr(cls, "solve_option_spec", None)
    return {**COMMON_SOLVE_OPTIONS, **(dict(own) if isinstance(own, Mapping) else {})}


def check_solve_options(values: Mapping[str, Any], spec: Mapping[str, Option], who: str = "") -> None:
    """Refuse a solve option outside its domain, in one ConfigError naming the option, the domain and the value.

    Parameters
    ----------
    values
        The options given, by name (``threads``, ``seed``, ...); None is "the solver's default".
    spec
        The domains, :data:`COMMON_SOLVE_OPTIONS` or :func:`solve_option_spec` of a backend.
    who
        Whose domain it is, for the message (``"backend 'scip'"``); empty for the common one.
    """
    for key, value in values.items():
        option = spec.get(key)
        if option is None or value is None:
            continue
        try:
            option.check(value)
        except ValueError as exc:
            flag = "--" + key.replace("_", "-")
            whose = f" for {who}" if who else ""
            domain = str(exc).removesuffix(" or None")
            raise ConfigError(f"{key} ({flag}) must be {domain}{whose}, got {_short(value)}") from None


def _short(value: Any) -> str:
    text = repr(value) if not isinstance(value, (dict, list)) else f"a {type(value).__name__}"
    return text if len(text) <= 40 else text[:30] + "..."


def _fresh(default: Any) -> Any:
    """A copy of a mutable default (a table), so that no instance changes another's."""
    return copy.deepcopy(default) if isinstance(default, (dict, list, set)) else default
