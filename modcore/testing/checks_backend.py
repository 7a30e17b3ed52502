"""Checks of a backend: optima of the reference problems, verification, infeasibility, limits, seeds.

Every solve goes through :func:`modcore.testing.harness.solve_scene` with the
reference encoding (``bigm``) and the installed dynamics, so a failure points
at the backend.  Reference solves are cached per backend and shared by the
checks that only read them; checks that need a fresh solve make their own.
Exact backends must reach each optimum to a relative 1e-4 and prove it;
discretised ones (``capabilities.exact = False``) to their declared tolerance.
"""

from __future__ import annotations

import numpy as np

from modcore.backend import Capabilities, SolveOptions, Status
from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.errors import CapabilityError, ModcoreError
from modcore.model import MIQPModel
from modcore.testing.checks_common import known_features
from modcore.testing.enumeration import enumerate_optimum
from modcore.testing.harness import (
    REFERENCE_ENCODING,
    Solve,
    Subject,
    cached,
    reference_plugin,
    relative_error,
    solve_scene,
)
from modcore.testing.references import (
    ReferenceProblem,
    feasible_reference_names,
    reference_problem,
    stand_still_objective,
    stand_still_result,
    time_limit_scene,
)
from modcore.testing.suite import Check, make_check

REFERENCE_TIME_LIMIT = 20.0
"""Seconds a backend gets for one reference problem (SCIP needs under 7 on a loaded 2-core machine);
an anytime backend that runs to its limit spends this much on each."""
TIME_LIMIT = 1.0
"""The limit of the time-limit check; the backend must return within ``1.1 * limit + 2`` s."""
MIP_GAP = 0.25
"""The relative gap of the mip-gap check."""


def backend_checks(subject: Subject) -> list[Check]:
    """The checks of a backend, chosen by its declared capabilities."""
    caps = capabilities(subject)
    checks = [make_check(check_reaches_optimum, "backend", name, problem=name) for name in feasible_reference_names()]
    checks += [
        make_check(check_solutions_pass_verify, "backend"),
        make_check(check_reports_consistent_objective, "backend"),
        make_check(check_reports_infeasible, "backend"),
        make_check(check_respects_time_limit, "backend"),
        make_check(check_same_seed_same_answer, "backend"),
    ]
    if caps.warm_start:
        checks.append(make_check(check_accepts_warm_start, "backend"))
    if _missing_features(subject):
        checks.append(make_check(check_refuses_outside_capabilities, "backend"))
    checks.append(make_check(check_honours_mip_gap, "backend"))
    return checks


def capabilities(subject: Subject) -> Capabilities:
    """The capabilities of the backend as made with its options (a backend may adjust them per instance)."""
    return subject.make().capabilities


def tolerance(subject: Subject) -> float:
    """Relative objective tolerance: 1e-4 for exact backends, the declared one otherwise."""
    caps = capabilities(subject)
    return 1e-4 if caps.exact else max(1e-4, caps.tolerance)


def _missing_features(subject: Subject) -> list[str]:
    return sorted(known_features() - capabilities(subject).features())


def _solve(subject: Subject, scene, options: SolveOptions, warm_start=None) -> Solve:  # type: ignore[no-untyped-def]
    """Solve ``scene`` with the backend and big-M; binaries fixed first for a backend without them."""
    backend = subject.make()
    prepare = None if backend.capabilities.binary else _fixed_sides(scene)
    return solve_scene(scene, backend, reference_plugin("encoding", REFERENCE_ENCODING), options,
                       warm_start=warm_start, prepare=prepare)


def _fixed_sides(scene):  # type: ignore[no-untyped-def]
    """For a continuous backend: fix the big-M binaries at the side choice of a known trajectory.

    The trajectory is the enumeration's optimum of the scene when it has one
    (the QP left is then the MIQP restricted to an optimal side choice, whose
    optimum is exactly ``J*``), and standing still otherwise (for the
    infeasible scene every side choice is infeasible, for the time-limit
    scene standing still is feasible).  The binaries are in the block
    ``bigm_side`` ``(n, T, 4)``, sides in the order right, left, above, below.
    """
    from modcore.polish import fix_binaries

    found = cached(("enumeration", scene.name), lambda: _enumerate_or_none(scene))
    if found is not None:
        robot, obstacles = found.robot[:, :2], found.obstacles[:, :, :2]
    else:
        robot = np.tile(scene.robot.start, (scene.horizon, 1))
        obstacles = np.array([np.tile(o.position, (scene.horizon, 1)) for o in scene.obstacles]).reshape(
            len(scene.obstacles), scene.horizon, 2)

    def prepare(built):  # type: ignore[no-untyped-def]
        delta = robot[None] - obstacles  # (n, T, 2)
        slack = np.stack([delta[..., 0], -delta[..., 0], delta[..., 1], -delta[..., 1]], axis=-1)
        xi = np.ones(slack.shape)
        np.put_along_axis(xi, np.argmax(slack, axis=-1)[..., None], 0.0, axis=-1)
        x = np.full(built.model.n_variables, np.nan)
        if "bigm_side" in built.model.blocks:
            x[built.model.blocks["bigm_side"]] = xi
        return fix_binaries(built.model, x)

    return prepare


