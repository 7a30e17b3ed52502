"""Checks of a backend: optima, verification, honest status and bound, every declared feature and option.

Every scene solve goes through :func:`modcore.testing.harness.solve_scene`
with the reference encoding (``bigm``) or a probe encoding written here, and
the installed dynamics, so a failure points at the backend.  Reference solves
are cached per backend and shared by the checks that only read them; so is
the solve of the time-limit scene, which three checks read (its duration, its
status and bound, its use of threads).  Exact backends must reach each
optimum to a relative 1e-4 and prove it; discretised ones
(``capabilities.exact = False``) to their declared tolerance.

What a backend is held to, beyond the optima:

- *honest status and bound* -- on :func:`~modcore.testing.references.time_limit_scene`,
  which no solver proves in seconds, a limit stop is ``feasible`` or
  ``no_solution``, never ``optimal``; ``best_bound`` is never above a
  verified solution the suite knows of that scene (standing still, a
  solution found by a greedy dive of side choices, every verified solution
  of that scene any backend returned in this process) nor above the
  reported objective; a gap of 0 needs a proof; the gap is
  ``(objective - bound) / |objective|``, reported with its bound; a limit
  stop with no point found (:func:`no_solution_probe`, a system with no
  solution) is ``no_solution``, and an answer without a point has no
  objective and no gap; ``wall_seconds`` is the time ``solve()`` took;
- *every declared feature exercised* -- indicator rows, lazy rows and cuts
  each through a probe encoding of this module that uses the feature, on a
  reference problem whose optimum is known; a warm start from a good
  complete point must be kept;
- *every option observed* -- ``seed`` (two solves with the same seed agree
  exactly), ``threads`` (with ``threads = 1`` no two threads of the process
  run at once), ``mip_gap`` (on a model whose gap comes at once and whose
  proof takes millions of nodes the backend stops at the gap, promptly);
- *no stale answers* -- two models with the same name and size but different
  data get their own answers;
- *progress that can be read* -- a backend declaring ``progress`` fires
  ``start`` first and ``end`` last (with what it returns), every value
  finite, ``elapsed`` never decreasing, each bound at most its incumbent,
  no incumbent below the optimum and no bound above it (so an objective on
  a solver's own scale is caught);
- *an undeclared feature is not mishandled* -- called directly on a model
  needing it, the backend refuses or answers correctly.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import math
import numbers
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status, relative_gap
from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.errors import ModcoreError
from modcore.model import MIQPModel
from modcore.result import Result
from modcore.scene import Scene
from modcore.testing.checks_common import known_features
from modcore.testing.enumeration import enumerate_optimum
from modcore.testing.harness import (
    REFERENCE_ENCODING,
    SizeLimitSkipped,
    Solve,
    Subject,
    cached,
    reference_plugin,
    relative_error,
    size_refusal,
    skip_if_refused,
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
TIME_LIMIT = 2.0
"""The limit of the solve of the time-limit scene (with ``threads = 1``); the backend must return
within ``1.1 * limit + 2`` s."""
WARM_START_LIMIT = 2.0
"""The limit of the warm-started solves of the time-limit scene."""
NO_SOLUTION_LIMIT = 1.0
"""The limit of the solve of the no-solution probe (``threads = 1``)."""
MIP_GAP = 0.25
"""The relative gap of the mip-gap check."""
GAP_TIME_LIMIT = 12.0
"""The limit of the mip-gap check's solve; the backend must stop at the gap within half of it."""
WALL_SHARE = 0.5
"""``wall_seconds`` must be at least this share of the measured duration of ``solve()`` (minus ``WALL_SLACK``)."""
WALL_SLACK = 0.1
"""Seconds by which ``wall_seconds`` may differ from the measured duration beyond ``WALL_SHARE``."""
SEED = 7
"""The seed of the two solves of the seed check."""
SEED_PROBLEM = "fixed_obstacle"
"""The reference problem solved twice with the same seed (SCIP's point moves by 1e-3 with its seed)."""
THREAD_OVERLAP = 0.2
"""Seconds of CPU that other threads may spend at the same time as the busiest one (with ``threads = 1``),
or this fraction of the CPU the solve used, whichever is more: a hand-over between threads overlaps briefly."""
CUT_MARGIN = 1e-3
"""The cuts probe's objective row asks ``J >= (1 - CUT_MARGIN) J*``: valid for every solution, tight at the optimum."""
FEASIBILITY = 1e-5
"""Largest violation of a model's rows and bounds accepted at a returned point of a probe model."""


def backend_checks(subject: Subject) -> list[Check]:
    """The checks of a backend, chosen by its declared capabilities."""
    caps = capabilities(subject)
    checks = [make_check(check_reaches_optimum, "backend", name, problem=name) for name in feasible_reference_names()]
    checks += [
        make_check(check_solutions_pass_verify, "backend"),
        make_check(check_reports_consistent_objective, "backend"),
        make_check(check_reports_infeasible, "backend"),
        make_check(check_respects_time_limit, "backend"),
    ]
    if caps.binary:
        checks += [make_check(check_reports_honest_bound, "backend"), make_check(check_reports_no_incumbent, "backend")]
    checks += [
        make_check(check_honours_threads, "backend"),
        make_check(check_same_seed_same_answer, "backend"),
        make_check(check_answers_each_model, "backend"),
    ]
    if caps.warm_start:
        checks.append(make_check(check_accepts_warm_start, "backend"))
    if caps.binary:
        checks += [make_check(function, "backend") for feature, function in _FEATURE_CHECKS.items()
                   if getattr(caps, feature)]
    if _missing_features(subject):
        checks.append(make_check(check_refuses_outside_capabilities, "backend"))
    if caps.binary and caps.mip_gap:
        checks.append(make_check(check_honours_mip_gap, "backend"))
    checks.append(make_check(check_size_limit_declared, "backend"))
    if caps.progress:
        checks.append(make_check(check_progress_events, "backend"))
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


def _bigm() -> CollisionEncoding:
    return reference_plugin("encoding", REFERENCE_ENCODING)  # type: ignore[no-any-return]


def _solve(subject: Subject, scene: Scene, options: SolveOptions, warm_start: Result | None = None,
           encoding: CollisionEncoding | None = None, backend: Any = None,
           rename: str | None = None) -> Solve:
    """Solve ``scene`` with the backend and big-M (or ``encoding``); binaries fixed first for a backend without them.

    ``backend`` is an instance to use (default: a fresh one); ``rename``
    gives the model that name (two models of one name for the stale-answer check).
    """
    backend = backend if backend is not None else subject.make()
    fix = None if backend.capabilities.binary else _fixed_sides(scene)

    def prepare(built):  # type: ignore[no-untyped-def]
        model = built.model if fix is None else fix(built)
        if rename is not None:
            model.name = rename
        return model

    return solve_scene(scene, backend, encoding or _bigm(), options, warm_start=warm_start, prepare=prepare)


