"""Every input refused cleanly and up front (issue 16.1): files, nesting, lengths, magnitudes, model size."""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import VALID_SCENE_TOML, make_obstacle, make_robot, make_scene, valid_scene_dict, write_scene
from modcore.config import SolveConfig, config_from_dict, load_config
from modcore.errors import ConfigError, ModcoreError, SceneError
from modcore.input_limits import (COORDINATE_LIMIT, DEFAULT_MAX_MODEL_SIZE, MAX_FILE_BYTES, MAX_NESTING,
                                  check_model_size, clip, estimate_model_size)
from modcore.planner import Planner
from modcore.scene import Weights
from modcore.scene_io import load_scene, scene_from_dict

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenes"


def _one_line(error: BaseException, *fragments: str, limit: int = 900) -> str:
    """The error's message, checked to be one short line holding every fragment."""
    text = str(error)
    assert "\n" not in text and len(text) <= limit, text[:200]
    for fragment in fragments:
        assert fragment in text, text
    return text


def _scene_text(**replace: str) -> str:
    """VALID_SCENE_TOML with whole top-level ``key = value`` lines replaced."""
    text = VALID_SCENE_TOML
    for key, value in replace.items():
        text, count = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text, count=1)
        assert count == 1, key
    return text


# ---- files -------------------------------------------------------------------------------------------
def test_a_directory_a_fifo_and_a_device_are_refused_unread(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # reading it would block for ever: it must be refused from its stat alone
    for path, kind in ((tmp_path, "a directory"), (fifo, "FIFO"), (Path("/dev/zero"), "character device")):
        with pytest.raises(SceneError) as info:
            load_scene(path)
        _one_line(info.value, str(path), "cannot read", kind)
        with pytest.raises(ConfigError) as info:
            load_config(path)
        _one_line(info.value, str(path), kind)


def test_a_file_above_the_size_limit_is_refused_from_its_size(tmp_path: Path) -> None:
    path = tmp_path / "huge.toml"
    with open(path, "wb") as handle:  # sparse: nothing is written, the size is what counts
        handle.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    _one_line(info.value, "file too large", f"{MAX_FILE_BYTES:,}")


# ---- nesting and lengths -------------------------------------------------------------------------------
@pytest.mark.parametrize("depth", [MAX_NESTING + 1, 100, 5000, 100_000])
def test_deep_arrays_and_tables_are_refused_before_parsing(tmp_path: Path, depth: int) -> None:
    for deep in ("[" * depth + "]" * depth, "{a = " * depth + "1" + "}" * depth):
        path = write_scene(tmp_path, _scene_text(name=deep))
        with pytest.raises(SceneError) as info:
            load_scene(path)
        _one_line(info.value, str(path), f"nesting deeper than {MAX_NESTING}", "line 1")


def test_brackets_inside_strings_and_comments_do_not_count(tmp_path: Path) -> None:
    deep = "[" * 50 + "{" * 50
    text = _scene_text(name=f'"{deep} \\" {deep}"') + f"# {deep}\n"
    text = text.replace("horizon = ", f"description = '''{deep}\n{deep}'''\nhorizon = ", 1)
    scene = load_scene(write_scene(tmp_path, text))
    assert scene.name.startswith(deep)


def test_description_must_be_text_not_a_table() -> None:
    data = valid_scene_dict()
    nested: Any = 1
    for _ in range(10):
        nested = {"a": nested}
    data["description"] = nested
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    _one_line(info.value, "description", "must be a string")


def test_a_structure_built_in_python_is_refused_without_recursion() -> None:
    data = valid_scene_dict()
    nested: list[Any] = []
    for _ in range(100_000):
        nested = [nested]
    data["robot"]["start"] = nested
    with pytest.raises(SceneError) as info:
        scene_from_dict(data)
    _one_line(info.value, "robot.start", "nested deeper")
    with pytest.raises(SceneError) as info:
        make_scene(robot=make_robot(goal=nested))
    _one_line(info.value, "robot.goal", "nested deeper")


def test_long_values_are_never_echoed_whole(tmp_path: Path) -> None:
    huge = "9" * 3_000_000
    for text in (_scene_text(tau=f'"{huge}"'), _scene_text(horizon=f"[{'1,' * 200_000}]"),
                 _scene_text(name=f'"{huge}"'), VALID_SCENE_TOML.replace('name = "A"', f'{huge} = 1')):
        path = write_scene(tmp_path, text)
        with pytest.raises(SceneError) as info:
            load_scene(path)
        _one_line(info.value, str(path), limit=700)
    assert len(clip(huge)) < 100 and "3,000,000 characters" in clip(huge)
    assert len(clip(list(range(10**6)))) < 100


# ---- magnitudes ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("changes", "key", "fragment"),
    [
        ({"tau": 1e308}, "tau", "[1e-06, 10000]"),
        ({"tau": 1e-9}, "tau", "[1e-06, 10000]"),
        ({"horizon": 2**63 - 1}, "horizon", "<= 1,000,000"),
        ({"robot": make_robot(start=(1e30, 0.0), bounds=None)}, "robot.start", "<= 1e+06"),
        ({"robot": make_robot(goal=(0.0, -1e300))}, "robot.goal", "<= 1e+06"),
        ({"robot": make_robot(radius=1e30)}, "robot.radius", "<= 1e+06"),
        ({"robot": make_robot(u_max=1e5)}, "robot.u_max", "<= 10000"),
        ({"robot": make_robot(bounds={"x": (-1e7, 2.5), "y": (-1.0, 1.0)})}, "robot.bounds.x", "<= 1e+06"),
        ({"obstacles": (make_obstacle(position=(1e30, 0.0)),)}, "obstacles[0] (A).position", "<= 1e+06"),
        ({"obstacles": (make_obstacle(radius=1e30),)}, "obstacles[0] (A).radius", "<= 1e+06"),
        ({"obstacles": (make_obstacle(weight=1e30),)}, "obstacles[0] (A).weight", "<= 1e+06"),
        ({"obstacles": (make_obstacle(s_max=1e300),)}, "obstacles[0] (A).s_max", "<= 10000"),
        ({"obstacles": (make_obstacle(s_bounds={"y": (-1e9, 0.0)}),)}, "obstacles[0] (A).s_bounds.y", "<= 10000"),
        ({"obstacles": (make_obstacle(radius=None, half_extents=(1e30, 0.2)),)}, "half_extents", "<= 1e+06"),
        ({"obstacles": (make_obstacle(radius=None, s_max=0.0, vertices=((1e30, 0), (0, 1), (-1, 0))),)},
         "vertices", "<= 1e+06"),
        ({"weights": Weights(alpha_o=1e30)}, "weights.alpha_o", "<= 1e+06"),
        ({"horizon": 100_000, "tau": 1000.0}, "horizon", "could travel"),
        ({"weights": Weights(alpha_r=1e6, alpha_re=1e6), "robot": make_robot(goal=(1e5, 0.0), bounds=None)},
         "weights.alpha_re", "goal term"),
        ({"weights": Weights(alpha_o=1e6), "obstacles": (make_obstacle(weight=1e6, s_max=1e4),), "tau": 1.0},
         "obstacles[0].weight", "displacement cost"),
    ],
)
def test_magnitudes_beyond_the_stated_range_are_refused_naming_the_key(changes: dict, key: str, fragment: str) -> None:
    with pytest.raises(SceneError) as info:
        make_scene(**changes)
    assert info.value.key == key or key in (info.value.key or ""), info.value
    _one_line(info.value, fragment)


