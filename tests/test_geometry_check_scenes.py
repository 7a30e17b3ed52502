"""The shaped scenes mean what their comments say: the same bodies as their square-built versions, or a cover."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import shapely

from modcore.geometry_check import footprint_outline, obstacle_outline
from modcore.scene_io import load_scene
from modcore.scenegen import FONT_5X6, glyph_pixels, glyph_strokes, letters_scene, scene_to_toml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "scenes"
BENCH_SCENES = ROOT / "benchmarks" / "scenes"


def body(obstacle, grow=None):
    """The obstacle's shape at its start position, grown by a footprint when given (its C-obstacle)."""
    outline = obstacle_outline(obstacle)
    if grow is not None:
        outline = (outline[:, None, :] + grow[None, :, :]).reshape(-1, 2)
    return shapely.MultiPoint(outline + obstacle.position).convex_hull


def union(obstacles, grow=None):
    return shapely.union_all([body(o, grow) for o in obstacles])


def same_region(a, b) -> bool:
    return a.symmetric_difference(b).area < 1e-9


def test_robot_strokes_cover_every_pixel_once():
    strokes = glyph_strokes("ROBOT")
    cells = [(c, r) for c0, r0, c1, r1 in strokes for c in range(c0, c1 + 1) for r in range(r0, r1 + 1)]
    assert len(strokes) == 25
    assert sorted(cells) == sorted(glyph_pixels("ROBOT", FONT_5X6))


def test_robot_rectangles_are_the_grouped_squares_to_the_robot():
    """Each stroke rectangle grown by the robot's footprint is the union of its grown squares, so the same problem."""
    rectangles = load_scene(BENCH_SCENES / "robot_rectangles.toml")
    groups = load_scene(BENCH_SCENES / "robot_groups.toml")
    footprint = footprint_outline(rectangles)
    for rectangle in rectangles.obstacles:
        members = [o for o in groups.obstacles if o.group == rectangle.name]
        assert rectangle.weight == len(members)
        assert same_region(body(rectangle, footprint), union(members, footprint))
    assert {o.name.split("_")[0] for o in groups.obstacles} == {o.name for o in rectangles.obstacles}


def test_the_generated_files_are_what_the_generators_make():
    spec = importlib.util.spec_from_file_location("shapes_bench", ROOT / "benchmarks" / "shapes.py")
    shapes_bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(shapes_bench)  # type: ignore[union-attr]
    for strokes in ("rectangles", "groups"):
        scene, comment = shapes_bench.robot_variant(strokes)
        assert (BENCH_SCENES / f"robot_{strokes}.toml").read_text() == scene_to_toml(scene, comment)
    office, comment = shapes_bench.office_squares(load_scene(EXAMPLES / "office.toml"))
    assert (BENCH_SCENES / "office_squares.toml").read_text() == scene_to_toml(office, comment)


def test_tables_shapes_has_the_walls_of_the_square_file():
    squares = load_scene(EXAMPLES / "tables.toml")
    for name in ("tables_shapes", "tables_safe"):
        shaped = load_scene(EXAMPLES / f"{name}.toml")
        assert same_region(union([o for o in squares.obstacles if o.is_fixed]),
                           union([o for o in shaped.obstacles if o.is_fixed]))
        movable = {o.name: body(o) for o in squares.obstacles if not o.is_fixed}
        assert {o.name for o in shaped.obstacles if not o.is_fixed} == set(movable)
        assert all(same_region(body(o), movable[o.name]) for o in shaped.obstacles if not o.is_fixed)
    assert load_scene(EXAMPLES / "tables_safe.toml").obstacle_contacts


def test_the_office_cover_holds_the_polygon_and_the_rectangles():
    office = load_scene(EXAMPLES / "office.toml")
    cover = load_scene(BENCH_SCENES / "office_squares.toml")
    (desk,) = [o for o in office.obstacles if o.shape == "polygon"]
    cells = union([o for o in cover.obstacles if o.name.startswith(desk.name + "_")])
    assert body(desk).difference(cells).area < 1e-9
    for rectangle in (o for o in office.obstacles if o.shape == "rectangle"):
        members = [o for o in cover.obstacles if o.group == rectangle.name]
        assert same_region(body(rectangle), union(members))
        assert sum(o.weight for o in members) == pytest.approx(rectangle.weight)


def test_shapes_groups_and_keys_survive_the_toml_writer(tmp_path):
    scene = letters_scene("IO", pitch=2.5, radius=1.0, width=40.0, height=18.0, horizon=5, strokes="rectangles")
    scene = scene.replace(obstacle_contacts=True, continuous_safety=True)
    path = tmp_path / "io.toml"
    path.write_text(scene_to_toml(scene), encoding="utf-8")
    again = load_scene(path)
    assert again.obstacles == scene.obstacles
    assert (again.obstacle_contacts, again.continuous_safety) == (True, True)
    office = load_scene(EXAMPLES / "office.toml")
    (tmp_path / "office.toml").write_text(scene_to_toml(office), encoding="utf-8")
    assert load_scene(tmp_path / "office.toml").obstacles == office.obstacles