def _enumerate_or_none(scene):  # type: ignore[no-untyped-def]
    if len(scene.obstacles) > 4 or scene.horizon > 12:
        return None  # the time-limit scene: too big to enumerate, and standing still serves
    found = enumerate_optimum(scene)
    return found if found.status == "optimal" else None


def reference_solve(subject: Subject, problem: str) -> tuple[ReferenceProblem, Solve]:
    """The (cached) solve of one reference problem with the reference time limit."""
    ref = reference_problem(problem)
    options = SolveOptions(time_limit=REFERENCE_TIME_LIMIT)
    solve = cached((subject.key(), "reference", problem), lambda: _solve(subject, ref.scene, options))
    return ref, solve


def _rejection(solve: Solve) -> str | None:
    if solve.verification is not None and not solve.verification.ok:
        return "modcore.verify rejects the solution: " + "; ".join(solve.verification.failures)
    return None


def check_reaches_optimum(subject: Subject, problem: str) -> str:
    """Reaches the known optimum of a reference problem (and moves the obstacles it moves)."""
    ref, solve = reference_solve(subject, problem)
    caps, tol = capabilities(subject), tolerance(subject)
    status = solve.outcome.status
    assert status.has_solution and solve.trajectory is not None, (
        f"{problem}: expected the optimum J* = {ref.objective:.10g}, got {solve.describe()}; "
        f"a backend must solve this small problem within {REFERENCE_TIME_LIMIT:g} s"
    )
    rejected = _rejection(solve)
    assert rejected is None, f"{problem}: {rejected}"
    if caps.exact:
        assert status is Status.OPTIMAL, (
            f"{problem}: reported {status.value}; an exact backend must prove the optimum of a reference problem "
            "(return Status.OPTIMAL when the solver proves it)"
        )
    J = float(solve.result.objective)  # type: ignore[arg-type]
    err = relative_error(J, ref.objective)  # type: ignore[arg-type]
    hint = ("a J below the optimum means a constraint is not enforced" if J < ref.objective
            else "the backend stopped short of the optimum or solves a different model")  # type: ignore[operator]
    assert err <= tol, f"{problem}: J = {J:.10g} but J* = {ref.objective:.10g} (rel. error {err:.2e} > {tol:g}); {hint}"
    if caps.exact:
        moved = frozenset(solve.result.moved_obstacles())
        assert moved == ref.moved, (
            f"{problem}: moves {sorted(moved) or 'nothing'} but the optimum moves {sorted(ref.moved) or 'nothing'}"
        )
    return f"J = {J:.8g}, J* = {ref.objective:.8g}, rel. error {err:.1e}, {solve.seconds:.2f} s"


def _feasible_solves(subject: Subject) -> list[tuple[ReferenceProblem, Solve]]:
    return [reference_solve(subject, name) for name in feasible_reference_names()]


def check_solutions_pass_verify(subject: Subject) -> str:
    """Every solution it returns on the reference problems passes ``modcore.verify``."""
    failures, checked = [], 0
    for ref, solve in _feasible_solves(subject):
        if solve.trajectory is None:
            continue
        checked += 1
        rejected = _rejection(solve)
        if rejected:
            failures.append(f"{ref.name}: {rejected}")
    assert not failures, "; ".join(failures) + (" -- a solution the verifier rejects is never a success; check that "
                                                "integrality and every row of the model are enforced")
    assert checked, "no reference problem was solved, so nothing could be verified"
    return f"{checked} solutions verified"


