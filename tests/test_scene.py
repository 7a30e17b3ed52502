"""Scene loading and validation (spec section 2): every bad input is one clear SceneError."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import VALID_SCENE_TOML, make_obstacle, make_robot, make_scene, valid_scene_dict, write_scene
from modcore.errors import ModcoreError, SceneError
from modcore.scene import ObstacleSpec, RobotSpec, Scene, Weights
from modcore.scene_io import load_scene, scene_from_dict

ROBOT_MODELS = ("single_integrator", "double_integrator")


def _load_text(tmp_path: Path, text: str) -> Scene:
    return load_scene(write_scene(tmp_path, text), known_models=ROBOT_MODELS)


def _mutate(old: str, new: str) -> str:
    """VALID_SCENE_TOML with ``old`` (which must occur once) replaced by ``new``."""
    assert VALID_SCENE_TOML.count(old) == 1, f"test bug: {old!r} must occur once in VALID_SCENE_TOML"
    return VALID_SCENE_TOML.replace(old, new)


def _assert_one_clear_error(exc: SceneError, source: str | None, key: str | None, fault: str) -> None:
    """The message is one line ``source: key: fault...`` naming file, key and fault."""
    message = str(exc)
    assert "\n" not in message, f"message is not one line: {message!r}"
    assert "Traceback" not in message
    assert exc.source == source
    assert exc.key == key
    prefix = ": ".join(p for p in (source, key) if p)
    assert message.startswith(prefix + ": "), f"{message!r} does not start with {prefix!r}"
    assert fault in message, f"{fault!r} not in {message!r}"


# ---- a valid scene -----------------------------------------------------------------


def test_valid_scene_file_loads_with_every_key(valid_scene_file: Path) -> None:
    scene = load_scene(valid_scene_file, known_models=ROBOT_MODELS)
    assert scene.name == "valid"
    assert scene.horizon == 6 and scene.tau == 0.5
    assert scene.weights == Weights(alpha_r=0.5, alpha_o=100.0, alpha_re=10.0)
    assert scene.source == str(valid_scene_file)
    robot = scene.robot
    assert robot.model == "single_integrator"
    assert robot.start == (0.0, 0.0) and robot.goal == (2.0, 0.0)
    assert robot.bounds == {"x": (-0.5, 2.5), "y": (-1.0, 1.0)}
    assert scene.obstacle_names == ["A", "B"]
    a, b = scene.obstacles
    assert a.velocity_bound("x") == (-1.0, 1.0) and not a.is_fixed
    assert a.weight == 1.0
    # s_bounds overrides s_max on its axis only; an axis left out keeps s_max.
    assert b.velocity_bound("y") == (-0.5, 0.0)
    assert b.velocity_bound("x") == (-0.0, 0.0)
    assert b.weight == 2.0
    assert b.bounds == {"x": (0.5, 1.5), "y": (0.0, 1.0)}
    assert scene.separation(a) == pytest.approx(0.4)
    assert scene.separation(b) == pytest.approx(0.3)


def test_minimal_scene_takes_paper_defaults(tmp_path: Path) -> None:
    text = """\
