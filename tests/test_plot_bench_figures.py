"""Bench figures readable at the paper's size: plain-number log ticks, one legend, m shown by marker, no overlaps,
and an exact run stopped by its time limit drawn as such."""

from __future__ import annotations

import itertools
import zlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from modcore.bench.figures import PAGE_WIDTH, grid_figure, time_limited, tradeoff_figure, write_figures  # noqa: E402
from modcore.scenegen import scene_to_toml  # noqa: E402
from test_plot_figures import pushed_case  # noqa: E402


def run_row(domain: str, m: int, cpu: float, objective: float, status: str = "feasible", **extra) -> dict:
    row = {"id": hash((domain, m)) % 10_000, "domain": domain, "m": m, "robot_model": "single_integrator",
           "status": status, "objective": objective, "J_r": objective / 2, "J_o": objective / 4, "mip_gap": None,
           "best_bound": None, "cpu_seconds": cpu, "scene": domain, "backend": "scip", "encoding": "bigm",
           "slicing": "uniform", "alpha_o": None, "scene_hash": domain}
    row.update(extra)
    return row


def tradeoff_rows() -> list[dict]:
    """Domain "square": m = 1 stopped at 90 s with gap 0.5 (its own best: epsilon 0 against the best known J*),
    m = 2..3 worse; domain "tables": m = 1 optimal, m = 2 2 % worse."""
    return [run_row("square", 1, 90.0, 10.0, mip_gap=0.5, best_bound=5.0),
            run_row("square", 2, 4.0, 12.0), run_row("square", 3, 1.5, 15.0),
            run_row("tables", 1, 30.0, 20.0, status="optimal", mip_gap=0.0, best_bound=20.0),
            run_row("tables", 2, 3.0, 20.4)]


def rendered_texts(figure) -> list[str]:  # type: ignore[no-untyped-def]
    figure.canvas.draw()
    return [label.get_text() for ax in figure.axes for label in ax.get_xticklabels() + ax.get_yticklabels()]


def test_the_tradeoff_ticks_are_plain_numbers_and_points_carry_no_text():
    figure = tradeoff_figure(write_rows(tradeoff_rows()))
    try:
        ax = figure.axes[0]
        assert ax.get_xscale() == "log"
        labels = [t for t in rendered_texts(figure) if t]
        assert labels and not any("$" in t or "^" in t or "times" in t for t in labels)
        assert {"2", "5", "10", "20", "50"} <= set(labels)
        assert all(text.get_text() == "" for text in ax.texts)  # m is a marker shape: no labels to overlap
    finally:
        plt.close(figure)


def write_rows(rows: list[dict]) -> list[dict]:
    from modcore.bench.report import with_epsilon

    return with_epsilon(rows)


def test_a_time_limited_exact_run_is_drawn_hollow_with_its_bound_range_and_named_in_the_legend():
    rows = write_rows(tradeoff_rows())
    limited = [r for r in rows if time_limited(r)]
    assert [(r["domain"], r["epsilon"], r["epsilon_max"]) for r in limited] == [("square", 0.0, 1.0)]
    figure = tradeoff_figure(rows)
    try:
        ax = figure.axes[0]
        hollow = [line for line in ax.lines if line.get_markerfacecolor() == "white"]
        # not at epsilon 0 (its own objective is the best known J*): at (J - bound) / bound = (10 - 5) / 5
        assert len(hollow) == 1 and list(hollow[0].get_xdata()) == [90.0] and list(hollow[0].get_ydata()) == [1.0]
        bars = [line for line in ax.lines if line.get_linestyle() == ":" and list(line.get_xdata()) == [90.0, 90.0]]
        assert len(bars) == 1 and list(bars[0].get_ydata()) == pytest.approx([0.0, 1.0])  # down to eps vs J*
        (legend,) = figure.legends
        texts = [t.get_text() for t in legend.get_texts()]
        assert "square SI" in texts and "tables SI" in texts
        assert "m = 1 (exact)" in texts and "m = 2" in texts and "m = 3" in texts
        assert any(t.startswith("m = 1 stopped by its time limit") and "not an optimum" in t for t in texts)
        assert figure.get_size_inches()[0] == pytest.approx(PAGE_WIDTH)
    finally:
        plt.close(figure)
    rows = [r for r in write_rows(tradeoff_rows()) if r["domain"] == "tables"]
    figure = tradeoff_figure(rows)
    try:
        assert not any("time limit" in t.get_text() for t in figure.legends[0].get_texts())  # only when there is one
    finally:
        plt.close(figure)


def grid_rows() -> list[dict]:
    rows = []
    for domain, m in itertools.product(("left", "right"), (1, 2)):
        scene, result = pushed_case()
        result.slicing = {"strategy": "uniform", "m": m, "lengths": [4, 4] if m == 2 else [8]}
        rows.append(run_row(domain, m, 10.0 * m, result.objective + m, mip_gap=0.3 if m == 1 else None,
                            scene_toml=scene_to_toml(scene), result=zlib.compress(result.to_json().encode())))
    return write_rows(rows)


def test_the_grid_has_one_shared_legend_headers_and_no_overlapping_labels():
    figure = grid_figure(grid_rows(), "single_integrator")
    try:
        panels = [ax for ax in figure.axes if ax.get_title()]
        assert len(panels) == 4 and all(ax.get_legend() is None for ax in panels)
        (legend,) = figure.legends
        texts = [t.get_text() for t in legend.get_texts()]
        for expected in ("robot path", "start", "goal", "obstacle at start", "fixed obstacle", "robot bounds box",
                         "slice boundary (a window starts)", "orange frame: m = 1 stopped by its time limit"):
            assert expected in texts
        assert figure.get_size_inches()[0] == pytest.approx(PAGE_WIDTH)
        assert all("time limit" in ax.get_title() for ax in panels[:2])  # the m = 1 row says it was stopped
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        labels = [ax.title for ax in panels] + [t for ax in panels for t in ax.texts if t.get_text() in ("left", "right")]
        labels += [ax.yaxis.label for ax in panels if ax.get_ylabel()] + [legend]
        assert len(labels) >= 4 + 2 + 2 + 1
        boxes = [label.get_window_extent(renderer) for label in labels]
        for (i, a), (j, b) in itertools.combinations(enumerate(boxes), 2):
            assert not a.overlaps(b), (labels[i], labels[j])
    finally:
        plt.close(figure)


def test_write_figures_writes_the_grid_and_the_tradeoff(tmp_path):
    written = write_figures(grid_rows(), tmp_path)
    assert sorted(p.name for p in written) == ["grid_single_integrator.png", "tradeoff.png"]
    assert all(p.stat().st_size > 0 for p in written)


def test_a_time_limited_exact_run_with_no_bound_gets_an_arrow_up_not_a_point_at_zero_alone():
    rows = write_rows([run_row("icra", 1, 50.0, 10.0, mip_gap=None, best_bound=None), run_row("icra", 2, 5.0, 11.0)])
    figure = tradeoff_figure(rows)
    try:
        ax = figure.axes[0]
        (arrow,) = [text for text in ax.texts if text.arrow_patch is not None]
        assert arrow.xy == (50.0, ax.get_ylim()[1]) and arrow.xyann == (50.0, 0.0)  # from eps 0 up to the top
    finally:
        plt.close(figure)
