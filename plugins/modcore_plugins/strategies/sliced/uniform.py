"""The paper's uniform horizon slicing (section "Horizon Slicing").

The ``T - 1`` transitions are split into ``m`` consecutive slices as evenly
as possible (earlier slices take the extra one); each slice is solved exactly
from the state where the previous one ended, with the goal-tracking term
``alpha_r alpha_re |p_end - p_goal|^2`` on its last position.  ``m = 1`` is
the exact, unsliced solve.  The time limit, if any, is shared equally.
"""

from __future__ import annotations

from modcore.plugin import hookimpl
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, WindowSolver, solve_in_windows, split_transitions


def solve_uniform(scene: Scene, slices: int, solver: WindowSolver, time_limit: float | None) -> Result:
    """Uniform slicing of ``scene`` into ``slices`` parts within ``time_limit`` seconds in all."""
    if slices == 1:
        return solver.solve_window(scene, time_limit=time_limit)
    lengths = split_transitions(scene.horizon - 1, slices)
    per_slice = None if time_limit is None else time_limit / slices
    windows = [(length, length, per_slice) for length in lengths]
    return solve_in_windows(scene, windows, solver, f"{slices} slices solved in turn; optimality not proven")


class UniformSlicing(SlicingStrategy):
    """``m`` slices of (nearly) equal length solved one after the other."""

    name = "uniform"
    description = "the paper's horizon slicing: m equal slices solved in turn (m = 1: exact)"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        return solve_uniform(scene, slices, solver, solver.time_limit)


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register uniform slicing."""
    registry.add_slicing(UniformSlicing)
