"""Property tests: no corruption of a correct result file passes the verifier, and none crashes it.

Hypothesis corrupts a correct file (``test_verify_file.good_data``) at a random place: a number
moved by more than the tolerances, a value replaced by one of another JSON type, a key removed.
Each must end as a refusal (ResultError) or a failed verification, never a pass and never another
exception.  No solver; a few seconds.
"""

from __future__ import annotations

import copy
import json
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import go_around_scene
from modcore.errors import ResultError
from modcore.verify_file import verify_data
from test_verify_file import good_data

SCENE = go_around_scene()
GOOD = good_data(SCENE)
CHECKED_NUMBERS = ("objective", "J_r", "J_o", "tau")
"""Top-level numbers the verifier compares with what it recomputes or with the scene."""


def number_paths(data: Any, path: tuple = ()) -> list[tuple]:
    """Every path to a number in the solution's arrays and checked scalars."""
    if isinstance(data, dict):
        return [p for key, value in data.items() for p in number_paths(value, (*path, key))]
    if isinstance(data, list):
        return [p for index, value in enumerate(data) for p in number_paths(value, (*path, index))]
    return [path] if isinstance(data, float | int) and not isinstance(data, bool) else []


ARRAY_NUMBERS = [p for key in ("robot", "controls", "obstacles", "displacements") for p in number_paths(GOOD[key], (key,))]
PATHS = ARRAY_NUMBERS + [(k,) for k in CHECKED_NUMBERS]


def get(data: Any, path: tuple) -> Any:
    for part in path:
        data = data[part]
    return data


def put(data: Any, path: tuple, value: Any) -> None:
    get(data, path[:-1])[path[-1]] = value


def outcome(data: Any) -> str:
    """``refused``, ``failed`` or ``passed``; any other exception propagates and fails the test."""
    try:
        report = verify_data(SCENE, data)
    except ResultError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 400, str(exc)
        return "refused"
    return "passed" if report.ok else "failed"


FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(path=st.sampled_from(PATHS), delta=st.floats(1e-2, 1e3), sign=st.sampled_from((-1.0, 1.0)))
def test_moving_any_checked_number_is_never_a_pass(path: tuple, delta: float, sign: float) -> None:
    data = copy.deepcopy(GOOD)
    put(data, path, get(data, path) + sign * delta)
    assert outcome(data) in ("refused", "failed"), path


JSON_OTHERS = st.one_of(
    st.none(), st.booleans(), st.text(max_size=5),
    st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.sampled_from((float("nan"), float("inf"), -float("inf"))),
)


@FAST
@given(path=st.sampled_from(PATHS), value=JSON_OTHERS)
def test_a_number_replaced_by_another_type_is_refused(path: tuple, value: Any) -> None:
    data = copy.deepcopy(GOOD)
    put(data, path, value)
    assert outcome(data) in ("refused", "failed"), (path, value)


REQUIRED = ["scene", "status", "objective", "J_r", "J_o", "mip_gap", "backend", "encoding", "slicing",
            "solve_seconds", "tau", "robot", "controls", "obstacles", "displacements"]


@FAST
@given(keys=st.sets(st.sampled_from(REQUIRED), min_size=1, max_size=4))
def test_removing_required_keys_is_refused(keys: set[str]) -> None:
    data = {k: v for k, v in copy.deepcopy(GOOD).items() if k not in keys}
    assert outcome(data) == "refused", keys


ANY_JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(allow_nan=False, allow_infinity=False), st.integers(), st.text(max_size=4)),
    lambda children: st.one_of(st.lists(children, max_size=3), st.dictionaries(st.text(max_size=4), children, max_size=3)),
    max_leaves=12,
)


@FAST
@given(key=st.sampled_from(sorted(GOOD)), value=ANY_JSON)
def test_any_value_anywhere_never_crashes_and_passes_only_if_harmless(key: str, value: Any) -> None:
    data = copy.deepcopy(GOOD)
    data[key] = value
    verdict = outcome(data)
    if verdict == "passed":  # only keys the verifier does not hold to anything, or the same value again
        assert key in ("message", "model", "verification", "extra", "best_bound", "backend", "encoding",
                       "solve_seconds", "mip_gap") or json.dumps(value) == json.dumps(GOOD[key]), (key, value)
        if key == "best_bound" and value is not None:
            assert value <= GOOD["objective"] + 1e-6
        if key == "mip_gap" and value is not None:
            assert 0 <= value <= 1e-4
        if key == "solve_seconds":
            assert value >= 0 and math.isfinite(value)


def test_the_unchanged_file_passes() -> None:
    assert outcome(copy.deepcopy(GOOD)) == "passed"
    assert len(PATHS) > 50  # the arrays' numbers are all candidates


@pytest.mark.parametrize("status", ["infeasible", "no_solution", "error"])
def test_a_non_solution_status_with_any_array_is_refused(status: str) -> None:
    for key in ("robot", "controls", "obstacles", "displacements"):
        data = {k: v for k, v in copy.deepcopy(GOOD).items() if k not in ("robot", "controls", "obstacles", "displacements")}
        data.update(status=status, objective=None, J_r=None, J_o=None, **{key: GOOD[key]})
        assert outcome(data) == "refused", (status, key)
