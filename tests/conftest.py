"""Shared builders of small scenes and results for the core's test suite.

Plain functions (importable as ``from conftest import make_scene``) build
scenes in Python; fixtures wrap the ones most tests use.  Every scene is tiny
so that a SCIP solve of it takes well under a second.
"""

from __future__ import annotations

import contextlib
import io
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import modcore
from modcore.backend import Status
from modcore.plugin import default_registry
from modcore.result import Result
from modcore.scene import ObstacleSpec, RobotSpec, Scene, Weights
# the scene texts, one copy shared with benchmarks/ (modcore.testing.scene_texts), re-exported for the tests
from modcore.testing.scene_texts import CORRIDOR_SCENE_TOML, INFEASIBLE_SCENE_TOML  # noqa: F401
from modcore.testing.scene_texts import EVERY_KEY_SCENE_TOML as VALID_SCENE_TOML

MODCORE_SCRIPT = Path(sys.executable).with_name("modcore")
"""The console script installed with the package, next to the venv's python."""

SOLVER_TIME_LIMIT = 20.0
"""Time limit for every SCIP solve of a tiny scene (they take well under a second)."""


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``modcore ARGV`` in this process: the exit code (argparse's exit taken as its code), stdout and stderr."""
    from modcore.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def valid_scene_dict() -> dict[str, Any]:
    """The parsed form of :data:`VALID_SCENE_TOML`, a fresh copy each call."""
    return tomllib.loads(VALID_SCENE_TOML)


def write_scene(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    """Write scene TOML text into ``tmp_path`` and return the file's path."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def make_robot(**changes: Any) -> RobotSpec:
    """A single-integrator robot from (0, 0) to (2, 0) in the box x [-0.5, 2.5], y [-1, 1]."""
    values: dict[str, Any] = {
        "model": "single_integrator",
        "radius": 0.2,
        "start": (0.0, 0.0),
        "goal": (2.0, 0.0),
        "u_max": 1.0,
        "bounds": {"x": (-0.5, 2.5), "y": (-1.0, 1.0)},
    }
    values.update(changes)
    return RobotSpec(**values)


def make_obstacle(name: str = "A", position: tuple[float, float] = (1.0, 0.0), **changes: Any) -> ObstacleSpec:
    """A movable obstacle of radius 0.2 and ``s_max`` 1 at ``position``."""
    values: dict[str, Any] = {"name": name, "position": position, "radius": 0.2, "s_max": 1.0}
    values.update(changes)
    return ObstacleSpec(**values)


def make_scene(
    horizon: int = 6,
    tau: float = 0.5,
    robot: RobotSpec | None = None,
    obstacles: tuple[ObstacleSpec, ...] | None = None,
    weights: Weights | None = None,
    name: str = "tiny",
) -> Scene:
    """A tiny scene: one obstacle straddling the straight path (0, 0) -> (2, 0)."""
    return Scene(
        name=name,
        horizon=horizon,
        tau=tau,
        robot=robot or make_robot(),
        obstacles=(make_obstacle(),) if obstacles is None else obstacles,
        weights=weights or Weights(),
    )


def go_around_scene() -> Scene:
    """Room on both sides (y in [-1, 1]) and a costly obstacle: the robot goes around it."""
    return make_scene(name="go_around")


def push_scene() -> Scene:
    """The robot is held to |y| <= 0.1, so it cannot pass the obstacle at (1, 0) without pushing it."""
    return make_scene(robot=make_robot(bounds={"x": (-0.5, 2.5), "y": (-0.1, 0.1)}), name="push")


def double_integrator_scene() -> Scene:
    """A double integrator (|a| <= 1, |v| <= 1) passing one obstacle."""
    robot = make_robot(model="double_integrator", goal=(1.5, 0.0), v_max=1.0, bounds={"x": (-0.5, 2.0), "y": (-1.0, 1.0)})
    return make_scene(horizon=6, robot=robot, obstacles=(make_obstacle(position=(0.8, 0.0)),), name="double")


def infeasible_scene() -> Scene:
    """No trajectory exists: the robot starts at 2 m/s towards a fixed obstacle and can barely brake.

    Step 2 has ``x = 0 + tau v + tau^2/2 a`` in ``[0.9875, 1.0125]`` and
    ``|y| <= 0.0125``, inside the fixed obstacle's square (centre (1, 0),
    half-size 0.1 + 0.3 = 0.4).  (A single integrator can always stand still,
    and obstacles can too, so only a forced motion makes a scene infeasible.)
    """
    robot = RobotSpec(
        model="double_integrator",
        radius=0.1,
        start=(0.0, 0.0),
        goal=(3.0, 0.0),
        u_max=0.1,
        start_state=(0.0, 0.0, 2.0, 0.0),
    )
    wall = ObstacleSpec(name="wall", position=(1.0, 0.0), radius=0.3, s_max=0.0)
    return Scene(name="infeasible", horizon=4, tau=0.5, robot=robot, obstacles=(wall,))


def grid_scene(horizon: int = 16) -> Scene:
    """Nine movable obstacles on a 3 x 3 grid across the path: SCIP does not prove it in a few seconds."""
    obstacles = tuple(
        ObstacleSpec(name=f"O{i}{j}", position=(1.0 + i, -1.0 + j), radius=0.3, s_max=0.5)
        for i in range(3)
        for j in range(3)
    )
    robot = make_robot(goal=(4.0, 0.3), bounds={"x": (-0.5, 4.5), "y": (-2.0, 2.0)})
    return Scene(name="grid", horizon=horizon, tau=0.5, robot=robot, obstacles=obstacles)


def straight_line_result(scene: Scene, through: bool = True) -> Result:
    """A hand-made single-integrator result that is right in every respect but, maybe, separation.

    The robot moves in a straight line at constant speed from the start to the
    goal (it must stay within ``u_max``); obstacles stand still.  Costs are
    recomputed, so the reported objective matches.  ``through=False`` detours
    the path to ``y = 0.45`` (clear of the default obstacle at (1, 0)).
    """
    dynamics = default_registry().get("dynamics", scene.robot.model)()
    T = scene.horizon
    start, goal = np.asarray(scene.robot.start, float), np.asarray(scene.robot.goal, float)
    s = np.linspace(0.0, 1.0, T)
    robot = np.zeros((T, 3))
    robot[:, :2] = start + s[:, None] * (goal - start)
    if not through:
        robot[1:-1, 1] = 0.45
    controls = np.diff(robot, axis=0) / scene.tau
    obstacles = {o.name: np.tile(np.asarray(o.start_state, float), (T, 1)) for o in scene.obstacles}
    result = Result(
        scene=scene.name,
        status=Status.OPTIMAL,
        backend="hand",
        encoding="none",
        slicing={"strategy": "uniform", "m": 1},
        tau=scene.tau,
        solve_seconds=0.0,
        robot=robot,
        controls=controls,
        obstacles=obstacles,
        robot_model=scene.robot.model,
    )
    result.recompute_costs(scene, dynamics)
    return result


@pytest.fixture
def tiny_scene() -> Scene:
    """One obstacle on the straight path, room to go around (:func:`go_around_scene`)."""
    return go_around_scene()


@pytest.fixture
def valid_scene_file(tmp_path: Path) -> Path:
    """:data:`VALID_SCENE_TOML` written to a temporary file."""
    return write_scene(tmp_path, VALID_SCENE_TOML)


@pytest.fixture(scope="session")
def solved_tiny() -> tuple[Scene, Result]:
    """The go-around scene solved once by SCIP for the whole session (tests using it are ``solver``)."""
    scene = go_around_scene()
    return scene, modcore.solve(scene, time_limit=SOLVER_TIME_LIMIT)


# ---- tests leave no files behind ------------------------------------------------------------
REPO_ROOT = Path(__file__).resolve().parent.parent
_ROOT_BEFORE: set[str] = set()


def pytest_sessionstart(session: pytest.Session) -> None:
    """Remember what the repository's top folder holds, to catch tests that write into it."""
    _ROOT_BEFORE.update(p.name for p in REPO_ROOT.iterdir())


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail the run when a test left a new file in the repository's top folder (write to tmp_path)."""
    left = sorted({p.name for p in REPO_ROOT.iterdir()} - _ROOT_BEFORE - {".pytest_cache", ".hypothesis"})
    if left and _ROOT_BEFORE:
        print(f"\nconftest: tests left files in {REPO_ROOT}: {', '.join(left)} (write them under tmp_path)")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
