"""Progress events: the reporter's rules, the Planner's relay with the strategies' windows and rounds, SCIP's events
against its own incumbent trace, the terminal line and plain lines of ``modcore solve``, and the bench's table."""

from __future__ import annotations

import io
import math
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import CORRIDOR_SCENE_TOML
from modcore.backend import Backend, BackendResult, Capabilities, SolveOptions, Status
from modcore.cli.progress import PLAIN_PREFIX, ProgressDisplay, choose_mode
from modcore.config import SolveConfig
from modcore.model import MIQPModel
from modcore.planner import Planner
from modcore.plugin import build_registry, hookimpl
from modcore.progress import BACKEND_KINDS, Progress, ProgressReporter, progress_gap
from modcore.scene_io import load_scene
from modcore.testing.checks_backend import _progress_problems

TINY_SCENE = CORRIDOR_SCENE_TOML
"""Two obstacles in a corridor too narrow to pass them (test_bench's scene): SCIP proves it in under a second."""

SCRIPT = [("incumbent", 10.0, 2.0), ("incumbent", 12.0, None), ("bound", None, 4.0), ("incumbent", 8.0, None),
          ("bound", None, 3.0)]
"""What the scripted backend fires: a worse incumbent (12) and a lower bound (3) must not be relayed."""


class ScriptedBackend(Backend):
    """Fires :data:`SCRIPT` through a ProgressReporter and finds nothing (so the answer needs no verifier)."""

    name = "scripted_progress"
    description = "test: fires known progress events"
    capabilities = Capabilities(progress=True)

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        progress = ProgressReporter(options.on_progress, self.name, bound_interval=0.0)
        progress.start()
        for kind, incumbent, bound in SCRIPT:
            if kind == "incumbent":
                progress.incumbent(incumbent, bound)
            else:
                progress.bound(bound)
        return progress.end(BackendResult(Status.NO_SOLUTION, message="scripted"))


def registry_with(backend: type[Backend]):  # type: ignore[no-untyped-def]
    hooks = types.ModuleType("modcore_progress_test_plugin")
    hooks.modcore_register_backends = hookimpl(lambda registry: registry.add_backend(backend))  # type: ignore[attr-defined]
    registry = build_registry(extra_plugins=[("progress_test", hooks)])
    assert not registry.broken, registry.broken
    return registry


@pytest.fixture
def tiny(tmp_path: Path):  # type: ignore[no-untyped-def]
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_SCENE)
    return load_scene(path)


# ---- the reporter -------------------------------------------------------------------------------------------------


def test_the_reporter_relays_only_improvements_and_keeps_a_failing_callback_out() -> None:
    events: list[Progress] = []
    reporter = ProgressReporter(events.append, "x", bound_interval=0.0)
    reporter.start()
    for value in (5.0, 6.0, math.nan, 4.0):
        reporter.incumbent(value)
    reporter.bound(1.0)
    reporter.bound(0.5)  # lower: not news
    reporter.bound(1e20)  # "no bound" as solvers spell it
    reporter.end(BackendResult(Status.FEASIBLE, objective=4.0, best_bound=1.0))
    assert [(e.kind, e.incumbent, e.bound) for e in events] == [
        ("start", None, None), ("incumbent", 5.0, None), ("incumbent", 4.0, None), ("bound", 4.0, 1.0),
        ("end", 4.0, 1.0)]
    assert events[-1].gap == pytest.approx(0.75) and events[-1].message == "ended feasible"
    assert all(b.elapsed >= a.elapsed for a, b in zip(events, events[1:]))

    def broken(event: Progress) -> None:
        raise RuntimeError("display bug")

    failing = ProgressReporter(broken, "x")
    failing.start()  # must not raise inside a solver's callback
    assert isinstance(failing.error, RuntimeError) and not failing.active
    assert progress_gap(None, 1.0) is None and progress_gap(2.0, 1.0) == 0.5


