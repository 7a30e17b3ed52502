"""Exact solve warm-started from uniform slicing.

Uniform slicing (``m`` slices, ``--slices`` or the option ``slices``) runs
first on a share of the time limit; its joined, verified trajectory is handed
to the full unsliced solve as a MIP start (its encoding variables completed
first, see ``modcore.warm_start``), and its cost cuts the exact model to what
can do at least as well (``modcore.cost_bounds``: smaller boxes, smaller M,
far pairs dropped; option ``cap``).  The exact solve so starts with an
incumbent: stopped at any time it returns a feasible answer at least as good
as the sliced one, with its gap; given the time, it proves the optimum.
Needs a backend that declares warm start.
"""

from __future__ import annotations

import dataclasses
import time

from modcore.backend import Status, relative_gap
from modcore.errors import ConfigError
from modcore.plugin import hookimpl
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, WindowSolver
from modcore_plugins.uniform import solve_uniform


class WarmStartedExact(SlicingStrategy):
    """Uniform slicing for an incumbent, then the exact solve from it."""

    name = "warmstart"
    description = "exact solve with a MIP start from uniform slicing (anytime, proves the optimum)"
    needs_warm_start = True
    option_defaults = {"slices": 2, "warm_share": 0.25, "cap": True}
    option_help = {
        "slices": "slices of the uniform pass when --slices is 1",
        "warm_share": "share of the time limit given to the uniform pass (0 < share < 1)",
        "cap": "cut the exact model to what can beat the sliced answer (modcore.cost_bounds; same optimum)",
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        if not 0 < self.options["warm_share"] < 1:
            raise ConfigError(f"slicing 'warmstart': warm_share must be in (0, 1), got {self.options['warm_share']}")
        if self.options["slices"] < 1:
            raise ConfigError(f"slicing 'warmstart': slices must be >= 1, got {self.options['slices']}")

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        m = slices if slices > 1 else min(self.options["slices"], scene.horizon - 1)
        limit = solver.time_limit
        start = time.perf_counter()
        warm = solve_uniform(scene, m, solver, None if limit is None else limit * self.options["warm_share"])
        warm_seconds = time.perf_counter() - start
        remaining = None if limit is None else max(0.1, limit - warm_seconds)
        record = {
            "slices": m,
            "status": warm.status.value,
            "objective": warm.objective,
            "seconds": warm_seconds,
        }
        if not warm.has_solution:
            exact = solver.solve_window(scene, time_limit=remaining)
        else:
            cap = warm.objective if self.options["cap"] else None
            exact = solver.solve_window(scene, time_limit=remaining, warm_start=warm, objective_cap=cap)
            exact = _no_worse_than(exact, warm)
        exact.slicing = {"warm_start": record}
        exact.solve_seconds = time.perf_counter() - start
        return exact


def _no_worse_than(exact: Result, warm: Result) -> Result:
    """The exact solve's answer, or the warm one where the backend lost or did not keep the start.

    A backend may drop a partial MIP start it cannot complete in time (SCIP
    did on SQUARE-36); the answer is then at least the sliced one, with the
    exact solve's bound (so its gap stays valid).
    """
    if exact.has_solution and exact.objective is not None and exact.objective <= warm.objective + 1e-9:
        return exact
    kept = dataclasses.replace(warm, status=Status.FEASIBLE, best_bound=exact.best_bound, model=exact.model)
    kept.mip_gap = relative_gap(warm.objective, exact.best_bound)
    outcome = "ended " + exact.status.value if not exact.has_solution else f"found J = {exact.objective:.6g} only"
    kept.message = f"exact solve {outcome} ({exact.message}); the sliced answer is kept"
    kept.extra = {**warm.extra, "exact_status": exact.status.value, "exact_objective": exact.objective}
    return kept


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the warm-started exact strategy."""
    registry.add_slicing(WarmStartedExact)