def check_reports_consistent_objective(subject: Subject) -> str:
    """Reports an objective equal to the solution's and a bound not above the known optimum."""
    tol, problems = tolerance(subject), []
    for ref, solve in _feasible_solves(subject):
        x, outcome = solve.x, solve.outcome
        if x is None or outcome.objective is None:
            continue
        actual = solve.built.model.objective_value(x)
        if relative_error(outcome.objective, actual) > tol:
            problems.append(f"{ref.name}: reported objective {outcome.objective:.10g}, but the returned x has "
                            f"0.5 x'Px + q'x + c = {actual:.10g} (include the model's constant)")
        if outcome.best_bound is not None and outcome.best_bound > ref.objective * (1 + tol) + 1e-9:  # type: ignore[operator]
            problems.append(f"{ref.name}: best_bound {outcome.best_bound:.10g} is above the optimum {ref.objective:.10g}")
        if outcome.gap is not None and not outcome.gap >= 0:
            problems.append(f"{ref.name}: gap {outcome.gap!r} must be >= 0")
    assert not problems, "; ".join(problems)
    return "objective, bound and gap consistent"


def check_reports_infeasible(subject: Subject) -> str:
    """Reports ``infeasible`` on a scene that has no solution."""
    ref = reference_problem("infeasible_walled_goal")
    solve = _solve(subject, ref.scene, SolveOptions(time_limit=REFERENCE_TIME_LIMIT))
    assert solve.outcome.status is Status.INFEASIBLE, (
        f"{ref.name} has no solution (proof in modcore.testing.references.infeasible_walled_goal), but the "
        f"backend reported {solve.describe()}; return Status.INFEASIBLE when the solver proves infeasibility"
    )
    return f"infeasible in {solve.seconds:.2f} s"


def check_respects_time_limit(subject: Subject, limit: float = TIME_LIMIT) -> str:
    """Returns within ``1.1 x limit + 2`` s, with an incumbent as ``feasible`` or as ``no_solution``."""
    solve = _solve(subject, time_limit_scene(), SolveOptions(time_limit=limit))
    allowed = 1.1 * limit + 2.0
    assert solve.seconds <= allowed, (
        f"with time_limit = {limit:g} s the backend returned after {solve.seconds:.2f} s (allowed {allowed:.1f} s); "
        "pass SolveOptions.time_limit to the solver, minus the time spent building"
    )
    status = solve.outcome.status
    assert status in (Status.OPTIMAL, Status.FEASIBLE, Status.NO_SOLUTION), (
        f"stopped by the time limit it reported {status.value}; report feasible (with the incumbent) or no_solution"
    )
    if status.has_solution:
        assert solve.trajectory is not None, f"reported {status.value} without a solution vector"
        rejected = _rejection(solve)
        assert rejected is None, f"the incumbent at the time limit: {rejected}"
    return f"{status.value} after {solve.seconds:.2f} s (limit {limit:g} s)"


def check_same_seed_same_answer(subject: Subject) -> str:
    """Two solves with the same seed give the same status, objective and trajectory."""
    ref = reference_problem("corridor_small")
    options = SolveOptions(time_limit=REFERENCE_TIME_LIMIT, seed=7)
    first, second = (_solve(subject, ref.scene, options) for _ in range(2))
    assert first.outcome.status is second.outcome.status, (
        f"same seed, different status: {first.outcome.status.value} then {second.outcome.status.value}"
    )
    if first.trajectory is not None and second.trajectory is not None:
        a, b = first.result.objective, second.result.objective
        assert relative_error(a, b) <= 1e-9, f"same seed, different objectives: {a!r} then {b!r}; pass the seed on"  # type: ignore[arg-type]
        worst = float(np.max(np.abs(first.result.robot - second.result.robot)))  # type: ignore[operator]
        assert worst <= 1e-6, f"same seed, robot trajectories differ by up to {worst:.2e}"
    return f"{first.outcome.status.value} twice, J = {first.result.objective}"


def check_accepts_warm_start(subject: Subject) -> str:
    """Uses a warm start: never returns worse than it, and keeps the optimum when started at it."""
    scene = time_limit_scene()
    start_j = stand_still_objective(scene)
    solve = _solve(subject, scene, SolveOptions(time_limit=2.0), warm_start=stand_still_result(scene))
    assert solve.outcome.status.has_solution and solve.result.objective is not None, (
        f"warm-started with a feasible point (standing still, J = {start_j:g}) and a 2 s limit it returned "
        f"{solve.describe()}; a backend that declares warm_start must keep the start as its incumbent"
    )
    assert solve.result.objective <= start_j * (1 + 1e-6), (
        f"warm-started at J = {start_j:g} it returned J = {solve.result.objective:.6g}, worse than its start: "
        "the warm start was not used (pass it to the solver as a MIP start; NaN marks values left to the solver)"
    )
    ref, cold = reference_solve(subject, "corridor_small")
    if cold.trajectory is not None:
        warm = _solve(subject, ref.scene, SolveOptions(time_limit=REFERENCE_TIME_LIMIT), warm_start=cold.result)
        assert warm.outcome.status is cold.outcome.status and warm.result.objective is not None, (
            f"started at its own optimum of {ref.name} it returned {warm.describe()}"
        )
        err = relative_error(warm.result.objective, ref.objective)  # type: ignore[arg-type]
        assert err <= tolerance(subject), f"started at the optimum of {ref.name} it returned J = {warm.result.objective}"
    return f"J = {solve.result.objective:.6g} from a start at J = {start_j:g} in 2 s"


