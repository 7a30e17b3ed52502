"""Figures from the bench store, readable at the paper's size: the Figs. 5/6 grid and the time-vs-epsilon chart.

:func:`write_figures` writes into a folder:

* ``grid_<robot model>.png`` -- rows ``m = 1..5`` (the slicings run), columns
  the domains, 7.2 in wide (a page width) at 200 dpi: each panel the stored
  trajectory drawn as :func:`modcore.plot.draw_result` draws a plan, its
  figures in two short lines (a time-limited ``m = 1`` says so), the domain
  above each column and ``m`` beside each row, one legend and one colour bar
  of time (a fraction of the horizon, as the domains' horizons differ) for
  the whole figure;
* ``tradeoff.png`` -- CPU time (log scale, ticks as plain numbers) against
  ``epsilon`` (symmetric log scale: 0 and a few per cent are told apart
  from 10 and 1000) per domain and robot model: a colour per domain and
  model, a marker shape per ``m`` (no text beside the points, so nothing
  overlaps), one legend beside the chart.  An ``m = 1`` run stopped by its
  time limit is not an optimum, so it is not drawn at epsilon 0 (where its
  own objective, the best known ``J*``, would put it): it is drawn hollow at
  its epsilon against the best dual bound (an upper bound of its true
  epsilon), with a dotted bar down to its epsilon against the best known
  ``J*`` (a lower bound), and the legend says so.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Sequence

from modcore.atomic_write import atomic_output
from modcore.bench.report import _short, with_epsilon
from modcore.bench.store import FINISHED, decode_result
from modcore.result import Result
from modcore.scene_io import scene_from_dict

__all__ = ["PAGE_WIDTH", "grid_figure", "tradeoff_figure", "write_grid", "write_tradeoff", "write_figures",
           "time_limited"]

PAGE_WIDTH = 7.2
"""Inches: the paper's text width; the figures are laid out at it (fonts 6-8 pt stay readable printed)."""

DPI = 200

M_MARKERS = {1: "o", 2: "s", 3: "^", 4: "D", 5: "v", 6: "P", 7: "X", 8: "*"}
"""The marker of each ``m`` in the trade-off chart (the same for every series)."""

CROWDED = 12
"""Obstacles above which a grid panel writes no names (they would cover the panel)."""


