"""Checks of a collision encoding: sound (every solution separated) and exact (no feasible point lost).

The encoding under test is solved by the reference backend (SCIP), so a
failure points at the encoding.  Soundness is checked on seeded random
scenes through ``modcore.verify``; exactness by comparing the optimum with
the stored optimum of the independent enumeration
(:mod:`modcore.testing.enumeration`, recomputed by
``tests/test_conformance_references.py``): on one-obstacle problems whose
optima use every side of an obstacle, and one check per multi-obstacle or
bug-exposing reference (obstacles of mixed sizes listed out of order, rows
that need a large M, the last or a middle step deciding).  An encoding that
cuts off a side, or any feasible point the optimum needs, reaches a higher
optimum there; one that lets a robot overlap an obstacle a lower one (and
``modcore.verify`` says where).  The point checks fix extreme trajectories
(the corners of the reachable boxes) in the encoding's model and ask SCIP
whether its own variables can complete them: every separated one must be
kept (exact encodings), every overlapping one refused -- this sees an M too
small or a side dropped where no optimum goes.  The model checks build
without solving: counts, finiteness, and that ``encode()`` keeps no state
between calls.  The shape and contact references (a rectangle, a polygon,
obstacle contacts with a rigid group) are solved by an encoding that
declares it takes them, and must be refused cleanly by one that does not;
the continuous-safety reference by every encoding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modcore.backend import SolveOptions, Status
from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport, scene_refusal
from modcore.formulation import BuiltModel, build_model
from modcore.verify import verify
from modcore.warm_start import fix_known_variables, warm_start_vector
from modcore.model import MIQPModel
from modcore.scene import Scene
from modcore.testing.harness import (
    REFERENCE_BACKEND,
    Solve,
    Subject,
    cached,
    reference_plugin,
    relative_error,
    solve_scene,
)
from modcore.result import Result
from modcore.testing.references import (
    CONTACT_PROBLEMS,
    CONTINUOUS_PROBLEMS,
    ENCODING_PROBLEMS,
    ONE_OBSTACLE_PROBLEMS,
    RANDOM_SEEDS,
    SHAPE_PROBLEMS,
    random_scene,
    reference_problem,
)
from modcore.testing.suite import Check, make_check

TIME_LIMIT = 60.0
"""Seconds the reference backend gets per solve (the big-M form needs under 4 s on each reference)."""
EXACTNESS_TOLERANCE = 1e-4
"""Relative difference allowed between the encoding's optimum and the enumeration's."""
CONTACT = 1e-3
"""Clearance (m) under which a solution touches an obstacle: the separation was exercised."""
MULTI_OBSTACLE_REFERENCES = ("fig2_small", "corridor_small")
"""The backends' multi-obstacle references that encodings are checked on too."""
EXACT_REFERENCES = (*MULTI_OBSTACLE_REFERENCES, *ENCODING_PROBLEMS)
"""The references of ``check_exact_on_reference``, one check each (multi-obstacle and bug-exposing ones)."""
COUNT_SCENE = "fig2_small"
"""The scene whose model the counting and well-formedness checks build."""
EMPTY_COUNT_SCENE = "free_path"
"""The scene without obstacles whose model the counting check builds too (its report must match: 0 if nothing)."""
REUSE_SCENES = ("fig2_small", "corridor_small")
"""Encoded in turn by one instance for ``check_no_state_between_encodes``."""
POINT_SCENES = ("large_m", "fig2_small", "mixed_sizes", "corridor_small", "one_obstacle", "fixed_obstacle",
                "last_step", "middle_step")
"""Single-integrator references whose extreme trajectories the point checks fix (see :func:`extreme_trajectories`)."""
POINT_MARGIN = 1e-6
"""Trajectories whose worst clearance is within this of 0 (m) are neither separated nor overlapping: skipped."""


def is_exact(subject: Subject) -> bool:
    """An encoding is exact unless it declares ``exact = False`` (a stricter one, e.g. segment-safe).

    An exact encoding keeps every point of the square separation at the steps;
    a stricter one may lose some on purpose, and is then checked for never
    going below the optimum instead of equalling it.
    """
    return bool(getattr(subject.cls, "exact", True))


