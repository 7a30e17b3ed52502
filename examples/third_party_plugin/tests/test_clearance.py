"""What the clearance encoding adds beyond conformance: the margin kept, its optimum, and a bad margin refused.

The conformance suite (``test_conformance.py``) checks the default, margin 0,
against the paper's optima.  A margin ``d`` solves the paper's problem with
the robot ``d`` larger, so its optimum here is the one that
``modcore.testing.enumerate_optimum`` (an exact solver written apart from
modcore's model builder) finds on the scene with the robot's radius grown by
``d``: derived without this encoding.
"""

import dataclasses

import numpy as np
import pytest

from modcore import Planner, SolveConfig, verify
from modcore.errors import ConfigError
from modcore.formulation import build_model
from modcore.plugin import default_registry
from modcore.testing import enumerate_optimum, reference_problem
from modcore_clearance import ClearanceEncoding

MARGIN = 0.05


def _grown(scene, margin):
    """The scene with the robot ``margin`` larger: the problem a margin solves."""
    return dataclasses.replace(scene, robot=dataclasses.replace(scene.robot, radius=scene.robot.radius + margin))


def _clearance(scene, result):
    """The smallest ``max(|dx|, |dy|) - (r_robot + r_i)`` over every obstacle and step (m)."""
    robot = np.asarray(result.robot)[:, :2]
    obstacles = result.obstacle_array(scene)[:, :, :2]
    gap = np.abs(robot[None] - obstacles).max(axis=2)
    radii = np.array([o.radius for o in scene.obstacles])
    return float((gap - (scene.robot.radius + radii)[:, None]).min())


def test_registered_through_its_entry_point():
    """Installed (pip install .), modcore finds it under its one name, like any built-in."""
    entry = default_registry().entries["encoding"]["clearance"]
    assert entry.cls is ClearanceEncoding and entry.source == "clearance"


@pytest.mark.parametrize("options, message", [
    ({"margin": -0.1}, r"clearance.*margin.*>= 0.*-0\.1"),
    ({"margin": "0.1"}, r"clearance.*margin.*float"),
    ({"margn": 0.1}, r"clearance.*margn"),
])
def test_a_bad_option_is_refused_naming_it(options, message):
    with pytest.raises(ConfigError, match=message):
        ClearanceEncoding(**options)
    with pytest.raises(ConfigError, match=message):
        Planner(SolveConfig(encoding="clearance", encoding_options=options))


def test_every_row_keeps_the_margin():
    """The side rows' right-hand side is r_robot + r_i + margin; pairs that far apart anyway get nothing."""
    scene = reference_problem("fig2_small").scene
    registry = default_registry()
    robot, obstacle = registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")()
    plain = build_model(scene, robot, obstacle, ClearanceEncoding())
    wide = build_model(scene, robot, obstacle, ClearanceEncoding(margin=MARGIN))
    radii = np.array([o.radius for o in scene.obstacles]) + scene.robot.radius
    lower = wide.model.row_lower[wide.model.row_mask("clearance_separation")]
    assert lower.size and np.all(np.isin(np.round(lower, 12), np.round(radii + MARGIN, 12)))
    counts, plain_counts = wide.encoding_report.details, plain.encoding_report.details
    assert counts["margin"] == MARGIN and plain_counts["margin"] == 0.0
    assert counts["pairs_never_close"] <= plain_counts["pairs_never_close"]  # wider: no more pairs always apart
    assert wide.model.n_binaries >= plain.model.n_binaries > 0


@pytest.mark.solver
@pytest.mark.parametrize("name", ["one_obstacle", "fixed_obstacle"])
def test_margin_reaches_the_optimum_of_the_grown_robot(name):
    """With margin d: J equals the enumeration's optimum of the robot d larger, above J*; the margin is kept."""
    ref = reference_problem(name)
    expected = enumerate_optimum(_grown(ref.scene, MARGIN))
    result = Planner(SolveConfig(encoding="clearance", encoding_options={"margin": MARGIN})).solve(ref.scene)
    assert result.status.value == "optimal" and expected.status == "optimal"
    assert result.objective == pytest.approx(expected.objective, rel=1e-4)
    assert result.objective > ref.objective * (1 + 1e-3)  # the margin costs something: not the paper's J*
    assert verify(ref.scene, result).ok and verify(_grown(ref.scene, MARGIN), result).ok
    assert _clearance(ref.scene, result) == pytest.approx(MARGIN, abs=1e-5)  # kept, and no more than needed
    assert result.model["encoding"]["margin"] == MARGIN  # the result says which problem it solved


def test_margin_zero_writes_the_rows_of_bigm_tight():
    """At the default the model is the built-in bigm-tight's, row for row: the paper's problem, as tight."""
    registry = default_registry()
    for name in ("fig2_small", "corridor_small", "free_path"):
        scene = reference_problem(name).scene
        robot, obstacle = registry.get("dynamics", scene.robot.model)(), registry.get("dynamics", "obstacle")()
        ours = build_model(scene, robot, obstacle, ClearanceEncoding()).model
        theirs = build_model(scene, robot, obstacle, registry.get("encoding", "bigm-tight")()).model
        assert ours.n_binaries == theirs.n_binaries and ours.n_rows == theirs.n_rows, name
        assert np.array_equal(ours.binary, theirs.binary), name
        assert ours.A.shape == theirs.A.shape and (ours.A != theirs.A).nnz == 0, name
        assert np.array_equal(ours.row_lower, theirs.row_lower) and np.array_equal(ours.row_upper, theirs.row_upper)
