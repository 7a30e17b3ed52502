"""Checks of a horizon-slicing strategy: joined trajectory valid, ``m = 1`` exact, ``J^s >= J*``, epsilon.

The strategy runs inside a :class:`~modcore.planner.Planner` with the
reference backend and encoding (SCIP, big-M), in a registry where it stands
under its own name, exactly as a user would run it.  ``J*`` is the known
optimum of the reference problem (:mod:`modcore.testing.references`), and
``epsilon = (J^s - J*) / J*`` (spec section 1) is computed here and shown.
A strategy may report its own epsilon as ``result.extra["epsilon"]``; it must
then agree with the check's to :data:`EPSILON_TOLERANCE`.
"""

from __future__ import annotations

import numpy as np

from modcore.backend import Status
from modcore.config import SolveConfig
from modcore.planner import Planner
from modcore.result import Result
from modcore.testing.harness import (
    REFERENCE_BACKEND,
    REFERENCE_ENCODING,
    Subject,
    cached,
    reference_plugin,
    registry_with,
    relative_error,
)
from modcore.testing.references import reference_problem
from modcore.testing.suite import Check, make_check
from modcore.verify import verify

TIME_LIMIT = 120.0
"""Overall time limit of one sliced solve (SCIP proves each reference in under 5 s)."""
OPTIMUM_TOLERANCE = 1e-4
"""Relative slack of ``J^s >= J*`` and of ``m = 1`` against the unsliced solve (solver tolerance)."""
EPSILON_TOLERANCE = 1e-3
"""Largest difference allowed between a reported ``extra["epsilon"]`` and the check's."""

SLICED_CASES = (("corridor_small", 2), ("corridor_small", 3), ("double_integrator", 2), ("free_path", 10))
"""(problem, m) whose joined trajectories are verified; ``m = T - 1`` on the free path is one step a slice."""
OPTIMUM_CASES = (("one_obstacle", 2), ("fig2_small", 2), ("corridor_small", 2), ("corridor_small", 3))
"""(problem, m) whose ``J^s`` is compared with ``J*``."""
EXACT_CASES = ("one_obstacle", "corridor_small")
"""Problems solved with ``m = 1`` and unsliced."""

def slicing_checks(subject: Subject) -> list[Check]:
    """The checks of a slicing strategy."""
    return [
        make_check(check_one_slice_equals_unsliced, "slicing"),
        make_check(check_joined_trajectory_verified, "slicing"),
        make_check(check_not_below_optimum, "slicing"),
    ]


def planner_for(subject: Subject, slices: int) -> Planner:
    """A planner running the strategy under test with SCIP and big-M."""
    reference_plugin("backend", REFERENCE_BACKEND)  # skips when SCIP is missing
    config = SolveConfig(backend=REFERENCE_BACKEND, encoding=REFERENCE_ENCODING, slicing=subject.name,
                         slices=slices, time_limit=TIME_LIMIT, slicing_options=dict(subject.options))
    return Planner(config, registry_with(subject))


def sliced(subject: Subject, problem: str, slices: int) -> Result:
    """The (cached) result of solving reference ``problem`` with ``slices`` slices."""
    scene = reference_problem(problem).scene
    return cached((subject.key(), "sliced", problem, slices), lambda: planner_for(subject, slices).solve(scene))


def _attempt(subject: Subject, problem: str, slices: int) -> Result | str:
    """The sliced result, or a one-line description of the exception the strategy raised."""
    try:
        return sliced(subject, problem, slices)
    except Exception as exc:  # noqa: BLE001 - a crash of the strategy fails this case, the others still run
        return f"{problem}, m = {slices}: the strategy raised {type(exc).__name__}: {exc}"


def _describe(result: Result) -> str:
    j = "n/a" if result.objective is None else f"{result.objective:.10g}"
    return f"status {result.status.value}, J = {j}" + (f" ({result.message})" if result.message else "")