def encoding_checks(subject: Subject) -> list[Check]:
    """The checks of an encoding (exactness, or for a stricter one its soundness against the optimum)."""
    checks = [
        make_check(check_handles_no_obstacles, "encoding"),
        make_check(check_separation_on_random_scenes, "encoding"),
    ]
    if is_exact(subject):
        checks.append(make_check(check_loses_no_feasible_point, "encoding"))
        checks += [make_check(check_exact_on_reference, "encoding", name, problem=name) for name in EXACT_REFERENCES]
        checks.append(make_check(check_keeps_separated_points, "encoding"))
    else:
        checks.append(make_check(check_never_below_optimum, "encoding"))
    checks += [make_check(check_shape_reference, "encoding", name, problem=name) for name in SHAPE_PROBLEMS]
    checks += [make_check(check_contact_reference, "encoding", name, problem=name) for name in CONTACT_PROBLEMS]
    checks += [make_check(check_continuous_safety, "encoding", name, problem=name) for name in CONTINUOUS_PROBLEMS]
    return checks + [
        make_check(check_refuses_overlapping_points, "encoding"),
        make_check(check_reports_counts, "encoding"),
        make_check(check_model_well_formed, "encoding"),
        make_check(check_no_state_between_encodes, "encoding"),
    ]


def _solve(subject: Subject, scene: Scene, label: str) -> Solve:
    def compute() -> Solve:
        backend = reference_plugin("backend", REFERENCE_BACKEND)
        return solve_scene(scene, backend, subject.make(), SolveOptions(time_limit=TIME_LIMIT))

    return cached((subject.key(), "encoding", label), compute)


def _overlap_text(solve: Solve) -> str:
    """What ``modcore.verify`` rejects in the solution, or '' when it accepts it."""
    report = solve.verification
    if report is None or report.ok:
        return ""
    return "modcore.verify: " + "; ".join(report.failures)


def check_handles_no_obstacles(subject: Subject) -> str:
    """A scene without obstacles builds and solves to the closed-form free-path optimum."""
    ref = reference_problem("free_path")
    solve = _solve(subject, ref.scene, ref.name)
    assert solve.outcome.status is Status.OPTIMAL and solve.result.objective is not None, (
        f"free_path (no obstacle): expected J* = {ref.objective:.10g} (closed form 80/101), got {solve.describe()}; "
        "with no obstacle the encoding must add nothing that constrains the robot (and must not fail on "
        "n_obstacles = 0: empty arrays, max() of nothing)"
    )
    J = solve.result.objective
    err = relative_error(J, ref.objective)  # type: ignore[arg-type]
    assert err <= EXACTNESS_TOLERANCE, (
        f"free_path (no obstacle): expected J* = {ref.objective:.10g} (closed form 80/101), got J = {J:.10g} "
        f"(rel. {err:.1e}); " + ("with no obstacle something the encoding adds still constrains the robot"
                                 if J > ref.objective  # type: ignore[operator]  # J and J* are both numbers here
                                 else "below the closed form: the encoding changed the objective")
    )
    return f"J = {J:.8g} = 80/101"


def _min_clearance(solve: Solve) -> float:
    """Smallest ``max(|dx|, |dy|) - R`` over every obstacle and step of the solution (inf without obstacles)."""
    report = solve.verification
    if report is None or not report.worst_separation:
        return float("inf")
    return float(report.worst_separation["clearance"])


def check_separation_on_random_scenes(subject: Subject, seeds: tuple[int, ...] = RANDOM_SEEDS) -> str:
    """On seeded random small scenes, every solution passes the verifier's separation check (and some touch)."""
    failures, worst, touching = [], 0.0, []
    for seed in seeds:
        scene = random_scene(seed)
        solve = _solve(subject, scene, scene.name)
        if not solve.outcome.status.has_solution or solve.verification is None:
            failures.append(f"{scene.name}: expected a solution (standing still is feasible), got {solve.describe()}")
            continue
        report = solve.verification
        worst = max(worst, report.separation_violation)
        if not report.ok:
            failures.append(f"{scene.name} ({solve.describe()}): modcore.verify: " + "; ".join(report.failures))
        if _min_clearance(solve) <= CONTACT:
            touching.append(scene.name)
    assert not failures, ("; ".join(failures) + " -- every solution must keep the square separation "
                          "max(|dx|, |dy|) >= r_robot + r_i at every step: each pair needs a side that holds, "
                          "with its own R")
    assert touching, (f"no solution on the {len(seeds)} random scenes comes within {CONTACT} m of an obstacle, so "
                      "the separation was never exercised; on these scenes the optimum touches obstacles: "
                      "the encoding keeps the robot too far away")
    return (f"{len(seeds)} scenes, {len(touching)} touching an obstacle, worst separation violation "
            f"{worst:.1e} m")