def _best(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    solved = [r for r in rows if r["status"] in FINISHED and r.get("objective") is not None and r.get("result")]
    return min(solved, key=lambda r: r["objective"]) if solved else None


def time_limited(row: dict[str, Any]) -> bool:
    """True for an exact (``m = 1``) run that ended with a solution it did not prove optimal (its time limit)."""
    return int(row["m"]) == 1 and row["status"] != "optimal" and row.get("objective") is not None


def _ratio(row: dict[str, Any]) -> float:
    """Height over width of the row's workspace (its bounds), 0.75 when unknown."""
    try:
        bounds = tomllib.loads(row.get("scene_toml") or "")["robot"]["bounds"]
        return (bounds["y"][1] - bounds["y"][0]) / (bounds["x"][1] - bounds["x"][0])
    except (KeyError, TypeError, ZeroDivisionError, tomllib.TOMLDecodeError):
        return 0.75


def _plain(value: float, _position: Any = None) -> str:
    """A tick label as a plain number (``0.01``, ``5``, ``100``), never ``10^2`` or ``6 x 10^0``."""
    return f"{value:g}"


def _panel_text(row: dict[str, Any]) -> str:
    """Two short lines: the costs; the gap (m = 1) or epsilon, and the CPU seconds."""
    costs = f"J_r {row['J_r']:.3g}, J_o {row['J_o']:.3g}"
    seconds = f"{(row.get('cpu_seconds') or 0):.0f} s"
    if int(row["m"]) == 1:
        if time_limited(row):
            gap = f", gap {row['mip_gap']:.2g}" if row.get("mip_gap") is not None else ""
            return f"{costs}\ntime limit: {row['status']}{gap}, {seconds}"
        return f"{costs}\noptimal, {seconds}"
    eps = row.get("epsilon")
    return f"{costs}\neps {eps:.2g}, {seconds}" if eps is not None else f"{costs}\n{seconds}"


def grid_figure(rows: Sequence[dict[str, Any]], model: str) -> Any:
    """The grid of ``model``'s runs (rows m, columns domains) as a matplotlib figure; None when nothing to draw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from modcore.plot import TIME_COLOURS, add_legend, draw_result

    mine = [r for r in rows if (r.get("robot_model") or "scene") == model]
    domains = list(dict.fromkeys(r["domain"] for r in mine))
    ms = sorted({int(r["m"]) for r in mine})
    if not domains or not ms:
        return None
    width = (PAGE_WIDTH - 0.6) / len(domains)
    ratio = min(max(max(_ratio(r) for r in mine), 0.3), 1.3)
    figure, axes = plt.subplots(len(ms), len(domains), squeeze=False, layout="constrained",
                                figsize=(PAGE_WIDTH, len(ms) * (width * ratio + 0.45) + 1.3))
    for i, m in enumerate(ms):
        for j, domain in enumerate(domains):
            ax = axes[i][j]
            row = _best([r for r in mine if r["domain"] == domain and int(r["m"]) == m])
            if row is None:
                ax.set_axis_off()
                ax.text(0.5, 0.5, f"{domain}, m = {m}:\nno solution", ha="center", va="center", fontsize=7,
                        transform=ax.transAxes)
                continue
            scene = scene_from_dict(tomllib.loads(row["scene_toml"]), source=f"store run {row['id']}")
            result = Result.from_dict(decode_result(row) or {}, source=f"store run {row['id']}")
            draw_result(ax, scene, result, _panel_text(row), snapshots=len(scene.obstacles) <= CROWDED,
                        names=len(scene.obstacles) <= CROWDED)
            ax.title.set_fontsize(6)
            ax.tick_params(labelsize=6, length=2, pad=1)
            ax.set_xlabel("x [m]" if i == len(ms) - 1 else "", fontsize=6, labelpad=1)
            ax.set_ylabel(f"m = {m}\ny [m]" if j == 0 else "", fontsize=7 if j == 0 else 6, labelpad=1)
            for text in ax.texts:
                text.set_fontsize(5)
            for line in ax.lines:  # marks scaled to a panel a quarter of a page wide
                line.set_markersize(line.get_markersize() * 0.55)
                line.set_linewidth(line.get_linewidth() * 0.7)
                if line.get_label().startswith("slice boundary"):
                    line.set_label("slice boundary (a window starts)")
            if time_limited(row):  # not an optimum: framed in orange
                for spine in ax.spines.values():
                    spine.set_edgecolor("darkorange")
                    spine.set_linewidth(1.5)
    for j, domain in enumerate(domains):
        axes[0][j].annotate(domain, (0.5, 1.0), xytext=(0, 22), xycoords="axes fraction", textcoords="offset points",
                            ha="center", va="bottom", fontsize=8, fontweight="bold")
    drawn = [ax for ax in axes.flat if ax.axison]
    extra = []
    if any(time_limited(r) for r in mine):
        from matplotlib.patches import Patch

        extra.append((Patch(fill=False, ec="darkorange", lw=1.5), "orange frame: m = 1 stopped by its time limit"))
    add_legend(figure, drawn, extra, fontsize=6, ncols=3)
    bar = figure.colorbar(ScalarMappable(Normalize(0, 1), colormaps[TIME_COLOURS]), ax=list(axes.flat),
                          location="right", shrink=0.4, aspect=30, pad=0.01)
    bar.set_label("time: fraction of the horizon, (k-1)/(T-1)", fontsize=6)
    bar.ax.tick_params(labelsize=5)
    figure.suptitle(f"{model.replace('_', ' ')}: rows m = {', '.join(map(str, ms))}, columns the domains",
                    fontsize=8)
    return figure


def write_grid(rows: Sequence[dict[str, Any]], model: str, path: Path) -> bool:
    """Write :func:`grid_figure` to ``path`` (whole or not at all); False when nothing to draw."""
    import matplotlib.pyplot as plt

    figure = grid_figure(rows, model)
    if figure is None:
        return False
    with atomic_output(path) as temporary:  # the figure whole or not at all (a temporary file, renamed)
        figure.savefig(temporary, dpi=DPI)
    plt.close(figure)
    return True


def _drawn_epsilon(row: dict[str, Any]) -> float:
    """Where a run is drawn: its epsilon, or for a time-limited m = 1 its epsilon against the best bound (if known)."""
    if time_limited(row) and row.get("epsilon_max") is not None:
        return max(float(row["epsilon_max"]), float(row["epsilon"]))
    return float(row["epsilon"])


def _one_per_m(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One run per ``m`` (repeats, or runs with other time limits): the median by CPU time, as Table 1 takes."""
    by_m: dict[int, list[dict[str, Any]]] = {}
    for run in runs:
        by_m.setdefault(int(run["m"]), []).append(run)
    chosen = []
    for m in sorted(by_m):
        ordered = sorted(by_m[m], key=lambda r: r["cpu_seconds"])
        chosen.append(ordered[(len(ordered) - 1) // 2])
    return chosen


def tradeoff_figure(rows: Sequence[dict[str, Any]]) -> Any:
    """CPU time against epsilon, one series per (domain, robot model), as a matplotlib figure; None if no points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    series: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        if r["status"] not in FINISHED or r.get("objective") is None or r.get("cpu_seconds") is None:
            continue
        if r.get("epsilon") is None:
            continue
        series.setdefault((r["domain"], r.get("robot_model") or "scene"), []).append(r)
    if not series:
        return None
    figure, ax = plt.subplots(figsize=(PAGE_WIDTH, 3.6), layout="constrained")
    handles: list[Any] = []
    labels: list[str] = []
    limited_seen = False
    unbounded: list[tuple[float, float, str]] = []  # time-limited m = 1 runs with no bound known: arrows up
    for index, ((domain, model), runs) in enumerate(sorted(series.items())):
        points = _one_per_m(runs)
        colour = f"C{index % 10}"
        style = "--" if model == "double_integrator" else "-"
        xs, ys = [p["cpu_seconds"] for p in points], [_drawn_epsilon(p) for p in points]
        ax.plot(xs, ys, style, color=colour, lw=1.0, zorder=2)
        for p, y in zip(points, ys):
            m = int(p["m"])
            limited = time_limited(p)
            limited_seen |= limited
            ax.plot([p["cpu_seconds"]], [y], M_MARKERS.get(m, "o"), color=colour, ms=5, zorder=3,
                    mfc="white" if limited else colour, mew=1.4 if limited else 0.8)
            if limited and y > p["epsilon"]:
                ax.plot([p["cpu_seconds"]] * 2, [p["epsilon"], y], ":", color=colour, lw=1.0, zorder=2)
            elif limited:
                unbounded.append((p["cpu_seconds"], y, colour))
        handles.append(Line2D([], [], ls=style, color=colour, lw=1.2))
        labels.append(f"{domain} {_short(model)}")
    ms = sorted({int(r["m"]) for points in series.values() for r in points})
    for m in ms:
        handles.append(Line2D([], [], ls="none", marker=M_MARKERS.get(m, "o"), color="black", ms=5))
        labels.append(f"m = {m}" + (" (exact)" if m == 1 else ""))
    if limited_seen:
        handles.append(Line2D([], [], ls=":", marker="o", color="black", mfc="white", ms=5, mew=1.4))
        labels.append("m = 1 stopped by its time limit:\nnot an optimum; hollow at eps vs\nthe best bound "
                      "(how far it may\nbe), dotted down to eps vs\nthe best known J* (no bound\nknown: "
                      "a dotted arrow up)")
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(_plain))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_yscale("symlog", linthresh=0.01, linscale=0.5)
    ax.set_ylim(bottom=-0.005)  # epsilon >= 0 against the best known J*: no negative half
    ax.yaxis.set_major_formatter(FuncFormatter(_plain))
    top = ax.get_ylim()[1]
    for x, y, colour in unbounded:  # its true epsilon is somewhere above: no bound says how far
        ax.annotate("", xy=(x, top), xytext=(x, y), arrowprops={"arrowstyle": "->", "ls": ":", "color": colour,
                                                                 "lw": 1.0})
    ax.tick_params(labelsize=7)
    ax.set_xlabel("CPU time [s] (log scale)", fontsize=8)
    ax.set_ylabel("epsilon = (J - J*) / J*\n(J* best known; symlog scale)", fontsize=8)
    ax.set_title("Computational trade-off of horizon slicing", fontsize=9)
    ax.grid(True, which="major", lw=0.3)
    figure.legend(handles, labels, loc="outside right upper", fontsize=7, title="series and m", title_fontsize=7)
    return figure


def write_tradeoff(rows: Sequence[dict[str, Any]], path: Path) -> bool:
    """Write :func:`tradeoff_figure` to ``path`` (whole or not at all); False when nothing to draw."""
    import matplotlib.pyplot as plt

    figure = tradeoff_figure(rows)
    if figure is None:
        return False
    with atomic_output(path) as temporary:  # the figure whole or not at all (a temporary file, renamed)
        figure.savefig(temporary, dpi=DPI)
    plt.close(figure)
    return True


def write_figures(rows: Sequence[dict[str, Any]], folder: str | Path,
                  all_rows: Sequence[dict[str, Any]] | None = None) -> list[Path]:
    """Write the grid per robot model and the trade-off chart into ``folder``; the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = with_epsilon(rows, all_rows)
    written = []
    for model in dict.fromkeys(r.get("robot_model") or "scene" for r in rows):
        path = folder / f"grid_{model}.png"
        if write_grid(rows, model, path):
            written.append(path)
    path = folder / "tradeoff.png"
    if write_tradeoff(rows, path):
        written.append(path)
    return written
