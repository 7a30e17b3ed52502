"""The paper's uniform horizon slicing (section "Horizon Slicing").

The ``T - 1`` transitions are split into ``m`` consecutive slices as evenly
as possible (earlier slices take the extra one); each slice is solved exactly
from the state where the previous one ended, with the goal-tracking term
``alpha_r alpha_re |p_end - p_goal|^2`` on its last position.  ``m = 1`` is
the exact, unsliced solve.  The time limit, if any, is shared equally.

The fast first plan (option ``first_plan``, issue 16.4): ``m = 1`` with a time
limit, on a scene of at least ``first_plan_size`` obstacle-steps (``auto``, the
default) or any scene (``always``), runs the ``capped`` strategy of the
Planner's registry with ``incumbent = "windows"``: a verified plan from short
windows first, then the exact solve warm-started from it and capped at its
cost, so the default command returns a plan where SCIP alone finds none in
the limit (ROBOT-74 at 20 s).  Without a time limit, or with ``never``, ``m = 1``
is the plain exact solve.
"""

from __future__ import annotations

from modcore.options import Option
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


FIRST_PLAN_CHOICES = ("auto", "always", "never")


class UniformSlicing(SlicingStrategy):
    """``m`` slices of (nearly) equal length solved one after the other."""

    name = "uniform"
    description = "the paper's horizon slicing: m equal slices solved in turn (m = 1: exact)"
    option_spec = {
        "first_plan": Option(str, "auto", choices=FIRST_PLAN_CHOICES,
                             help="m = 1 with a time limit: find a plan fast first (short windows), then solve "
                                  "exactly from it, capped at its cost (the capped strategy, incumbent = "
                                  "windows); auto: on scenes of at least first_plan_size obstacle-steps, "
                                  "never: the plain exact solve; without a time limit always the plain one"),
        "first_plan_size": Option(int, 300, low=1, help="auto's threshold: obstacles x transitions "
                                                        "(SQUARE-36 540, ROBOT-74 3,626; Fig. 2 156)"),
    }

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices == 1 and self._first_plan_wanted(scene, solver):
            capped = self.plugin_class("slicing", "capped")(registry=self.registry, incumbent="windows")
            result = capped.run(scene, 1, solver)
            result.slicing = {"first_plan": True, **result.slicing}
            return result  # type: ignore[no-any-return]
        return solve_uniform(scene, slices, solver, solver.time_limit)

    def _first_plan_wanted(self, scene: Scene, solver: WindowSolver) -> bool:
        """Whether the exact solve (m = 1) starts from a fast first plan: a time limit, a backend that takes it."""
        choice = self.options["first_plan"]
        if choice == "never" or solver.time_limit is None or self.registry is None:
            return False
        capabilities = getattr(getattr(solver, "backend", None), "capabilities", None)
        if capabilities is None or not (capabilities.warm_start and capabilities.exact):
            return False
        if self.registry.find("slicing", "capped") is None:  # a lookup: a lazy registry loads capped alone
            return False
        return choice == "always" or len(scene.obstacles) * (scene.horizon - 1) >= self.options["first_plan_size"]


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register uniform slicing."""
    registry.add_slicing(UniformSlicing)