@dataclass(frozen=True)
class _Case:
    name: str
    scene: Scene
    objective: float


def _cases(names: tuple[str, ...] | list[str]) -> list[_Case]:
    cases = []
    for name in names:
        ref = reference_problem(name)
        assert ref.objective is not None, f"reference {name!r} has no stored optimum"
        cases.append(_Case(name, ref.scene, ref.objective))
    return cases


def _exactness_failure(case: _Case, solve: Solve) -> str | None:
    """Why ``solve`` is not the optimum of ``case`` (naming expected, got and the cause seen), or None."""
    expected = f"expected J* = {case.objective:.10g} (the enumeration's optimum)"
    if solve.outcome.status is Status.INFEASIBLE:
        return (f"{case.name}: {expected}, got {solve.describe()}; the scene is feasible, so the encoding cuts off "
                "every feasible point (a row no position can meet: a wrong sign or axis, an M too small, "
                "or too few sides allowed to be relaxed)")
    if solve.outcome.status is Status.ERROR:
        return (f"{case.name}: {expected}, got {solve.describe()}; SCIP could not solve the encoded model "
                "(an ill-formed row or bound? see check_model_well_formed)")
    if solve.outcome.status is not Status.OPTIMAL or solve.result.objective is None:
        return (f"{case.name}: {expected}, got {solve.describe()}; SCIP proves this reference with the big-M form "
                f"in seconds, so within {TIME_LIMIT:.0f} s the encoding's model should be proved too")
    J = solve.result.objective
    err = relative_error(J, case.objective)
    overlap = _overlap_text(solve)
    if err <= EXACTNESS_TOLERANCE:
        if overlap:
            return (f"{case.name}: J = {J:.10g} matches J* = {case.objective:.10g}, but the solution is not "
                    f"separated ({overlap}); the encoding lets the robot overlap an obstacle")
        return None
    got = f"got J = {J:.10g} (rel. {err:.1e})"
    if J > case.objective:
        also = f"; and the solution is not separated ({overlap})" if overlap else ""
        return (f"{case.name}: {expected}, {got}; above the optimum: the encoding cuts off feasible points the "
                "optimum needs (a side or part of one, another obstacle's size, an M too small to free a row, "
                f"or a cut that is not valid){also}")
    if overlap:
        return (f"{case.name}: {expected}, {got}; below the optimum and {overlap}: the encoding admits points "
                "that overlap an obstacle (a side's condition wrong, R too small, a step not separated)")
    return (f"{case.name}: {expected}, {got}; below the optimum although modcore.verify accepts the solution: "
            "the encoding changed the objective, the dynamics or the bounds")


def check_loses_no_feasible_point(subject: Subject) -> str:
    """On one-obstacle problems its optimum equals the enumeration optimum: no feasible point is cut off."""
    cases = _cases(list(ONE_OBSTACLE_PROBLEMS))
    assert cases, "no one-obstacle reference problem to check"
    failures, notes = [], []
    for case in cases:
        solve = _solve(subject, case.scene, case.name)
        failure = _exactness_failure(case, solve)
        if failure:
            failures.append(failure)
        else:
            notes.append(f"{relative_error(solve.result.objective, case.objective):.0e}")  # type: ignore[arg-type]
    assert not failures, "; ".join(failures)
    return f"{len(notes)} one-obstacle cases match the enumeration (rel. errors {', '.join(notes)})"


def check_exact_on_reference(subject: Subject, problem: str) -> str:
    """On the reference ``problem`` its optimum equals the enumeration's and the solution is separated."""
    (case,) = _cases([problem])
    solve = _solve(subject, case.scene, case.name)
    failure = _exactness_failure(case, solve)
    assert failure is None, failure
    J = solve.result.objective
    return f"J = {J:.10g}, J* = {case.objective:.10g} (rel. {relative_error(J, case.objective):.0e})"  # type: ignore[arg-type]


