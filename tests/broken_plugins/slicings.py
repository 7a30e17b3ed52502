"""A broken slicing strategy: uniform slicing that loses one transition."""

from __future__ import annotations

from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import WindowSolver
from modcore_plugins.uniform import UniformSlicing


class DropsStepSlicing(UniformSlicing):
    """Uniform slicing whose slices cover only ``T - 2`` transitions: the joined trajectory is a step short.

    Must fail ``check_joined_trajectory_verified``.
    """

    name = "broken_drops_step"
    description = "broken on purpose: the joined trajectory misses the last step"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices == 1:
            return solver.solve_window(scene)
        return super().run(scene.replace(horizon=scene.horizon - 1), slices, solver)
