"""Scene generators, the TOML writer, the committed domain files and ``modcore scene``."""

from __future__ import annotations

import importlib.util
import tomllib
from pathlib import Path

import pytest

from modcore.cli import main
from modcore.scene_io import load_scene, scene_from_dict
from modcore.scenegen import FONT_5X6, glyph_pixels, grid_scene, letters_scene, random_scene, scene_to_toml

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "examples" / "scenes"


def _outside_every_square(scene, point) -> bool:  # type: ignore[no-untyped-def]
    return all(max(abs(point[0] - o.position[0]), abs(point[1] - o.position[1])) >= scene.separation(o)
               for o in scene.obstacles)


def test_random_scene_is_fixed_by_its_seed() -> None:
    a, b, c = random_scene(30, seed=5), random_scene(30, seed=5), random_scene(30, seed=6)
    assert a == b
    assert a != c
    assert len(a.obstacles) == 30


@pytest.mark.parametrize("n", [0, 1, 40])
def test_random_scene_keeps_start_and_goal_clear_and_inside(n: int) -> None:
    scene = random_scene(n, seed=3, width=12.0, height=8.0)
    assert len(scene.obstacles) == n
    assert _outside_every_square(scene, scene.robot.start)
    assert _outside_every_square(scene, scene.robot.goal)
    assert scene.robot.start[0] < scene.robot.goal[0]  # left to right
    for o in scene.obstacles:
        assert 0.0 <= o.position[0] <= 12.0 and 0.0 <= o.position[1] <= 8.0


def test_random_scene_refuses_an_impossible_request() -> None:
    with pytest.raises(ValueError, match="could not place"):
        random_scene(5, seed=1, width=2.0, height=2.0, radius=(0.9, 1.0))


def test_robot_in_the_font_has_the_papers_74_squares() -> None:
    assert len(glyph_pixels("ROBOT", FONT_5X6)) == 74
    with pytest.raises(ValueError, match="not in the font"):
        glyph_pixels("Z")


def test_grid_and_letters_scenes() -> None:
    grid = grid_scene(6, 6, pitch=1.9, radius=0.7)
    assert len(grid.obstacles) == 36
    letters = letters_scene("ROBOT", pitch=2.5, radius=1.0, width=79.0, height=18.0, horizon=50)
    assert len(letters.obstacles) == 74
    assert _outside_every_square(letters, letters.robot.start)


def test_scene_to_toml_round_trips() -> None:
    scene = random_scene(12, seed=9, horizon=10)
    text = scene_to_toml(scene, "a comment\non two lines")
    assert text.startswith("# a comment\n# on two lines\n")
    assert scene_from_dict(tomllib.loads(text)) == scene


@pytest.mark.parametrize("name, count", [("icra", 17), ("square", 36), ("robot", 74), ("random", 100), ("tables", 24)])
def test_domain_files_load_with_the_papers_counts(name: str, count: int) -> None:
    scene = load_scene(SCENES / f"{name}.toml")
    assert len(scene.obstacles) == count
    assert scene.robot.start[0] < scene.robot.goal[0]
    text = (SCENES / f"{name}.toml").read_text()
    assert text.startswith("#") and "ssum" in text.lower()  # every domain says what it assumed


def test_domain_sizes_follow_the_paper() -> None:
    robot = load_scene(SCENES / "robot.toml")
    assert robot.robot.bounds == {"x": (0.0, 79.0), "y": (0.0, 18.0)}
    rand = load_scene(SCENES / "random.toml")
    assert rand.robot.bounds == {"x": (0.0, 24.0), "y": (0.0, 24.0)}


def test_committed_domains_are_what_the_script_makes() -> None:
    spec = importlib.util.spec_from_file_location("make_domains", ROOT / "benchmarks" / "make_domains.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    for build in (module.icra, module.square, module.robot, module.random_domain):
        scene, comment = build()
        assert (SCENES / f"{scene.name}.toml").read_text() == scene_to_toml(scene, comment), scene.name


def test_cli_scene_random_writes_a_loadable_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.toml"
    code = main(["scene", "random", "--obstacles", "7", "--seed", "4", "--width", "10", "--height", "6",
                 "--horizon", "12", "--output", str(out)])
    assert code == 0
    scene = load_scene(out)
    assert len(scene.obstacles) == 7 and scene.horizon == 12
    assert scene == random_scene(7, 4, width=10.0, height=6.0, horizon=12, radius=(0.6, 1.0), name=scene.name)
    assert "written to" in capsys.readouterr().out


def test_cli_scene_prints_toml_without_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scene", "grid", "--rows", "2", "--columns", "3"]) == 0
    data = tomllib.loads(capsys.readouterr().out)
    assert len(data["obstacles"]) == 6


def test_cli_scene_reports_an_impossible_request_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["scene", "random", "--obstacles", "50", "--seed", "1", "--width", "2", "--height", "2"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("modcore: error: scene random:") and len(err.strip().splitlines()) == 1