def test_the_limits_leave_the_existing_messages_for_signs_and_zero() -> None:
    with pytest.raises(SceneError, match="must be > 0"):
        make_scene(tau=0.0)
    with pytest.raises(SceneError, match="must be >= 2"):
        make_scene(horizon=1)
    with pytest.raises(SceneError, match="must be finite"):
        make_scene(robot=make_robot(radius=float("inf")))


def test_values_at_the_limits_are_accepted_and_build_finite_coefficients() -> None:
    scene = make_scene(horizon=4, tau=1.0, robot=make_robot(bounds={"x": (-COORDINATE_LIMIT, COORDINATE_LIMIT),
                                                                    "y": (-1.0, 1.0)}))
    _assert_model_finite(scene)


def _assert_model_finite(scene: Any) -> None:
    """Every coefficient of the built model is finite and every bound finite or infinite, far below 1e20 (SCIP's infinity)."""
    model = Planner(SolveConfig()).build(scene).model
    for name, values in (("A", model.A.tocoo().data), ("P", model.P.tocoo().data), ("q", model.q),
                         ("constant", np.array([model.constant]))):
        assert np.all(np.isfinite(values)) and np.all(np.abs(values) < 1e19), name
    for name, values in (("lb", model.lb), ("ub", model.ub), ("row_lower", model.row_lower),
                         ("row_upper", model.row_upper)):
        finite = values[np.isfinite(values)]
        assert not np.any(np.isnan(values)) and np.all(np.abs(finite) < 1e19), name


# ---- model size ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_the_size_estimate_bounds_every_bundled_scene_from_above(path: Path) -> None:
    scene = load_scene(path)
    estimate = estimate_model_size(scene)
    summary = Planner(SolveConfig()).build(scene).model.summary()
    assert summary["variables"] <= estimate.variables <= 3 * summary["variables"] + 1000, (summary, estimate)
    assert summary["binaries"] <= estimate.binaries and summary["rows"] <= estimate.rows
    assert estimate.variables < DEFAULT_MAX_MODEL_SIZE


def test_a_model_too_large_is_refused_up_front_with_its_estimate_and_key() -> None:
    long = make_scene(horizon=1_000_000, tau=1e-3)
    with pytest.raises(SceneError) as info:
        Planner(SolveConfig()).solve(long)  # refused before any array is allocated: this returns at once
    _one_line(info.value, "model too large", "23,000,000 variables", "horizon 1,000,000 x 1 obstacles",
              "--max-model-size", "--no-size-limit")
    assert info.value.key == "horizon"
    wide = make_scene(horizon=10, obstacles=tuple(make_obstacle(f"o{i}", (1.0 + i, 5.0)) for i in range(10_000)))
    with pytest.raises(SceneError) as info:
        check_model_size(wide, DEFAULT_MAX_MODEL_SIZE)
    assert info.value.key == "obstacles"