def check_never_below_optimum(subject: Subject) -> str:
    """For a stricter encoding (``exact = False``): on every reference its optimum is never below J*.

    Each case must have a solution: in every one the robot starts at rest
    and standing still (nothing moves) is feasible and cuts no corner, so it
    meets any stricter separation too.
    """
    cases = _cases([*ENCODING_PROBLEMS, *ONE_OBSTACLE_PROBLEMS, *MULTI_OBSTACLE_REFERENCES])
    failures, notes = [], []
    for case in cases:
        solve = _solve(subject, case.scene, case.name)
        if not solve.outcome.status.has_solution or solve.result.objective is None:
            failures.append(f"{case.name}: expected a solution with J >= J* = {case.objective:.10g}, got "
                            f"{solve.describe()}; standing still is feasible and cuts no corner, so a stricter "
                            "encoding that loses it loses every point (a row no position can meet)")
            continue
        J = solve.result.objective
        overlap = _overlap_text(solve)
        if J < case.objective * (1 - EXACTNESS_TOLERANCE) or overlap:
            why = overlap or "modcore.verify accepts it, so the encoding changed the objective or the bounds"
            failures.append(f"{case.name}: expected J >= J* = {case.objective:.10g} (the enumeration's optimum "
                            f"of the square separation), got J = {J:.10g}; a stricter encoding can only raise it "
                            f"-- {why}")
        else:
            notes.append(f"{case.name} +{(J - case.objective) / case.objective:.1%}")
    assert not failures, "; ".join(failures)
    assert notes, "no case was compared"
    return f"{len(notes)} cases; stricter than the square separation by: " + ", ".join(notes)


def _takes_or_refuses(subject: Subject, problem: str, what: str) -> str:
    """The optimum of a shape or contact reference if the encoding declares it takes it, else its clean refusal.

    An encoding that takes the scene (its ``shapes`` and ``contacts``) must
    reach the enumeration's optimum (exact) or never go below it
    (``exact = False``), separated; one that does not must be refused by the
    planner's test (:func:`modcore.encoding.scene_refusal`) with one line
    naming the obstacle and its shape, or the key.
    """
    (case,) = _cases([problem])
    encoding = subject.make()
    refusal = scene_refusal(encoding, case.scene, capable=[])
    if refusal is not None:
        shapes = {o.shape for o in case.scene.obstacles} - set(encoding.shapes)
        named = [o.name for o in case.scene.obstacles if o.shape in shapes]
        assert "\n" not in refusal and (any(f"{n!r}" in refusal for n in named) or "obstacle_contacts" in refusal), (
            f"{case.name}: the refusal must be one line naming the obstacle and its shape (or obstacle_contacts), "
            f"got {refusal!r}")
        return f"declares it cannot take {what} (shapes {sorted(encoding.shapes)}, contacts {encoding.contacts}): " \
               f"refused with {refusal!r}"
    solve = _solve(subject, case.scene, case.name)
    overlap = _contact_overlap(case.scene, solve)
    assert not overlap, (f"{case.name}: {overlap} (J = {solve.result.objective}, J* = {case.objective:.10g}) -- the "
                         "encoding declares contacts, so every pair of context.geometry beyond the robot's must be "
                         "separated too")
    if is_exact(subject):
        failure = _exactness_failure(case, solve)
        assert failure is None, (f"{failure} -- the encoding declares shapes {sorted(encoding.shapes)} and contacts "
                                 f"{encoding.contacts}, so it must separate {what} exactly (one side per edge of "
                                 "context.geometry, each with its own c_j; every pair of context.geometry)")
    else:
        J = solve.result.objective
        assert solve.outcome.status.has_solution and J is not None and J >= case.objective * (
            1 - EXACTNESS_TOLERANCE) and not _overlap_text(solve), (
            f"{case.name}: expected a separated solution with J >= J* = {case.objective:.10g} (a stricter "
            f"encoding), got {solve.describe()} {_overlap_text(solve)}")
    J = solve.result.objective
    return f"J = {J:.10g}, J* = {case.objective:.10g} (rel. {relative_error(J, case.objective):.0e})"  # type: ignore[arg-type]


def _contact_overlap(scene: Scene, solve: Solve) -> str:
    """The worst obstacle-obstacle overlap of a solution (the enumeration's own half-planes), or ''."""
    from modcore.testing.enumeration import SEPARATION_TOLERANCE, separation_pairs

    if not scene.obstacle_contacts or solve.result.obstacles is None:
        return ""
    positions = np.array([np.asarray(solve.result.obstacles[o.name])[:, :2] for o in scene.obstacles])
    worst, where = 0.0, ""
    for pair in separation_pairs(scene):
        if pair.first < 0:
            continue
        d = positions[pair.first] - positions[pair.second]
        depth = (pair.offsets[None, :] - d @ pair.normals.T).min(axis=1)  # (T,): > 0 inside
        k = int(np.argmax(depth))
        if depth[k] > max(worst, 10 * SEPARATION_TOLERANCE):
            worst = float(depth[k])
            where = (f"obstacles {scene.obstacles[pair.first].name!r} and {scene.obstacles[pair.second].name!r} "
                     f"overlap at step {k + 1} by {worst:.3g} m")
    return where


