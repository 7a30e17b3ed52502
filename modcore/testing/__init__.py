"""The modcore conformance suite: the shared checks every plugin must pass, ours and other people's.

Public API
----------
``check_backend``, ``check_encoding``, ``check_slicing``, ``check_dynamics``, ``check_plugin``
    Run every applicable check on a plugin (registered name, class or instance).
``parametrize_with_checks``
    One pytest test per check, for a plugin author's own test file.
``checks_for``, ``run_checks``, ``Check``, ``CheckOutcome``, ``SuiteReport``, ``CheckSkipped``
    The suite as data (used by ``modcore check`` and the pytest plugin).
``reference_problem``, ``REFERENCE_PROBLEMS``, ``ReferenceProblem``, ``enumerate_optimum``
    The reference problems with their known optima, and the independent
    enumeration that established them.
``EVERY_KEY_SCENE_TOML``, ``CORRIDOR_SCENE_TOML``, ``DOUBLE_INTEGRATOR_SCENE_TOML``, ``INFEASIBLE_SCENE_TOML``, ``renamed``
    Small scene files as TOML text (:mod:`modcore.testing.scene_texts`), one
    copy for the project's tests and benchmark scripts.

The pytest plugin (``pytest --modcore-plugin NAME``) lives in
:mod:`modcore.testing.pytest_plugin`; ``modcore check NAME`` runs the same suite
from the command line.  ``docs/plugins.md`` walks through writing a plugin.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "check_backend": "suite",
    "check_dynamics": "suite",
    "check_encoding": "suite",
    "check_plugin": "suite",
    "check_slicing": "suite",
    "parametrize_with_checks": "suite",
    "EnumerationResult": "enumeration",
    "enumerate_optimum": "enumeration",
    "CheckSkipped": "harness",
    "Subject": "harness",
    "as_subject": "harness",
    "ENCODING_PROBLEMS": "references",
    "ONE_OBSTACLE_PROBLEMS": "references",
    "REFERENCE_PROBLEMS": "references",
    "ReferenceProblem": "references",
    "reference_problem": "references",
    "Check": "suite",
    "CheckOutcome": "suite",
    "SuiteReport": "suite",
    "checks_for": "suite",
    "run_checks": "suite",
    "CORRIDOR_SCENE_TOML": "scene_texts",
    "DOUBLE_INTEGRATOR_SCENE_TOML": "scene_texts",
    "EVERY_KEY_SCENE_TOML": "scene_texts",
    "INFEASIBLE_SCENE_TOML": "scene_texts",
    "renamed": "scene_texts",
}
"""Public name -> submodule.  Loaded on first use, so that the pytest plugin (a submodule,
loaded by every pytest run) costs nothing until the suite is asked for."""

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'modcore.testing' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"modcore.testing.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
