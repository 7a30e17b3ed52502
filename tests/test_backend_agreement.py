"""Cross-backend agreement: SCIP, cvxpy+SCIP and CP-SAT+polish on the suite's reference problems and own scenes.

The exact backends agree within 1e-4 relative (with each other and with the
reference optimum, established apart from the code under test); CP-SAT and
its polish within the tolerance it declares for its grid.  Every result goes
through the planner, so it is verified; the last test runs the same scene
through ``modcore solve --backend ...`` for each.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from modcore import Scene, SolveConfig
from modcore.backend import Status
from modcore.planner import Planner
from modcore.plugin import default_registry
from modcore.scene import ObstacleSpec, RobotSpec

pytest.importorskip("pyscipopt")
pytest.importorskip("cvxpy")
pytest.importorskip("ortools")
pytest.importorskip("qpsolvers")

from modcore.testing.references import REFERENCE_PROBLEMS  # noqa: E402

EXACT = ("scip", "cvxpy")
LIMIT = 30.0


def cpsat_tolerance() -> float:
    return default_registry().get("backend", "cpsat")().capabilities.tolerance


def own_scene() -> Scene:
    """Two obstacles, one heavy and one-way, for the double integrator (not a reference problem)."""
    robot = RobotSpec("double_integrator", 0.2, (0.0, 0.0), (3.0, 0.2), 1.0, bounds={"x": (-0.5, 3.5), "y": (-0.6, 0.6)},
                      v_max=1.0)
    obstacles = (
        ObstacleSpec("A", (1.2, 0.1), 0.25, 1.0, weight=3.0),
        ObstacleSpec("B", (2.2, -0.3), 0.25, 0.5, s_bounds={"x": (0.0, 0.0)}),
    )
    return Scene("agreement_double", 10, 0.5, robot, obstacles)


CASES = {name: (lambda f=factory: (f().scene, f().objective)) for name, factory in REFERENCE_PROBLEMS.items()
         if factory().feasible}
CASES["own_double_integrator"] = lambda: (own_scene(), None)


def solve(scene: Scene, backend: str):  # type: ignore[no-untyped-def]
    result = Planner(SolveConfig(backend=backend, time_limit=LIMIT)).solve(scene)
    assert result.has_solution and result.verification["ok"], f"{backend}: {result.status.value} {result.message}"
    return result


@pytest.mark.solver
@pytest.mark.parametrize("case", sorted(CASES))
def test_backends_agree(case: str) -> None:
    scene, known = CASES[case]()
    results = {name: solve(scene, name) for name in (*EXACT, "cpsat")}
    for name in EXACT:
        assert results[name].status is Status.OPTIMAL, f"{name}: {results[name].message}"
    reference = known if known is not None else results["scip"].objective
    for name in EXACT:
        error = abs(results[name].objective - reference) / reference
        assert error <= 1e-4, f"{case}: {name} J = {results[name].objective:.10g} vs {reference:.10g} ({error:.1e})"
    error = abs(results["cpsat"].objective - reference) / reference
    assert error <= cpsat_tolerance(), (
        f"{case}: cpsat J = {results['cpsat'].objective:.10g} vs {reference:.10g} ({error:.1e} > {cpsat_tolerance()})"
    )
    assert results["cpsat"].status is Status.FEASIBLE  # a grid optimum proves nothing about the continuous one


SCENE_TOML = """
name = "cli_agreement"
horizon = 9
tau = 0.5

[robot]
model = "single_integrator"
radius = 0.2
start = [0.0, 0.0]
goal = [3.0, 0.0]
u_max = 1.0

[robot.bounds]
x = [-0.5, 3.5]
y = [-0.4, 0.4]

[[obstacles]]
name = "A"
position = [1.5, 0.05]
radius = 0.3
s_max = 1.0
"""


@pytest.mark.solver
def test_the_same_scene_through_the_cli_with_each_backend(tmp_path: Path) -> None:
    from modcore.cli import main

    scene_file = tmp_path / "scene.toml"
    scene_file.write_text(SCENE_TOML)
    objectives = {}
    for backend in ("scip", "cvxpy", "cpsat"):
        out = tmp_path / f"{backend}.json"
        code = main(["solve", str(scene_file), "--backend", backend, "--time-limit", str(LIMIT), "--json", str(out),
                     "--quiet"])
        assert code == 0, backend
        data = json.loads(out.read_text())
        assert data["backend"] == backend and data["status"] in ("optimal", "feasible")
        assert code == 0 and main(["verify", str(scene_file), str(out), "--quiet"]) == 0
        objectives[backend] = data["objective"]
    assert abs(objectives["cvxpy"] - objectives["scip"]) / objectives["scip"] <= 1e-4
    assert abs(objectives["cpsat"] - objectives["scip"]) / objectives["scip"] <= cpsat_tolerance()