class _FeatureProbe(CollisionEncoding):
    """A probe encoding that requires one backend feature (it is refused before it is ever solved)."""

    name = "feature_probe"
    description = "conformance probe: requires a backend feature"
    requires = frozenset({"binary"})

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        return EncodingReport(0, 0)


def _needs(feature: str) -> CollisionEncoding:
    """An instance of a probe encoding whose ``requires`` adds ``feature``."""
    probe = type(f"Needs_{feature}", (_FeatureProbe,), {"requires": frozenset({"binary", feature})})
    return probe()


def check_refuses_outside_capabilities(subject: Subject) -> str:
    """Refuses, with a CapabilityError naming it, a model that needs a feature it does not declare."""
    missing, notes = _missing_features(subject), []
    scene = reference_problem("one_obstacle").scene
    bigm = reference_plugin("encoding", REFERENCE_ENCODING)
    for feature in missing:
        model_feature = feature in ("binary", "quadratic_objective", "warm_start")
        encoding = bigm if model_feature else _needs(feature)
        warm = stand_still_result(scene) if feature == "warm_start" else None
        try:
            solve_scene(scene, subject.make(), encoding, SolveOptions(time_limit=10.0), warm_start=warm)
        except CapabilityError as exc:
            text = str(exc)
            assert subject.name in text and feature.split("_")[0] in text, (
                f"refused a model needing {feature} with an unclear message: {text!r}"
            )
            notes.append(feature)
        else:
            raise AssertionError(f"a model needing {feature} was accepted, but the backend does not declare it")
    for feature in set(missing) & {"binary", "quadratic_objective"}:
        built_scene = reference_problem("one_obstacle").scene
        _direct_call_is_safe(subject, built_scene, bigm, feature)
    return "refused: " + ", ".join(notes)


def _direct_call_is_safe(subject: Subject, scene, encoding, feature: str) -> None:  # type: ignore[no-untyped-def]
    """Called directly, past the capability check, the backend must not return a wrong answer."""
    from modcore.formulation import build_model

    built = build_model(scene, reference_plugin("dynamics", scene.robot.model),
                        reference_plugin("dynamics", "obstacle"), encoding)
    try:
        outcome = subject.make().solve(built.model, SolveOptions(time_limit=10.0))
    except ModcoreError:
        return
    if outcome.status.has_solution and outcome.x is not None:
        violation = built.model.max_violation(np.asarray(outcome.x, float))
        assert violation <= 1e-5, (
            f"called directly on a model with {feature.replace('_', ' ')}, which it does not declare, it returned "
            f"{outcome.status.value} with a point violating the model by {violation:.3g}; raise CapabilityError instead"
        )


def check_honours_mip_gap(subject: Subject, gap: float = MIP_GAP) -> str:
    """With ``mip_gap`` set, returns a verified solution within that gap of the optimum."""
    ref = reference_problem("fig2_small")
    solve = _solve(subject, ref.scene, SolveOptions(time_limit=REFERENCE_TIME_LIMIT, mip_gap=gap))
    status = solve.outcome.status
    assert status.has_solution and solve.trajectory is not None, f"with mip_gap = {gap} it returned {solve.describe()}"
    rejected = _rejection(solve)
    assert rejected is None, rejected
    J, worst = float(solve.result.objective), ref.objective / (1 - gap) * (1 + tolerance(subject))  # type: ignore[operator, arg-type]
    assert J <= worst, f"with mip_gap = {gap}: J = {J:.8g} is more than the gap above the optimum {ref.objective:.8g}"
    if status is Status.FEASIBLE:
        reported = solve.outcome.gap
        assert reported is not None and reported <= gap + 1e-9, (
            f"stopped as feasible with mip_gap = {gap} but reported gap {reported!r}; report the gap it stopped at"
        )
    return f"{status.value}, J = {J:.8g} (J* = {ref.objective:.8g}), gap {solve.outcome.gap}"
