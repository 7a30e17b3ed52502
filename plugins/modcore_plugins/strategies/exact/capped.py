"""The ``capped`` strategy (exact): an incumbent first, then exact solves capped at its cost.

Registered as ``capped``, its module ``strategies/exact/capped.py``; the old
name ``warmstart`` is an alias (configs, commands and benchmark matrices that
name it keep working).  "Warm start" means only the MIP start an exact solve
is handed (``SolveOptions.warm_start``); this strategy makes one from its
incumbent, and its name says what it adds: the cost cap.

Uniform slicing (``m`` slices, ``--slices`` or the option ``slices``; ``2m``
on half the share again if a window finds nothing) runs first on a share of
the time limit; its joined, verified trajectory is handed
to the full unsliced solve as a MIP start (its encoding variables completed
first, see ``modcore.warm_start``), and its cost cuts the exact model to what
can do at least as well (``modcore.cost_bounds``: smaller boxes, smaller M,
far pairs dropped; option ``cap``).  The exact solve so starts with an
incumbent: stopped at any time it returns a feasible answer at least as good
as the sliced one, with its gap; given the time, it proves the optimum.  When
its incumbent has cut the obstacles' budget ``J - J_free`` enough (option
``recap``), it restarts capped at the new cost, on a smaller model.
Needs a backend that declares warm start.  An exact strategy (``exact =
True``): ``m`` is a tuning knob of the incumbent pass, not a promise of ``m``
windows, and the conformance suite checks that every ``m`` gives ``J*``.
The plugins it uses -- the ``uniform`` strategy, the ``cpsat`` backend, the
``incumbent_encoding`` -- come from the Planner's registry (looked up in
:meth:`~modcore.options.Configurable.plugin_class`; a missing one is refused
when the Planner makes the strategy), never imported from their modules.
"""

from __future__ import annotations

import dataclasses
import time

from modcore.backend import Status, relative_gap
from modcore.cost_bounds import free_path_cost
from modcore.errors import ConfigError, ModcoreError
from modcore.options import Option
from modcore.plugin import hookimpl
from modcore.progress import report_stage
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, WindowSolver


INCUMBENT_SOURCES = ("uniform", "cpsat", "both")
CPSAT_DEFAULT_SECONDS = 30.0
"""CP-SAT's time for an incumbent when the solve has no time limit."""


