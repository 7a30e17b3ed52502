"""The paper's uniform horizon slicing (section "Horizon Slicing").

The ``T - 1`` transitions are split into ``m`` consecutive slices as evenly
as possible (earlier slices take the extra one); each slice is solved exactly
from the state where the previous one ended, with the goal-tracking term
``alpha_r alpha_re |p_end - p_goal|^2`` on its last position.  ``m = 1`` is
the exact, unsliced solve.  The time limit, if any, is shared equally.
"""

from __future__ import annotations

from modcore.backend import Status
from modcore.result import Result
from modcore.plugin import hookimpl
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, WindowSolver, join_trajectories, split_transitions, sub_scene


class UniformSlicing(SlicingStrategy):
    """``m`` slices of (nearly) equal length solved one after the other."""

    name = "uniform"
    description = "the paper's horizon slicing: m equal slices solved in turn (m = 1: exact)"

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        if slices == 1:
            return solver.solve_window(scene)
        lengths = split_transitions(scene.horizon - 1, slices)
        per_slice_limit = None if solver.time_limit is None else solver.time_limit / slices
        parts: list[Result] = []
        window = scene
        robot_state = None
        for index, length in enumerate(lengths):
            if parts:
                last = parts[-1]
                obstacle_states = last.obstacle_array(scene)[:, -1]
                window = sub_scene(scene, length + 1, last.robot[-1], obstacle_states)  # type: ignore[index]
            else:
                window = sub_scene(scene, length + 1, _start_state(solver, scene), _start_obstacles(scene))
            part = solver.solve_window(window, time_limit=per_slice_limit)
            parts.append(part)
            if not part.has_solution:
                return _failed(scene, parts, index)
        robot, controls, obstacles = join_trajectories(parts)
        first = parts[0]
        return Result(
            scene=scene.name,
            status=Status.FEASIBLE,
            backend=first.backend,
            encoding=first.encoding,
            slicing={"lengths": lengths},
            tau=scene.tau,
            solve_seconds=sum(p.solve_seconds for p in parts),
            robot=robot,
            controls=controls,
            obstacles=obstacles,
            robot_model=scene.robot.model,
            message=f"{slices} slices solved in turn; optimality not proven",
            extra={"slices": [_slice_summary(p, n) for p, n in zip(parts, lengths)]},
        )


def _start_state(solver: WindowSolver, scene: Scene):  # type: ignore[no-untyped-def]
    return solver.robot_dynamics(scene).initial_state(scene.robot)  # type: ignore[attr-defined]


def _start_obstacles(scene: Scene):  # type: ignore[no-untyped-def]
    import numpy as np

    return np.array([o.start_state for o in scene.obstacles], float).reshape(len(scene.obstacles), 3)


def _slice_summary(part: Result, transitions: int) -> dict[str, object]:
    return {
        "transitions": transitions,
        "status": part.status.value,
        "objective": part.objective,
        "J_r": part.J_r,
        "J_o": part.J_o,
        "solve_seconds": part.solve_seconds,
        "mip_gap": part.mip_gap,
    }


def _failed(scene: Scene, parts: list[Result], index: int) -> Result:
    last = parts[-1]
    status = Status.ERROR if last.status is Status.ERROR else Status.NO_SOLUTION
    return Result(
        scene=scene.name,
        status=status,
        backend=last.backend,
        encoding=last.encoding,
        slicing={},
        tau=scene.tau,
        solve_seconds=sum(p.solve_seconds for p in parts),
        robot_model=scene.robot.model,
        message=f"slice {index + 1} ended {last.status.value}: {last.message}",
        extra={"slices": [_slice_summary(p, 0) for p in parts]},
    )


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register uniform slicing."""
    registry.add_slicing(UniformSlicing)