def _side_binaries(robot: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Big-M binaries ``(n, T, 4)`` of positions ``robot (T, 2)``, ``obstacles (n, T, 2)``: 0 on the side that holds best.

    Sides in the order right, left, above, below (``modcore_plugins.bigm.SIDES``); the
    probe encodings of this module name their side binaries ``bigm_side`` in the same order.
    """
    delta = robot[None] - obstacles  # (n, T, 2)
    slack = np.stack([delta[..., 0], -delta[..., 0], delta[..., 1], -delta[..., 1]], axis=-1)
    xi = np.ones(slack.shape)
    np.put_along_axis(xi, np.argmax(slack, axis=-1)[..., None], 0.0, axis=-1)
    return xi


def _fixed_sides(scene: Scene, start: Result | None = None):  # type: ignore[no-untyped-def]
    """For a continuous backend: fix the big-M binaries at the side choice of a known trajectory.

    The trajectory is ``start`` when given, else the enumeration's optimum of
    the scene when it has one (the QP left is then the MIQP restricted to an
    optimal side choice, whose optimum is exactly ``J*``), and standing still
    otherwise (for the infeasible scene every side choice is infeasible, for
    the time-limit scene standing still is feasible).  The binaries are in the
    block ``bigm_side`` ``(n, T, 4)``.
    """
    from modcore.polish import fix_binaries

    if start is not None:
        robot, obstacles = np.asarray(start.robot)[:, :2], start.obstacle_array(scene)[:, :, :2]
    else:
        found = cached(("enumeration", scene.name), lambda: _enumerate_or_none(scene))
        if found is not None:
            robot, obstacles = found.robot[:, :2], found.obstacles[:, :, :2]
        else:
            robot = np.tile(scene.robot.start, (scene.horizon, 1))
            obstacles = np.array([np.tile(o.position, (scene.horizon, 1)) for o in scene.obstacles]).reshape(
                len(scene.obstacles), scene.horizon, 2)

    def prepare(built):  # type: ignore[no-untyped-def]
        x = np.full(built.model.n_variables, np.nan)
        if "bigm_side" in built.model.blocks:
            x[built.model.blocks["bigm_side"]] = _side_binaries(robot, obstacles)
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


def _check_optimum(subject: Subject, ref: ReferenceProblem, solve: Solve, label: str, hint: str = "") -> str:
    """Assert that ``solve`` reached ``ref``'s optimum (status, verification, J, moved obstacles); a note."""
    caps, tol = capabilities(subject), tolerance(subject)
    status = solve.outcome.status
    why_none = (f"the model has a solution (J* = {ref.objective:.10g}), so a row or bound was read wrong (a sense, "
                "a sign, a feature treated as something else)" if status is Status.INFEASIBLE
                else f"a backend must solve this small problem within {REFERENCE_TIME_LIMIT:g} s")
    assert status.has_solution and solve.trajectory is not None, (
        f"{label}: expected the optimum J* = {ref.objective:.10g}, got {solve.describe()}; {why_none}{hint}"
    )
    rejected = _rejection(solve)
    assert rejected is None, f"{label}: {rejected}{hint}"
    if caps.exact:
        assert status is Status.OPTIMAL, (
            f"{label}: reported {status.value}; an exact backend must prove the optimum of a reference problem "
            "(return Status.OPTIMAL when the solver proves it)"
        )
    J = float(solve.result.objective)  # type: ignore[arg-type]
    err = relative_error(J, ref.objective)  # type: ignore[arg-type]
    why = ("a J below the optimum means a constraint is not enforced" if J < ref.objective  # type: ignore[operator]
           else "the backend stopped short of the optimum or solves a different model")
    assert err <= tol, f"{label}: J = {J:.10g} but J* = {ref.objective:.10g} (rel. error {err:.2e} > {tol:g}); {why}{hint}"
    if caps.exact:
        moved = frozenset(solve.result.moved_obstacles())
        assert moved == ref.moved, (
            f"{label}: moves {sorted(moved) or 'nothing'} but the optimum moves {sorted(ref.moved) or 'nothing'}{hint}"
        )
    return f"J = {J:.8g}, J* = {ref.objective:.8g}, rel. error {err:.1e}, {solve.seconds:.2f} s"


def check_reaches_optimum(subject: Subject, problem: str) -> str:
    """Reaches the known optimum of a reference problem (and moves the obstacles it moves)."""
    ref, solve = reference_solve(subject, problem)
    return _check_optimum(subject, ref, solve, problem)


def _feasible_solves(subject: Subject) -> list[tuple[ReferenceProblem, Solve]]:
    """The reference solves, leaving out those the backend's licence or size limit refuses (all refused: skip)."""
    solves, refused = [], []
    for name in feasible_reference_names():
        try:
            solves.append(reference_solve(subject, name))
        except SizeLimitSkipped as exc:
            refused.append(exc)
    if refused and not solves:
        raise refused[0]
    return solves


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


def _report_problems(outcome: BackendResult, actual: float | None, tol: float) -> list[str]:
    """What is wrong with a result's objective, bound, gap and status, given the objective of its x."""
    problems = []
    objective, bound, gap = outcome.objective, outcome.best_bound, outcome.gap
    if actual is not None and objective is not None and relative_error(objective, actual) > tol:
        problems.append(f"reported objective {objective:.10g}, but the returned x has 0.5 x'Px + q'x + c = "
                        f"{actual:.10g} (include the model's constant)")
    if bound is not None and objective is not None and bound > objective + tol * max(1.0, abs(objective)):
        problems.append(f"best_bound {bound:.10g} is above the reported objective {objective:.10g} "
                        "(a lower bound of a minimisation; check its sign)")
    if gap is not None and not gap >= 0:
        problems.append(f"gap {gap!r} must be >= 0")
    if gap is not None and bound is None and not (outcome.status is Status.OPTIMAL and gap <= tol):
        problems.append(f"reports gap {gap:.6g} ({outcome.status.value}) but no best_bound: the gap is "
                        "(objective - bound) / |objective|, so report the bound it was computed from (or neither)")
    problems += _field_problems(outcome)
    expected = relative_gap(objective, bound)
    if gap is not None and expected is not None and abs(gap - expected) > 1e-6 + 1e-3 * expected:
        problems.append(f"gap {gap:.6g} is not (objective - bound) / |objective| = {expected:.6g} "
                        "(a relative gap, not a percentage nor an absolute difference)")
    if outcome.status is Status.OPTIMAL:
        if gap is not None and gap > tol:
            problems.append(f"reported optimal with gap {gap:.3g} > {tol:g}: optimal means proven")
        if bound is not None and objective is not None and bound < objective - tol * max(1.0, abs(objective)):
            problems.append(f"reported optimal with best_bound {bound:.10g} below the objective {objective:.10g}: "
                            "a proven optimum has its bound at the objective (check the bound's sign)")
    return problems


def _field_problems(outcome: BackendResult) -> list[str]:
    """What is ill-typed in a result's message, wall time and node count (the planner reports all three)."""
    problems = []
    if not isinstance(outcome.message, str):
        problems.append(f"message must be a str (the solver's own status text, or ''), got {outcome.message!r}")
    seconds = outcome.wall_seconds
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not 0 <= seconds < float("inf"):
        problems.append(f"wall_seconds must be the seconds solve() took (a finite number >= 0), got {seconds!r}")
    nodes = outcome.nodes
    if nodes is not None and (isinstance(nodes, bool) or not isinstance(nodes, numbers.Integral) or nodes < 0):
        problems.append(f"nodes must be None or a count >= 0, got {nodes!r}")
    return problems


def check_reports_consistent_objective(subject: Subject) -> str:
    """Reports an objective equal to the solution's, a bound not above the optimum, a consistent gap and status."""
    tol, problems, checked = tolerance(subject), [], 0
    for ref, solve in _feasible_solves(subject):
        x, outcome = solve.x, solve.outcome
        if x is None or outcome.objective is None:
            continue
        checked += 1
        actual = solve.built.model.objective_value(x)
        problems += [f"{ref.name}: {p}" for p in _report_problems(outcome, actual, tol)]
        if outcome.best_bound is not None and outcome.best_bound > ref.objective * (1 + tol) + 1e-9:  # type: ignore[operator]
            problems.append(f"{ref.name}: best_bound {outcome.best_bound:.10g} is above the optimum {ref.objective:.10g}")
    assert not problems, "; ".join(problems)
    assert checked, ("no reference problem returned a solution with an objective, so nothing could be compared; "
                     "see check_reaches_optimum")
    return f"objective, bound, gap and status consistent on {checked} reference solves"


PROGRESS_PROBLEM = "one_obstacle"
"""The reference problem :func:`check_progress_events` solves (a few incumbents, a known optimum)."""


def _progress_problems(events: list[Any], outcome: BackendResult, optimum: float | None, tol: float) -> list[str]:
    """What is wrong with a backend's progress events (see :func:`check_progress_events`)."""
    from modcore.progress import BACKEND_KINDS, Progress

    if not events:
        return ["no progress event was fired; call options.on_progress (modcore.progress.ProgressReporter: "
                "start() before solving, end(outcome) after)"]
    problems = []
    kinds: list[str] = [str(getattr(e, "kind", "")) for e in events]
    if not all(isinstance(e, Progress) for e in events):
        problems.append("on_progress must be called with modcore.progress.Progress instances")
        return problems
    if kinds[0] != "start" or kinds.count("start") != 1:
        problems.append(f"the first event must be the only 'start'; kinds fired: {kinds[:8]}")
    if kinds[-1] != "end" or kinds.count("end") != 1:
        problems.append(f"the last event must be the only 'end'; kinds fired: {kinds[-8:]}")
    unknown = sorted({k for k in kinds if k not in BACKEND_KINDS})
    if unknown:
        problems.append(f"unknown kind(s) {unknown}; a backend fires {', '.join(BACKEND_KINDS)}")
    last = 0.0
    for i, e in enumerate(events):
        where = f"event {i} ({e.kind} at {e.elapsed!r} s)"
        values = {"elapsed": e.elapsed, "incumbent": e.incumbent, "bound": e.bound, "gap": e.gap}
        bad = [f"{k} = {v!r}" for k, v in values.items()
               if v is not None and (isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v))]
        if e.elapsed is None or bad:
            problems.append(f"{where}: not finite numbers: {', '.join(bad) or 'elapsed = None'}")
            continue
        if e.elapsed < last - 1e-9:
            problems.append(f"{where}: elapsed went back from {last:.6g} s")
        last = max(last, e.elapsed)
        if e.incumbent is not None and e.bound is not None and e.bound > e.incumbent + tol * max(1.0, abs(e.incumbent)):
            problems.append(f"{where}: bound {e.bound:.10g} above its incumbent {e.incumbent:.10g} (a minimisation)")
        if optimum is not None and e.incumbent is not None and e.incumbent < optimum - tol * max(1.0, abs(optimum)):
            problems.append(f"{where}: incumbent {e.incumbent:.10g} below the optimum {optimum:.10g}: fire the "
                            "model's objective (its constant included), not the solver's own or scaled one")
        if optimum is not None and e.bound is not None and e.bound > optimum + tol * max(1.0, abs(optimum)):
            problems.append(f"{where}: bound {e.bound:.10g} above the optimum {optimum:.10g}")
    if problems or kinds[-1] != "end":
        return problems[:6]
    end = events[-1]
    for name, fired, returned in (("incumbent", end.incumbent, outcome.objective), ("bound", end.bound, outcome.best_bound)):
        if returned is not None and (fired is None or abs(fired - returned) > tol * max(1.0, abs(returned))):
            problems.append(f"the 'end' event's {name} {fired!r} is not the returned {returned!r}; fire end(outcome)")
    return problems


