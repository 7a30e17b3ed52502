"""Broken backends: SCIP with one fault each, the kind a real backend has; each names the check that catches it.

Every mutant runs and returns plausible answers (most pass every other
check): a status mapped one line wrong, a bound or gap misreported, an
option dropped, a feature declared and mishandled, stale state.  The faults
are in the translation layer (how the model goes to SCIP and how SCIP's
answer comes back), which is where a backend's bugs live.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any, ClassVar

import numpy as np

from modcore.backend import BackendResult, Capabilities, SolveOptions, Status
from modcore.model import MIQPModel, ObjectiveRows
try:  # the layout by kind (issue 13)
    from modcore_plugins.backends.scip import ScipBackend
except ModuleNotFoundError:  # the flat layout before it
    from modcore_plugins.scip import ScipBackend  # type: ignore[no-redef]


class _ModelView:
    """A view of a model with some attributes replaced (how a mutant misreads the model it is given)."""

    def __init__(self, model: MIQPModel, **replaced: Any) -> None:
        self._model = model
        self._replaced = replaced

    def __getattr__(self, name: str) -> Any:
        if name in self._replaced:
            return self._replaced[name]
        return getattr(self._model, name)


class DropsIntegralityBackend(ScipBackend):
    """Declares binaries but solves the continuous relaxation.

    Must fail ``check_solutions_pass_verify`` and ``check_reaches_optimum``:
    a relaxed side choice lets the robot overlap obstacles.
    """

    name = "broken_drops_integrality"
    description = "broken on purpose: solves the continuous relaxation"
    must_fail = ("check_solutions_pass_verify", "check_reaches_optimum[fixed_obstacle]")

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        return super().solve(_ModelView(model, binary=np.zeros(model.n_variables, bool)), options)  # type: ignore[arg-type]


class IgnoresTimeLimitBackend(ScipBackend):
    """Treats the time limit as advice: runs three times as long plus five seconds.

    Must fail ``check_respects_time_limit``.
    """

    name = "broken_ignores_time_limit"
    description = "broken on purpose: overruns the time limit"
    must_fail = "check_respects_time_limit"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        if options.time_limit is not None:
            options = dataclasses.replace(options, time_limit=3 * options.time_limit + 5)
        return super().solve(model, options)


class NeverOptimalBackend(ScipBackend):
    """Maps every SCIP status with a solution to ``feasible``, proofs included ("to be safe").

    Must fail ``check_reaches_optimum``: an exact backend must report the
    optimum it proved as ``optimal``.
    """

    name = "broken_never_optimal"
    description = "broken on purpose: reports a proven optimum as feasible"
    must_fail = "check_reaches_optimum"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if outcome.status is Status.OPTIMAL:
            outcome.status = Status.FEASIBLE
        return outcome


class LimitStopReportedOptimalBackend(ScipBackend):
    """Maps SCIP's ``timelimit`` with an incumbent to ``optimal`` (the status table has one line wrong).

    Must fail ``check_respects_time_limit`` and ``check_reports_honest_bound``:
    on the time-limit scene, which no solver proves in 2 s, ``optimal`` is a
    false claim (the references it proves are unaffected).
    """

    name = "broken_limit_stop_optimal"
    description = "broken on purpose: a time-limit stop is reported optimal"
    must_fail = ("check_respects_time_limit", "check_reports_honest_bound")

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if scip.getStatus() == "timelimit" and outcome.x is not None:
            outcome.status = Status.OPTIMAL
        return outcome


class BoundFromIncumbentBackend(ScipBackend):
    """After a limit stop reports the incumbent's objective as ``best_bound``, so the gap is 0 (status feasible).

    Must fail ``check_reports_honest_bound``: the bound is above a verified
    solution the suite knows (the dive's J = 1.05 against an incumbent of
    about 1900), and a zero gap claims a proof.
    """

    name = "broken_bound_from_incumbent"
    description = "broken on purpose: the bound of a limit stop is the incumbent"
    must_fail = "check_reports_honest_bound"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if outcome.status is Status.FEASIBLE and outcome.objective is not None:
            outcome.best_bound, outcome.gap = outcome.objective, 0.0
        return outcome


class CachesByNameAndSizeBackend(ScipBackend):
    """Caches results by the model's name and size (to save re-solving a window): a new model's data is never read.

    Must fail ``check_answers_each_model``: ``fixed_obstacle`` renamed like
    ``one_obstacle`` (same size) gets ``one_obstacle``'s answer.
    """

    name = "broken_caches_by_name_and_size"
    description = "broken on purpose: caches answers by model name and size"
    must_fail = "check_answers_each_model"
    _cache: ClassVar[dict[tuple[Any, ...], BackendResult]] = {}

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        key = (model.name, model.n_variables, model.n_rows, model.n_binaries)
        if key not in self._cache:
            self._cache[key] = super().solve(model, options)
        return dataclasses.replace(self._cache[key])


class IndicatorRowsAlwaysOnBackend(ScipBackend):
    """Declares indicator rows but adds each as a plain row, its binary ignored.

    Must fail ``check_uses_indicator_rows``: the probe's four sides all hold
    at once, which no point does (``infeasible``).
    """

    name = "broken_indicator_always_on"
    description = "broken on purpose: indicator rows added as plain rows"
    must_fail = "check_uses_indicator_rows"

    @staticmethod
    def _add_indicator_row(scip: Any, terms: dict, lower: float, upper: float, binary: Any, active_one: bool,
                           name: str) -> None:
        from pyscipopt.scip import Expr, ExprCons

        scip.addCons(ExprCons(Expr(terms), lhs=None if not np.isfinite(lower) else float(lower),
                              rhs=None if not np.isfinite(upper) else float(upper)), name=name)


class IndicatorValueIgnoredBackend(ScipBackend):
    """Declares indicator rows but makes every one active at 1: ``row_indicator_value`` is never read.

    Must fail ``check_uses_indicator_rows``: the probe's rows active at 0
    (above, below) then hold only when their binary is 1, and the
    at-least-one row counts a binary at 0 as a side on, so nothing separates
    the robot from the obstacle and ``J`` falls below ``J*``.
    """

    name = "broken_indicator_value_ignored"
    description = "broken on purpose: indicator rows always active at 1"
    must_fail = "check_uses_indicator_rows"

    @staticmethod
    def _add_indicator_row(scip: Any, terms: dict, lower: float, upper: float, binary: Any, active_one: bool,
                           name: str) -> None:
        ScipBackend._add_indicator_row(scip, terms, lower, upper, binary, True, name)


class LazyRowsNeverAddedBackend(ScipBackend):
    """Leaves the lazy rows out of SCIP's model and forgets to install the handler that adds them.

    Must fail ``check_uses_lazy_rows``: the probe's separation rows are all
    lazy, so the robot drives through the obstacle (``J < J*``, rejected by
    the verifier).
    """

    name = "broken_lazy_never_added"
    description = "broken on purpose: lazy rows are never added"
    must_fail = "check_uses_lazy_rows"

    def _install_lazy_rows(self, scip: Any, model: MIQPModel, variables: list[Any]) -> Any:
        return None


class CutsWrongSenseBackend(ScipBackend):
    """Reads the model's objective rows as ``<= lower`` (the sense of a row's upper side) instead of ``>=``.

    Must fail ``check_uses_cuts``: the probe's objective row ``J >= (1 - 1e-3) J*``
    read as ``<=`` leaves no solution.
    """

    name = "broken_cuts_wrong_sense"
    description = "broken on purpose: objective rows read with the wrong sense"
    must_fail = "check_uses_cuts"

    def _add_cuts(self, scip: Any, model: MIQPModel, variables: list[Any], epigraphs: dict[int, Any]) -> None:
        flipped = [ObjectiveRows(r.name, r.part, -r.coef, -r.linear, -r.lower) for r in model.objective_rows]
        super()._add_cuts(scip, _ModelView(model, objective_rows=flipped), variables, epigraphs)  # type: ignore[arg-type]


class IgnoresMipGapBackend(ScipBackend):
    """Never passes ``mip_gap`` to SCIP (the parameter line was lost), yet declares ``mip_gap``.

    Must fail ``check_honours_mip_gap``: on the market split probe the gap
    comes at the root and the proof never, so it runs to its 12 s limit.
    """

    name = "broken_ignores_mip_gap"
    description = "broken on purpose: mip_gap is not passed to SCIP"
    must_fail = "check_honours_mip_gap"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        return super().solve(model, dataclasses.replace(options, mip_gap=None))


class GapStopReportedOptimalBackend(ScipBackend):
    """Maps SCIP's ``gaplimit`` to ``optimal`` ("it reached the gap it was asked for").

    Must fail ``check_honours_mip_gap``: stopped at gap 0.19 on the market
    split probe it claims the optimum, with ``J = 124`` against ``J* = 101``.
    """

    name = "broken_gap_stop_optimal"
    description = "broken on purpose: a gap-limit stop is reported optimal"
    must_fail = "check_honours_mip_gap"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if scip.getStatus() == "gaplimit":
            outcome.status = Status.OPTIMAL
        return outcome


class IgnoresSeedBackend(ScipBackend):
    """Randomises SCIP for robustness with a fresh seed per solve, ignoring ``options.seed``.

    Must fail ``check_same_seed_same_answer``: SCIP's point on
    ``fixed_obstacle`` moves by about 1e-3 with its random seed, so two solves
    with seed 7 differ.
    """

    name = "broken_ignores_seed"
    description = "broken on purpose: random seed per solve, options.seed ignored"
    must_fail = "check_same_seed_same_answer"

    def _set_parameters(self, scip: Any, options: SolveOptions, start: float) -> None:
        super()._set_parameters(scip, dataclasses.replace(options, seed=None), start)
        scip.setParam("randomization/randomseedshift", int.from_bytes(os.urandom(3), "little"))


class IgnoresThreadsBackend(ScipBackend):
    """Always runs SCIP's concurrent solver on two threads (``solveConcurrent``), ignoring ``options.threads``.

    Must fail ``check_honours_threads``: with ``threads = 1`` two threads
    run at once (and, on an idle machine, the process uses two cores).
    """

    name = "broken_ignores_threads"
    description = "broken on purpose: concurrent SCIP on two threads whatever threads says"
    must_fail = "check_honours_threads"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        import pyscipopt

        plain = pyscipopt.Model

        class Concurrent(plain):  # type: ignore[misc, valid-type]
            def optimize(self) -> None:
                self.setIntParam("parallel/minnthreads", 2)
                self.setIntParam("parallel/maxnthreads", 2)
                self.solveConcurrent()

        pyscipopt.Model = Concurrent  # the backend makes its model through the module attribute
        try:
            return super().solve(model, options)
        finally:
            pyscipopt.Model = plain


class WarmStartReversedBackend(ScipBackend):
    """Reads the warm start in the wrong order (last variable first): the start SCIP gets is nonsense.

    Must fail ``check_accepts_warm_start``: started at the dive's point
    (J = 1.05) it returns what a cold 2 s solve finds (J of about 1900), or nothing.
    """

    name = "broken_warm_start_reversed"
    description = "broken on purpose: the warm start is read backwards"
    must_fail = "check_accepts_warm_start"

    def _add_warm_start(self, scip: Any, model: MIQPModel, variables: list[Any], x0: np.ndarray,
                        epigraphs: dict[int, Any] | None = None) -> bool:
        return super()._add_warm_start(scip, model, variables, np.asarray(x0, float)[::-1], epigraphs)


class ObjectiveWithoutConstantBackend(ScipBackend):
    """Reports the objective without the model's constant (``0.5 x'Px + q'x``), as SCIP's objective without its offset.

    Must fail ``check_reports_consistent_objective``: for the MOD models the
    constant is the goal term's ``|g|^2`` part (80 on ``free_path``).
    """

    name = "broken_objective_without_constant"
    description = "broken on purpose: objective reported without the model's constant"
    must_fail = "check_reports_consistent_objective"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        outcome = super().solve(model, options)
        if outcome.objective is not None:
            outcome.objective -= model.constant
        if outcome.best_bound is not None:
            outcome.best_bound -= model.constant
        return outcome


class BoundWithWrongSignBackend(ScipBackend):
    """Reports ``best_bound`` with the sign of a maximisation (``-dual bound``), the gap from SCIP unchanged.

    Must fail ``check_reports_consistent_objective``: a proven optimum with
    its bound at ``-J`` (and a gap that does not match it).
    """

    name = "broken_bound_wrong_sign"
    description = "broken on purpose: best_bound with the wrong sign"
    must_fail = "check_reports_consistent_objective"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if outcome.best_bound is not None:
            outcome.best_bound = -outcome.best_bound
        return outcome


class GapInPercentBackend(ScipBackend):
    """Reports the gap in percent, as SCIP's log shows it (``getGap() * 100``).

    Must fail ``check_reports_honest_bound`` and ``check_honours_mip_gap``:
    where the gap is not 0 (a limit stop, a gap stop) it is not
    ``(objective - bound) / |objective|``; the proven references (gap 0) do
    not show it.
    """

    name = "broken_gap_in_percent"
    description = "broken on purpose: the gap in percent"
    must_fail = ("check_reports_honest_bound", "check_honours_mip_gap")

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if outcome.gap is not None:
            outcome.gap = 100.0 * outcome.gap
        return outcome


class InfeasibleAsNoSolutionBackend(ScipBackend):
    """Reports SCIP's ``infeasible`` as ``no_solution`` (a missing line in the status table).

    Must fail ``check_reports_infeasible``.
    """

    name = "broken_infeasible_as_no_solution"
    description = "broken on purpose: infeasible reported as no_solution"
    must_fail = "check_reports_infeasible"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if outcome.status is Status.INFEASIBLE:
            outcome.status = Status.NO_SOLUTION
        return outcome


class GapZeroWhenProvenBackend(ScipBackend):
    """Reports gap 0 whenever SCIP proved something ("proven, so no gap"), infeasibility included.

    Must fail ``check_reports_infeasible``: an infeasible answer has no
    incumbent, so no objective for a gap to be relative to (the planner would
    show "gap 0 %" on an infeasible scene).  Optima are unaffected.
    """

    name = "broken_gap_zero_when_proven"
    description = "broken on purpose: gap 0 on an infeasible answer"
    must_fail = "check_reports_infeasible"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if outcome.status in (Status.OPTIMAL, Status.INFEASIBLE):
            outcome.gap = 0.0
        return outcome


class LimitStopAlwaysFeasibleBackend(ScipBackend):
    """Maps every limit stop to ``feasible`` ("a limit stop is feasible", docs half read), incumbent or not.

    Must fail ``check_reports_no_incumbent``: on the market split system,
    which has no solution, SCIP stops at the limit with none, and the mutant
    says ``feasible`` without a point.  Every scene where SCIP finds an
    incumbent before its limit is unaffected.
    """

    name = "broken_limit_stop_always_feasible"
    description = "broken on purpose: a limit stop without incumbent reported feasible"
    must_fail = "check_reports_no_incumbent"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        if outcome.status is Status.NO_SOLUTION:
            outcome.status = Status.FEASIBLE
        return outcome


class GapWithoutBoundBackend(ScipBackend):
    """Reports SCIP's gap but never fills ``best_bound`` (the field left at its default None).

    Must fail ``check_reports_honest_bound``: after the limit stop on the
    time-limit scene it reports a gap of about 1 with no bound, so nobody can
    check the gap against the bound (and the bound checks see nothing).
    """

    name = "broken_gap_without_bound"
    description = "broken on purpose: a gap but no best_bound"
    must_fail = "check_reports_honest_bound"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        outcome = super()._outcome(scip, model, variables, start)
        outcome.best_bound = None
        return outcome


class ForgetsWallTimeBackend(ScipBackend):
    """Never sets ``wall_seconds``: every result says the solve took 0 s (the field's default).

    Must fail ``check_respects_time_limit``: the 2 s solve of the time-limit
    scene reports 0 s, and the planner would show that as its solve time.
    """

    name = "broken_forgets_wall_time"
    description = "broken on purpose: wall_seconds left at 0"
    must_fail = "check_respects_time_limit"

    def _outcome(self, scip: Any, model: MIQPModel, variables: list[Any], start: float) -> BackendResult:
        return dataclasses.replace(super()._outcome(scip, model, variables, start), wall_seconds=0.0)


class LooseGapDeclaredExactBackend(ScipBackend):
    """Runs SCIP with a 1 % gap for speed and declares ``tolerance = 0.01`` but leaves ``exact = True``.

    Must fail ``check_capabilities_declared``: an exact backend promises 1e-4.
    """

    name = "broken_loose_gap_declared_exact"
    description = "broken on purpose: exact with a 1 % tolerance"
    must_fail = "check_capabilities_declared"
    capabilities = dataclasses.replace(ScipBackend.capabilities, tolerance=0.01)

    def _set_parameters(self, scip: Any, options: SolveOptions, start: float) -> None:
        super()._set_parameters(scip, options, start)
        scip.setParam("limits/gap", max(0.01, options.mip_gap or 0.0))


class DropsUndeclaredIndicatorRowsBackend(ScipBackend):
    """Declares no indicator rows, and when handed some anyway skips them instead of refusing.

    Must fail ``check_refuses_outside_capabilities``: called directly on a
    model separated by indicator rows it returns a point that violates the
    active ones (the robot drives through the obstacle).
    """

    name = "broken_drops_undeclared_indicators"
    description = "broken on purpose: skips indicator rows it does not declare"
    must_fail = "check_refuses_outside_capabilities"
    capabilities = Capabilities(binary=True, quadratic_objective=True, warm_start=True, exact=True, indicator=False,
                                lazy=True, cuts=True)

    @staticmethod
    def _add_indicator_row(scip: Any, terms: dict, lower: float, upper: float, binary: Any, active_one: bool,
                           name: str) -> None:
        return None


class ClaimsSizeLimitBackend(ScipBackend):
    """Declares a licence limit of 10 variables, so every check's model is "too large" and skipped, yet solves all.

    Must fail ``check_size_limit_declared``: a limit that refuses even the
    smallest reference problem dodges every check, and ``solve()`` answers a
    model its own ``size_refusal`` refuses.
    """

    name = "broken_claims_size_limit"
    description = "broken on purpose: a made-up licence limit that skips every check"
    must_fail = "check_size_limit_declared"

    def size_refusal(self, model: MIQPModel) -> str | None:
        if model.n_variables <= 10:
            return None
        return f"this licence takes at most 10 variables; model {model.name!r} has {model.n_variables}"


def _progress_rewritten(options: SolveOptions, rewrite: Any) -> SolveOptions:
    """``options`` whose ``on_progress`` hears each event as ``rewrite(event)`` turns it."""
    listener = options.on_progress
    if listener is None:
        return options
    return dataclasses.replace(options, on_progress=lambda event: listener(rewrite(event)))


class ProgressBoundAboveIncumbentBackend(ScipBackend):
    """Fires its progress with the bound and the incumbent swapped (a bound above its incumbent).

    Must fail ``check_progress_events``: for a minimisation no proven bound
    lies above a solution found, so a display showing it shows nonsense.
    """

    name = "broken_progress_bound_above_incumbent"
    description = "broken on purpose: progress events with bound and incumbent swapped"
    must_fail = "check_progress_events"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        def swap(event: Any) -> Any:
            if event.incumbent is None or event.bound is None:
                return event
            return dataclasses.replace(event, incumbent=event.bound, bound=event.incumbent)

        return super().solve(model, _progress_rewritten(options, swap))


class ProgressScaledObjectiveBackend(ScipBackend):
    """Fires incumbents on a solver's integer scale (x 400, a 0.05 grid's 1/h^2), as CP-SAT's objective is.

    Must fail ``check_progress_events``: the model's objective is what a
    progress event carries; the end event then differs from what is returned.
    """

    name = "broken_progress_scaled_objective"
    description = "broken on purpose: progress incumbents on the solver's integer scale"
    must_fail = "check_progress_events"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        def scale(event: Any) -> Any:
            return event if event.incumbent is None else dataclasses.replace(event, incumbent=400 * event.incumbent)

        return super().solve(model, _progress_rewritten(options, scale))
