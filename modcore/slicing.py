"""The horizon-slicing interface and the pieces every strategy shares.

A :class:`SlicingStrategy` turns one scene into a sequence of window solves
(section "Horizon Slicing"): it asks a :class:`WindowSolver` (the planner) to
solve sub-scenes exactly and joins their trajectories.  The helpers here split
the transitions, cut a sub-scene that starts where the last one ended, and
join results.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar, Protocol, Sequence

import numpy as np

from modcore.dynamics import RobotDynamics
from modcore.options import Configurable
from modcore.result import Result
from modcore.scene import AXES, Scene


class WindowSolver(Protocol):
    """What a strategy may call: an exact solve of one (sub-)scene."""

    def solve_window(
        self, scene: Scene, time_limit: float | None = None, warm_start: Result | None = None
    ) -> Result:
        """Solve ``scene`` unsliced with the configured backend and encoding; verified."""

    @property
    def time_limit(self) -> float | None:
        """The configured overall time limit, seconds (None: none)."""

    def robot_dynamics(self, scene: Scene) -> "RobotDynamics":
        """The robot dynamics plugin the scene names."""


class SlicingStrategy(Configurable, abc.ABC):
    """Base class of slicing plugins: :meth:`run` solves a scene in ``slices`` parts."""

    description: ClassVar[str] = ""
    requires_modules: ClassVar[tuple[str, ...]] = ()
    needs_warm_start: ClassVar[bool] = False

    @classmethod
    def kind(cls) -> str:
        return "slicing"

    @abc.abstractmethod
    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        """Solve ``scene`` with ``slices`` sub-problems through ``solver``; return the joined result."""


def split_transitions(transitions: int, slices: int) -> list[int]:
    """Transitions per slice, as even as possible, the earlier slices taking the extra one.

    ``split_transitions(39, 2) == [20, 19]``, ``split_transitions(39, 4) == [10, 10, 10, 9]``.
    """
    if not 1 <= slices <= transitions:
        raise ValueError(f"slices must be between 1 and {transitions} (T - 1), got {slices}")
    base, extra = divmod(transitions, slices)
    return [base + 1 if i < extra else base for i in range(slices)]


def sub_scene(scene: Scene, horizon: int, robot_state: np.ndarray, obstacle_states: np.ndarray) -> Scene:
    """The scene of one window: ``horizon`` states starting from the given robot and obstacle states.

    Obstacle states are clipped into their bounds (a solver may stop a hair
    outside); the goal term stays, and is the paper's goal-tracking term
    ``alpha_r alpha_re |p_end - p_goal|^2`` for every slice but the last.
    """
    robot_state = np.asarray(robot_state, float)
    robot = dataclasses.replace(
        scene.robot, start=(float(robot_state[0]), float(robot_state[1])), start_state=tuple(map(float, robot_state))
    )
    if scene.robot.bounds:
        robot = dataclasses.replace(robot, start=_clip_xy(robot.start, scene.robot.bounds))
        robot = dataclasses.replace(robot, start_state=(*robot.start, *robot_state[2:]))
    obstacles = []
    for obstacle, state in zip(scene.obstacles, np.asarray(obstacle_states, float)):
        clipped = [
            float(np.clip(state[j], *obstacle.bounds.get(axis, (-np.inf, np.inf)))) for j, axis in enumerate(AXES)
        ]
        obstacles.append(dataclasses.replace(obstacle, position=(clipped[0], clipped[1]), theta=clipped[2]))
    return dataclasses.replace(scene, horizon=horizon, robot=robot, obstacles=tuple(obstacles))


def _clip_xy(point: Sequence[float], bounds: Any) -> tuple[float, float]:
    x = float(np.clip(point[0], *bounds.get("x", (-np.inf, np.inf))))
    y = float(np.clip(point[1], *bounds.get("y", (-np.inf, np.inf))))
    return (x, y)


def join_trajectories(parts: Sequence[Result]) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Join window results that share boundary states into one trajectory."""
    robot = np.concatenate([parts[0].robot] + [p.robot[1:] for p in parts[1:]])  # type: ignore[index]
    controls = np.concatenate([p.controls for p in parts])  # type: ignore[misc]
    names = list((parts[0].obstacles or {}).keys())
    obstacles = {
        n: np.concatenate([parts[0].obstacles[n]] + [p.obstacles[n][1:] for p in parts[1:]])  # type: ignore[index]
        for n in names
    }
    return robot, controls, obstacles