def test_bounds_are_throttled() -> None:
    events: list[Progress] = []
    reporter = ProgressReporter(events.append, "x", bound_interval=3600.0)
    for bound in (1.0, 2.0, 3.0):
        reporter.bound(bound)
    assert [e.bound for e in events] == [1.0]  # the later ones are kept, fired with the next event
    reporter.incumbent(9.0)
    assert events[-1].bound == 3.0


# ---- the planner's relay --------------------------------------------------------------------------------------------


def test_the_planner_relays_a_backends_events_with_its_windows(tiny) -> None:  # type: ignore[no-untyped-def]
    seen: list[Progress] = []
    planner = Planner(SolveConfig(backend="scripted_progress", slices=2), registry_with(ScriptedBackend))
    result = planner.solve(tiny, on_progress=seen.append)
    assert result.status is Status.NO_SOLUTION
    kinds = [e.kind for e in seen]
    assert kinds == ["solve_start", "window_start", "start", "incumbent", "bound", "incumbent", "end", "window_end",
                     "solve_end"]
    assert [(e.incumbent, e.bound) for e in seen if e.kind in ("incumbent", "bound")] == [(10.0, 2.0), (10.0, 4.0),
                                                                                          (8.0, 4.0)]
    inside = [e for e in seen if e.kind in BACKEND_KINDS + ("window_start", "window_end")]
    assert {(e.window, e.n_windows) for e in inside} == {(1, 2)}  # uniform's first window, which found nothing
    assert seen[0].window is None and seen[-1].window is None
    assert all(b.elapsed >= a.elapsed for a, b in zip(seen, seen[1:]))
    assert {e.source for e in seen} == {"planner", "scripted_progress"}
    assert planner.solve(tiny).status is Status.NO_SOLUTION and len(seen) == 9  # on_progress was for one call


def test_a_failing_listener_stops_the_solve_with_its_own_error(tiny) -> None:  # type: ignore[no-untyped-def]
    def broken(event: Progress) -> None:
        if event.kind == "incumbent":
            raise ValueError("display bug")

    planner = Planner(SolveConfig(backend="scripted_progress"), registry_with(ScriptedBackend), on_progress=broken)
    with pytest.raises(ValueError, match="display bug"):
        planner.solve(tiny)


@pytest.mark.parametrize("fallback", [True, False])
def test_a_strategy_reports_its_rounds_and_phases(tiny, fallback: bool) -> None:  # type: ignore[no-untyped-def]
    planner = Planner(SolveConfig(backend="scripted_progress", slicing="capped", slices=2,
                                  slicing_options={"windows_fallback": fallback}),
                      registry_with(type("WarmScripted", (ScriptedBackend,), {
                          "name": "scripted_progress", "capabilities": Capabilities(warm_start=True, progress=True)})))
    seen: list[Progress] = []
    planner.solve(tiny, on_progress=seen.append)
    starts = [e for e in seen if e.kind == "window_start"]
    assert starts[0].message.startswith("incumbent pass: uniform m=2") and starts[0].window == 1
    fell_back = [e for e in starts if e.message.startswith("first plan: steps ")]
    assert bool(fell_back) == fallback  # the pass found nothing: the first plan's short windows are tried next
    if not fallback:
        assert starts[-1].message.startswith("exact solve (no incumbent)")


# ---- the conformance rule -------------------------------------------------------------------------------------------


def _events(*rows: tuple[str, float, float | None, float | None]) -> list[Progress]:
    return [Progress(kind, t, inc, bound, progress_gap(inc, bound)) for kind, t, inc, bound in rows]