name = "minimal"
horizon = 2
tau = 1
[robot]
model = "double_integrator"
radius = 0
start = [0, 0]
goal = [1, 1]
u_max = 2
"""
    scene = _load_text(tmp_path, text)
    assert scene.weights == Weights()
    assert scene.weights.alpha_r == 0.5 and scene.weights.alpha_o == 100.0 and scene.weights.alpha_re == 10.0
    assert scene.obstacles == ()
    assert scene.robot.bounds is None and scene.robot.v_max is None
    # integers are accepted where numbers are expected, and become floats
    assert isinstance(scene.tau, float) and scene.robot.goal == (1.0, 1.0)


def test_start_touching_an_obstacle_square_is_allowed(tmp_path: Path) -> None:
    # distance exactly r_robot + r_i = 0.4: on the boundary, not inside
    scene = _load_text(tmp_path, _mutate('position = [1.0, 0.0]', 'position = [0.4, 0.0]'))
    assert scene.obstacles[0].position == (0.4, 0.0)


EXAMPLE_SCENES = sorted((Path(__file__).parents[1] / "examples" / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", EXAMPLE_SCENES, ids=[p.stem for p in EXAMPLE_SCENES])
def test_example_scenes_load_and_build(path: Path) -> None:
    from modcore.planner import Planner

    scene = load_scene(path, known_models=ROBOT_MODELS)
    assert scene.horizon >= 2 and scene.obstacles
    built = Planner().build(scene)  # the model builds (no solve)
    sides = sum(len(scene.separation_sides(o)[1]) for o in scene.obstacles)  # 4 for a square or rectangle
    sides += sum(len(scene.contact_sides(a, b)[1]) for a, b in scene.contact_pairs())
    if scene.continuous_safety:  # bigm's binaries and the segment-safe rows' beside them
        assert built.model.n_binaries > sides * scene.horizon
    else:
        assert built.model.n_binaries == sides * scene.horizon


# ---- every bad input of the spec, from a file --------------------------------------------

BAD_FILES = [
    # (id, old text, new text, key, fault)
    ("missing-horizon", "horizon = 6\n", "", "horizon", "missing required key"),
    ("missing-name", 'name = "valid"\n', "", "name", "missing required key"),
    ("missing-robot-radius", "radius = 0.2\nstart", "start", "robot.radius", "missing required key"),
    ("missing-robot-goal", "goal = [2.0, 0.0]\n", "", "robot.goal", "missing required key"),
    ("missing-obstacle-sMax", "radius = 0.2\ns_max = 1.0\n", "radius = 0.2\n", "obstacles[0] (A).s_max", "missing required key"),
    ("missing-obstacle-name", 'name = "A"\n', "", "obstacles[0].name", "missing required key"),
    ("type-horizon-string", "horizon = 6", 'horizon = "six"', "horizon", "must be an integer"),
    ("type-horizon-float", "horizon = 6", "horizon = 6.5", "horizon", "must be an integer"),
    ("type-tau-string", "tau = 0.5", 'tau = "fast"', "tau", "must be a number"),
    ("type-u_max-bool", "u_max = 1.0", "u_max = true", "robot.u_max", "must be a number"),
    ("type-start-string", "start = [0.0, 0.0]", 'start = "origin"', "robot.start", "must be an array"),
    ("type-start-length", "start = [0.0, 0.0]", "start = [0.0, 0.0, 0.0]", "robot.start", "must have 2 numbers"),
    ("type-goal-items", "goal = [2.0, 0.0]", 'goal = [2.0, "zero"]', "robot.goal", "must hold numbers only"),
    ("type-name", 'name = "valid"', "name = 3", "name", "must be a string"),
    ("type-model", 'model = "single_integrator"', "model = 1", "robot.model", "must be a string"),
    ("type-weights", "[weights]\nalpha_r = 0.5\nalpha_o = 100.0\nalpha_re = 10.0\n", "weights = 3\n", "weights", "must be a table"),
    ("type-bounds-axis", "x = [-0.5, 2.5]", 'x = "wide"', "robot.bounds.x", "must be an array"),
    ("negative-robot-radius", "radius = 0.2\nstart", "radius = -0.2\nstart", "robot.radius", "must be >= 0"),
    ("negative-obstacle-radius", "radius = 0.1", "radius = -0.1", "obstacles[1] (B).radius", "must be >= 0"),
    ("negative-s_max", "s_max = 1.0", "s_max = -1.0", "obstacles[0] (A).s_max", "must be >= 0"),
    ("negative-u_max", "u_max = 1.0", "u_max = -1.0", "robot.u_max", "must be >= 0"),
    ("negative-weight", "weight = 2.0", "weight = -2.0", "obstacles[1] (B).weight", "must be >= 0"),
    ("negative-alpha_o", "alpha_o = 100.0", "alpha_o = -100.0", "weights.alpha_o", "must be >= 0"),
    ("horizon-1", "horizon = 6", "horizon = 1", "horizon", "must be >= 2"),
    ("horizon-0", "horizon = 6", "horizon = 0", "horizon", "must be >= 2"),
    ("horizon-negative", "horizon = 6", "horizon = -4", "horizon", "must be >= 2"),
    ("start-inside-obstacle", "start = [0.0, 0.0]", "start = [0.7, 0.1]", "robot.start", "inside obstacle 'A'"),
    ("duplicate-names", 'name = "B"', 'name = "A"', "obstacles[1] (A).name", "duplicate name"),
    ("inf-tau", "tau = 0.5", "tau = inf", "tau", "must be finite"),
    ("nan-tau", "tau = 0.5", "tau = nan", "tau", "must be finite"),
    ("nan-radius", "radius = 0.2\nstart", "radius = nan\nstart", "robot.radius", "must be finite"),
    ("nan-start", "start = [0.0, 0.0]", "start = [nan, 0.0]", "robot.start", "must be finite"),
    ("inf-goal", "goal = [2.0, 0.0]", "goal = [inf, 0.0]", "robot.goal", "must be finite"),
    ("minus-inf-bound", "x = [-0.5, 2.5]", "x = [-inf, 2.5]", "robot.bounds.x", "must be finite"),
    ("inf-alpha_re", "alpha_re = 10.0", "alpha_re = inf", "weights.alpha_re", "must be finite"),
    ("nan-position", "position = [1.0, 0.8]", "position = [1.0, nan]", "obstacles[1] (B).position", "must be finite"),
    ("inf-s_max", "s_max = 1.0", "s_max = +inf", "obstacles[0] (A).s_max", "must be finite"),
    ("nan-weight", "weight = 2.0", "weight = nan", "obstacles[1] (B).weight", "must be finite"),
    ("nan-s_bounds", "s_bounds = { y = [-0.5, 0.0] }", "s_bounds = { y = [nan, 0.0] }", "obstacles[1] (B).s_bounds.y", "must be finite"),
    ("unknown-model", 'model = "single_integrator"', 'model = "unicycle"', "robot.model", "unknown model 'unicycle'"),
    ("unknown-top-key", 'name = "valid"\n', 'name = "valid"\ncolour = "red"\n', "colour", "unknown key"),
    ("unknown-robot-key", "u_max = 1.0\n", "u_max = 1.0\nmass = 3.0\n", "robot.mass", "unknown key"),
    ("unknown-obstacle-key", "weight = 2.0\n", "weight = 2.0\nmass = 3.0\n", "obstacles[1] (B).mass", "unknown key"),
    ("unknown-weight-key", "alpha_re = 10.0\n", "alpha_re = 10.0\nbeta = 1.0\n", "weights.beta", "unknown key"),
    ("unknown-bounds-axis", "bounds = { x = [0.5, 1.5]", "bounds = { z = [0.5, 1.5]", "obstacles[1] (B).bounds.z", "unknown key"),
    ("bounds-low-above-high", "x = [-0.5, 2.5]", "x = [2.5, -0.5]", "robot.bounds.x", "low 2.5 is above high -0.5"),
    ("obstacle-bounds-low-above-high", "y = [0.0, 1.0]", "y = [1.0, 0.0]", "obstacles[1] (B).bounds.y", "is above high"),
    ("s_bounds-without-zero", "s_bounds = { y = [-0.5, 0.0] }", "s_bounds = { y = [0.1, 0.5] }", "obstacles[1] (B).s_bounds.y", "must contain 0"),
    ("tau-zero", "tau = 0.5", "tau = 0", "tau", "must be > 0"),
    ("tau-negative", "tau = 0.5", "tau = -0.5", "tau", "must be > 0"),
    ("start-outside-bounds", "start = [0.0, 0.0]", "start = [-1.0, 0.0]", "robot.start", "outside robot.bounds.x"),
    ("obstacle-outside-its-bounds", "position = [1.0, 0.8]", "position = [1.0, 1.5]", "obstacles[1] (B).position", "outside its bounds.y"),
]


@pytest.mark.parametrize(("old", "new", "key", "fault"), [case[1:] for case in BAD_FILES], ids=[c[0] for c in BAD_FILES])
def test_bad_scene_file_is_one_clear_scene_error(tmp_path: Path, old: str, new: str, key: str, fault: str) -> None:
    path = write_scene(tmp_path, _mutate(old, new))
    with pytest.raises(SceneError) as info:
        load_scene(path, known_models=ROBOT_MODELS)
    _assert_one_clear_error(info.value, str(path), key, fault)


def test_unknown_model_lists_the_installed_ones(tmp_path: Path) -> None:
    path = write_scene(tmp_path, _mutate('model = "single_integrator"', 'model = "unicycle"'))
    with pytest.raises(SceneError) as info:
        load_scene(path, known_models=ROBOT_MODELS)
    assert "installed: double_integrator, single_integrator" in str(info.value)


def test_unknown_model_is_refused_by_the_planner_without_a_model_list(tmp_path: Path) -> None:
    import modcore

    scene = load_scene(write_scene(tmp_path, _mutate('model = "single_integrator"', 'model = "unicycle"')))
    with pytest.raises(SceneError) as info:
        modcore.solve(scene, time_limit=1.0)
    assert info.value.key == "robot.model"
    assert "unicycle" in str(info.value) and str(scene.source) in str(info.value)


def test_bad_toml_syntax_names_the_file_and_the_line(tmp_path: Path) -> None:
    path = write_scene(tmp_path, _mutate("horizon = 6", "horizon = = 6"))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(f"{path}: not valid TOML")
    assert "line 2" in message
    assert "\n" not in message


def test_missing_file_is_a_scene_error(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(SceneError) as info:
        load_scene(path)
    _assert_one_clear_error(info.value, str(path), None, "no such file")


def test_unreadable_file_is_a_scene_error(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value).startswith(f"{path}: cannot read")
    with pytest.raises(SceneError) as info:
        load_scene(tmp_path)  # a folder
    assert str(info.value).startswith(f"{tmp_path}: cannot read")


def test_missing_robot_table(tmp_path: Path) -> None:
    data = valid_scene_dict()
    del data["robot"]
    with pytest.raises(SceneError) as info:
        scene_from_dict(data, source="s.toml")
    _assert_one_clear_error(info.value, "s.toml", "robot", "missing required table [robot]")


def test_obstacles_that_are_not_an_array_of_tables() -> None:
    data = valid_scene_dict()
    data["obstacles"] = 3
    with pytest.raises(SceneError) as info:
        scene_from_dict(data, source="s.toml")
    _assert_one_clear_error(info.value, "s.toml", "obstacles", "must be an array of tables")


def test_obstacle_entry_that_is_not_a_table() -> None:
    data = valid_scene_dict()
    data["obstacles"][1] = 7
    with pytest.raises(SceneError) as info:
        scene_from_dict(data, source="s.toml")
    _assert_one_clear_error(info.value, "s.toml", "obstacles[1]", "must be a table")


def test_integer_too_large_for_a_float_is_a_scene_error(tmp_path: Path) -> None:
    # TOML parses arbitrarily long integers; converting one to float must not escape as OverflowError
    path = write_scene(tmp_path, _mutate("u_max = 1.0", "u_max = 1" + "0" * 400))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    _assert_one_clear_error(info.value, str(path), "robot.u_max", "must be finite")


# ---- a scene built in Python is held to the same rules ------------------------------------

PYTHON_CASES = [
    # (id, scene builder, key, fault)
    ("horizon-1", lambda: make_scene(horizon=1), "horizon", "must be >= 2"),
    ("horizon-float", lambda: make_scene(horizon=2.5), "horizon", "must be an integer"),  # type: ignore[arg-type]
    ("horizon-bool", lambda: make_scene(horizon=True), "horizon", "must be an integer"),  # type: ignore[arg-type]
    ("tau-zero", lambda: make_scene(tau=0.0), "tau", "must be > 0"),
    ("tau-nan", lambda: make_scene(tau=math.nan), "tau", "must be finite"),
    ("tau-string", lambda: make_scene(tau="fast"), "tau", "must be a number"),  # type: ignore[arg-type]
    ("name-number", lambda: make_scene(name=3), "name", "must be a string"),  # type: ignore[arg-type]
    ("negative-radius", lambda: make_scene(robot=make_robot(radius=-0.1)), "robot.radius", "must be >= 0"),
    ("radius-string", lambda: make_scene(robot=make_robot(radius="big")), "robot.radius", "must be a number"),
    ("inf-u_max", lambda: make_scene(robot=make_robot(u_max=math.inf)), "robot.u_max", "must be finite"),
    ("negative-v_max", lambda: make_scene(robot=make_robot(v_max=-1.0)), "robot.v_max", "must be >= 0"),
    ("empty-model", lambda: make_scene(robot=make_robot(model="")), "robot.model", "must be a model name"),
    ("start-3d", lambda: make_scene(robot=make_robot(start=(0.0, 0.0, 0.0))), "robot.start", "must be [x, y]"),
    ("start-none", lambda: make_scene(robot=make_robot(start=None)), "robot.start", "must be [x, y]"),
    ("goal-number", lambda: make_scene(robot=make_robot(goal=5.0)), "robot.goal", "must be [x, y]"),
    ("start-state-mismatch", lambda: make_scene(robot=make_robot(start_state=(1.0, 0.0, 0.0))), "robot.start_state", "must equal robot.start"),
    ("bounds-crossed", lambda: make_scene(robot=make_robot(bounds={"x": (1.0, -1.0)})), "robot.bounds.x", "is above high"),
    ("bounds-axis-none", lambda: make_scene(robot=make_robot(bounds={"x": None})), "robot.bounds.x", "must be [low, high]"),
    ("bounds-not-a-mapping", lambda: make_scene(robot=make_robot(bounds=[(0.0, 1.0)])), "robot.bounds", "must be a table"),
    ("bounds-unknown-axis", lambda: make_scene(robot=make_robot(bounds={"z": (0.0, 1.0)})), "robot.bounds.z", "unknown axis"),
    ("start-outside-bounds", lambda: make_scene(robot=make_robot(start=(3.0, 0.0))), "robot.start", "outside robot.bounds.x"),
    ("start-inside-obstacle", lambda: make_scene(obstacles=(make_obstacle(position=(0.1, -0.2)),)), "robot.start", "inside obstacle 'A'"),
    ("duplicate-names", lambda: make_scene(obstacles=(make_obstacle(), make_obstacle(position=(1.0, 2.0)))), "obstacles[1] (A).name", "duplicate name"),
    ("obstacle-empty-name", lambda: make_scene(obstacles=(make_obstacle(name=""),)), "obstacles[0].name", "must be a non-empty string"),
    ("obstacle-negative-radius", lambda: make_scene(obstacles=(make_obstacle(radius=-0.2),)), "obstacles[0] (A).radius", "must be >= 0"),
    ("obstacle-nan-theta", lambda: make_scene(obstacles=(make_obstacle(theta=math.nan),)), "obstacles[0] (A).theta", "must be finite"),
    ("obstacle-position-none", lambda: make_scene(obstacles=(make_obstacle(position=None),)), "obstacles[0] (A).position", "must be [x, y]"),
    ("obstacle-s_bounds-none", lambda: make_scene(obstacles=(make_obstacle(s_bounds=None),)), "obstacles[0] (A).s_bounds", "must be a table"),
    ("obstacle-s_bounds-positive", lambda: make_scene(obstacles=(make_obstacle(s_bounds={"x": (0.5, 1.0)}),)), "obstacles[0] (A).s_bounds.x", "must contain 0"),
    ("negative-alpha_r", lambda: make_scene(weights=Weights(alpha_r=-1.0)), "weights.alpha_r", "must be >= 0"),
]


@pytest.mark.parametrize(("build", "key", "fault"), [c[1:] for c in PYTHON_CASES], ids=[c[0] for c in PYTHON_CASES])
def test_scene_built_in_python_is_validated(build: Any, key: str, fault: str) -> None:
    with pytest.raises(SceneError) as info:
        build()
    _assert_one_clear_error(info.value, None, key, fault)


def test_replace_validates_again() -> None:
    scene = make_scene()
    longer = scene.replace(horizon=9)
    assert longer.horizon == 9 and longer.obstacles == scene.obstacles
    with pytest.raises(SceneError) as info:
        scene.replace(horizon=1)
    assert info.value.key == "horizon"


def test_python_scene_and_file_scene_agree(valid_scene_file: Path) -> None:
    loaded = load_scene(valid_scene_file)
    built = Scene(
        name="valid",
        horizon=6,
        tau=0.5,
        robot=RobotSpec(
            model="single_integrator",
            radius=0.2,
            start=(0.0, 0.0),
            goal=(2.0, 0.0),
            u_max=1.0,
            bounds={"x": (-0.5, 2.5), "y": (-1.0, 1.0)},
        ),
        obstacles=(
            ObstacleSpec(name="A", position=(1.0, 0.0), radius=0.2, s_max=1.0),
            ObstacleSpec(
                name="B",
                position=(1.0, 0.8),
                radius=0.1,
                s_max=0.0,
                weight=2.0,
                s_bounds={"y": (-0.5, 0.0)},
                bounds={"x": (0.5, 1.5), "y": (0.0, 1.0)},
            ),
        ),
    )
    assert built == loaded  # ``source`` is not compared


def test_scene_error_is_a_modcore_error() -> None:
    assert issubclass(SceneError, ModcoreError)


# ---- property tests: random mutations never escape as anything but SceneError ----------------


def _paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path (tuple of dict keys and list indices) into nested dicts and lists."""
    out: list[tuple[Any, ...]] = []
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, list):
        items = enumerate(value)
    else:
        return out
    for key, child in items:
        out.append(prefix + (key,))
        out.extend(_paths(child, prefix + (key,)))
    return out


