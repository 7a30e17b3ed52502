"""Figures from the bench store: the Figs. 5/6 grid and the time-vs-epsilon trade-off chart.

:func:`write_figures` writes into a folder:

* ``grid_<robot model>.png`` -- rows ``m = 1..5`` (the slicings run), columns
  the domains: each panel the stored trajectory drawn as in the paper
  (obstacles at start grey, displaced cyan, the robot's path), as Figs. 5
  (single integrator) and 6 (double integrator);
* ``tradeoff.png`` -- CPU time (log scale) against ``epsilon`` per domain and
  robot model, each point labelled with its ``m``.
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


def _best(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    solved = [r for r in rows if r["status"] in FINISHED and r.get("objective") is not None and r.get("result")]
    return min(solved, key=lambda r: r["objective"]) if solved else None


def _panel_height(row: dict[str, Any], width: float) -> float:
    """Height of a panel ``width`` inches wide that shows the row's workspace at equal aspect."""
    try:
        bounds = tomllib.loads(row.get("scene_toml") or "")["robot"]["bounds"]
        ratio = (bounds["y"][1] - bounds["y"][0]) / (bounds["x"][1] - bounds["x"][0])
    except (KeyError, TypeError, ZeroDivisionError, tomllib.TOMLDecodeError):
        ratio = 0.75
    return min(max(width * ratio + 1.3, 2.2), 6.0)


def write_grid(rows: Sequence[dict[str, Any]], model: str, path: Path) -> bool:
    """One figure: rows m, columns domains, for ``model``; False when nothing to draw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from modcore.plot import draw_result

    mine = [r for r in rows if (r.get("robot_model") or "scene") == model]
    domains = list(dict.fromkeys(r["domain"] for r in mine))
    ms = sorted({int(r["m"]) for r in mine})
    if not domains or not ms:
        return False
    width = 5.5
    height = max(_panel_height(r, width) for r in mine)
    fig, axes = plt.subplots(len(ms), len(domains), figsize=(max(width * len(domains), 8.0), height * len(ms) + 0.6),
                             dpi=110, squeeze=False)
    for i, m in enumerate(ms):
        for j, domain in enumerate(domains):
            ax = axes[i][j]
            row = _best([r for r in mine if r["domain"] == domain and int(r["m"]) == m])
            if row is None:
                ax.set_axis_off()
                ax.set_title(f"{domain}, m={m}: no solution", fontsize=8)
                continue
            scene = scene_from_dict(tomllib.loads(row["scene_toml"]), source=f"store run {row['id']}")
            result = Result.from_dict(decode_result(row) or {}, source=f"store run {row['id']}")
            eps = row.get("epsilon")
            extra = f"gap {row['mip_gap']:.2g}" if m == 1 and row.get("mip_gap") is not None else (
                f"eps {eps:.2f}" if eps is not None else "")
            title = (f"{domain}, m={m}: J_r {row['J_r']:.1f}, J_o {row['J_o']:.2f}, {extra}, "
                     f"{(row.get('cpu_seconds') or 0):.0f} s")
            draw_result(ax, scene, result, title)
            legend = ax.get_legend()
            if legend is not None and (i, j) != (0, 0):
                legend.remove()
            for text in ax.texts:
                text.set_fontsize(4)
    fig.suptitle(f"{model}: rows m = {', '.join(map(str, ms))}", fontsize=10)
    fig.tight_layout()
    with atomic_output(path) as temporary:  # the figure whole or not at all (a temporary file, renamed)
        fig.savefig(temporary)
    plt.close(fig)
    return True


def write_tradeoff(rows: Sequence[dict[str, Any]], path: Path) -> bool:
    """CPU time against epsilon, one line per (domain, robot model); False when nothing to draw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series: dict[tuple[str, str], list[tuple[int, float, float]]] = {}
    for r in rows:
        if r["status"] not in FINISHED or r.get("objective") is None or r.get("cpu_seconds") is None:
            continue
        eps = r.get("epsilon")
        if eps is None:
            continue
        series.setdefault((r["domain"], r.get("robot_model") or "scene"), []).append((int(r["m"]), r["cpu_seconds"], eps))
    if not series:
        return False
    fig, ax = plt.subplots(figsize=(7, 5), dpi=120)
    for (domain, model), points in sorted(series.items()):
        points.sort()
        ax.plot([p[1] for p in points], [p[2] for p in points], "-o" if model != "double_integrator" else "--s",
                label=f"{domain} {_short(model)}", ms=4)
        for m, cpu, eps in points:
            ax.annotate(f"m={m}", (cpu, eps), textcoords="offset points", xytext=(3, 3), fontsize=6)
    ax.set_xscale("log")
    ax.set_xlabel("CPU time [s] (log)")
    ax.set_ylabel("epsilon = (J - J*) / J*,  J* best known m = 1")
    ax.set_title("Computational trade-off of horizon slicing")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    with atomic_output(path) as temporary:  # the figure whole or not at all (a temporary file, renamed)
        fig.savefig(temporary)
    plt.close(fig)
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