class CappedExact(SlicingStrategy):
    """An incumbent (uniform slicing or CP-SAT), then exact solves warm-started from it, capped at its cost."""

    name = "capped"
    aliases = ("warmstart",)
    """The old name, still accepted wherever a strategy is named (``--slicing warmstart``)."""
    description = "exact solves capped at an incumbent's cost (uniform slicing or CP-SAT), re-capped as it improves"
    needs_warm_start = True
    exact = True
    """``m`` only sets the incumbent pass; the answer is the optimum for every ``m`` (given the time)."""
    option_spec = {
        "slices": Option(int, 2, low=1, help="slices of the uniform pass when --slices is 1"),
        "warm_share": Option(float, 0.25, above=0, below=1, help="share of the time limit given to the uniform pass"),
        "cap": Option(bool, True, help="cut the exact model to what can beat the sliced answer "
                                        "(modcore.cost_bounds; same optimum)"),
        "recap": Option(float, 0.3, low=0, below=1, help="restart, re-capped, once the incumbent cuts the "
                                                          "obstacles' budget J - J_free by this share (0: never)"),
        "max_rounds": Option(int, 8, low=1, help="at most this many capped exact solves"),
        "incumbent": Option(str, "uniform", choices=INCUMBENT_SOURCES,
                            help="where the first incumbent comes from: uniform, cpsat (the whole scene) or "
                                 "both (the better)"),
        "cpsat_share": Option(float, 0.25, above=0, below=1,
                              help="share of the time limit given to CP-SAT when incumbent is cpsat or both"),
        "probe": Option(bool, False, help="before each capped solve, fix the binaries the capped relaxation "
                                           "rules out (modcore.probing)"),
        "incumbent_encoding": Option(str, "", help="encoding of the uniform pass and of the capped rounds that "
                                                    "improve the incumbent (e.g. bigm-tight, quick to incumbents, "
                                                    "when the configured one is hull, strong bounds); the last "
                                                    "round, with the rest of the time, uses the configured one; "
                                                    "empty: the configured one throughout"),
        "incumbent_share": Option(float, 0.5, above=0, below=1,
                                  help="with incumbent_encoding: share of the time limit for the pass and the "
                                       "improving rounds"),
    }

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        if self.registry is not None:
            self._check_plugins()

    def _check_plugins(self) -> None:
        """Look up now, in the Planner's registry, the plugins the incumbent pass uses (``uniform``, ``cpsat``)."""
        if self.options["incumbent"] in ("uniform", "both"):
            self._uniform()
        if self.options["incumbent"] in ("cpsat", "both"):
            self._needs("backend", "cpsat")
        if self.options["incumbent_encoding"]:
            self._needs("encoding", self.options["incumbent_encoding"])

    def _needs(self, kind: str, name: str) -> type:
        """The class of the ``kind`` plugin ``name`` this strategy uses; ConfigError naming the option when missing."""
        try:
            return self.plugin_class(kind, name)
        except ModcoreError as exc:
            option = "incumbent_encoding" if kind == "encoding" else "incumbent"
            raise ConfigError(f"slicing {self.name!r}: option {option!r} = {self.options[option]!r} needs "
                              f"{kind} {name!r}: {exc}") from None

    def _uniform(self) -> SlicingStrategy:
        """The ``uniform`` strategy of the bound registry, which the incumbent pass runs."""
        return self._needs("slicing", "uniform")(registry=self.registry)  # type: ignore[no-any-return]

    def run(self, scene: Scene, slices: int, solver: WindowSolver) -> Result:
        m = slices if slices > 1 else min(self.options["slices"], scene.horizon - 1)
        start = time.perf_counter()
        warm, record = self._incumbent(scene, m, solver)
        if not warm.has_solution:
            report_stage(solver, round=None, phase="exact solve (no incumbent)")
            exact = solver.solve_window(scene, time_limit=_remaining(solver.time_limit, start))
            rounds: list[dict[str, object]] = []
        elif self.options["incumbent_encoding"]:
            exact, rounds = self._two_phase_rounds(scene, solver, warm, start)
        else:
            exact, rounds = self._capped_rounds(scene, solver, warm, start)
        exact.slicing = {"warm_start": record, "rounds": rounds}
        exact.solve_seconds = time.perf_counter() - start
        return exact

    def _incumbent(self, scene: Scene, m: int, solver: WindowSolver) -> tuple[Result, dict[str, object]]:
        """The first incumbent: uniform slicing, CP-SAT on the whole scene, or the better of both."""
        limit, source = solver.time_limit, self.options["incumbent"]
        if self.options["incumbent_encoding"]:
            solver = _WithEncoding(solver, self.options["incumbent_encoding"])
        start = time.perf_counter()
        record: dict[str, object] = {"source": source}
        warm: Result | None = None
        if source in ("uniform", "both"):
            share = None if limit is None else limit * self.options["warm_share"]
            uniform = self._uniform()
            report_stage(solver, round=None, phase=f"incumbent pass: uniform m={m}")
            warm = uniform.run(scene, m, _WithEncoding(solver, None, time_limit=share))
            used = m
            if not warm.has_solution and 2 * m <= scene.horizon - 1:
                # A window found nothing in its time: shorter windows are easier (half the share again).
                used = 2 * m
                report_stage(solver, phase=f"incumbent pass: uniform m={used}")
                warm = uniform.run(scene, used, _WithEncoding(solver, None, None if share is None else share / 2))
            record.update(slices=used, uniform_status=warm.status.value, uniform_objective=warm.objective,
                          uniform_seconds=round(time.perf_counter() - start, 3))
        if source in ("cpsat", "both"):
            began = time.perf_counter()
            share = limit * self.options["cpsat_share"] if limit is not None else CPSAT_DEFAULT_SECONDS
            hint = warm if warm is not None and warm.has_solution else None
            report_stage(solver, phase="incumbent pass: cpsat")
            cp = solver.solve_window(scene, time_limit=share, warm_start=hint, backend="cpsat")
            record.update(cpsat_status=cp.status.value, cpsat_objective=cp.objective,
                          cpsat_seconds=round(time.perf_counter() - began, 3))
            if cp.has_solution and (warm is None or not warm.has_solution or cp.objective < warm.objective):
                warm = cp
        assert warm is not None
        record.update(status=warm.status.value, objective=warm.objective, seconds=time.perf_counter() - start)
        return warm, record

    def _two_phase_rounds(
        self, scene: Scene, solver: WindowSolver, incumbent: Result, start: float
    ) -> tuple[Result, list[dict[str, object]]]:
        """Capped rounds with ``incumbent_encoding`` up to ``incumbent_share`` of the limit, then the configured one.

        The first phase improves the incumbent where its encoding is quickest
        at it; the last round, capped at the best cost found, proves with the
        configured encoding's stronger bound.  Without a time limit the first
        phase runs its rounds to the end.
        """
        limit = solver.time_limit
        phase_limit = None if limit is None else limit * self.options["incumbent_share"]
        first = _WithEncoding(solver, self.options["incumbent_encoding"], time_limit=phase_limit)
        exact, rounds = self._capped_rounds(scene, first, incumbent, start)
        for entry in rounds:
            entry["encoding"] = self.options["incumbent_encoding"]
        out_of_time = limit is not None and _remaining(limit, start) <= 0.5
        if exact.status is Status.OPTIMAL or out_of_time or not exact.has_solution:
            return exact, rounds
        final, last = self._capped_rounds(scene, solver, exact, start, done=len(rounds))
        return final, rounds + last

    def _capped_rounds(
        self, scene: Scene, solver: WindowSolver, incumbent: Result, start: float, done: int = 0
    ) -> tuple[Result, list[dict[str, object]]]:
        """Exact solves from the incumbent, each capped at its cost; re-capped when it improves enough.

        A round stops early (``stop_at_objective``) once its incumbent has cut
        the obstacles' budget ``J - J_free`` by the share ``recap``: the next
        round's model, capped at that cost, is smaller.  The last round runs
        to the proof or the time limit.  ``done`` rounds came before (their
        number continues in the progress events).
        """
        rounds: list[dict[str, object]] = []
        free = free_path_cost(scene)
        while True:
            cap = incumbent.objective if self.options["cap"] else None
            stop = None
            if cap is not None and self.options["recap"] > 0 and len(rounds) + 1 < self.options["max_rounds"]:
                stop = free + (1.0 - self.options["recap"]) * (cap - free)
            began = time.perf_counter()
            report_stage(solver, round=done + len(rounds) + 1, phase="exact solve" + (
                "" if cap is None else f" capped at J = {cap:.6g}") + ("" if stop is None else f", re-cap at {stop:.6g}"))
            exact = solver.solve_window(
                scene, time_limit=_remaining(solver.time_limit, start), warm_start=incumbent,
                objective_cap=cap, stop_at_objective=stop, **({"probe": True} if self.options["probe"] else {}),
            )
            exact = _no_worse_than(exact, incumbent)
            rounds.append({
                "cap": cap, "stop_at": stop, "status": exact.status.value, "objective": exact.objective,
                "probe": exact.extra.get("probe"),
                "best_bound": exact.best_bound, "binaries": exact.model.get("binaries"),
                "seconds": round(time.perf_counter() - began, 3),
            })
            stopped_early = stop is not None and exact.objective is not None and exact.objective <= stop + 1e-9
            incumbent = exact
            out_of_time = solver.time_limit is not None and _remaining(solver.time_limit, start) <= 0.5
            if exact.status is Status.OPTIMAL or not stopped_early or out_of_time:
                return exact, rounds


