"""What the tight big-M encoding adds beyond conformance: fewer binaries and smaller Ms than the paper's."""

import numpy as np
import pytest

from modcore.encodings import side_reach
from modcore.formulation import build_model
from modcore.plugin import default_registry
from modcore.testing import reference_problem
from modcore_tight_bigm import TightBigMEncoding


def _build(name, encoding):
    scene = reference_problem(name).scene
    registry = default_registry()
    robot = registry.get("dynamics", scene.robot.model)()
    return build_model(scene, robot, registry.get("dynamics", "obstacle")(), encoding)


@pytest.mark.parametrize("name", ["fig2_small", "corridor_small", "one_obstacle"])
def test_fewer_binaries_and_no_larger_m_than_bigm(name):
    bigm = default_registry().get("encoding", "bigm")()
    paper, tight = _build(name, bigm), _build(name, TightBigMEncoding())
    assert tight.model.n_binaries < paper.model.n_binaries
    assert tight.encoding_report.details["M_max"] <= paper.encoding_report.details["M"] + 1e-12


def test_registered_through_its_entry_point():
    """Installed (pip install .), modcore finds it like any built-in; skipped when run from the source tree."""
    entry = default_registry().entries["encoding"].get("tight_bigm")
    if entry is None:
        pytest.skip("the package is not installed; pip install it to register the entry point")
    assert entry.cls is TightBigMEncoding and entry.source == "tight_bigm"


def test_pairs_that_never_meet_get_nothing():
    built = _build("fig2_small", TightBigMEncoding())
    details = built.encoding_report.details
    assert details["pairs_never_colliding"] > 0
    assert details["pairs"] == details["pairs_never_colliding"] + details["pairs_one_side"] + details["pairs_disjunctive"]


def test_side_reach_holds_every_feasible_point():
    """The reach boxes come from the model's bounds, so the start (a feasible state) lies inside them."""
    built = _build("corridor_small", TightBigMEncoding())
    scene = built.scene
    from modcore.encoding import CollisionContext

    model = built.model
    robot = model.blocks["robot_state"][:, :2]
    obstacles = model.blocks["obstacle_state"][:, :, :2]
    context = CollisionContext(scene, robot, obstacles, np.full(3, 0.45), np.arange(scene.horizon))
    reach = side_reach(model, context)
    dmin, dmax = reach.s_min, reach.s_max
    start = np.array(scene.robot.start) - np.array([o.position for o in scene.obstacles])  # (n, 2)
    d0 = np.stack([start[:, 0], -start[:, 0], start[:, 1], -start[:, 1]], axis=-1)
    assert np.all(dmin[:, 0] <= d0 + 1e-12) and np.all(d0 <= dmax[:, 0] + 1e-12)
