"""Checks of a collision encoding: sound (every solution separated) and exact (no feasible point lost).

The encoding under test is solved by the reference backend (SCIP), so a
failure points at the encoding.  Soundness is checked on seeded random
scenes through ``modcore.verify``; exactness by comparing the optimum with
the independent enumeration (:mod:`modcore.testing.enumeration`) on
one-obstacle problems whose optima use every side of an obstacle -- an
encoding that cuts off a side, or any feasible point the optimum needs,
reaches a higher optimum there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modcore.backend import SolveOptions, Status
from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.formulation import build_model
from modcore.model import MIQPModel
from modcore.testing.enumeration import enumerate_optimum
from modcore.testing.harness import (
    REFERENCE_BACKEND,
    Solve,
    Subject,
    cached,
    reference_plugin,
    relative_error,
    solve_scene,
)
from modcore.testing.references import ONE_OBSTACLE_PROBLEMS, RANDOM_SEEDS, random_scene, reference_problem
from modcore.testing.suite import Check, make_check

TIME_LIMIT = 60.0
"""Seconds the reference backend gets per solve."""
EXACTNESS_TOLERANCE = 1e-4
"""Relative difference allowed between the encoding's optimum and the enumeration's."""
RANDOM_ONE_OBSTACLE_SEEDS = (21, 22)
"""Seeds of the random one-obstacle scenes compared with the enumeration."""


def is_exact(subject: Subject) -> bool:
    """An encoding is exact unless it declares ``exact = False`` (a stricter one, e.g. segment-safe).

    An exact encoding keeps every point of the square separation at the steps;
    a stricter one may lose some on purpose, and is then checked for never
    going below the optimum instead of equalling it.
    """
    return bool(getattr(subject.cls, "exact", True))


def encoding_checks(subject: Subject) -> list[Check]:
    """The checks of an encoding (exactness, or for a stricter one its soundness against the optimum)."""
    exactness = check_loses_no_feasible_point if is_exact(subject) else check_never_below_optimum
    return [
        make_check(check_handles_no_obstacles, "encoding"),
        make_check(check_separation_on_random_scenes, "encoding"),
        make_check(exactness, "encoding"),
        make_check(check_reports_counts, "encoding"),
        make_check(check_model_well_formed, "encoding"),
    ]


def _solve(subject: Subject, scene, label: str) -> Solve:  # type: ignore[no-untyped-def]
    def compute() -> Solve:
        backend = reference_plugin("backend", REFERENCE_BACKEND)
        return solve_scene(scene, backend, subject.make(), SolveOptions(time_limit=TIME_LIMIT))

    return cached((subject.key(), "encoding", label), compute)


def check_handles_no_obstacles(subject: Subject) -> str:
    """A scene without obstacles builds and solves to the closed-form free-path optimum."""
    ref = reference_problem("free_path")
    solve = _solve(subject, ref.scene, ref.name)
    assert solve.outcome.status is Status.OPTIMAL and solve.result.objective is not None, (
        f"the free path (no obstacle) ended {solve.describe()}; with no obstacle the encoding must add nothing "
        "that constrains the robot"
    )
    err = relative_error(solve.result.objective, ref.objective)  # type: ignore[arg-type]
    assert err <= EXACTNESS_TOLERANCE, f"free path: J = {solve.result.objective:.10g}, closed form {ref.objective:.10g}"
    return f"J = {solve.result.objective:.8g} = 80/101"


def check_separation_on_random_scenes(subject: Subject, seeds: tuple[int, ...] = RANDOM_SEEDS) -> str:
    """On seeded random small scenes, every solution passes the verifier's separation check."""
    failures, worst = [], 0.0
    for seed in seeds:
        scene = random_scene(seed)
        solve = _solve(subject, scene, scene.name)
        if not solve.outcome.status.has_solution or solve.verification is None:
            failures.append(f"{scene.name}: {solve.describe()} (standing still is feasible, so a solution exists)")
            continue
        report = solve.verification
        worst = max(worst, report.separation_violation)
        if not report.ok:
            failures.append(f"{scene.name}: " + "; ".join(report.failures))
    assert not failures, ("; ".join(failures) + " -- the encoding lets the robot overlap an obstacle's square "
                          "max(|dx|, |dy|) >= r_robot + r_i; every relaxed side needs a side that holds")
    return f"{len(seeds)} scenes, worst separation violation {worst:.1e} m"


@dataclass(frozen=True)
class _Case:
    name: str
    scene: object
    objective: float


def _exactness_cases() -> list[_Case]:
    cases = [_Case(name, ref.scene, ref.objective) for name, ref in
             ((n, f()) for n, f in ONE_OBSTACLE_PROBLEMS.items())]  # type: ignore[misc]
    for seed in RANDOM_ONE_OBSTACLE_SEEDS:
        scene = random_scene(seed, n_obstacles=1)
        cases.append(_Case(scene.name, scene, float(enumerate_optimum(scene).objective)))  # type: ignore[arg-type]
    return cases