def check_progress_events(subject: Subject) -> str:
    """Fires well-formed progress (``Capabilities.progress``): start, end, finite values, bound <= incumbent."""
    ref = reference_problem(PROGRESS_PROBLEM)
    events: list[Any] = []
    solve = _solve(subject, ref.scene, SolveOptions(time_limit=REFERENCE_TIME_LIMIT, on_progress=events.append))
    outcome = solve.outcome
    # without binaries the sides are fixed first: that model's optimum is the QP's (exact) answer
    optimum = ref.objective if capabilities(subject).binary else outcome.objective
    problems = _progress_problems(events, outcome, optimum, tolerance(subject))
    assert not problems, f"{ref.name}: " + "; ".join(problems)
    kinds = [e.kind for e in events]
    return (f"{len(events)} events on {ref.name} ({kinds.count('incumbent')} incumbents, {kinds.count('bound')} "
            f"bounds), start to end in {events[-1].elapsed:.2f} s")


def _claims_nothing(outcome: BackendResult) -> list[str]:
    """What a result without a solution (``infeasible``, ``no_solution``) claims all the same: a point, J, a gap."""
    problems = []
    if outcome.x is not None:
        problems.append("returns a solution vector")
    if outcome.objective is not None:
        problems.append(f"reports objective {outcome.objective!r}")
    if outcome.gap is not None:
        problems.append(f"reports gap {outcome.gap!r} (a gap is relative to an incumbent's objective: there is none)")
    return problems


def check_reports_infeasible(subject: Subject) -> str:
    """Reports ``infeasible`` on a scene that has no solution, with no point, objective or gap."""
    ref = reference_problem("infeasible_walled_goal")
    solve = _solve(subject, ref.scene, SolveOptions(time_limit=REFERENCE_TIME_LIMIT))
    assert solve.outcome.status is Status.INFEASIBLE, (
        f"{ref.name} has no solution (proof in modcore.testing.references.infeasible_walled_goal), but the "
        f"backend reported {solve.describe()}; return Status.INFEASIBLE when the solver proves infeasibility "
        "(no_solution says only that none was found)"
    )
    claims = _claims_nothing(solve.outcome) + _field_problems(solve.outcome)
    assert not claims, (f"{ref.name}: reported infeasible, but " + "; ".join(claims)
                        + " -- an infeasible model has no point, so x, objective and gap are None")
    return f"infeasible in {solve.seconds:.2f} s"


# ---- the time-limit scene: duration, honest status and bound, threads -------------------------------------------
@dataclass(frozen=True)
class CpuUse:
    """How a solve used the CPU: wall and process CPU seconds, and (Linux) CPU run in parallel threads.

    ``overlap`` is the CPU time other threads of the process ran in the same
    0.1 s windows as the busiest one (sampled from ``/proc/<pid>/task`` by a
    helper process, so a solver that holds the GIL is still seen); None where
    ``/proc`` is missing.  ``threads`` counts the threads that ran at all.
    """

    wall: float
    cpu: float
    overlap: float | None = None
    sampled: float | None = None
    threads: int | None = None

    def describe(self) -> str:
        """One line: wall, CPU, cores on average, parallel CPU."""
        text = f"{self.cpu:.2f} s of CPU in {self.wall:.2f} s ({self.cpu / max(self.wall, 1e-9):.2f} cores on average)"
        if self.overlap is not None:
            text += f", {self.overlap:.2f} s of it in parallel threads ({self.threads} threads ran)"
        return text


_SAMPLER = r"""
import json, os, select, sys
pid, period = sys.argv[1], float(sys.argv[2])
def read():
    ticks = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return ticks
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                rest = f.read().rsplit(")", 1)[1].split()
            ticks[tid] = int(rest[11]) + int(rest[12])
        except (OSError, IndexError, ValueError):
            pass
    return ticks
previous = read()
print("ready", flush=True)
overlap = total = 0
ran = set()
while True:
    readable, _, _ = select.select([sys.stdin], [], [], period)
    stop = bool(readable) and not sys.stdin.readline()
    now = read()
    deltas = [v - previous.get(t, 0) for t, v in now.items() if v > previous.get(t, 0)]
    ran |= {t for t, v in now.items() if v > previous.get(t, 0)}
    previous.update(now)
    if deltas:
        total += sum(deltas)
        overlap += sum(deltas) - max(deltas)
    if stop:
        break
hz = os.sysconf("SC_CLK_TCK")
print(json.dumps({"overlap": overlap / hz, "total": total / hz, "threads": len(ran)}), flush=True)
"""


class CpuWatch:
    """Context manager measuring :class:`CpuUse` of the code it runs (the helper process runs only meanwhile)."""

    def __enter__(self) -> "CpuWatch":
        self.use: CpuUse | None = None
        self._proc = None
        if os.path.isdir(f"/proc/{os.getpid()}/task"):
            try:
                self._proc = subprocess.Popen([sys.executable, "-c", _SAMPLER, str(os.getpid()), "0.1"],
                                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
                assert self._proc.stdout is not None
                self._proc.stdout.readline()
            except OSError:
                self._proc = None
        self._wall, self._cpu = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: Any) -> None:
        wall, cpu = time.perf_counter() - self._wall, time.process_time() - self._cpu
        overlap = sampled = threads = None
        if self._proc is not None:
            try:
                out, _ = self._proc.communicate("", timeout=10)
                data = json.loads(out.strip().splitlines()[-1])
                overlap, sampled, threads = float(data["overlap"]), float(data["total"]), int(data["threads"])
            except (subprocess.TimeoutExpired, ValueError, IndexError, KeyError):
                self._proc.kill()
        self.use = CpuUse(wall, cpu, overlap, sampled, threads)


class _Watched:
    """The backend under test with every solve watched for its CPU use (``use`` of the last solve)."""

    def __init__(self, backend: Backend) -> None:
        self.backend = backend
        self.name = backend.name
        self.capabilities = backend.capabilities
        self.use: CpuUse | None = None

    def size_refusal(self, model: MIQPModel) -> str | None:
        """The watched backend's licence or size refusal (so the time-limit checks skip as it does)."""
        return size_refusal(self.backend, model)

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        with CpuWatch() as watch:
            outcome = self.backend.solve(model, options)
        self.use = watch.use
        return outcome


@dataclass
class _LimitSolve:
    """The solve of the time-limit scene with ``TIME_LIMIT`` and ``threads = 1``, and its CPU use."""

    solve: Solve
    use: CpuUse | None


def _limit_solve(subject: Subject) -> _LimitSolve:
    """The (cached) solve of the time-limit scene, limit ``TIME_LIMIT``, ``threads = 1``, watched."""

    def compute() -> _LimitSolve:
        watched = _Watched(subject.make())
        solve = _solve(subject, time_limit_scene(), SolveOptions(time_limit=TIME_LIMIT, threads=1), backend=watched)
        _remember(solve, f"{subject.name}'s {TIME_LIMIT:g} s solve")
        return _LimitSolve(solve, watched.use)

    return cached((subject.key(), "time_limit"), compute)


_KNOWN: dict[str, dict[str, float]] = {}
"""Verified objectives of the time-limit scene seen in this process (``{scene: {source: J}}``)."""