def check_one_slice_equals_unsliced(subject: Subject, problems: tuple[str, ...] = EXACT_CASES) -> str:
    """With ``m = 1`` it returns the optimum of the unsliced solve (and of ``J*``)."""
    failures, notes = [], []
    for problem in problems:
        ref = reference_problem(problem)
        one = _attempt(subject, problem, 1)
        if isinstance(one, str):
            failures.append(one)
            continue
        unsliced = planner_for(subject, 1).solve_window(ref.scene)
        if not one.has_solution or one.objective is None:
            failures.append(f"{problem}, m = 1: {_describe(one)}; m = 1 is the unsliced problem and must be "
                            "solved exactly (call solver.solve_window(scene))")
            continue
        for label, target in (("the unsliced solve", unsliced.objective), ("J*", ref.objective)):
            if target is not None and relative_error(one.objective, target) > OPTIMUM_TOLERANCE:
                failures.append(f"{problem}, m = 1: J = {one.objective:.10g} differs from {label} {target:.10g}; "
                                "with m = 1 a strategy must solve the whole horizon as one window")
        proven = "" if one.status is Status.OPTIMAL else f" (reported {one.status.value}, though exact)"
        notes.append(f"{problem} J = {one.objective:.8g}{proven}")
    assert not failures, "; ".join(failures)
    return "; ".join(notes)


def check_joined_trajectory_verified(subject: Subject, cases: tuple[tuple[str, int], ...] = SLICED_CASES) -> str:
    """The joined trajectory of ``m > 1`` slices has every step, is continuous and passes ``modcore.verify``."""
    failures = []
    for problem, m in cases:
        scene = reference_problem(problem).scene
        result = _attempt(subject, problem, m)
        label = f"{problem}, m = {m}"
        if isinstance(result, str):
            failures.append(result)
            continue
        if not result.has_solution:
            failures.append(f"{label}: {_describe(result)}; every slice of this small problem has a solution, "
                            "and the joined trajectory must keep T states (share the boundary state once)")
            continue
        dynamics = reference_plugin("dynamics", scene.robot.model)
        robot = np.asarray(result.robot)
        if robot.shape[0] != scene.horizon:
            failures.append(f"{label}: joined robot trajectory has {robot.shape[0]} states, the scene {scene.horizon}")
            continue
        report = verify(scene, result, dynamics)
        if not report.ok:
            failures.append(f"{label}: " + "; ".join(report.failures))
        lengths = result.slicing.get("lengths")
        if lengths is not None and sum(lengths) != scene.horizon - 1:
            failures.append(f"{label}: slice lengths {lengths} cover {sum(lengths)} transitions, not T - 1 = "
                            f"{scene.horizon - 1}")
    assert not failures, "; ".join(failures)
    return ", ".join(f"{p} m={m}" for p, m in cases) + " verified"


def check_not_below_optimum(subject: Subject, cases: tuple[tuple[str, int], ...] = OPTIMUM_CASES) -> str:
    """``J^s >= J*`` on the joined trajectory; reports ``epsilon`` (and checks a reported one)."""
    failures, notes = [], []
    for problem, m in cases:
        ref = reference_problem(problem)
        result = _attempt(subject, problem, m)
        label = f"{problem}, m = {m}"
        if isinstance(result, str):
            failures.append(result)
            continue
        if result.objective is None:
            failures.append(f"{label}: {_describe(result)}")
            continue
        J_star, J_s = float(ref.objective), float(result.objective)  # type: ignore[arg-type]
        epsilon = (J_s - J_star) / J_star
        if epsilon < -OPTIMUM_TOLERANCE:
            failures.append(f"{label}: J^s = {J_s:.10g} is below the optimum J* = {J_star:.10g}; the joined "
                            "trajectory must break a constraint (or its costs are not the full objective)")
        if result.status is Status.OPTIMAL and epsilon > OPTIMUM_TOLERANCE:
            failures.append(f"{label}: reported optimal with epsilon = {epsilon:.3g}; a sliced solve is feasible")
        reported = result.extra.get("epsilon")
        if reported is not None and not abs(float(reported) - epsilon) <= EPSILON_TOLERANCE:
            failures.append(f"{label}: reports extra['epsilon'] = {reported!r}, but (J^s - J*) / J* = {epsilon:.6g}")
        notes.append(f"{problem} m={m}: eps {epsilon:+.4f}" + ("" if reported is None else f" (reported {float(reported):+.4f})"))
    assert not failures, "; ".join(failures)
    return "; ".join(notes)