def check_loses_no_feasible_point(subject: Subject) -> str:
    """On one-obstacle problems its optimum equals the enumeration optimum: no feasible point is cut off."""
    failures, notes = [], []
    for case in _exactness_cases():
        solve = _solve(subject, case.scene, case.name)
        if solve.outcome.status is not Status.OPTIMAL or solve.result.objective is None:
            failures.append(f"{case.name}: expected J* = {case.objective:.10g}, got {solve.describe()}")
            continue
        J = solve.result.objective
        err = relative_error(J, case.objective)
        if err > EXACTNESS_TOLERANCE:
            why = "the encoding cuts off feasible points (a side, or part of one)" if J > case.objective else \
                "the encoding admits points that overlap the obstacle"
            failures.append(f"{case.name}: J = {J:.10g} but the enumeration optimum is {case.objective:.10g} "
                            f"(rel. {err:.1e}); {why}")
        notes.append(f"{err:.0e}")
    assert not failures, "; ".join(failures)
    return f"{len(notes)} one-obstacle cases match the enumeration (rel. errors {', '.join(notes)})"


def check_never_below_optimum(subject: Subject) -> str:
    """For a stricter encoding (``exact = False``): on one-obstacle problems its optimum is never below J*."""
    failures, notes = [], []
    for case in _exactness_cases():
        solve = _solve(subject, case.scene, case.name)
        if not solve.outcome.status.has_solution or solve.result.objective is None:
            notes.append(f"{case.name}: no solution")
            continue
        J = solve.result.objective
        if J < case.objective * (1 - EXACTNESS_TOLERANCE):
            failures.append(f"{case.name}: J = {J:.10g} is below the optimum {case.objective:.10g} of the square "
                            "separation; a stricter encoding can only raise it, so a point overlaps an obstacle")
        else:
            notes.append(f"{case.name} +{(J - case.objective) / case.objective:.1%}")
    assert not failures, "; ".join(failures)
    return "stricter than the square separation by: " + ", ".join(notes)


class _NoSeparation(CollisionEncoding):
    """Adds nothing: the base model, to count what the encoding under test adds."""

    name = "no_separation_probe"
    description = "conformance probe: no collision constraints"
    requires = frozenset()

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        return EncodingReport(0, 0)


def _built(scene, encoding: CollisionEncoding):  # type: ignore[no-untyped-def]
    robot = reference_plugin("dynamics", scene.robot.model)
    return build_model(scene, robot, reference_plugin("dynamics", "obstacle"), encoding)


def check_reports_counts(subject: Subject) -> str:
    """Its EncodingReport gives the binaries and rows it really added."""
    scene = reference_problem("fig2_small").scene
    base, built = _built(scene, _NoSeparation()), _built(scene, subject.make())
    report = built.encoding_report
    assert isinstance(report, EncodingReport), f"encode() must return an EncodingReport, got {type(report).__name__}"
    added_binaries = built.model.n_binaries - base.model.n_binaries
    added_rows = built.model.n_rows - base.model.n_rows
    assert report.binaries == added_binaries, (
        f"reports {report.binaries} binaries but added {added_binaries}; count what encode() adds"
    )
    assert report.rows == added_rows, f"reports {report.rows} rows but added {added_rows}"
    assert isinstance(report.details, dict), f"EncodingReport.details must be a dict, got {type(report.details).__name__}"
    return f"fig2_small: {report.binaries} binaries, {report.rows} rows, details {sorted(report.details)}"


def check_model_well_formed(subject: Subject) -> str:
    """What it adds is finite: coefficients, row sides (or infinite), bounds with lb <= ub, binaries in {0, 1}."""
    scene = reference_problem("corridor_small").scene
    base, built = _built(scene, _NoSeparation()), _built(scene, subject.make())
    model, n0, m0 = built.model, base.model.n_variables, base.model.n_rows
    problems = []
    a = model.A.tocsr()[m0:]
    if not np.all(np.isfinite(a.data)):
        problems.append("a row coefficient is not finite (an infinite big-M?)")
    low, high = model.row_lower[m0:], model.row_upper[m0:]
    if np.any(np.isnan(low)) or np.any(np.isnan(high)) or np.any(low > high):
        problems.append("a row has NaN sides or a lower side above its upper side")
    if np.any(np.isposinf(low)) or np.any(np.isneginf(high)):
        problems.append("a row can never hold (lower side +inf or upper side -inf)")
    lb, ub, binary = model.lb[n0:], model.ub[n0:], model.binary[n0:]
    if np.any(lb > ub) or np.any(np.isnan(lb)) or np.any(np.isnan(ub)):
        problems.append("a new variable has crossed or NaN bounds")
    if np.any(binary & ((lb < 0) | (ub > 1))):
        problems.append("a binary variable has bounds outside [0, 1]")
    if model.P.shape != (model.n_variables, model.n_variables):
        problems.append("P does not cover the variables added")
    assert not problems, "; ".join(problems)
    return f"{model.n_variables - n0} variables and {model.n_rows - m0} rows added, all finite"