def test_the_conformance_rule_catches_a_bound_above_its_incumbent_and_a_scaled_objective() -> None:
    outcome = BackendResult(Status.OPTIMAL, objective=2.0, best_bound=2.0)
    good = _events(("start", 0.0, None, None), ("incumbent", 0.1, 3.0, 1.0), ("end", 0.2, 2.0, 2.0))
    assert _progress_problems(good, outcome, 2.0, 1e-4) == []
    swapped = _events(("start", 0.0, None, None), ("incumbent", 0.1, 1.0, 3.0), ("end", 0.2, 2.0, 2.0))
    assert any("above its incumbent" in p for p in _progress_problems(swapped, outcome, 2.0, 1e-4))
    scaled = _events(("start", 0.0, None, None), ("incumbent", 0.1, 800.0, None), ("end", 0.2, 800.0, 2.0))
    assert any("is not the returned 2.0" in p for p in _progress_problems(scaled, outcome, 2.0, 1e-4))
    below = _events(("start", 0.0, None, None), ("incumbent", 0.1, 0.5, None), ("end", 0.2, 2.0, 2.0))
    assert any("below the optimum" in p for p in _progress_problems(below, outcome, 2.0, 1e-4))
    backwards = _events(("start", 0.5, None, None), ("end", 0.2, 2.0, 2.0))
    assert any("went back" in p for p in _progress_problems(backwards, outcome, 2.0, 1e-4))
    assert any("first event" in p for p in _progress_problems(good[1:], outcome, 2.0, 1e-4))
    assert any("not finite" in p for p in _progress_problems(
        _events(("start", 0.0, None, None), ("end", 0.1, math.inf, 2.0)), outcome, 2.0, 1e-4))


# ---- SCIP ------------------------------------------------------------------------------------------------------------


@pytest.mark.solver
def test_scip_fires_the_incumbents_of_its_trace(tiny) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("pyscipopt")
    seen: list[Progress] = []
    result = Planner(SolveConfig(backend="scip", time_limit=20.0)).solve(tiny, on_progress=seen.append)
    assert result.status is Status.OPTIMAL
    backend = [e for e in seen if e.source == "scip"]
    assert backend[0].kind == "start" and backend[-1].kind == "end"
    assert _progress_problems(backend, _outcome_of(result), result.objective, 1e-4) == []
    fired = [e.incumbent for e in backend if e.kind == "incumbent"]
    trace = [value for _, value in result.extra["anytime"]["incumbents"]]
    assert fired, "SCIP found incumbents but fired none"
    for value in trace[:-1]:  # the last point is the model's own objective, also the end event's
        assert min(abs(value - f) for f in fired) <= 1e-9 * max(1.0, abs(value)), (value, fired)
    assert backend[-1].incumbent == pytest.approx(result.extra["backend_objective"], rel=1e-12)
    assert seen[-1].kind == "solve_end" and seen[-1].incumbent == pytest.approx(result.objective, rel=1e-9)


def _outcome_of(result: Any) -> BackendResult:
    return BackendResult(result.status, objective=result.extra["backend_objective"], best_bound=result.best_bound)


# ---- the display ------------------------------------------------------------------------------------------------------


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_mode_follows_the_terminal_quiet_and_verbose() -> None:
    assert choose_mode("auto", _Terminal(), quiet=False, verbose=False) == "line"
    assert choose_mode("auto", io.StringIO(), quiet=False, verbose=False) == "plain"
    assert choose_mode("auto", _Terminal(), quiet=False, verbose=True) == "plain"  # the solver's log is not overwritten
    assert choose_mode("line", io.StringIO(), quiet=True, verbose=False) == "off"
    assert choose_mode("off", _Terminal(), quiet=False, verbose=False) == "off"


def test_the_status_line_is_redrawn_in_place_and_cleared() -> None:
    stream = _Terminal()
    display = ProgressDisplay(stream, "line")
    display(Progress("incumbent", 1.5, 31.25, 30.0, progress_gap(31.25, 30.0), window=2, n_windows=4,
                     message="new incumbent", source="scip"))
    display(Progress("bound", 2.5, 31.25, 31.0, progress_gap(31.25, 31.0), window=2, n_windows=4, source="scip"))
    display.close()
    text = stream.getvalue()
    assert "\n" not in text and text.count("\r") == 3 and text.endswith("\r\x1b[K")
    first = text.split("\r")[1]
    assert first.startswith("modcore 1.5 s  window 2/4  J 31.25  bound 30  gap 4.00 %") and "scip" in first