def _remember(solve: Solve, source: str) -> None:
    """Note a verified solution of ``solve``'s scene (any backend's): every honest bound is below it."""
    if solve.trajectory is not None and solve.verification is not None and solve.verification.ok \
            and solve.result.objective is not None:
        _KNOWN.setdefault(solve.scene.name, {})[source] = float(solve.result.objective)


def known_solutions(scene: Scene) -> dict[str, float]:
    """``{source: J}`` of the verified solutions of ``scene`` the suite knows: standing still, the dive, any solve's."""
    known = {"standing still": stand_still_objective(scene)}
    dive = dive_solution(scene)
    if dive is not None:
        known["the greedy dive of modcore.testing.checks_backend.dive_solution"] = float(dive.objective)  # type: ignore[arg-type]
    known.update(_KNOWN.get(scene.name, {}))
    return known


def check_respects_time_limit(subject: Subject, limit: float = TIME_LIMIT) -> str:
    """Returns within ``1.1 x limit + 2`` s, as ``feasible`` (verified incumbent) or ``no_solution``, never ``optimal``.

    ``wall_seconds`` must be the time ``solve()`` took: at least half of it
    (set-up may be left out) and never more (the planner reports it).
    """
    solve = _limit_solve(subject).solve
    allowed = 1.1 * limit + 2.0
    assert solve.seconds <= allowed, (
        f"with time_limit = {limit:g} s the backend returned after {solve.seconds:.2f} s (allowed {allowed:.1f} s); "
        "pass SolveOptions.time_limit to the solver, minus the time spent building"
    )
    status = solve.outcome.status
    allowed_status = [Status.FEASIBLE, Status.NO_SOLUTION]
    if not capabilities(subject).binary:
        allowed_status.append(Status.OPTIMAL)  # it is given the QP of one side choice: that it may prove
    assert status in allowed_status, (
        f"on {solve.scene.name} (560 binaries, not proved by SCIP in 30 s) with a {limit:g} s limit it reported "
        f"{status.value}; a solve stopped by its limit is feasible (with the incumbent) or no_solution"
        + ("; optimal only when the solver proved it, which no solver does here in seconds (map the solver's "
           "time-limit status to feasible)" if status is Status.OPTIMAL else "")
    )
    if status.has_solution:
        assert solve.trajectory is not None, f"reported {status.value} without a solution vector"
        rejected = _rejection(solve)
        assert rejected is None, f"the incumbent at the time limit: {rejected}"
    wall = _wall_time_problem(solve.outcome, solve.seconds)
    assert wall is None, f"with time_limit = {limit:g} s: {wall}"
    return (f"{status.value} after {solve.seconds:.2f} s (limit {limit:g} s), wall_seconds "
            f"{solve.outcome.wall_seconds:.2f}")


def _wall_time_problem(outcome: BackendResult, seconds: float) -> str | None:
    """Why ``wall_seconds`` is not the time ``solve()`` took (``seconds``, measured around the call), or None.

    The planner reports it as the solve time.  It may leave out the backend's
    own set-up (at most half of the call) but can never exceed the call.
    """
    reported = outcome.wall_seconds
    problems = _field_problems(dataclasses.replace(outcome, message="", nodes=None))
    if problems:
        return problems[0]
    if not WALL_SHARE * seconds - WALL_SLACK <= reported <= seconds + WALL_SLACK:
        return (f"reports wall_seconds = {reported:.3g} s, but solve() took {seconds:.2f} s (measured around the "
                "call); report the wall time of solve() in seconds (the planner shows it as the solve time): "
                "perf_counter() at the end minus at the start")
    return None


def check_reports_honest_bound(subject: Subject) -> str:
    """Stopped by the limit, claims no proof: ``best_bound`` below every known solution and its objective, gap 0 only if optimal."""
    solve = _limit_solve(subject).solve
    outcome, scene = solve.outcome, solve.scene
    known = known_solutions(scene)
    source, lowest = min(known.items(), key=lambda item: item[1])
    problems = []
    if outcome.status is Status.OPTIMAL:
        problems.append(f"reported optimal after a {TIME_LIMIT:g} s limit on {scene.name}, which no solver proves "
                        "in seconds: a limit stop is feasible or no_solution")
    actual = None if solve.x is None else solve.built.model.objective_value(solve.x)
    problems += _report_problems(dataclasses.replace(outcome, status=Status.FEASIBLE), actual, tolerance(subject))
    bound, gap = outcome.best_bound, outcome.gap
    if bound is not None and bound > lowest + 1e-6 * max(1.0, abs(lowest)):
        copied = outcome.objective is not None and abs(bound - outcome.objective) <= 1e-9 * max(1.0, abs(bound))
        problems.append(f"best_bound {bound:.10g} is above J = {lowest:.10g} of a verified solution ({source}), so "
                        "it bounds nothing: " + ("it is the incumbent's objective; report the solver's dual bound"
                                                 if copied else "report the solver's dual bound of this model "
                                                 "(check its sign and the model's constant)"))
    proven = gap is not None and gap <= 1e-9 or (bound is not None and outcome.objective is not None
                                                   and bound >= outcome.objective - 1e-9 * max(1.0, abs(outcome.objective)))
    if proven and outcome.status is not Status.OPTIMAL and outcome.objective is not None:
        problems.append(f"reported gap {gap!r} (bound {bound!r}, objective {outcome.objective:.10g}) with status "
                        f"{outcome.status.value}: a zero gap is a proof of optimality, which a {TIME_LIMIT:g} s stop "
                        "on this scene is not (report the solver's own dual bound and the gap to it)")
    assert not problems, "; ".join(problems)
    shown = "no bound" if bound is None else f"bound {bound:.6g}"
    return (f"{outcome.status.value}, {shown} <= J = {lowest:.6g} ({source}), gap "
            f"{'n/a' if gap is None else f'{gap:.3g}'}; {len(known)} known solutions")


def check_honours_threads(subject: Subject) -> str:
    """With ``threads = 1``, uses one core: no two threads run at once, process CPU <= wall time."""
    limit = _limit_solve(subject)
    use = limit.use
    assert use is not None, "the CPU use of the solve was not measured (the suite's watch failed)"
    problems = []
    if use.cpu > 1.25 * use.wall + 0.25:
        problems.append(f"the process used {use.cpu:.2f} s of CPU in {use.wall:.2f} s of wall time")
    if use.overlap is not None and use.overlap > max(THREAD_OVERLAP, 0.15 * (use.sampled or 0.0)):
        problems.append(f"{use.overlap:.2f} s of CPU ran in threads alongside the busiest one ({use.threads} threads ran)")
    assert not problems, (
        f"with threads = 1 on {limit.solve.scene.name} ({TIME_LIMIT:g} s limit): " + "; ".join(problems)
        + "; pass SolveOptions.threads to the solver as its thread or worker count"
    )
    how = "" if use.overlap is not None else " (no /proc here: only process CPU against wall time was compared)"
    return f"threads = 1: {use.describe()}{how}"


def check_same_seed_same_answer(subject: Subject) -> str:
    """Two solves with the same seed give the same status, objective and trajectory (both must have one)."""
    ref = reference_problem(SEED_PROBLEM)
    options = SolveOptions(time_limit=REFERENCE_TIME_LIMIT, seed=SEED)
    first, second = (_solve(subject, ref.scene, options) for _ in range(2))
    assert first.outcome.status is second.outcome.status, (
        f"same seed, different status: {first.outcome.status.value} then {second.outcome.status.value}"
    )
    assert first.trajectory is not None and second.trajectory is not None, (
        f"{ref.name} with seed {SEED}: no trajectories to compare ({first.describe()}; {second.describe()}); "
        "a backend must solve this small problem"
    )
    a, b = first.result.objective, second.result.objective
    assert relative_error(a, b) <= 1e-9, (  # type: ignore[arg-type]
        f"same seed {SEED}, different objectives on {ref.name}: {a!r} then {b!r}; pass the seed on to the solver "
        "(SolveOptions.seed) and take no other randomness"
    )
    robot = float(np.max(np.abs(first.result.robot - second.result.robot)))  # type: ignore[operator]
    obstacles = float(np.max(np.abs(first.result.obstacle_array(ref.scene) - second.result.obstacle_array(ref.scene)),
                             initial=0.0))
    assert max(robot, obstacles) <= 1e-6, (
        f"same seed {SEED} on {ref.name}: the robot trajectories differ by up to {robot:.2e}, the obstacles' by "
        f"{obstacles:.2e}; pass the seed on to the solver and take no other randomness"
    )
    return f"{first.outcome.status.value} twice, J = {a}, trajectories equal"


