"""The plan's figure reads without a caption: every mark in the legend, time as colour, the compare figure's panels."""

from __future__ import annotations

import contextlib
import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from modcore.plot import TIME_COLOURS, draw_result, motion_steps, results_figure, slice_boundaries  # noqa: E402
from modcore.plugin import default_registry  # noqa: E402
from modcore.result import Result  # noqa: E402
from modcore.scene import ObstacleSpec, RobotSpec, Scene  # noqa: E402
from modcore.status import Status  # noqa: E402

HORIZON = 9


def pushed_case(noise: float = 0.004) -> tuple[Scene, Result]:
    """A hand-made sliced plan: P pushed 1 m down in steps 3-4 before the robot passes, N moved ``noise`` m (solver
    noise), F and the small K fixed; the robot's step 7 -> 8 passes through K (a corner cut); slices of 4 + 4."""
    robot = RobotSpec("single_integrator", 0.2, (0.0, 0.0), (8.0, 0.0), 100.0, bounds={"x": (-1.0, 9.0), "y": (-2.0, 2.0)})
    obstacles = (ObstacleSpec("P", (4.0, 0.0), 0.5, 1.0), ObstacleSpec("N", (2.0, 1.5), 0.3, 1.0),
                 ObstacleSpec("F", (6.0, -1.0), 0.5, 0.0), ObstacleSpec("K", (6.5, 0.0), 0.1, 0.0))
    scene = Scene("pushes", HORIZON, 0.5, robot, obstacles)
    robot_xy = np.column_stack([np.arange(HORIZON, dtype=float), np.zeros(HORIZON), np.zeros(HORIZON)])
    states = {o.name: np.tile([o.position[0], o.position[1], 0.0], (HORIZON, 1)) for o in obstacles}
    states["P"][2, 1], states["P"][3:, 1] = -0.5, -1.0
    states["N"][-1, 0] += noise
    result = Result("pushes", Status.FEASIBLE, "hand", "none", {"strategy": "uniform", "m": 2, "lengths": [4, 4]},
                    scene.tau, 1.5, robot=robot_xy, controls=np.diff(robot_xy, axis=0) / scene.tau, obstacles=states,
                    robot_model="single_integrator")
    result.recompute_costs(scene, default_registry().get("dynamics", "single_integrator")())
    return scene, result


def labels_of(ax) -> list[str]:  # type: ignore[no-untyped-def]
    return ax.get_legend_handles_labels()[1]


def test_the_legend_names_every_mark_drawn():
    scene, result = pushed_case()
    figure, ax = plt.subplots()
    draw_result(ax, scene, result)
    labels = labels_of(ax)
    plt.close(figure)
    for expected in ("robot path", "start", "goal", "obstacle at start", "obstacle at end (moved > 1 cm)",
                     "fixed obstacle", "robot bounds box", "robot footprint at each step", "displacement",
                     "obstacle while moving (colour: step)", "robot at step k (colour: step)",
                     "slice boundary (steps 5)", "corner cut"):
        assert expected in labels, expected
    assert len(labels) == len(set(labels))  # each kind once


def test_the_figure_carries_one_legend_with_every_entry_and_a_time_colour_bar():
    scene, result = pushed_case()
    figure = results_figure(scene, [result])
    try:
        (legend,) = figure.legends
        texts = [t.get_text() for t in legend.get_texts()]
        assert texts == labels_of(figure.axes[0])
        bars = [ax for ax in figure.axes if "step k" in ax.get_ylabel()]
        assert len(bars) == 1 and "tau = 0.5 s" in bars[0].get_ylabel()
        assert bars[0].get_ylim() == pytest.approx((1, HORIZON))
    finally:
        plt.close(figure)


def test_noise_below_the_threshold_is_not_drawn_as_a_push():
    scene, result = pushed_case(noise=0.004)
    cyan = to_rgba("cyan", 0.6)

    def ends(threshold: float) -> int:
        figure, ax = plt.subplots()
        draw_result(ax, scene, result, moved_threshold=threshold)
        count = sum(1 for patch in ax.patches if patch.get_facecolor() == pytest.approx(cyan))
        plt.close(figure)
        return count

    assert ends(0.01) == 1          # P only: N's 4 mm is noise at the default 1 cm
    assert ends(0.001) == 2         # P and N at 1 mm
    assert ends(2.0) == 0           # nothing moved 2 m