def test_plain_lines_are_rate_limited_and_every_one_is_marked() -> None:
    stream = io.StringIO()
    display = ProgressDisplay(stream, "plain", interval=3600.0)
    for value in (9.0, 8.0, 7.0):
        display(Progress("incumbent", 1.0, value, None, None, source="scip"))
    display(Progress("window_end", 2.0, 7.0, 6.5, progress_gap(7.0, 6.5), message="feasible", source="planner"))
    display.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and all(line.startswith(PLAIN_PREFIX) for line in lines)
    assert "J 9" in lines[0] and "window_end" in lines[1] and "J 7" in lines[1]


# ---- the bench's table -------------------------------------------------------------------------------------------------


@pytest.mark.solver
def test_a_bench_run_stores_its_progress_as_one_row_per_time(tmp_path: Path) -> None:
    pytest.importorskip("pyscipopt")
    from modcore.bench.child import run_cell
    from modcore.bench.matrix import Cell
    from modcore.bench.store import Store

    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY_SCENE)
    cell = Cell.from_dict(_cell_dict(scene))
    sent: list[dict[str, Any]] = []
    record = run_cell(cell.to_dict(), sent.append)
    rows = [{k: v for k, v in m.items() if k != "event"} for m in sent if m["event"] == "progress"]
    assert rows and rows[0]["kind"] == "solve_start" and rows[-1]["kind"] == "solve_end"
    with Store(tmp_path / "bench.sqlite") as store:
        run_id = store.add(cell, {**record, "progress": rows})
        stored = store.progress_rows(run_id)
    assert [r["kind"] for r in stored] == [r["kind"] for r in rows]
    assert stored[-1]["incumbent"] == pytest.approx(record["objective"])
    seconds = np.array([r["seconds"] for r in stored])
    assert np.all(np.diff(seconds) >= 0)
    for r in stored:
        if r["incumbent"] is not None and r["bound"] is not None:
            assert r["bound"] <= r["incumbent"] * (1 + 1e-4) + 1e-9


def _cell_dict(scene: Path) -> dict[str, Any]:
    from modcore.bench.matrix import Matrix

    return Matrix(scenes=(str(scene),), slices=(2,), time_limit=20.0).cells()[0].to_dict()


@pytest.mark.solver
def test_capped_reports_its_incumbent_pass_windows_then_its_rounds(tiny) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("pyscipopt")
    seen: list[Progress] = []
    result = Planner(SolveConfig(backend="scip", slicing="capped", slices=2, time_limit=30.0)).solve(
        tiny, on_progress=seen.append)
    assert result.status is Status.OPTIMAL
    starts = [e for e in seen if e.kind == "window_start"]
    assert [(e.window, e.n_windows, e.round) for e in starts[:2]] == [(1, 2, None), (2, 2, None)]
    assert all(e.message.startswith("incumbent pass: uniform m=2") for e in starts[:2])
    rounds = starts[2:]
    assert rounds and [e.round for e in rounds] == list(range(1, len(rounds) + 1))
    assert rounds[0].window is None and rounds[0].message.startswith("exact solve capped at J = ")
    assert seen[-1].kind == "solve_end" and seen[-1].incumbent == pytest.approx(result.objective)


@pytest.mark.solver
def test_quiet_prints_no_progress_and_plain_marks_every_line(tmp_path: Path) -> None:
    pytest.importorskip("pyscipopt")
    import contextlib

    from modcore.cli import main

    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY_SCENE)
    for flags, quiet in ((["--quiet"], True), (["--progress", "plain"], False)):  # off: as quiet (choose_mode)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["solve", str(scene), "--time-limit", "20", *flags])
        assert code == 0, err.getvalue()
        assert (out.getvalue() == "") is quiet
        lines = err.getvalue().splitlines()
        if flags[-1] == "plain":  # at least the window's end, every line marked
            assert lines and all(line.startswith(PLAIN_PREFIX) for line in lines), lines
            assert "window_end" in lines[-1] and "optimal" in lines[-1]
        else:
            assert lines == [], lines