VALID_DICT = valid_scene_dict()
VALID_PATHS = _paths(VALID_DICT)


def _get(data: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        data = data[key]
    return data


NUMBER_PATHS = [p for p in VALID_PATHS if isinstance(_get(VALID_DICT, p), (int, float)) and not isinstance(_get(VALID_DICT, p), bool)]

toml_values = st.recursive(
    st.one_of(
        st.text(max_size=5),
        st.integers(min_value=-(10**6), max_value=10**6),
        st.floats(allow_nan=True, allow_infinity=True),
        st.booleans(),
        st.just(10**400),
    ),
    lambda children: st.one_of(st.lists(children, max_size=4), st.dictionaries(st.text(max_size=3), children, max_size=3)),
    max_leaves=6,
)
"""Values TOML can hold (strings, integers of any size, floats with inf/nan, booleans, arrays, tables)."""


@st.composite
def mutated_scene_dicts(draw: st.DrawFn) -> dict[str, Any]:
    """A valid scene dict after one to three random mutations."""
    data = copy.deepcopy(VALID_DICT)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["drop", "retype", "negative", "non_finite"]))
        if kind in ("negative", "non_finite"):
            path = draw(st.sampled_from(NUMBER_PATHS))
        else:
            path = draw(st.sampled_from(VALID_PATHS))
        try:
            parent = _get(data, path[:-1])
            current = parent[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this path
        if not isinstance(parent, (dict, list)):
            continue  # an earlier mutation replaced the table by a string
        if kind == "drop":
            del parent[path[-1]]
        elif kind == "retype":
            parent[path[-1]] = draw(toml_values.filter(lambda v: type(v) is not type(current)))
        elif kind == "negative":
            if isinstance(current, (int, float)) and not isinstance(current, bool):
                parent[path[-1]] = draw(st.sampled_from([-abs(current), -1, -0.5, -(10**400)]))
        else:
            parent[path[-1]] = draw(st.sampled_from([math.inf, -math.inf, math.nan]))
    return data


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_scene_dicts())
def test_mutated_scene_dict_loads_or_raises_scene_error(data: dict[str, Any]) -> None:
    try:
        scene = scene_from_dict(data, source="mutated.toml", known_models=ROBOT_MODELS)
    except SceneError as exc:
        message = str(exc)
        assert message.startswith("mutated.toml: ")
        assert exc.key, f"no key named in {message!r}"
        assert "\n" not in message
    else:
        assert isinstance(scene, Scene)
        assert scene.horizon >= 2 and scene.tau > 0


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(NUMBER_PATHS), st.sampled_from([math.inf, -math.inf, math.nan]))
def test_any_non_finite_number_is_refused(path: tuple[Any, ...], value: float) -> None:
    data = copy.deepcopy(VALID_DICT)
    _get(data, path[:-1])[path[-1]] = value
    with pytest.raises(SceneError) as info:
        scene_from_dict(data, source="nf.toml", known_models=ROBOT_MODELS)
    expected = "must be an integer" if path == ("horizon",) else "must be finite"
    assert expected in str(info.value)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([p for p in VALID_PATHS if isinstance(p[-1], str)]))
