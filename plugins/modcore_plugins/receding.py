"""Receding-horizon slicing (model-predictive style).

A window of ``window`` transitions is solved exactly from the current state,
with the goal(-tracking) term on its last position; its first ``commit``
transitions are kept and the window moves on.  The last window reaches the
end of the horizon and is kept whole.  Unlike uniform slicing, every kept
step was planned seeing ``window - commit`` steps beyond it, which is what
lets it foresee an obstacle just past a slice boundary.  The time limit, if
any, is shared equally by the windows; ``--slices`` is not used.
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
    option_defaults = {"window": 10, "commit": 5}
    option_help = {"window": "transitions solved per window (W)", "commit": "transitions kept per window (C <= W)"}

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        window, commit = self.options["window"], self.options["commit"]
        if window < 1 or not 1 <= commit <= window:
            raise ConfigError(
                f"slicing 'receding': need window >= 1 and 1 <= commit <= window, got window={window}, commit={commit}"
            )

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        schedule = receding_schedule(scene.horizon - 1, self.options["window"], self.options["commit"])
        per_window = None if solver.time_limit is None else solver.time_limit / len(schedule)
        windows = [(solved, kept, per_window) for solved, kept in schedule]
        result = solve_in_windows(
            scene, windows, solver, f"{len(windows)} receding windows (W={self.options['window']}, "
            f"C={self.options['commit']}); optimality not proven"
        )
        result.slicing.update({"m": len(windows), "window": self.options["window"], "commit": self.options["commit"]})
        return result


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register receding-horizon slicing."""
    registry.add_slicing(RecedingHorizon)