class _WithEncoding:
    """A window solver that solves every window with the named encoding (None: as configured),
    optionally under a shorter overall limit."""

    def __init__(self, solver: WindowSolver, encoding: str | None, time_limit: float | None = None) -> None:
        self._solver, self._encoding, self._limit = solver, encoding, time_limit

    @property
    def time_limit(self) -> float | None:
        return self._solver.time_limit if self._limit is None else self._limit

    def solve_window(self, scene: Scene, **kwargs: object) -> Result:
        if self._encoding is not None:
            kwargs = {"encoding": self._encoding, **kwargs}
        return self._solver.solve_window(scene, **kwargs)  # type: ignore[arg-type]

    def __getattr__(self, name: str) -> object:
        return getattr(self._solver, name)


def _remaining(limit: float | None, start: float) -> float | None:
    """Seconds left of ``limit`` since ``start`` (at least 0.1; None without a limit)."""
    return None if limit is None else max(0.1, limit - (time.perf_counter() - start))


def _no_worse_than(exact: Result, warm: Result) -> Result:
    """The exact solve's answer, or the warm one where the backend lost or did not keep the start.

    A backend may drop a partial MIP start it cannot complete in time (SCIP
    did on SQUARE-36), or prove an optimum a hair above the start (CP-SAT's
    polished answer, within the gap); the answer is then the start, with the
    exact solve's bound (so its gap stays valid) and, if proven, its status.
    """
    if exact.has_solution and exact.objective is not None and exact.objective <= warm.objective + 1e-9:
        return exact
    # The warm answer is no worse than the exact one: if that one is proven optimal, so is the warm one.
    status = Status.OPTIMAL if exact.status is Status.OPTIMAL else Status.FEASIBLE
    kept = dataclasses.replace(warm, status=status, best_bound=exact.best_bound, model=exact.model)
    kept.mip_gap = relative_gap(warm.objective, exact.best_bound)
    outcome = "ended " + exact.status.value if not exact.has_solution else f"found J = {exact.objective:.6g} only"
    kept.message = f"exact solve {outcome} ({exact.message}); the warm start is kept"
    kept.extra = {**warm.extra, "exact_status": exact.status.value, "exact_objective": exact.objective}
    return kept


@hookimpl
def modcore_register_slicings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the warm-started exact strategy."""
    registry.add_slicing(CappedExact)