def test_dropping_a_required_key_names_it(path: tuple[Any, ...]) -> None:
    data = copy.deepcopy(VALID_DICT)
    del _get(data, path[:-1])[path[-1]]
    try:
        scene_from_dict(data, source="drop.toml", known_models=ROBOT_MODELS)
    except SceneError as exc:
        assert "missing required" in str(exc)
        assert path[-1] in (exc.key or "")
    # else: the key was optional (weights, bounds, weight, s_bounds, obstacles, ...)


SCENE_FIELDS = [("scene", f.name) for f in dataclasses.fields(Scene) if f.name not in ("robot", "obstacles", "weights", "source")]
ROBOT_FIELDS = [("robot", f.name) for f in dataclasses.fields(RobotSpec) if f.name != "model"]
OBSTACLE_FIELDS = [("obstacle", f.name) for f in dataclasses.fields(ObstacleSpec)]
WEIGHT_FIELDS = [("weights", f.name) for f in dataclasses.fields(Weights)]
python_values = st.one_of(
    st.none(),
    st.text(max_size=4),
    st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True)),
    st.lists(st.floats(-3, 3), max_size=4).map(tuple),
    st.dictionaries(st.sampled_from(["x", "y", "theta", "z"]), st.one_of(st.none(), st.tuples(st.floats(-3, 3), st.floats(-3, 3))), max_size=2),
)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(SCENE_FIELDS + ROBOT_FIELDS + OBSTACLE_FIELDS + WEIGHT_FIELDS), python_values)
def test_python_scene_with_any_field_value_is_valid_or_scene_error(target: tuple[str, str], value: Any) -> None:
    where, name = target
    scene = make_scene()
    try:
        if where == "scene":
            scene.replace(**{name: value})
        elif where == "robot":
            scene.replace(robot=dataclasses.replace(scene.robot, **{name: value}))
        elif where == "weights":
            scene.replace(weights=Weights(**{name: value}))
        else:
            scene.replace(obstacles=(dataclasses.replace(scene.obstacles[0], **{name: value}),))
    except SceneError as exc:
        assert exc.key, f"no key named in {exc}"
        assert "\n" not in str(exc)