def test_snapshots_show_when_an_obstacle_moved_in_the_colour_of_its_step():
    scene, result = pushed_case()
    assert motion_steps(result.obstacles["P"], 0.01) == (3, 4)
    assert motion_steps(result.obstacles["N"], 0.01) is None
    figure, ax = plt.subplots()
    draw_result(ax, scene, result)
    handles, labels = ax.get_legend_handles_labels()
    snapshot = handles[labels.index("obstacle while moving (colour: step)")]
    colours = colormaps[TIME_COLOURS]
    assert snapshot.get_edgecolor()[:3] == pytest.approx(colours(2 / (HORIZON - 1))[:3])  # P half-way at step 3
    ys = snapshot.get_xy()[:, 1]
    assert (ys.min() + ys.max()) / 2 == pytest.approx(-0.5)  # drawn where P stands at step 3
    assert any(text.get_text() == "P\nsteps 3-4" for text in ax.texts)
    dots = [c for c in ax.collections if c.get_label() == "robot at step k (colour: step)"]
    assert len(dots) == 1 and dots[0].get_facecolors()[0][:3] == pytest.approx(colours(0.0)[:3])
    assert dots[0].get_facecolors()[-1][:3] == pytest.approx(colours(1.0)[:3])
    plt.close(figure)


def test_slice_boundaries_are_where_each_window_starts():
    _, result = pushed_case()
    assert slice_boundaries(result) == [4]
    result.slicing = {"strategy": "uniform", "m": 3, "lengths": [3, 3, 2]}
    assert slice_boundaries(result) == [3, 6]
    result.slicing = {"strategy": "uniform", "m": 1}
    assert slice_boundaries(result) == []


def test_the_compare_figure_has_two_panels_on_shared_axes():
    scene, sliced = pushed_case()
    _, exact = pushed_case()
    exact.slicing = {"strategy": "uniform", "m": 1}
    figure = results_figure(scene, [exact, sliced], ["exact", "sliced"])
    try:
        panels = [ax for ax in figure.axes if ax.get_title()]
        assert [ax.get_title() for ax in panels] == ["exact", "sliced"]
        assert panels[0].get_shared_x_axes().joined(panels[0], panels[1])
        assert panels[0].get_shared_y_axes().joined(panels[0], panels[1])
        assert len(figure.legends) == 1
        width, height = figure.get_size_inches()
        assert width > height  # two panels side by side
    finally:
        plt.close(figure)


@pytest.mark.solver
def test_solve_compare_exact_draws_exact_beside_sliced_and_states_every_time(tmp_path, monkeypatch):
    """A tiny scene solved sliced and exact through the CLI: the figure gets both plans, the summary both times."""
    import modcore.plot
    from conftest import go_around_scene
    from modcore.scenegen import scene_to_toml
    from modcore.cli import main

    drawn = []
    real = modcore.plot.plot_results
    monkeypatch.setattr(modcore.plot, "plot_results", lambda scene, results, path, titles=None, threshold=0.01:
                        (drawn.append((list(results), titles)), real(scene, results, path, titles, threshold)))
    scene = tmp_path / "scene.toml"
    scene.write_text(scene_to_toml(go_around_scene()), encoding="utf-8")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["solve", str(scene), "--slices", "2", "--compare-exact", "--time-limit", "20",
                     "--plot", str(tmp_path / "compare.png")])
    text = out.getvalue()
    assert code == 0, text
    (results, titles), = drawn
    assert [r.slicing["m"] for r in results] == [1, 2]
    assert titles[0].startswith("go_around exact (m = 1)") and "sliced (uniform, m = 2)" in titles[1]
    assert results[0].objective <= results[1].objective + 1e-6  # the exact plan is no worse
    first = text.splitlines()[0]
    assert " s sliced + " in first and " s exact = " in first
    (time_line,) = [line for line in text.splitlines() if line.strip().startswith("time:")]
    assert "uniform m=2 + " in time_line and "exact solve (--compare-exact)" in time_line
    total = float(time_line.split("; ")[1].split(" s total")[0])
    parts = [float(p.strip().split(" s ")[0]) for p in time_line.split("time:")[1].split(";")[0].split("+")]
    assert total >= sum(parts) - 1e-6  # the wall time holds both solves
    assert (tmp_path / "compare.png").stat().st_size > 0
