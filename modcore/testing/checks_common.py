"""Checks of what a plugin declares as data, for every kind: names, options, capabilities, layout.

These checks read class attributes and make an instance; they solve nothing,
so they run even where a plugin's solver is not installed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from modcore.backend import Capabilities
from modcore.dynamics import ObstacleDynamics, RobotDynamics
from modcore.errors import ModcoreError
from modcore.options import declaration_problems
from modcore.testing.harness import Subject
from modcore.testing.suite import Check, make_check

def known_features() -> frozenset[str]:
    """Every backend feature an encoding may require: ``features()`` of a backend that has them all."""
    every = {f.name: True for f in dataclasses.fields(Capabilities) if isinstance(f.default, bool)}
    return Capabilities(**every).features()


def _static(function, kind: str) -> Check:  # type: ignore[no-untyped-def]
    from dataclasses import replace

    return replace(make_check(function, kind), static=True)


def common_checks(subject: Subject) -> list[Check]:
    """The declaration checks of ``subject``'s kind."""
    checks = [_static(check_declaration, subject.kind)]
    specific = {
        "backend": check_capabilities_declared,
        "encoding": check_requires_known_features,
        "dynamics": check_state_layout_declared,
    }.get(subject.kind)
    if specific is not None:
        checks.append(_static(specific, subject.kind))
    return checks


def check_declaration(subject: Subject) -> str:
    """Declares a name, a description, its modules and its options (each default in its domain), and can be made."""
    cls, problems = subject.cls, []
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name or name != name.strip() or " " in name:
        problems.append(f"class attribute `name` must be a non-empty word (it is the registry key), got {name!r}")
    description = getattr(cls, "description", "")
    if not isinstance(description, str) or not description.strip():
        problems.append("set class attribute `description` to one line saying what the plugin does "
                        "(`modcore plugins` shows it)")
    modules = getattr(cls, "requires_modules", ())
    if not isinstance(modules, tuple) or not all(isinstance(m, str) and m for m in modules):
        problems.append(f"`requires_modules` must be a tuple of module names, got {modules!r}")
    if subject.kind != "dynamics":
        defaults = getattr(cls, "option_defaults", {})
        helps = getattr(cls, "option_help", {})
        if not isinstance(defaults, Mapping):
            problems.append(f"`option_defaults` must be a mapping of option -> default, got {type(defaults).__name__}")
        elif not isinstance(helps, Mapping) or set(helps) - set(defaults):
            extra = sorted(set(helps) - set(defaults)) if isinstance(helps, Mapping) else helps
            problems.append(f"`option_help` describes options that `option_defaults` lacks: {extra}")
        problems += [f"`option_spec`: {fault}" for fault in declaration_problems(cls)]
    try:
        instance = subject.make()
    except ModcoreError as exc:
        problems.append(f"cannot be made with options {dict(subject.options)}: {exc}")
    except Exception as exc:  # noqa: BLE001
        problems.append(f"{cls.__name__}({', '.join(subject.options)}) raised {type(exc).__name__}: {exc}; "
                        f"a plugin must be constructible from its options alone")
    else:
        if subject.kind != "dynamics" and not isinstance(getattr(instance, "options", None), dict):
            problems.append("the instance has no `options` dict: call `super().__init__(**options)` in `__init__`")
    assert not problems, "; ".join(problems)
    return f"{subject.kind} {name!r}: {description.strip()[:60]}"


def check_capabilities_declared(subject: Subject) -> str:
    """Declares its capabilities as a ``Capabilities`` object with a sane tolerance."""
    caps = getattr(subject.cls, "capabilities", None)
    assert isinstance(caps, Capabilities), (
        f"class attribute `capabilities` must be a modcore.backend.Capabilities, got {caps!r}; "
        "declare what the backend accepts, e.g. Capabilities(binary=True, quadratic_objective=True)"
    )
    assert 0 < caps.tolerance < 1, f"capabilities.tolerance must be a relative tolerance in (0, 1), got {caps.tolerance!r}"
    if caps.exact:
        assert caps.tolerance <= 1e-4, (
            f"an exact backend promises the optimum to 1e-4 or better, but declares tolerance {caps.tolerance:g}; "
            "declare exact=False for a discretised or approximate backend"
        )
    return "features: " + ", ".join(sorted(caps.features())) + ("" if caps.exact else f"; tolerance {caps.tolerance:g}")


def check_requires_known_features(subject: Subject) -> str:
    """Names in ``requires`` only backend features that exist (``Capabilities.features()`` of a backend with all)."""
    requires = getattr(subject.cls, "requires", None)
    assert isinstance(requires, frozenset), f"`requires` must be a frozenset of feature names, got {requires!r}"
    unknown = sorted(requires - known_features())
    assert not unknown, (f"`requires` names unknown backend features {unknown}; "
                         f"known: {', '.join(sorted(known_features()))}")
    return "requires: " + (", ".join(sorted(requires)) or "nothing")


def check_state_layout_declared(subject: Subject) -> str:
    """Declares state and control names, pose and position indices consistent with each other."""
    cls = subject.cls
    assert issubclass(cls, (RobotDynamics, ObstacleDynamics)), (
        f"{cls.__name__} must subclass RobotDynamics (a robot model) or ObstacleDynamics (the obstacle model)"
    )
    states, controls = getattr(cls, "state_names", None), getattr(cls, "control_names", None)
    for label, names in (("state_names", states), ("control_names", controls)):
        assert isinstance(names, tuple) and names and all(isinstance(n, str) for n in names), (
            f"`{label}` must be a non-empty tuple of strings, got {names!r}"
        )
        assert len(set(names)) == len(names), f"`{label}` repeats a name: {names!r}"
    assert isinstance(states, tuple) and isinstance(controls, tuple)  # checked above (narrows them for mypy)
    nx = len(states)
    pose, position = tuple(getattr(cls, "pose_indices", ())), tuple(getattr(cls, "position_indices", ()))
    assert pose and all(isinstance(i, int) and 0 <= i < nx for i in pose) and len(set(pose)) == len(pose), (
        f"`pose_indices` must be distinct state indices in 0..{nx - 1}, got {pose!r}"
    )
    assert len(position) == 2 and len(set(position)) == 2 and all(0 <= i < nx for i in position), (
        f"`position_indices` must be two distinct state indices (x, y), got {position!r}"
    )
    assert set(position) <= set(pose), (
        f"the position {position} must be part of the pose {pose}: the path term moves the position"
    )
    a, b = cls().matrices(0.5)
    assert np.shape(a) == (nx, nx) and np.shape(b) == (nx, len(controls)), (
        f"matrices(0.5) must return A of shape ({nx}, {nx}) and B of shape ({nx}, {len(controls)}) "
        f"to match state_names and control_names, got {np.shape(a)} and {np.shape(b)}"
    )
    return f"state ({', '.join(states)}), control ({', '.join(controls)})"