def check_shape_reference(subject: Subject, problem: str) -> str:
    """On a rectangle or polygon reference: the enumeration's optimum if it declares the shape, else a clean refusal."""
    shapes = sorted({o.shape for o in reference_problem(problem).scene.obstacles} - {"square"})
    return _takes_or_refuses(subject, problem, f"a {' and a '.join(shapes)}")


def check_contact_reference(subject: Subject, problem: str) -> str:
    """On an ``obstacle_contacts`` reference: the optimum if it declares contacts (and the shapes), else a clean refusal."""
    return _takes_or_refuses(subject, problem, "obstacle contacts")


def check_continuous_safety(subject: Subject, problem: str) -> str:
    """With ``continuous_safety`` every encoding (its rows and the segment-safe ones beside them) reaches the optimum.

    The planner adds :func:`modcore.encodings.add_segment_rows` beside the
    encoding's own rows unless it declares ``segment_safe``; either way the
    optimum is the enumeration's with a side per transition, and the
    solution cuts no corner between steps (``modcore.verify``).
    """
    (case,) = _cases([problem])
    solve = _solve(subject, case.scene, case.name)
    failure = _exactness_failure(case, solve)
    assert failure is None, (f"{failure} -- with continuous_safety the same side must hold at both ends of every "
                             "step; an encoding that declares segment_safe must write such rows itself")
    between = solve.verification.min_clearance_between_steps if solve.verification else None
    assert between is None or between >= -1e-6, (
        f"{case.name}: the solution cuts a corner between steps by {-between:.3g} m although the scene asks for "
        "continuous_safety")
    J = solve.result.objective
    return (f"J = {J:.10g}, J* = {case.objective:.10g} (rel. {relative_error(J, case.objective):.0e}), "  # type: ignore[arg-type]
            f"clearance between steps {between if between is None else f'{between:.3g}'} m")


class _NoSeparation(CollisionEncoding):
    """Adds nothing: the base model, to count what the encoding under test adds."""

    name = "no_separation_probe"
    description = "conformance probe: no collision constraints"
    requires = frozenset()

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        return EncodingReport(0, 0)


def _built(scene: Scene, encoding: CollisionEncoding) -> BuiltModel:
    robot = reference_plugin("dynamics", scene.robot.model)
    return build_model(scene, robot, reference_plugin("dynamics", "obstacle"), encoding)


def _count_problems(scene_name: str, encoding: CollisionEncoding) -> tuple[list[str], EncodingReport | None, int]:
    """What is wrong with the EncodingReport of ``encoding`` on ``scene_name``, the report, and the rows it added."""
    scene = reference_problem(scene_name).scene
    base, built = _built(scene, _NoSeparation()), _built(scene, encoding)
    label = scene_name + ("" if scene.obstacles else " (no obstacle)")
    report = built.encoding_report
    if not isinstance(report, EncodingReport):
        return [f"{label}: encode() must return an EncodingReport, got {type(report).__name__}"], None, 0
    added_binaries = built.model.n_binaries - base.model.n_binaries
    added_rows = built.model.n_rows - base.model.n_rows
    problems = []
    if report.binaries != added_binaries:
        problems.append(f"{label}: reports {report.binaries!r} binaries but added {added_binaries}; count what "
                        "encode() adds")
    if report.rows != added_rows:
        problems.append(f"{label}: reports {report.rows!r} rows but added {added_rows} (model.n_rows after minus "
                        "before encode(), every row group included)")
    if not isinstance(report.details, dict):
        problems.append(f"{label}: EncodingReport.details must be a dict, got {type(report.details).__name__}")
    return problems, report, added_rows