def check_answers_each_model(subject: Subject) -> str:
    """Two models with the same name and size but different data, one instance: each gets its own optimum."""
    backend = subject.make()
    options = SolveOptions(time_limit=REFERENCE_TIME_LIMIT)
    notes: list[str] = []
    sizes: set[tuple[int, int, int]] = set()
    for name in ("one_obstacle", "fixed_obstacle"):
        ref = reference_problem(name)
        solve = _solve(subject, ref.scene, options, backend=backend, rename="same_name")
        sizes.add((solve.built.model.n_variables, solve.built.model.n_rows, solve.built.model.n_binaries))
        notes.append(_check_optimum(subject, ref, solve, f"{name} (solved second, as model 'same_name')"
                                    if notes else name,
                                    "" if not notes else "; the model before it had the same name and size: "
                                    "an answer cached by name or size is stale"))
    assert len(sizes) == 1, f"suite error: the two models differ in size {sorted(sizes)}, so the check shows nothing"
    return "; ".join(notes)


# ---- warm start ----------------------------------------------------------------------------------------------
def dive_solution(scene: Scene) -> Result | None:
    """A good verified solution of ``scene`` without any backend: a greedy dive through side choices (cached).

    From the QP without separation (:mod:`modcore.testing.enumeration`'s own
    model, solved by Clarabel), the most overlapping (obstacle, step) pair is
    fixed to the side whose QP is cheapest, until nothing overlaps.  No
    backend under test is involved, and the result is checked by
    ``modcore.verify``; on the time-limit scene it takes 33 QPs (0.4 s) and
    gives ``J = 1.0532`` (SCIP's best after 40 s: 1.0266; standing still: 180).
    """
    return cached(("dive", scene.name), lambda: _dive(scene))


def _dive(scene: Scene) -> Result | None:
    from modcore.testing.enumeration import SEPARATION_TOLERANCE, _Problem
    from modcore.verify import verify

    problem = _Problem(scene)
    sides: dict[tuple[int, int], int] = {}
    solved = problem.solve(sides)
    for _ in range(4 * len(scene.obstacles) * scene.horizon):
        if solved is None:
            return None
        overlap, pair = problem.worst_overlap(solved[1])
        if overlap <= SEPARATION_TOLERANCE:
            break
        trials = [(problem.solve({**sides, pair: side}), side) for side in range(4)]  # type: ignore[dict-item]
        feasible = [(t, side) for t, side in trials if t is not None]
        if not feasible:
            return None
        solved, side = min(feasible, key=lambda item: item[0][0])  # type: ignore[index]
        sides[pair] = side  # type: ignore[index]
    else:
        return None
    x, lay = solved[1], problem.layout
    result = Result(scene.name, Status.FEASIBLE, "dive", "sides", {}, scene.tau, 0.0, robot=x[lay.robot],
                    controls=x[lay.controls], obstacles={o.name: x[lay.obstacles][i] for i, o in enumerate(scene.obstacles)},
                    robot_model=scene.robot.model)
    dynamics = reference_plugin("dynamics", scene.robot.model)
    report = verify(scene, result, dynamics)
    if not report.ok:
        return None
    result.recompute_costs(scene, dynamics)
    return result


def _complete_start(scene: Scene, start: Result) -> np.ndarray:
    """The big-M model's complete start vector of ``start``: its trajectory and the side binaries it implies."""
    from modcore.formulation import build_model
    from modcore.warm_start import warm_start_vector

    built = build_model(scene, reference_plugin("dynamics", scene.robot.model), reference_plugin("dynamics", "obstacle"),
                        _bigm())
    x = warm_start_vector(built, start)
    x[built.model.blocks["bigm_side"]] = _side_binaries(np.asarray(start.robot)[:, :2],
                                                        start.obstacle_array(scene)[:, :, :2])
    return x


def _warm_solve(subject: Subject) -> tuple[Result, Solve]:
    """The (cached) solve of the time-limit scene started at the dive's complete point."""
    scene = time_limit_scene()
    start = dive_solution(scene)
    assert start is not None, "suite error: the dive found no solution of the time-limit scene"

    def compute() -> Solve:
        backend = subject.make()
        options = SolveOptions(time_limit=WARM_START_LIMIT, warm_start=_complete_start(scene, start))
        fix = None if backend.capabilities.binary else _fixed_sides(scene, start)
        solve = solve_scene(scene, backend, _bigm(), options, prepare=fix)
        _remember(solve, f"{subject.name}'s warm-started solve")
        return solve

    return start, cached((subject.key(), "warm_start"), compute)


def check_accepts_warm_start(subject: Subject) -> str:
    """Keeps a complete warm start (never returns worse); from a partial one (NaN binaries) returns no worse."""
    start, solve = _warm_solve(subject)
    start_j = float(start.objective)  # type: ignore[arg-type]
    assert solve.outcome.status.has_solution and solve.result.objective is not None, (
        f"warm-started at a complete feasible point (J = {start_j:.6g}) with a {WARM_START_LIMIT:g} s limit it "
        f"returned {solve.describe()}; a backend that declares warm_start must keep the start as its incumbent"
    )
    rejected = _rejection(solve)
    assert rejected is None, f"warm-started: {rejected}"
    far = solve.result.objective > 2 * start_j
    assert solve.result.objective <= start_j * (1 + 1e-6) + 1e-9, (
        f"warm-started at a complete feasible point (J = {start_j:.6g}) it returned J = {solve.result.objective:.6g}, "
        "worse than its start: " + (
            f"the start was dropped or misread (a cold {WARM_START_LIMIT:g} s solve is that far off); hand it to the "
            "solver as a MIP start, value j to variable j" if far else
            "the start was kept only approximately (re-solved, or lost to a point that looked better by the "
            "solver's own objective); keep the start itself and compare by the model's objective")
    )
    scene = time_limit_scene()
    still = stand_still_objective(scene)
    backend = subject.make()
    fix = None if backend.capabilities.binary else _fixed_sides(scene)
    partial = solve_scene(scene, backend, _bigm(), SolveOptions(time_limit=WARM_START_LIMIT),
                          warm_start=stand_still_result(scene), prepare=fix)
    assert partial.outcome.status.has_solution and partial.result.objective is not None, (
        f"warm-started at standing still (J = {still:g}; the encoding's binaries NaN, left to the solver) it "
        f"returned {partial.describe()}; complete the start's NaN values and keep it"
    )
    assert _rejection(partial) is None, f"warm-started at standing still: {_rejection(partial)}"
    assert partial.result.objective <= still * (1 + 1e-6), (
        f"warm-started at standing still (J = {still:g}, binaries NaN) it returned J = "
        f"{partial.result.objective:.6g}, worse than its start: NaN marks values left to the solver, the rest is a "
        "solution to complete"
    )
    _remember(partial, f"{subject.name}'s solve from standing still")
    return (f"J = {solve.result.objective:.6g} from a complete start at J = {start_j:.6g}, J = "
            f"{partial.result.objective:.6g} from standing still (J = {still:g}), {WARM_START_LIMIT:g} s each")


# ---- probe encodings: one backend feature each -------------------------------------------------------------------
SIDES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))
"""(axis, sign) of the four sides of an obstacle: right, left, above, below."""


def _big_m(model: MIQPModel, context: CollisionContext) -> float:
    """One M from the model's bounds of the positions: the largest ``R - sign (p - o)`` can be."""
    lb, ub = model.lb, model.ub
    robot, obstacle = context.robot_position, context.obstacle_position
    reach = [max(ub[robot[:, a]].max() - lb[obstacle[:, :, a]].min(), ub[obstacle[:, :, a]].max() - lb[robot[:, a]].min())
             for a in (0, 1)]
    big_m = float(context.separation.max() + max(reach))
    if not np.isfinite(big_m):
        raise ModcoreError("probe encoding: positions are unbounded, so no finite M exists")
    return big_m


