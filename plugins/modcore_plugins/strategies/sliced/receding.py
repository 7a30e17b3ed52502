"""Receding-horizon slicing (model-predictive style).

Each window is solved exactly from the current state, with the goal(-tracking)
term on its last position; its first transitions are kept and the next window
starts where they end.  Unlike uniform slicing, every kept step but the last
window's was planned seeing the steps beyond it, which is what lets it
foresee an obstacle just past a slice boundary.  The time limit, if any, is
shared equally by the windows.

With the options at 0 (the default) ``m = --slices`` sets the windows: there
are ``m``, window ``i`` keeps slice ``i`` of the uniform split
(``split_transitions``: ``ceil((T-1)/m)`` or one less) and solves it with the
next slice as its look-ahead (``window`` > 0: that many transitions instead,
never fewer than it keeps); the last window is its slice alone.  ``m = 1`` is
the exact, unsliced solve, as for every strategy.  This is what
``modcore check receding`` checks (a sliced strategy: ``exact = False``).

With ``commit`` set the options fix the windows instead and ``--slices`` is
not used (not even ``1``): solve ``window`` transitions (0: ``2 commit``),
keep the first ``commit``, move on; the window that reaches the end of the
horizon is kept whole.  Such an instance is a different strategy from the one
the conformance suite checks: its window count follows from ``T``, ``window``
and ``commit``, not from ``m``.
"""

from __future__ import annotations

from modcore.errors import ConfigError
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, WindowSolver, solve_in_windows, split_transitions


def receding_schedule(transitions: int, window: int, commit: int) -> list[tuple[int, int]]:
    """``(solved, kept)`` transitions of every window covering ``transitions`` (explicit ``commit``)."""
    schedule, position = [], 0
    while position < transitions:
        remaining = transitions - position
        if remaining <= window:
            schedule.append((remaining, remaining))
            break
        schedule.append((window, commit))
        position += commit
    return schedule


def sliced_schedule(transitions: int, slices: int, window: int = 0) -> list[tuple[int, int]]:
    """``(solved, kept)`` of ``slices`` windows: each keeps its slice of the uniform split, looking ahead.

    Window ``i`` solves its slice and the next (or ``window`` transitions,
    at least its slice), never past the horizon; the last solves its slice.
    ``sliced_schedule(11, 2) == [(11, 6), (5, 5)]``.
    """
    kept = split_transitions(transitions, slices)
    schedule, position = [], 0
    for i, length in enumerate(kept):
        ahead = window or length + (kept[i + 1] if i + 1 < len(kept) else 0)
        schedule.append((min(transitions - position, max(length, ahead)), length))
        position += length
    return schedule


class RecedingHorizon(SlicingStrategy):
    """``m`` windows, each keeping its slice and looking one slice ahead (or what ``window``/``commit`` fix)."""

    name = "receding"
    description = "receding horizon: m windows, each solved with a look-ahead, its first part kept"
    option_spec = {
        "window": Option(int, 0, low=0, help="transitions solved per window (W); 0: its slice and the next "
                                              "(with commit: 2 * commit)"),
        "commit": Option(int, 0, low=0, help="transitions kept per window (C <= W), fixing the windows "
                                              "(--slices unused); 0: m windows, each keeping its slice of the "
                                              "uniform split"),
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        window, commit = self.options["window"], self.options["commit"]
        if window and commit > window:
            raise ConfigError(
                f"slicing 'receding': need 0 <= commit <= window (0 = derive from --slices), "
                f"got window={window}, commit={commit}"
            )

    def schedule(self, transitions: int, slices: int) -> list[tuple[int, int]]:
        """``(solved, kept)`` transitions of each window: ``m`` windows, or what the options fix."""
        window, commit = self.options["window"], self.options["commit"]
        if commit:
            return receding_schedule(transitions, min(transitions, window or 2 * commit), commit)
        return sliced_schedule(transitions, slices, window)

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        schedule = self.schedule(scene.horizon - 1, slices)
        if len(schedule) == 1:
            return solver.solve_window(scene, time_limit=solver.time_limit)
        per_window = None if solver.time_limit is None else solver.time_limit / len(schedule)
        windows = [(solved, kept, per_window) for solved, kept in schedule]
        solved = [s for s, _ in schedule]
        result = solve_in_windows(
            scene, windows, solver, f"{len(windows)} receding windows (solved {solved} transitions, kept "
            f"{[k for _, k in schedule]}); optimality not proven"
        )
        result.slicing.update({"m": len(windows), "solved": solved})
        return result


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register receding-horizon slicing."""
    registry.add_slicing(RecedingHorizon)
