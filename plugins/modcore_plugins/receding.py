"""Receding-horizon slicing (model-predictive style).

A window of ``window`` transitions is solved exactly from the current state,
with the goal(-tracking) term on its last position; its first ``commit``
transitions are kept and the window moves on.  The last window reaches the
end of the horizon and is kept whole.  Unlike uniform slicing, every kept
step was planned seeing ``window - commit`` steps beyond it, which is what
lets it foresee an obstacle just past a slice boundary.  The time limit, if
any, is shared equally by the windows.

Without the options, ``m = --slices`` sets them: ``commit = ceil((T-1)/m)``
and ``window = 2 commit`` (capped at ``T - 1``), so there are ``m`` windows
and ``m = 1`` is the exact, unsliced solve, as for every strategy.
"""

from __future__ import annotations

from modcore.errors import ConfigError
from modcore.plugin import hookimpl
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, WindowSolver, solve_in_windows


def receding_schedule(transitions: int, window: int, commit: int) -> list[tuple[int, int]]:
    """``(solved, kept)`` transitions of every window covering ``transitions``."""
    schedule, position = [], 0
    while position < transitions:
        remaining = transitions - position
        if remaining <= window:
            schedule.append((remaining, remaining))
            break
        schedule.append((window, commit))
        position += commit
    return schedule


class RecedingHorizon(SlicingStrategy):
    """Solve ``window`` transitions, keep the first ``commit``, move on."""

    name = "receding"
    description = "receding horizon: solve a window of W steps, keep the first C, move on"
    option_defaults = {"window": 0, "commit": 0}
    option_help = {
        "window": "transitions solved per window (W); 0: 2 * commit",
        "commit": "transitions kept per window (C <= W); 0: ceil((T - 1) / m)",
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        window, commit = self.options["window"], self.options["commit"]
        if window < 0 or commit < 0 or (window and commit > window):
            raise ConfigError(
                f"slicing 'receding': need 0 <= commit <= window (0 = derive from --slices), "
                f"got window={window}, commit={commit}"
            )

    def window_and_commit(self, transitions: int, slices: int) -> tuple[int, int]:
        """The options, or what ``slices`` implies where they are 0."""
        commit = self.options["commit"] or -(-transitions // slices)
        window = self.options["window"] or min(transitions, 2 * commit)
        return window, min(commit, window)

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        window, commit = self.window_and_commit(scene.horizon - 1, slices)
        schedule = receding_schedule(scene.horizon - 1, window, commit)
        per_window = None if solver.time_limit is None else solver.time_limit / len(schedule)
        windows = [(solved, kept, per_window) for solved, kept in schedule]
        if len(windows) == 1:
            return solver.solve_window(scene, time_limit=solver.time_limit)
        result = solve_in_windows(
            scene, windows, solver, f"{len(windows)} receding windows (W={window}, C={commit}); optimality not proven"
        )
        result.slicing.update({"m": len(windows), "window": window, "commit": commit})
        return result


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register receding-horizon slicing."""
    registry.add_slicing(RecedingHorizon)