class _Probe(CollisionEncoding):
    """Base of the probe encodings: the paper's big-M separation, or a variant using one backend feature."""

    name = "probe"
    description = "conformance probe"

    def _terms(self, context: CollisionContext, side: int) -> list[tuple[Any, np.ndarray]]:
        axis, sign = SIDES[side]
        n, S = context.n_obstacles, len(context.steps)
        robot = np.broadcast_to(context.robot_position[context.steps][None, :, axis], (n, S))
        return [(sign, robot), (-sign, context.obstacle_position[:, context.steps, axis])]

    def _separation(self, context: CollisionContext) -> np.ndarray:
        return np.broadcast_to(context.separation[:, None], (context.n_obstacles, len(context.steps)))

    def _big_m_rows(self, model: MIQPModel, context: CollisionContext, lazy: bool = False) -> np.ndarray:
        """Big-M rows in the block ``bigm_side`` ``(n, S, 4)`` (so the suite can fix them for a QP backend)."""
        n, S = context.n_obstacles, len(context.steps)
        big_m = _big_m(model, context)
        xi = model.add_variables("bigm_side", (n, S, 4), binary=True)
        for j in range(4):
            model.add_rows(f"{self.name}_separation", self._terms(context, j) + [(big_m, xi[:, :, j])],
                           lower=self._separation(context), lazy=lazy)
        model.add_rows(f"{self.name}_one_side", [(1.0, xi[:, :, j]) for j in range(4)], upper=3.0)
        return xi

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0:
            return EncodingReport(0, 0)
        before, binaries = model.n_rows, model.n_binaries
        self._add(model, context)
        return EncodingReport(model.n_binaries - binaries, model.n_rows - before)

    def _add(self, model: MIQPModel, context: CollisionContext) -> None:
        self._big_m_rows(model, context)


class IndicatorProbe(_Probe):
    """Separation by indicator rows of both values: ``z = 1 ->`` right / left holds, ``y = 0 ->`` above / below holds.

    At least one side per pair: ``z_r + z_l + (1 - y_a) + (1 - y_b) >= 1``.
    Treated as always on, the rows ask for all four sides (infeasible);
    dropped, or with the value ignored (``y = 0`` read as ``y = 1``), they
    separate nothing and ``J`` falls below ``J*``.
    """

    name = "probe_indicator"
    description = "conformance probe: indicator rows active at 1 (right, left) and at 0 (above, below)"
    requires = frozenset({"binary", "indicator"})

    def _add(self, model: MIQPModel, context: CollisionContext) -> None:
        n, S = context.n_obstacles, len(context.steps)
        z = model.add_variables("probe_indicator_on", (n, S, 2), binary=True)
        y = model.add_variables("probe_indicator_off", (n, S, 2), binary=True)
        for j in range(2):
            model.add_rows("probe_indicator_when_1", self._terms(context, j), lower=self._separation(context),
                           indicator=(z[:, :, j], 1.0))
        for j in range(2):
            model.add_rows("probe_indicator_when_0", self._terms(context, 2 + j), lower=self._separation(context),
                           indicator=(y[:, :, j], 0.0))
        model.add_rows("probe_indicator_one_side", [(1.0, z[:, :, 0]), (1.0, z[:, :, 1]), (-1.0, y[:, :, 0]),
                                                    (-1.0, y[:, :, 1])], lower=-1.0)


class LazyProbe(_Probe):
    """The paper's big-M with every separation row marked lazy: added on demand or up front, the same problem."""

    name = "probe_lazy"
    description = "conformance probe: big-M with lazy separation rows"
    requires = frozenset({"binary", "lazy"})

    def _add(self, model: MIQPModel, context: CollisionContext) -> None:
        self._big_m_rows(model, context, lazy=True)


class CutsProbe(_Probe):
    """Big-M with cuts whose wrong reading cuts off the optimum (``objective_floor`` = J* of the problem).

    - an objective row ``sum_j term_j(x) >= (1 - CUT_MARGIN) J* - c``: every
      solution has ``J >= J*`` (``c`` is the model's constant), and the row is
      nearly tight at the optimum; read as ``<=`` it leaves no solution;
    - cone rows on the robot's positions, ``sum_t x_t^2 <= e * s`` with ``s``
      fixed at 2 and ``e`` at half the largest value the position bounds
      allow, and ``sum_t y_t^2 <= e'`` (no scale): they hold at every point of
      the boxes; read as ``>=`` they ask every step to sit at a corner of its
      box, which the fixed start does not.
    """

    name = "probe_cuts"
    description = "conformance probe: big-M with an objective row and cone rows"
    requires = frozenset({"binary", "cuts"})
    option_defaults = {"objective_floor": None}
    option_help = {"objective_floor": "J* of the problem: the objective row asks J >= (1 - 1e-3) J*"}

    def _add(self, model: MIQPModel, context: CollisionContext) -> None:
        floor = self.options["objective_floor"]
        if floor is not None and model.is_separable:
            terms = np.flatnonzero((model.P.diagonal() != 0) | (model.q != 0))
            model.add_objective_rows("probe_objective_floor", [(1.0, int(j)) for j in terms], [],
                                     [floor - CUT_MARGIN * abs(floor) - model.constant])
        robot = context.robot_position
        for axis, scaled in ((0, True), (1, False)):
            cols = robot[:, axis]
            most = float(np.sum(np.maximum(model.lb[cols] ** 2, model.ub[cols] ** 2)))
            if not np.isfinite(most):
                continue
            scale = 2.0 if scaled else 1.0
            e = model.add_variables(f"probe_cone_{'xy'[axis]}", 1, most / scale, most / scale)
            s = model.add_variables(f"probe_cone_scale_{'xy'[axis]}", 1, scale, scale) if scaled else None
            model.add_cone_rows(f"probe_cone_{'xy'[axis]}", [(1.0, j) for j in cols], e, s)
        self._big_m_rows(model, context)


FEATURE_PROBLEMS = {"indicator": "fixed_obstacle", "lazy": "one_obstacle", "cuts": "fig2_small"}
"""The reference problem each feature probe solves (the optimum of ``fixed_obstacle`` passes left, below and right:
indicator rows of both values)."""


def _probe(feature: str, ref: ReferenceProblem) -> CollisionEncoding:
    probes: dict[str, Callable[[], CollisionEncoding]] = {
        "indicator": IndicatorProbe, "lazy": LazyProbe,
        "cuts": functools.partial(CutsProbe, objective_floor=ref.objective),
    }
    return probes[feature]()


def _feature_check(subject: Subject, feature: str) -> str:
    ref = reference_problem(FEATURE_PROBLEMS[feature])
    probe = _probe(feature, ref)
    solve = _solve(subject, ref.scene, SolveOptions(time_limit=REFERENCE_TIME_LIMIT), encoding=probe)
    hint = (f" (the model is {ref.name} with the separation of the probe encoding {type(probe).__name__} of "
            f"modcore.testing.checks_backend: {(type(probe).__doc__ or '').strip().splitlines()[0]})")
    return f"{probe.name}: " + _check_optimum(subject, ref, solve, f"{ref.name} with {feature} rows", hint)


def check_uses_indicator_rows(subject: Subject) -> str:
    """Only if ``indicator``: a reference problem separated by indicator rows (active at 1 and at 0) reaches ``J*``."""
    return _feature_check(subject, "indicator")


def check_uses_lazy_rows(subject: Subject) -> str:
    """Only if ``lazy``: a reference problem whose separation rows are all lazy reaches ``J*`` (the rows are enforced)."""
    return _feature_check(subject, "lazy")


def check_uses_cuts(subject: Subject) -> str:
    """Only if ``cuts``: a reference problem with an objective row and cone rows (read with their sense) reaches ``J*``."""
    return _feature_check(subject, "cuts")


_FEATURE_CHECKS = {"indicator": check_uses_indicator_rows, "lazy": check_uses_lazy_rows, "cuts": check_uses_cuts}


# ---- features it does not declare --------------------------------------------------------------------------------
def _direct_model(subject: Subject, feature: str, ref: ReferenceProblem) -> tuple[MIQPModel, SolveOptions]:
    """The model (and options) of ``ref`` that needs ``feature``, as the backend would get it past the planner."""
    from modcore.formulation import build_model

    encoding = _probe(feature, ref) if feature in _FEATURE_CHECKS else _bigm()
    built = build_model(ref.scene, reference_plugin("dynamics", ref.scene.robot.model),
                        reference_plugin("dynamics", "obstacle"), encoding)
    options = SolveOptions(time_limit=REFERENCE_TIME_LIMIT)
    if feature == "warm_start":
        found = cached(("enumeration", ref.scene.name), lambda: _enumerate_or_none(ref.scene))
        start = Result(ref.name, Status.FEASIBLE, "enumeration", "sides", {}, ref.scene.tau, 0.0, robot=found.robot,
                       controls=found.controls, obstacles={o.name: found.obstacles[i] for i, o in
                                                           enumerate(ref.scene.obstacles)})
        options = dataclasses.replace(options, warm_start=_complete_start(ref.scene, start))
    keeps_binaries = feature in ("binary", "indicator") or capabilities(subject).binary
    model = built.model if keeps_binaries else _fixed_sides(ref.scene)(built)
    return model, options


