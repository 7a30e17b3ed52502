"""SCIP constraint handler for a model's lazy rows (used by the SCIP backend).

The backend leaves the rows marked lazy (``model.row_lazy``; plain rows
only, lazy indicator rows go up front) out of the SCIP model and installs
:class:`LazyRowHandler`, a ``pyscipopt.Conshdlr`` without constraints of its
own (``needscons=False``) that holds them as one sparse matrix:

- ``conscheck``: a solution is feasible only if every lazy row not yet added
  holds (relative tolerance :data:`FEASIBILITY_TOLERANCE`, as SCIP's linear
  rows).  SCIP checks every candidate through it, its heuristics' too, so
  every incumbent satisfies every row of the model.
- ``consenfolp``: the priority is below the integrality handler's (0) and
  the nonlinear one's (50), so it sees integral LP solutions whose objective
  epigraphs hold.  The violated lazy rows are added to SCIP as global linear
  constraints and the LP is solved again (``CONSADDED``), in the same branch
  and bound.  First the handler tries a *repair*: set the binaries (of zero
  objective, in no indicator row) that relax the violated rows to the value
  that relaxes them.  If the repaired point satisfies every row, the LP
  solution's continuous part was already feasible (for a separation
  encoding: no collision, only side binaries left unset): the point goes to
  SCIP (``trySol``) and, having the node's LP objective, closes the node
  (``CUTOFF``).  If not, only the violated rows tied to the failure are
  added (the rows of pairs that really collide).
- ``conssepalp`` (off by default, :data:`SEPARATION_FREQUENCY`): the same at
  fractional LP solutions.  Every node (1) added more rows and was slower on
  the small scenes; at the root only (0) it halved the nodes on Fig. 2 but
  was slower on two of three small scenes (measured on shared cores).
- ``consenfops`` / ``consenforelax``: the violated rows are added.
- ``conslock``: every variable of a lazy row is locked in the direction its
  coefficient and the row's finite sides require (SCIP calls it once, with
  no constraint, when it transforms the problem), so presolve's dual
  reductions do not fix a variable that only the lazy rows hold in place.

Candidates that a heuristic found and ``conscheck`` refused only for unset
binaries are repaired the same way and handed back to SCIP by a small
primal heuristic (:class:`RepairHeuristic`) at the next node.

Settings it needs (:data:`SAFETY_PARAMETERS`, set by :func:`install`, after
the backend's ``parameters``): strong dual reductions off (they may drop
optimal solutions judged by the visible constraints alone; the locks alone
were enough in the tests, this is the second guard); symmetry handling off
(symmetries of the model without the lazy rows, e.g. the four side binaries
of a pair, are not symmetries of the problem; SCIP 10 already skipped
symmetry detection with this handler included, so this is a guard too); the
components presolver off (it would solve parts linked only through lazy
rows on their own).  Restarts stay on: the added rows are global
constraints of the transformed problem and survive a restart (seen in the
tests), the locks are set once on the transformed problem, and a pending
repaired candidate is dropped when a new run starts.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, TypeVar

import numpy as np
import pyscipopt
import scipy.sparse as sp
from pyscipopt import SCIP_HEURTIMING, SCIP_RESULT, SCIP_STAGE
from pyscipopt.scip import Expr, ExprCons, Term

from modcore.model import MIQPModel

FEASIBILITY_TOLERANCE = 1e-6
"""Relative violation above which a lazy row counts as violated (SCIP's default feasibility tolerance)."""
INTEGRALITY_TOLERANCE = 1e-6
"""A binary within this of the value that relaxes a row is not set again by the repair."""

T = TypeVar("T")

HANDLER_NAME = "modcore_lazy"
HEURISTIC_NAME = "modcore_lazy_repair"
CHECK_PRIORITY = -7_000_000
"""Below every built-in handler (nonlinear -4000010, indicator -6000000): SCIP stops checking a candidate
at the first handler that refuses it, so the Python check sees only candidates feasible for everything
else, and a candidate it refuses for unset binaries alone is feasible once they are repaired."""
ENFORCE_PRIORITY = -10
"""Below integrality (0) and the nonlinear handler (50), above the linear one (-1e6)."""
SEPARATION_FREQUENCY = -1
"""``-1``: rows are added at integral LP solutions only; ``k >= 0``: also separate fractional LP
solutions every ``k`` levels of depth (``0``: at the root only).  SCIP parameter
``constraints/modcore_lazy/sepafreq``."""

SAFETY_PARAMETERS: dict[str, Any] = {
    "misc/usesymmetry": 0,
    "misc/allowstrongdualreds": False,
    "constraints/components/maxprerounds": 0,
    "constraints/components/propfreq": -1,
}
"""SCIP settings a model with rows SCIP cannot see needs (see the module docstring)."""


def lazy_row_mask(model: MIQPModel) -> np.ndarray:
    """Rows the handler takes: lazy and plain (lazy indicator rows are left to the backend)."""
    return model.row_lazy & (model.row_indicator < 0)


@dataclass
class LazyStatistics:
    """What the handler did in one solve."""

    lazy_rows: int
    rows_added: int = 0
    rounds: int = 0
    separation_rounds: int = 0
    checks: int = 0
    checks_rejected: int = 0
    repairs_tried: int = 0
    repairs_stored: int = 0
    cutoffs: int = 0
    candidates_repaired: int = 0
    candidates_stored: int = 0
    candidates_unread: int = 0
    """Refused candidates SCIP would not give the values of (e.g. solutions of the original space)."""
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """Plain numbers for ``BackendResult.details``."""
        out: dict[str, Any] = dict(self.__dict__)
        out["handler_seconds"] = round(out.pop("seconds"), 4)
        return out


@dataclass
class _Candidate:
    """A refused heuristic solution, repaired, waiting for :class:`RepairHeuristic`."""

    objective: float
    run: int
    variables: list[Any]  # active transformed variables
    values: np.ndarray
    flips: list[tuple[int, float]]  # (handler column, new value)


class LazyRowHandler(pyscipopt.Conshdlr):
    """Holds the lazy rows of a model and adds the violated ones to SCIP on demand.

    Parameters
    ----------
    model
        The neutral model; its rows ``rows`` are the lazy ones.
    variables
        The SCIP (original) variable of every model variable, by index.
    rows
        Indices of the lazy rows, left out of the SCIP model.
    """

    def __init__(self, model: MIQPModel, variables: list[Any], rows: np.ndarray) -> None:
        super().__init__()
        a = model.A.tocsr()
        self.row_index = np.asarray(rows, dtype=np.int64)
        lazy = a[self.row_index]
        binary, plain = model.binary, model.row_indicator < 0
        # Eager plain rows that share a binary with the lazy rows: the repair must keep them.
        lazy_binaries = np.unique(lazy.indices)
        lazy_binaries = lazy_binaries[binary[lazy_binaries]]
        eager = plain.copy()
        eager[self.row_index] = False
        if lazy_binaries.size:
            eager &= np.asarray(a[:, lazy_binaries].getnnz(axis=1) > 0).reshape(-1)
        else:
            eager[:] = False
        linked_rows = np.flatnonzero(eager)
        linked = a[linked_rows]
        self.columns = np.unique(np.concatenate([lazy.indices, linked.indices])).astype(np.int64)
        local = np.full(model.n_variables, -1, dtype=np.int64)
        local[self.columns] = np.arange(self.columns.size)
        self.lazy = _on_columns(lazy, local, self.columns.size)
        self.lower, self.upper = model.row_lower[self.row_index], model.row_upper[self.row_index]
        self.linked = _on_columns(linked, local, self.columns.size)
        self.linked_lower, self.linked_upper = model.row_lower[linked_rows], model.row_upper[linked_rows]
        self.variables = [variables[j] for j in self.columns]
        # The repair may set a binary only if nothing else sees it: no objective term, no indicator row.
        p = model.P.tocsc()
        seen = (model.q != 0) | (np.diff(p.indptr) > 0)
        indicator_rows = np.flatnonzero(~plain)
        if indicator_rows.size:
            seen[a[indicator_rows].indices] = True
            seen[model.row_indicator[indicator_rows]] = True
        self.settable = binary[self.columns] & ~seen[self.columns]
        self.added = np.zeros(self.row_index.size, bool)
        self.stats = LazyStatistics(lazy_rows=int(self.row_index.size))
        self.pending: _Candidate | None = None

    # ---- evaluation --------------------------------------------------------------------
    def _values(self, solution: Any) -> np.ndarray:
        """Values of the handler's columns in ``solution`` (None: the current LP solution)."""
        get = self.model.getSolVal
        return np.fromiter((get(solution, v) for v in self.variables), float, len(self.variables))

    @staticmethod
    def _violated(activity: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        scale = np.maximum(1.0, np.abs(activity))
        with np.errstate(invalid="ignore"):
            below = (lower - activity) > FEASIBILITY_TOLERANCE * np.maximum(scale, np.abs(lower))
            above = (activity - upper) > FEASIBILITY_TOLERANCE * np.maximum(scale, np.abs(upper))
        return below | above

    def violated_rows(self, values: np.ndarray) -> np.ndarray:
        """Positions (in the handler's list) of the lazy rows not yet added that ``values`` violate."""
        bad = self._violated(self.lazy @ values, self.lower, self.upper) & ~self.added
        return np.flatnonzero(bad)

    def repair(self, values: np.ndarray, violated: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
        """Set binaries to relax ``violated``: the repaired values if every row then holds, and the rows to add.

        The rows to add are those of ``violated`` that stay violated or
        share a set binary with a row the repair breaks (for a separation
        encoding: the rows of a pair whose every side is violated, so that
        relaxing them all breaks its at-least-one-side row); all of
        ``violated`` if that leaves none.
        """
        activity = self.lazy @ values
        sub = self.lazy[violated]
        rows_of, cols, coef = np.repeat(np.arange(violated.size), np.diff(sub.indptr)), sub.indices, sub.data
        need_up = activity[violated] < self.lower[violated]
        target = ((coef > 0) == need_up[rows_of]).astype(float)  # the value of the binary that relaxes the row
        helps = self.settable[cols] & (np.abs(values[cols] - target) > INTEGRALITY_TOLERANCE)
        if helps.any():
            where = np.flatnonzero(helps)
            helps[where[~self._can_take(cols[where], target[where])]] = False
        changed, first = np.unique(cols[helps], return_index=True)
        repaired = values.copy()
        repaired[changed] = target[helps][first]
        lazy_bad = self._violated(self.lazy @ repaired, self.lower, self.upper)
        linked_bad = self._violated(self.linked @ repaired, self.linked_lower, self.linked_upper)
        if not lazy_bad.any() and not linked_bad.any():
            return repaired, violated
        broken = np.union1d(self.lazy[np.flatnonzero(lazy_bad)].indices, self.linked[np.flatnonzero(linked_bad)].indices)
        culprits = np.intersect1d(changed, broken)
        tied = np.zeros(violated.size, bool)
        if culprits.size:
            tied = np.asarray(sub[:, culprits].getnnz(axis=1) > 0).reshape(-1)
        chosen = violated[tied | lazy_bad[violated]]
        return None, (chosen if chosen.size else violated)

    def _can_take(self, columns: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Which of ``columns`` SCIP lets a solution set to ``targets`` (global bounds, not multi-aggregated)."""
        scip = self.model
        if scip is None or scip.getStage() != SCIP_STAGE.SOLVING:
            return np.ones(columns.size, bool)
        ok = np.ones(columns.size, bool)
        for n, (k, value) in enumerate(zip(columns, targets)):
            var = scip.getTransformedVar(self.variables[k])
            ok[n] = (var.getStatus() != "MULTAGGR" and var.getLbGlobal() <= value + INTEGRALITY_TOLERANCE
                     and value - INTEGRALITY_TOLERANCE <= var.getUbGlobal())
        return ok

    # ---- acting on SCIP ------------------------------------------------------------------
    def add_rows(self, positions: np.ndarray) -> None:
        """Add lazy rows (positions in the handler's list) to SCIP as global linear constraints."""
        scip = self.model
        for k in positions:
            begin, end = self.lazy.indptr[k], self.lazy.indptr[k + 1]
            terms = {Term(self.variables[c]): float(v)
                     for c, v in zip(self.lazy.indices[begin:end], self.lazy.data[begin:end])}
            low, high = self.lower[k], self.upper[k]
            cons = ExprCons(Expr(terms), lhs=float(low) if np.isfinite(low) else None,
                            rhs=float(high) if np.isfinite(high) else None)
            scip.addCons(cons, name=f"lazy_r{int(self.row_index[k])}", local=False, removable=False)
        self.added[positions] = True
        self.stats.rows_added += int(len(positions))
        self.stats.rounds += 1

    def _try_repaired_lp_solution(self, repaired: np.ndarray, values: np.ndarray) -> bool:
        """Give SCIP the LP solution with its binaries repaired; True when the node can be closed."""
        scip = self.model
        self.stats.repairs_tried += 1
        sol = scip.createSol(initlp=True)
        try:
            for k in np.flatnonzero(repaired != values):
                scip.setSolVal(sol, self.variables[k], float(repaired[k]))
        except Exception:  # noqa: BLE001 -- a fixed or multi-aggregated binary: leave it to the rows
            scip.freeSol(sol)
            return False
        objective = scip.getSolObjVal(sol, original=False)
        stored = scip.trySol(sol, printreason=False, free=True)
        self.stats.repairs_stored += int(stored)
        lp_objective = scip.getLPObjVal()
        slack = 1e-9 * max(1.0, abs(lp_objective))
        # The node's LP objective is attained by a feasible point (or an incumbent at least as good
        # exists): nothing below this node can be better.
        return (stored and objective <= lp_objective + slack) or scip.getUpperbound() <= lp_objective + slack

    def _enforce(self, solution: Any, repair: bool) -> dict[str, Any]:
        values = self._values(solution)
        violated = self.violated_rows(values)
        if violated.size == 0:
            return {"result": SCIP_RESULT.FEASIBLE}
        to_add = violated
        if repair:
            repaired, to_add = self.repair(values, violated)
            if repaired is not None:
                if self._try_repaired_lp_solution(repaired, values):
                    self.stats.cutoffs += 1
                    return {"result": SCIP_RESULT.CUTOFF}
                to_add = violated
        self.add_rows(to_add)
        return {"result": SCIP_RESULT.CONSADDED}

    def _keep_candidate(self, solution: Any, values: np.ndarray, violated: np.ndarray) -> None:
        """Remember a refused candidate whose repair is feasible and better than the incumbent.

        Only SCIP's reads of the candidate are guarded: SCIP refuses them for
        some solutions (one of the original space, with no transformed
        values), and such a candidate is skipped and counted
        (``candidates_unread``).  The repair itself is not guarded: a bug in
        it surfaces (as a failed solve) instead of silently losing repairs.
        """
        scip = self.model
        if scip.getStage() != SCIP_STAGE.SOLVING:
            return
        objective = _read_from_scip(lambda: scip.getSolObjVal(solution, original=False))
        if objective is None:
            self.stats.candidates_unread += 1
            return
        if objective >= scip.getUpperbound() or (self.pending is not None and objective >= self.pending.objective):
            return
        repaired, _ = self.repair(values, violated)
        if repaired is None:
            return
        active = scip.getVars(transformed=True)
        active_values = _read_from_scip(
            lambda: np.fromiter((scip.getSolVal(solution, v) for v in active), float, len(active)))
        if active_values is None:
            self.stats.candidates_unread += 1
            return
        self.pending = _Candidate(
            objective,
            scip.getNRuns(),
            active,
            active_values,
            [(int(k), float(repaired[k])) for k in np.flatnonzero(repaired != values)],
        )
        self.stats.candidates_repaired += 1

    def submit_pending(self, heuristic: Any) -> bool:
        """Hand the pending repaired candidate to SCIP (from :class:`RepairHeuristic`); True if stored."""
        candidate, self.pending = self.pending, None
        scip = self.model
        if candidate is None or candidate.run != scip.getNRuns() or candidate.objective >= scip.getUpperbound():
            return False
        sol = scip.createSol(heuristic)
        try:
            for var, value in zip(candidate.variables, candidate.values):
                scip.setSolVal(sol, var, float(value))
            for k, value in candidate.flips:
                scip.setSolVal(sol, self.variables[k], value)
        except Exception:  # noqa: BLE001 -- a variable changed status since: drop the candidate
            scip.freeSol(sol)
            return False
        stored = bool(scip.trySol(sol, printreason=False, free=True))
        self.stats.candidates_stored += int(stored)
        return stored

    # ---- SCIP callbacks ----------------------------------------------------------------------
    def conscheck(self, constraints, solution, checkintegrality, checklprows, printreason, completely):  # type: ignore[no-untyped-def]
        start = time.perf_counter()
        self.stats.checks += 1
        values = self._values(solution)
        violated = self.violated_rows(values)
        result = SCIP_RESULT.FEASIBLE
        if violated.size:
            self.stats.checks_rejected += 1
            result = SCIP_RESULT.INFEASIBLE
            self._keep_candidate(solution, values, violated)
        self.stats.seconds += time.perf_counter() - start
        return {"result": result}

    def conssepalp(self, constraints, nusefulconss):  # type: ignore[no-untyped-def]
        start = time.perf_counter()
        result = SCIP_RESULT.DIDNOTFIND
        values = self._values(None)
        violated = self.violated_rows(values)
        if violated.size:
            repaired, to_add = self.repair(values, violated)
            if repaired is None:
                self.add_rows(to_add)
                self.stats.separation_rounds += 1
                result = SCIP_RESULT.CONSADDED
        self.stats.seconds += time.perf_counter() - start
        return {"result": result}

    def consenfolp(self, constraints, nusefulconss, solinfeasible):  # type: ignore[no-untyped-def]
        return self._timed(self._enforce, None, True)

    def consenfops(self, constraints, nusefulconss, solinfeasible, objinfeasible):  # type: ignore[no-untyped-def]
        return self._timed(self._enforce, None, False)

    def consenforelax(self, solution, constraints, nusefulconss, solinfeasible):  # type: ignore[no-untyped-def]
        return self._timed(self._enforce, solution, False)

    def conslock(self, constraint, locktype, nlockspos, nlocksneg):  # type: ignore[no-untyped-def]
        if constraint is not None:  # the handler has no constraints of its own
            return
        down, up = self._lock_counts()
        scip = self.model
        for k in np.flatnonzero((down > 0) | (up > 0)):
            var = scip.getTransformedVar(self.variables[k])
            scip.addVarLocksType(var, locktype, int(nlockspos * down[k] + nlocksneg * up[k]),
                                 int(nlockspos * up[k] + nlocksneg * down[k]))

    def _lock_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """Per column: lazy rows that a decrease (``down``) / an increase (``up``) of it may violate."""
        t = self.lazy.tocoo()
        finite_low, finite_high = np.isfinite(self.lower[t.row]), np.isfinite(self.upper[t.row])
        positive = t.data > 0
        down_rows = (positive & finite_low) | (~positive & finite_high)
        up_rows = (positive & finite_high) | (~positive & finite_low)
        n = self.columns.size
        return np.bincount(t.col[down_rows], minlength=n), np.bincount(t.col[up_rows], minlength=n)

    def _timed(self, method: Any, *args: Any) -> Any:
        start = time.perf_counter()
        try:
            return method(*args)
        finally:
            self.stats.seconds += time.perf_counter() - start


class RepairHeuristic(pyscipopt.Heur):
    """Hands SCIP the heuristic candidates the handler refused for unset binaries only, repaired."""

    def __init__(self, handler: LazyRowHandler) -> None:
        super().__init__()
        self.handler = handler

    def heurexec(self, heurtiming, nodeinfeasible):  # type: ignore[no-untyped-def]
        if self.handler.pending is None:
            return {"result": SCIP_RESULT.DIDNOTRUN}
        found = self.handler._timed(self.handler.submit_pending, self)
        return {"result": SCIP_RESULT.FOUNDSOL if found else SCIP_RESULT.DIDNOTFIND}


def _read_from_scip(read: Callable[[], T]) -> T | None:
    """``read()``, or None when SCIP refuses it for this solution.

    pyscipopt reports SCIP's refusals as plain ``Exception`` (a SCIP return
    code) or ``Warning`` (a stage check), so nothing narrower can be caught;
    ``read`` must hold SCIP calls only, never modcore's own code.
    """
    try:
        return read()
    except Exception:  # noqa: BLE001 -- see the docstring: only SCIP's calls are inside
        return None


def _on_columns(matrix: sp.csr_matrix, local: np.ndarray, n: int) -> sp.csr_matrix:
    """``matrix`` with its columns renumbered by ``local`` (every column it uses must be mapped)."""
    return sp.csr_matrix((matrix.data, local[matrix.indices], matrix.indptr), shape=(matrix.shape[0], n))


def install(scip: Any, model: MIQPModel, variables: list[Any], rows: np.ndarray) -> LazyRowHandler:
    """Include a :class:`LazyRowHandler` for ``rows`` (and its repair heuristic) in ``scip``; set what it needs."""
    handler = LazyRowHandler(model, variables, rows)
    scip.includeConshdlr(
        handler, HANDLER_NAME, "modcore lazy rows, added where the solution violates them",
        sepapriority=0, enfopriority=ENFORCE_PRIORITY, chckpriority=CHECK_PRIORITY,
        sepafreq=SEPARATION_FREQUENCY, propfreq=-1, eagerfreq=-1, maxprerounds=0, needscons=False,
    )
    scip.includeHeur(
        RepairHeuristic(handler), HEURISTIC_NAME, "repaired binaries of refused candidates", "L",
        priority=1_000_000, freq=1, freqofs=0, maxdepth=-1,
        timingmask=SCIP_HEURTIMING.BEFORENODE | SCIP_HEURTIMING.AFTERLPNODE | SCIP_HEURTIMING.AFTERPSEUDONODE,
    )
    for key, value in SAFETY_PARAMETERS.items():
        scip.setParam(key, value)
    return handler