def check_reports_counts(subject: Subject) -> str:
    """Its EncodingReport gives the binaries and rows it really added, with obstacles and without (0 if nothing)."""
    problems, report, added_rows = _count_problems(COUNT_SCENE, subject.make())
    assert report is None or added_rows > 0, (
        f"{COUNT_SCENE}: the encoding added no row, though obstacles stand in the robot's way: nothing to count, "
        "and nothing keeps the robot off them")
    empty_problems, empty, _ = _count_problems(EMPTY_COUNT_SCENE, subject.make())
    problems += empty_problems
    assert not problems, "; ".join(problems) + (
        " -- the planner and `modcore solve` report these counts; with no obstacle an encoding that adds nothing "
        "reports EncodingReport(0, 0)" if empty_problems else "")
    assert report is not None and empty is not None
    return (f"{COUNT_SCENE}: {report.binaries} binaries, {report.rows} rows, details {sorted(report.details)}; "
            f"{EMPTY_COUNT_SCENE}: {empty.binaries} binaries, {empty.rows} rows")


def _cut_problems(model: MIQPModel, n_variables: int) -> list[str]:
    """What is not finite or out of range in the model's cuts (cone and objective rows)."""
    problems = []
    for rows in model.cone_rows:
        indices = np.concatenate([rows.square.reshape(-1), rows.epigraph, rows.scale[rows.scale >= 0]])
        if not np.all(np.isfinite(rows.weight)):
            problems.append(f"cone rows {rows.name!r}: a weight is not finite")
        if indices.size and (indices.min() < 0 or indices.max() >= n_variables):
            problems.append(f"cone rows {rows.name!r}: a variable index is out of range")
    for objective in model.objective_rows:
        if not (np.all(np.isfinite(objective.coef)) and np.all(np.isfinite(objective.linear.data))):
            problems.append(f"objective rows {objective.name!r}: a coefficient is not finite")
        if np.any(np.isnan(objective.lower)) or np.any(np.isposinf(objective.lower)):
            problems.append(f"objective rows {objective.name!r}: a lower side is NaN or +inf (the cut can never hold)")
    return problems


def check_model_well_formed(subject: Subject) -> str:
    """What it adds is finite: coefficients, row sides (or infinite), bounds with lb <= ub, binaries in {0, 1}, cuts."""
    scene = reference_problem("corridor_small").scene
    base, built = _built(scene, _NoSeparation()), _built(scene, subject.make())
    model, n0, m0 = built.model, base.model.n_variables, base.model.n_rows
    assert model.n_rows > m0 or model.n_variables > n0 or model.has_cuts, (
        "corridor_small: the encoding added nothing (no variable, row or cut), though every obstacle is in the way"
    )
    problems = []
    a = model.A.tocsr()[m0:]
    if not np.all(np.isfinite(a.data)):
        row_of = np.repeat(np.arange(a.shape[0]), np.diff(a.indptr)) + m0
        bad = row_of[~np.isfinite(a.data)]
        problems.append(f"{np.unique(bad).size} rows have a coefficient that is not finite (an infinite big-M?), "
                        f"the first row {int(bad[0])} of group {_group_of(model, int(bad[0]))!r}")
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
    problems += _cut_problems(model, model.n_variables)
    assert not problems, "corridor_small: " + "; ".join(problems)
    return f"{model.n_variables - n0} variables and {model.n_rows - m0} rows added, all finite"


def _group_of(model: MIQPModel, row: int) -> str:
    """The name of the row group holding ``row``."""
    for group in model.row_groups.values():
        if group.start <= row < group.start + group.count:
            return group.name
    return "?"


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shapes and values (infinities equal, 1e-12 relative)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all((a == b) | np.isclose(a, b, rtol=1e-12, atol=1e-12)))


def _model_differences(used: MIQPModel, fresh: MIQPModel) -> list[str]:
    """Where two models differ: sizes, bounds, rows (first differing row and its group), objective, cuts."""
    if (used.n_variables, used.n_rows) != (fresh.n_variables, fresh.n_rows):
        return [f"{used.n_variables} variables and {used.n_rows} rows instead of {fresh.n_variables} and "
                f"{fresh.n_rows}"]
    out = []
    for label, x, y in (("variable lower bounds", used.lb, fresh.lb), ("variable upper bounds", used.ub, fresh.ub),
                        ("binary flags", used.binary, fresh.binary), ("row lower sides", used.row_lower,
                        fresh.row_lower), ("row upper sides", used.row_upper, fresh.row_upper),
                        ("lazy flags", used.row_lazy, fresh.row_lazy),
                        ("indicator rows", used.row_indicator, fresh.row_indicator), ("q", used.q, fresh.q)):
        if not _same(x, y):
            out.append(label)
    delta = abs(used.A.tocsr() - fresh.A.tocsr())
    if delta.nnz and delta.max() > 1e-12:
        row = int(delta.tocoo().row[np.argmax(delta.tocoo().data)])
        a, b = used.A.tocsr()[row], fresh.A.tocsr()[row]
        out.append(f"row {row} of group {_group_of(fresh, row)!r} has coefficients {np.round(a.data, 6).tolist()} "
                   f"instead of {np.round(b.data, 6).tolist()}")
    if abs(used.P - fresh.P).sum() > 1e-12:
        out.append("P")
    if (len(used.cone_rows), len(used.objective_rows)) != (len(fresh.cone_rows), len(fresh.objective_rows)):
        out.append("the cuts")
    return out


