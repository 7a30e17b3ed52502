"""Probing under an objective cap: fix the binaries whose other value cannot beat a known solution.

For a binary ``x_j`` and a value ``v``, the continuous relaxation with
``x_j = v`` is a convex QP; its optimum is a lower bound on every solution
with ``x_j = v``.  If that bound exceeds the cap (the cost of a known
solution), or the QP is infeasible, no better solution has ``x_j = v``, so
``x_j`` is fixed to ``1 - v``.  Each fixing tightens the relaxation for the
next probes, and passes repeat while something is fixed.

Why it pays here: the big-M relaxation lets the robot pass through an
obstacle for free.  Probing removes the sides a cheap solution cannot use
(e.g. squeezing past a lane's far obstacle), and a pair left with one side
gets that side as a plain row: the relaxation then has to pay for pushing.
Works for any encoding (it only sees binaries and rows) with any QP backend.

Soundness: a side is ruled out only when the QP's objective is above the cap
by a relative ``PROBE_MARGIN`` (solver tolerances), or when the QP backend
reports it infeasible; any other outcome leaves the binary free.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from modcore.backend import Backend, BackendResult, SolveOptions, Status
from modcore.cost_bounds import CAP_SLACK
from modcore.model import MIQPModel

PROBE_MARGIN = 1e-5
"""Relative margin above the cap before a relaxation's optimum rules a value out."""


@dataclass
class ProbeReport:
    """What probing did: QPs solved, binaries fixed, passes, seconds, and why it stopped."""

    binaries: int
    fixed: int = 0
    qps: int = 0
    passes: int = 0
    seconds: float = 0.0
    root_bound: float | None = None
    stopped: str = "done"
    infeasible: bool = False

    def as_dict(self) -> dict[str, object]:
        """The report for a result's ``extra``."""
        return {
            "binaries": self.binaries, "fixed": self.fixed, "qps": self.qps, "passes": self.passes,
            "seconds": round(self.seconds, 3), "root_bound": self.root_bound, "stopped": self.stopped,
            "infeasible": self.infeasible,
        }


class _Relaxation:
    """The continuous relaxation of a model, re-solved under changing bounds."""

    def __init__(self, model: MIQPModel, backend: Backend, deadline: float) -> None:
        self.model = model.relaxed()
        self.backend, self.deadline, self.solves = backend, deadline, 0

    def solve(self, lb: np.ndarray, ub: np.ndarray) -> BackendResult:
        """The relaxation's optimum under ``lb <= x <= ub`` (within the relaxation's own bounds)."""
        self.solves += 1
        remaining = max(0.5, self.deadline - time.perf_counter())
        return self.backend.solve(self.model.with_bounds(lb, ub), SolveOptions(time_limit=remaining))


def _rules_out(outcome: BackendResult, limit: float) -> bool:
    """True when the relaxation proves no solution under the cap: infeasible, or optimal above it."""
    if outcome.status is Status.INFEASIBLE:
        return True
    return outcome.status is Status.OPTIMAL and outcome.objective is not None and outcome.objective > limit


def probe_binaries(
    model: MIQPModel, cap: float, qp_backend: Backend, seconds: float, passes: int = 3
) -> tuple[MIQPModel, ProbeReport]:
    """A copy of ``model`` with every binary fixed whose other value the capped relaxation rules out.

    ``cap`` is the cost of a known solution (kept: its values are never ruled
    out), ``qp_backend`` a convex QP backend (``qpsolvers``), ``seconds`` the
    budget.  The model is returned unchanged when nothing is fixed.
    """
    start = time.perf_counter()
    binaries = np.flatnonzero(model.binary)
    report = ProbeReport(binaries=int(binaries.size))
    if binaries.size == 0:
        return model, report
    limit = cap * (1.0 + CAP_SLACK) + CAP_SLACK
    limit += PROBE_MARGIN * max(abs(limit), 1.0)
    relaxation = _Relaxation(model, qp_backend, start + seconds)
    lb, ub = relaxation.model.lb.copy(), relaxation.model.ub.copy()
    root = relaxation.solve(lb.copy(), ub.copy())
    report.root_bound = root.objective if root.status is Status.OPTIMAL else None
    if root.status is not Status.OPTIMAL or root.x is None or _rules_out(root, limit):
        report.stopped = f"relaxation ended {root.status.value}" if root.status is not Status.OPTIMAL else (
            "the relaxation's optimum is above the cap: no solution under it")
        report.infeasible = _rules_out(root, limit)
        report.seconds = time.perf_counter() - start
        return model, report
    x = np.asarray(root.x, float)
    for _ in range(passes):
        report.passes += 1
        fixed_before = report.fixed
        for j in binaries:
            if lb[j] == ub[j]:
                continue
            if time.perf_counter() > start + seconds:
                report.stopped = "time budget"
                break
            for value in (0.0, 1.0):
                if abs(x[j] - value) <= 1e-9:
                    continue  # the relaxation's optimum already has it: not ruled out
                trial_lb, trial_ub = lb.copy(), ub.copy()
                trial_lb[j] = trial_ub[j] = value
                if _rules_out(relaxation.solve(trial_lb, trial_ub), limit):
                    lb[j] = ub[j] = 1.0 - value
                    report.fixed += 1
                    if abs(x[j] - (1.0 - value)) > 1e-9:
                        again = relaxation.solve(lb.copy(), ub.copy())
                        if again.status is not Status.OPTIMAL or again.x is None:
                            report.infeasible = again.status is Status.INFEASIBLE
                            report.stopped = f"relaxation ended {again.status.value}"
                            return _finish(model, lb, ub, binaries, report, relaxation, start)
                        x = np.asarray(again.x, float)
                        report.root_bound = again.objective
                    break
        if report.stopped != "done" or report.fixed == fixed_before:
            break
    return _finish(model, lb, ub, binaries, report, relaxation, start)


def _finish(
    model: MIQPModel, lb: np.ndarray, ub: np.ndarray, binaries: np.ndarray, report: ProbeReport,
    relaxation: _Relaxation, start: float,
) -> tuple[MIQPModel, ProbeReport]:
    """The model with the fixed binaries' bounds, and the report completed."""
    report.qps = relaxation.solves
    report.seconds = time.perf_counter() - start
    if report.fixed == 0 or report.infeasible:
        return model, report
    values = np.full(model.n_variables, np.nan)
    fixed = binaries[lb[binaries] == ub[binaries]]
    values[fixed] = lb[fixed]
    return model.fixed(values, fixed, name=f"{model.name}-probed"), report