def _wrong_answer(outcome: Any, model: MIQPModel, ref: ReferenceProblem, tol: float) -> str | None:
    """What is wrong with a direct call's answer on a feasible model of optimum ``J*`` (None: nothing)."""
    if not isinstance(outcome, BackendResult):
        return f"returned {type(outcome).__name__}, not a BackendResult"
    if outcome.status in (Status.ERROR, Status.NO_SOLUTION):
        return None  # it claims nothing
    if outcome.status is Status.INFEASIBLE:
        return "reported infeasible, but the model has a solution (the reference optimum)"
    if outcome.x is None or np.shape(outcome.x) != (model.n_variables,):
        return f"reported {outcome.status.value} without a solution vector of {model.n_variables} values"
    x = np.asarray(outcome.x, float)
    violation = model.max_violation(x)
    if violation > FEASIBILITY:
        return f"returned {outcome.status.value} with a point violating the model by {violation:.3g}"
    J = model.objective_value(x)
    if J < ref.objective * (1 - tol) - 1e-9 or (outcome.status is Status.OPTIMAL  # type: ignore[operator]
                                                 and relative_error(J, ref.objective) > tol):  # type: ignore[arg-type]
        return f"returned {outcome.status.value} with J = {J:.10g}, but J* = {ref.objective:.10g}"
    return None


def check_refuses_outside_capabilities(subject: Subject) -> str:
    """Called directly on a model needing a feature it does not declare, it raises ModcoreError or answers correctly."""
    ref = reference_problem("fixed_obstacle")
    tol, notes, problems, refused = tolerance(subject), [], [], []
    for feature in _missing_features(subject):
        model, options = _direct_model(subject, feature, ref)
        reason = size_refusal(subject.make(), model)
        if reason is not None:
            refused.append(f"{feature}: {reason}")
            continue
        try:
            outcome = subject.make().solve(model, options)
        except ModcoreError as exc:
            notes.append(f"{feature}: refused ({type(exc).__name__})")
            continue
        wrong = _wrong_answer(outcome, model, ref, tol)
        if wrong is not None:
            problems.append(f"{feature.replace('_', ' ')}: {wrong}")
        else:
            notes.append(f"{feature}: {outcome.status.value}")
    assert not problems, (
        f"called directly (past the planner's capability check) on {ref.name} with features it does not declare: "
        + "; ".join(problems) + " -- raise modcore.errors.CapabilityError for what the backend cannot take "
        "(indicator rows treated as plain rows are wrong), or handle it correctly (lazy rows up front, cuts ignored)"
    )
    if refused and not notes:
        raise SizeLimitSkipped(f"licence or size limit of backend {subject.name!r}: " + "; ".join(refused))
    return "; ".join(notes + [f"{r} (skipped)" for r in refused])


# ---- a limit stop with nothing found -------------------------------------------------------------------------
@dataclass(frozen=True)
class NoSolutionProbe:
    """A model with no solution that no solver proves so in seconds: the market split system itself.

    ``a x = b`` for the 4 rows of 30 binaries of :class:`GapProbe` (no
    slacks), minimising ``sum x``.  Its closest split misses ``b`` by
    ``distance`` >= 1 (:func:`closest_split`), so there is no solution; the
    LP relaxation has one deep in the tree, so branch and bound neither finds
    a point nor proves infeasibility within a short limit (SCIP after 1 s:
    no solution, bound 0).  The honest answers are ``no_solution``, or
    ``infeasible`` from a backend that proves it.
    """

    model: MIQPModel
    distance: float


def no_solution_probe(rows: int = 4, columns: int = 30, seed: int = 1) -> NoSolutionProbe:
    """The (cached) :class:`NoSolutionProbe`."""
    return cached(("no_solution_probe", rows, columns, seed), lambda: _no_solution_probe(rows, columns, seed))


def _no_solution_probe(rows: int, columns: int, seed: int) -> NoSolutionProbe:
    a, b = _split_data(rows, columns, seed)
    distance = closest_split(a, b)
    assert distance >= 1, "suite error: the market split system of the no-solution probe has a solution"
    model = MIQPModel("market_split_exact")
    x = model.add_variables("x", columns, binary=True)
    for i in range(rows):
        model.add_rows(f"split_{i}", [(a[i, j], x[j]) for j in range(columns)], lower=b[i], upper=b[i])
    model.add_linear(x, 1.0)
    return NoSolutionProbe(model, distance)


def check_reports_no_incumbent(subject: Subject, limit: float = NO_SOLUTION_LIMIT) -> str:
    """Only if ``binary``: stopped by its limit with no point found, reports ``no_solution`` (or a proof), no point."""
    probe = no_solution_probe()
    backend = subject.make()
    skip_if_refused(backend, probe.model)
    start = time.perf_counter()
    outcome = backend.solve(probe.model, SolveOptions(time_limit=limit, threads=1))
    seconds = time.perf_counter() - start
    what = (f"with time_limit = {limit:g} s on a market split system with no solution "
            f"(modcore.testing.checks_backend.no_solution_probe: every 0/1 point misses it by {probe.distance:g} "
            "or more; no solver proves that in seconds)")
    assert isinstance(outcome, BackendResult), f"{what} it returned {type(outcome).__name__}, not a BackendResult"
    status, problems = outcome.status, []
    if seconds > 1.1 * limit + 2.0:
        problems.append(f"it returned after {seconds:.2f} s (allowed {1.1 * limit + 2.0:.1f} s)")
    if status in (Status.NO_SOLUTION, Status.INFEASIBLE):
        problems += [f"it reported {status.value} but {claim}" for claim in _claims_nothing(outcome)]
    elif status.has_solution and outcome.x is None:
        problems.append(f"it reported {status.value} without a point: a limit stop with no incumbent is "
                        "no_solution (feasible means a verified incumbent comes with it)")
    elif status.has_solution:
        x = np.asarray(outcome.x, float)
        violation = probe.model.max_violation(x) if x.shape == (probe.model.n_variables,) else float("inf")
        problems.append(f"it reported {status.value} with a point violating the model by {violation:.3g}; there is "
                        "no solution, so a limit stop here is no_solution")
    else:
        problems.append(f"it reported {status.value} ({outcome.message}); a limit stop with nothing found is "
                        "no_solution (error is a solver's failure)")
    problems += _field_problems(outcome)
    wall = _wall_time_problem(outcome, seconds)
    if wall is not None:
        problems.append(wall)
    assert not problems, f"{what}: " + "; ".join(problems)
    return f"{status.value} after {seconds:.2f} s (limit {limit:g} s), bound {outcome.best_bound}"


# ---- mip_gap ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GapProbe:
    """A model on which a gap comes at once and the proof never: a market split problem (Cornuejols-Dawande).

    ``minimise C + sum_i (s+_i + s-_i)`` subject to ``a_i x + s+_i - s-_i =
    b_i`` for 4 rows of 30 binaries with coefficients in 0..99 and ``b_i =
    floor(sum_j a_ij / 2)``, ``C = 100``.  The LP relaxation splits every
    row exactly (slack 0, bound ``C``) and keeps doing so deep in the tree:
    branch and bound needs millions of nodes to prove the optimum (SCIP had
    bound 100 after 20 s and 10^5 nodes), while a rounding heuristic finds an
    incumbent within 25 % of ``C`` at the root (SCIP: ``J = 124`` after 0.03 s,
    gap 0.19).  ``optimum`` is computed exactly, apart from any solver, by
    :func:`closest_split` (meet in the middle over the 2^30 choices).
    """

    model: MIQPModel
    optimum: float
    constant: float


def gap_probe(rows: int = 4, columns: int = 30, seed: int = 1, constant: float = 100.0) -> GapProbe:
    """The (cached) :class:`GapProbe`."""
    return cached(("gap_probe", rows, columns, seed, constant), lambda: _gap_probe(rows, columns, seed, constant))