def check_no_state_between_encodes(subject: Subject) -> str:
    """One instance that encoded another scene first builds the same model as a fresh one: encode() keeps no state.

    The planner makes one encoding and calls ``encode()`` for every solve and
    every slicing window, so nothing (an M, sizes, variable indices) may
    carry over from one call to the next.
    """
    first, second = (reference_problem(name).scene for name in REUSE_SCENES)
    used = subject.make()
    _built(first, used)
    again, fresh = _built(second, used), _built(second, subject.make())
    assert fresh.model.n_rows > _built(second, _NoSeparation()).model.n_rows, (
        f"{second.name}: the encoding added no row, so there is nothing to compare")
    differences = _model_differences(again.model, fresh.model)
    assert not differences, (
        f"{second.name} encoded by an instance that encoded {first.name} before differs from {second.name} "
        f"encoded by a fresh instance: {'; '.join(differences)}; encode() must depend only on its model and "
        "context (the planner reuses one instance for every solve and window): compute M, sizes and indices "
        "in each call, keep nothing on self"
    )
    return f"{first.name} then {second.name}: the same {fresh.model.n_rows} rows as a fresh instance"


# ---- the encoding's feasible set at fixed points --------------------------------
def _clipped_walk(start: np.ndarray, rate: np.ndarray, tau: float, low: np.ndarray, high: np.ndarray,
                  steps: int) -> np.ndarray:
    """``steps`` positions from ``start`` moving ``tau * rate`` per step, stopping at the box ``[low, high]``."""
    path = np.empty((steps, start.size))
    path[0] = start
    for k in range(1, steps):
        path[k] = np.clip(path[k - 1] + tau * rate, low, high)
    return path


def extreme_trajectories(scene: Scene) -> list[tuple[str, Result]]:
    """Dynamically feasible single-integrator trajectories that go as far as the bounds allow.

    The robot drives at ``u_max`` in each of the 8 directions (or stands
    still) until its box stops it; the obstacles stand still, or move at
    their velocity bounds against or along the robot's direction until their
    boxes stop them.  These reach the corners of the per-step reachable boxes
    that the encodings' M and pruning are derived from, so an M too small
    or a side dropped shows here even when no optimum goes there.
    """
    T, tau, spec = scene.horizon, scene.tau, scene.robot
    robot_model = reference_plugin("dynamics", spec.model)
    obstacle_model = reference_plugin("dynamics", "obstacle")
    low, high = (np.asarray(b, float) for b in robot_model.state_bounds(spec))
    low, high = np.atleast_2d(low)[0], np.atleast_2d(high)[0]
    start = robot_model.initial_state(spec)
    out = []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            rate = np.zeros(start.size)
            rate[:2] = spec.u_max * np.array([dx, dy], float)
            robot = _clipped_walk(start, rate, tau, low, high, T)
            controls = np.diff(robot, axis=0) / tau
            for mode in ("still", "against", "along") if (dx, dy) != (0, 0) else ("still",):
                obstacles = {}
                for o in scene.obstacles:
                    o_low, o_high = (np.atleast_2d(np.asarray(b, float))[0] for b in obstacle_model.state_bounds(o))
                    s_low, s_high = (np.atleast_2d(np.asarray(b, float))[0] for b in obstacle_model.control_bounds(o))
                    against = {"still": 0.0, "against": -1.0, "along": 1.0}[mode] * np.array([dx, dy, 0.0])
                    velocity = np.where(against > 0, s_high, np.where(against < 0, s_low, np.clip(0.0, s_low, s_high)))
                    velocity = np.where(np.isfinite(velocity), velocity, np.clip(0.0, s_low, s_high))
                    obstacles[o.name] = _clipped_walk(obstacle_model.initial_state(o), velocity, tau, o_low, o_high, T)
                label = f"robot at u_max towards ({dx:+d}, {dy:+d}), obstacles {mode}"
                out.append((label, Result(scene.name, Status.FEASIBLE, "", "", {}, scene.tau, 0.0, robot=robot,
                                          controls=controls, obstacles=obstacles, robot_model=spec.model)))
    return out


