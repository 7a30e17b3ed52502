"""modcore: Minimum Obstacle Displacement planning as a mixed-integer QP.

The core defines the scene, dynamics, the solver-neutral model, the
interfaces of backends, encodings and slicing strategies, results and the
independent verifier; every solver lives in a plugin.  ``import modcore``
imports no solver.

The public names below are imported on first use (``modcore.Planner``,
``from modcore import Scene``), so that ``import modcore`` -- and every
``modcore`` command, which imports it first -- does not pay for numpy,
scipy and shapely before it needs them.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from modcore.backend import Status
    from modcore.config import SolveConfig, load_config
    from modcore.errors import ModcoreError
    from modcore.planner import Planner, solve
    from modcore.result import Result
    from modcore.scene import ObstacleSpec, RobotSpec, Scene, Weights
    from modcore.scene_io import load_scene
    from modcore.verify import Verification, verify

__version__ = "0.1.0"

__all__ = [
    "ModcoreError",
    "ObstacleSpec",
    "Planner",
    "Result",
    "RobotSpec",
    "Scene",
    "SolveConfig",
    "Status",
    "Verification",
    "Weights",
    "load_config",
    "load_scene",
    "solve",
    "verify",
]

_HOME = {
    "ModcoreError": "modcore.errors",
    "ObstacleSpec": "modcore.scene",
    "Planner": "modcore.planner",
    "Result": "modcore.result",
    "RobotSpec": "modcore.scene",
    "Scene": "modcore.scene",
    "SolveConfig": "modcore.config",
    "Status": "modcore.backend",
    "Verification": "modcore.verify",
    "Weights": "modcore.scene",
    "load_config": "modcore.config",
    "load_scene": "modcore.scene_io",
    "solve": "modcore.planner",
    "verify": "modcore.verify",
}
"""The module each public name is defined in (imported on first use)."""


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (then kept)."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'modcore' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The ``modcore`` module, which keeps a public function over a submodule of the same name (``verify``).

    Importing ``modcore.verify`` sets the attribute ``modcore.verify`` to the submodule; eagerly, the
    package's own ``from modcore.verify import verify`` then rebound it to the function.  Imported lazily,
    the function must win the same way.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and _HOME.get(name) == value.__name__ and hasattr(value, name):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
