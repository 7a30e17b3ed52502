"""Deliberately broken plugins: the conformance suite must fail each on the check it names.

Every mutant is a class with ``must_fail`` (a check name, full or base, or a
tuple of them) in one module per kind (``backends``, ``encodings``,
``slicings``, ``dynamics``) or in ``common`` (declaration faults of any kind).
They are never registered through entry points; the tests hand the classes to
``modcore.testing`` directly, as a plugin author's test would.
:func:`catalogue` collects them for ``tests/test_suite_power.py``.
"""

from __future__ import annotations

import importlib
import inspect

MODULES = ("common", "backends", "encodings", "slicings", "dynamics")
"""The modules of the catalogue."""


def must_fail(mutant: type) -> tuple[str, ...]:
    """The check names a mutant must fail, as a tuple."""
    names = mutant.must_fail  # type: ignore[attr-defined]
    return (names,) if isinstance(names, str) else tuple(names)


def catalogue() -> list[type]:
    """Every mutant class defined in the catalogue modules (not imported ones), in module order."""
    found: list[type] = []
    for module_name in MODULES:
        module = importlib.import_module(f"{__name__}.{module_name}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == module.__name__ and "must_fail" in vars(cls):
                found.append(cls)
    return found