def test_contacts_between_too_many_obstacles_are_refused_before_the_pairs_are_checked() -> None:
    many = tuple(make_obstacle(f"o{i}", (1.0 + i, 5.0)) for i in range(500))  # 124,750 pairs
    with pytest.raises(SceneError) as info:
        make_scene(obstacles=many).replace(obstacle_contacts=True)
    _one_line(info.value, "obstacle_contacts", "124,750 contact pairs", "100,000")


def test_the_size_limit_is_lifted_by_the_config() -> None:
    scene = load_scene(EXAMPLES / "corridor.toml")
    with pytest.raises(SceneError, match="model too large"):
        Planner(SolveConfig(max_model_size=100)).build(scene)
    built = Planner(SolveConfig(max_model_size=0)).build(scene)
    assert built.model.n_variables > 100
    with pytest.raises(ConfigError, match="max_model_size"):
        SolveConfig(max_model_size=-1)


# ---- config files and option tables ------------------------------------------------------------------------
def test_a_5000_deep_backend_options_table_is_a_clean_refusal(tmp_path: Path) -> None:
    path = tmp_path / "config.toml"
    path.write_text("[backend_options]\nparameters = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    _one_line(info.value, str(path), "nesting deeper")
    nested: Any = 1
    for _ in range(5000):
        nested = {"a": nested}
    with pytest.raises(ConfigError) as info:
        config_from_dict({"backend_options": {"parameters": nested}}, "cfg")
    _one_line(info.value, "cfg", "backend_options.parameters", "nested deeper")


# ---- property tests over the scene grammar -----------------------------------------------------------------
hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SPECIAL = [0, -0.0, 1e-300, -1.0, 1e6, 1e6 + 1, 1e30, 1e308, -1e308, 2**63 - 1, 2**64, float("inf"), float("nan"),
           True, "1", None, [], {}]
number = st.one_of(st.floats(-20, 20, allow_nan=False), st.integers(-5, 30), st.sampled_from(SPECIAL))
point = st.one_of(st.lists(number, min_size=2, max_size=2), number, st.lists(number, max_size=4))
interval = st.one_of(st.tuples(number, number).map(list), number)


@st.composite
def scene_data(draw: st.DrawFn) -> dict[str, Any]:
    """A scene dict near the grammar: each key kept, dropped, or given a special value or a wrong type."""
    data = tomllib.loads(VALID_SCENE_TOML)
    data["horizon"] = draw(st.one_of(st.integers(2, 8), st.sampled_from(SPECIAL)))
    data["tau"] = draw(st.one_of(st.floats(0.05, 2.0), st.sampled_from(SPECIAL)))
    robot = data["robot"]
    for key in ("start", "goal"):
        robot[key] = draw(st.one_of(st.just(robot[key]), point))
    for key in ("radius", "u_max"):
        robot[key] = draw(st.one_of(st.just(robot[key]), number))
    if draw(st.booleans()):
        robot["bounds"] = {"x": draw(interval), "y": draw(interval)}
    weights = data["weights"]
    for key in ("alpha_r", "alpha_o", "alpha_re"):
        weights[key] = draw(st.one_of(st.just(weights[key]), number))
    for obstacle in data["obstacles"]:
        for key in ("radius", "s_max", "weight"):
            obstacle[key] = draw(st.one_of(st.just(obstacle.get(key, 1.0)), number))
        obstacle["position"] = draw(st.one_of(st.just(obstacle["position"]), point))
        if draw(st.booleans()):
            obstacle.pop("radius", None)
            obstacle["half_extents"] = draw(point)
    if draw(st.booleans()):
        data["description"] = draw(st.one_of(st.text(max_size=20), number, st.just({"a": {"b": [1]}})))
    if draw(st.integers(0, 5)) == 0:
        data.pop(draw(st.sampled_from(sorted(data))))
    return data


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene_data())
def test_every_scene_is_accepted_or_refused_in_one_line(data: dict[str, Any]) -> None:
    try:
        scene = scene_from_dict(data, source="fuzz.toml", known_models=["single_integrator", "double_integrator"])
    except SceneError as exc:
        _one_line(exc, "fuzz.toml", limit=700)
        return
    except ModcoreError as exc:  # pragma: no cover - a refusal of another kind still has to be one line
        _one_line(exc)
        return
    _assert_model_finite(scene)  # accepted: its model is finite and within SCIP's range


@settings(max_examples=60, deadline=None)
@given(st.text(alphabet='[]{}"\'#=\n abc1,.\\', max_size=200))
def test_any_text_is_parsed_or_refused_in_one_line(text: str) -> None:
    try:
        scene_from_dict(tomllib.loads(text), source="fuzz.toml")
    except tomllib.TOMLDecodeError:
        return  # load_scene turns this into "not valid TOML"
    except SceneError as exc:
        _one_line(exc, limit=700)