@dataclass(frozen=True)
class _Point:
    scene: Scene
    label: str
    result: Result
    clearance: float  # worst max(|dx|, |dy|) - R over obstacles and steps
    where: str  # the pair of the worst clearance


def _points(scene_names: tuple[str, ...] = POINT_SCENES) -> list[_Point]:
    """Every extreme trajectory of the point scenes, with its worst clearance (verified apart from separation)."""
    points = []
    for name in scene_names:
        scene = reference_problem(name).scene
        dynamics = reference_plugin("dynamics", scene.robot.model)
        for label, result in extreme_trajectories(scene):
            report = verify(scene, result, dynamics)
            other = [f for f in report.failures if "overlaps" not in f]
            assert not other, f"{name}, {label}: the suite's own trajectory is not feasible: {other}"
            worst = report.worst_separation
            clearance = float(worst["clearance"])
            if abs(clearance) > POINT_MARGIN:
                where = f"obstacle {worst['obstacle']!r} at step {worst['step']}"
                points.append(_Point(scene, label, result, clearance, where))
    return points


def _admits(subject: Subject, point: _Point) -> tuple[bool, str]:
    """Whether the encoding's model, with every variable but its own fixed at ``point``, has a solution."""
    def compute() -> tuple[bool, str]:
        built = _built(point.scene, subject.make())
        fixed = fix_known_variables(built.model, warm_start_vector(built, point.result), suffix="point")
        outcome = reference_plugin("backend", REFERENCE_BACKEND).solve(fixed, SolveOptions(time_limit=TIME_LIMIT))
        return outcome.status.has_solution, outcome.status.value

    return cached((subject.key(), "encoding point", point.scene.name, point.label), compute)


def check_keeps_separated_points(subject: Subject) -> str:
    """Exact encodings: every separated extreme trajectory of the point scenes can be completed in its variables.

    The trajectory fixes every variable of the model but the encoding's own;
    an exact encoding keeps every separated point, so its rows must then
    have a solution in its variables (this is also what completing a warm
    start asks).  The trajectories reach the corners of the reachable boxes
    (:func:`extreme_trajectories`), where a big-M row needs its largest M.
    """
    points = [p for p in _points() if p.clearance > 0]
    assert points, "no separated trajectory to check"
    lost = []
    for point in points:
        admitted, status = _admits(subject, point)
        if not admitted:
            lost.append(f"{point.scene.name}, {point.label} (separated: clearance {point.clearance:.3g} m or more), "
                        f"ended {status}")
    assert not lost, (f"{len(lost)} of {len(points)} separated trajectories are cut off: " + "; ".join(lost)
                      + " -- with the trajectory fixed the encoding's rows have no solution, so the encoding "
                      "cuts off feasible points (an M too small at the box's corners, a side dropped or pruned "
                      "wrongly, another obstacle's size, or a cut that is not valid)")
    return f"{len(points)} separated trajectories of {', '.join(POINT_SCENES)} kept"


def check_refuses_overlapping_points(subject: Subject) -> str:
    """Every overlapping extreme trajectory of the point scenes is refused: no values of its variables admit it."""
    points = [p for p in _points() if p.clearance < 0]
    assert points, "no overlapping trajectory to check"
    admitted = []
    for point in points:
        ok, status = _admits(subject, point)
        if ok:
            admitted.append(f"{point.scene.name}, {point.label} (overlaps {point.where} by {-point.clearance:.3g} m), "
                            f"ended {status}")
    assert not admitted, (f"{len(admitted)} of {len(points)} overlapping trajectories are admitted: "
                          + "; ".join(admitted) + " -- with the trajectory fixed the encoding's rows still have a "
                          "solution, so the encoding lets the robot overlap an obstacle (binaries not binary, "
                          "every side relaxable, a side's condition wrong, R too small)")
    return f"{len(points)} overlapping trajectories of {', '.join(POINT_SCENES)} refused"
