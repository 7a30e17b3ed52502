"""modcore: Minimum Obstacle Displacement planning as a mixed-integer QP.

The core defines the scene, dynamics, the solver-neutral model, the
interfaces of backends, encodings and slicing strategies, results and the
independent verifier; every solver lives in a plugin.  ``import modcore``
imports no solver.
"""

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