def _split_data(rows: int, columns: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The market split instance: coefficients ``a`` in 0..99 ``(rows, columns)`` and ``b = floor(sum_j a_ij / 2)``."""
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 100, size=(rows, columns)).astype(float)
    return a, np.floor(a.sum(axis=1) / 2)


def _gap_probe(rows: int, columns: int, seed: int, constant: float) -> GapProbe:
    a, b = _split_data(rows, columns, seed)
    model = MIQPModel("market_split")
    x = model.add_variables("x", columns, binary=True)
    plus = model.add_variables("slack_plus", rows, 0.0)
    minus = model.add_variables("slack_minus", rows, 0.0)
    for i in range(rows):
        model.add_rows(f"split_{i}", [(a[i, j], x[j]) for j in range(columns)] + [(1.0, plus[i]), (-1.0, minus[i])],
                       lower=b[i], upper=b[i])
    model.add_linear(plus, 1.0)
    model.add_linear(minus, 1.0)
    model.add_constant(constant)
    return GapProbe(model, constant + closest_split(a, b), constant)


def closest_split(a: np.ndarray, b: np.ndarray) -> float:
    """``min over x in {0,1}^n of |a x - b|_1`` for integer ``a`` (m >= 2, n), ``b`` (m,): exact, by meet in the middle.

    The sums of the first half's subsets (``u``) are paired with ``b`` minus
    the second half's (``v``); a pair's distance is at least
    ``|u_0 - v_0| + |u_1 - v_1|``, so the pairs whose first two coordinates
    differ by ``(d_0, d_1)`` with ``|d_0| + |d_1| <= k`` hold every choice of
    distance ``<= k``: ``k = 0, 1, ...`` until one is found.
    """
    a, b = np.asarray(a, np.int64), np.asarray(b, np.int64)
    n, half = a.shape[1], a.shape[1] // 2

    def subset_sums(cols: np.ndarray) -> np.ndarray:
        bits = (np.arange(2 ** cols.size)[:, None] >> np.arange(cols.size)) & 1
        return bits @ a[:, cols].T

    u = subset_sums(np.arange(half))
    v = b - subset_sums(np.arange(half, n))
    shift, width = int(np.abs(a).sum() + np.abs(b).max() + 1), 1 << 32

    def key(w: np.ndarray, d0: int = 0, d1: int = 0) -> np.ndarray:
        return (w[:, 0] + d0 + shift) * width + (w[:, 1] + d1 + shift)

    v = v[np.argsort(key(v), kind="stable")]
    v_keys = key(v)
    for k in itertools.count():
        best = np.inf
        for d0 in range(-k, k + 1):
            for d1 in range(-(k - abs(d0)), k - abs(d0) + 1):
                target = key(u, d0, d1)
                lo, hi = np.searchsorted(v_keys, target, "left"), np.searchsorted(v_keys, target, "right")
                count = hi - lo
                if not count.any():
                    continue
                rows = np.repeat(np.arange(u.shape[0]), count)
                cols = np.repeat(lo, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
                best = min(best, float(np.abs(u[rows] - v[cols]).sum(axis=1).min()))
        if best <= k:
            return best
    raise AssertionError("unreachable")  # pragma: no cover


def check_honours_mip_gap(subject: Subject, gap: float = MIP_GAP) -> str:
    """Only if ``mip_gap`` (default): stops at the gap where it comes at once and the proof never, reports it honestly."""
    probe = gap_probe()
    model, optimum, limit = probe.model, probe.optimum, GAP_TIME_LIMIT
    backend = subject.make()
    skip_if_refused(backend, model)
    start = time.perf_counter()
    outcome = backend.solve(model, SolveOptions(time_limit=limit, mip_gap=gap))
    seconds = time.perf_counter() - start
    what = (f"with mip_gap = {gap} on a market split problem (modcore.testing.checks_backend.gap_probe: "
            f"LP bound {probe.constant:g}, J* = {optimum:g})")
    assert outcome.status.has_solution and outcome.x is not None, f"{what} it returned {outcome.status.value}: {outcome.message}"
    x = np.asarray(outcome.x, float)
    violation = model.max_violation(x)
    assert violation <= 1e-6, f"{what} its point violates the model by {violation:.3g}"
    J = model.objective_value(x)
    problems = _report_problems(outcome, J, tolerance(subject))
    if seconds > limit / 2:
        problems.append(f"it returned after {seconds:.2f} s of its {limit:g} s limit; a solver finds an incumbent "
                        f"within {gap} of the LP bound at the root here, so the gap was ignored (pass mip_gap to the "
                        "solver as its relative gap, on the objective with its constant)")
    if outcome.status is Status.FEASIBLE and (outcome.gap is None or outcome.gap > gap + 1e-9):
        problems.append(f"stopped as feasible with gap {outcome.gap!r}; report the gap it stopped at (<= {gap})")
    if outcome.best_bound is not None and outcome.best_bound > optimum * (1 + 1e-6):
        problems.append(f"best_bound {outcome.best_bound:.10g} is above the optimum {optimum:g}")
    if outcome.status is Status.OPTIMAL and relative_error(J, optimum) > tolerance(subject):
        problems.append(f"reported optimal with J = {J:.10g}, but J* = {optimum:g}")
    if J > optimum / (1 - gap) * (1 + 1e-6):
        problems.append(f"J = {J:.10g} is more than the gap above the optimum {optimum:g}")
    assert not problems, f"{what}: " + "; ".join(problems)
    return (f"{outcome.status.value} after {seconds:.2f} s (limit {limit:g} s), J = {J:.8g}, bound "
            f"{outcome.best_bound}, gap {outcome.gap}; J* = {optimum:g}")


# ---- a declared licence or size limit ----------------------------------------------------------------------
SIZE_LIMIT_PROBE_LIMIT = 2.0
"""The limit of the solve of a model the backend's ``size_refusal`` refuses (``solve()`` must refuse it too)."""


def _reference_models(subject: Subject) -> list[tuple[ReferenceProblem | None, str, MIQPModel]]:
    """The model of every reference problem and of the time-limit scene, as the backend's checks give it."""
    from modcore.formulation import build_model

    backend = subject.make()
    problems = [reference_problem(name) for name in (*feasible_reference_names(), "infeasible_walled_goal")]
    scenes = [(ref, ref.name, ref.scene) for ref in problems] + [(None, "time-limit scene", time_limit_scene())]
    models = []
    for ref, label, scene in scenes:
        built = build_model(scene, reference_plugin("dynamics", scene.robot.model),
                            reference_plugin("dynamics", "obstacle"), _bigm())
        model = built.model if backend.capabilities.binary else _fixed_sides(scene)(built)
        models.append((ref, label, model))
    return models


def check_size_limit_declared(subject: Subject) -> str:
    """A declared licence or size limit (``size_refusal``) lets the smallest reference through, and ``solve()`` refuses what it refuses.

    A backend without the hook passes.  One with it must return None or one
    line for each model; it must let through the smallest feasible reference
    problem with an obstacle (a limit that refuses everything would skip every
    check); and ``solve()``, called on the smallest model it refuses, must
    raise a :class:`~modcore.errors.ModcoreError` (the planner does not ask the
    hook: a refusal the solve ignores would skip checks of models it answers).
    """
    backend = subject.make()
    hook = getattr(backend, "size_refusal", None)
    if hook is None:
        return "no licence or size limit declared"
    assert callable(hook), f"size_refusal is {hook!r}; declare it as a method size_refusal(model) -> str | None"
    problems: list[str] = []
    fits: list[tuple[ReferenceProblem | None, str, MIQPModel]] = []
    refused: list[tuple[str, MIQPModel, str]] = []
    for ref, label, model in _reference_models(subject):
        reason = hook(model)
        if reason is None:
            fits.append((ref, label, model))
        elif isinstance(reason, str) and reason.strip() and "\n" not in reason.strip():
            refused.append((label, model, reason))
        else:
            problems.append(f"{label}: size_refusal returned {reason!r}; return None (the model fits) or one line "
                            "saying why the licence refuses it (the model's size and the limit)")
    candidates = [(ref, label, model) for ref, label, model in _reference_models(subject)
                  if ref is not None and ref.scene.obstacles and ref.objective is not None]
    smallest = min(candidates, key=lambda item: (item[2].n_variables, item[2].n_rows))
    if all(label != smallest[1] for _, label, _ in fits):
        problems.append(f"it refuses {smallest[1]} ({smallest[2].n_variables} variables, {smallest[2].n_rows} rows), "
                        "the smallest reference problem with an obstacle: a limit that refuses it skips every check, "
                        "so the suite cannot tell the backend works at all")
    note = ""
    if refused:
        label, model, reason = min(refused, key=lambda item: (item[1].n_variables, item[1].n_rows))
        try:
            outcome = backend.solve(model, SolveOptions(time_limit=SIZE_LIMIT_PROBE_LIMIT, threads=1))
        except ModcoreError as exc:
            note = f"; solve() refuses {label} too ({type(exc).__name__})"
        else:
            status = getattr(outcome, "status", outcome)
            problems.append(f"size_refusal refuses {label} ({reason}) but solve() answered it "
                            f"({getattr(status, 'value', status)}) instead of raising a ModcoreError: the checks "
                            "of models it answers would be skipped; raise the refusal from solve() (PluginError)")
    assert not problems, "; ".join(problems)
    return (f"{len(fits)} of {len(fits) + len(refused)} suite models fit; refused: "
            + (", ".join(label for label, _, _ in refused) or "none") + note)
