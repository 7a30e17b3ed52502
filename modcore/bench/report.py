"""The paper's Table 1 from the bench store: rows domain x m, per robot model CPU, Gap/epsilon, J_r, J_o.

``Gap/eps`` is the MIP gap for ``m = 1`` and ``epsilon = (J^s - J*) / J*``
for ``m > 1`` (the Discussion's definition), with ``J*`` the proven optimum of
the same scene, backend, encoding, robot model and weights in the store or,
failing one, the best solution any run of that group found (then epsilon is a
lower bound on the true one; ``epsilon_max`` against the best dual bound of
the exact runs is an upper bound).  Marks: ``*`` the run stopped at its time limit (its gap is shown);
``~`` epsilon against a ``J*`` that is not proven optimal (the best known
value); ``no sol.`` no solution; a failed run (killed,
crashed or error) shows its status.  Repeats are summarised by the run of
median CPU time.
"""

from __future__ import annotations

import json
import statistics
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from modcore.bench.store import FINISHED, reference_from_rows

MODEL_TITLES = {"single_integrator": "Robot model (robot_model1)", "double_integrator": "Robot model (robot_model2)"}


@dataclass
class Entry:
    """One table cell group: the summary of the runs of (row, robot model)."""

    row: dict[str, Any] | None
    runs: int
    failed: int
    cpu: float | None
    gap_or_epsilon: float | None
    mark: str
    J_r: float | None
    J_o: float | None
    epsilon_max: float | None = None


def _group_key(row: dict[str, Any]) -> tuple[Any, ...]:
    config = json.loads(row.get("config") or "{}")
    return (row["scene_hash"], row["backend"], row["encoding"], config.get("robot_model"), config.get("alpha_o"),
            json.dumps(config.get("robot_overrides", {}), sort_keys=True))


def references(rows: Sequence[dict[str, Any]]) -> dict[tuple[Any, ...], dict[str, Any]]:
    """``J*`` of every group (see :func:`modcore.bench.store.reference_from_rows`)."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for row in rows:
        if row["status"] in FINISHED:
            groups.setdefault(_group_key(row), []).append(row)
    out = {}
    for key, members in groups.items():
        ref = reference_from_rows(members)
        if ref is not None:
            out[key] = ref
    return out


def with_epsilon(rows: Sequence[dict[str, Any]], all_rows: Sequence[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Rows with ``epsilon`` (and ``epsilon_max`` against the best bound) recomputed from the store."""
    refs = references(all_rows if all_rows is not None else rows)
    out = []
    for row in rows:
        row = dict(row)
        ref = refs.get(_group_key(row))
        if ref is not None and row.get("objective") is not None:  # m = 1 too: 0 unless a better J* is known
            row["J_star"], row["J_star_status"] = ref["J_star"], ref["status"]
            row["epsilon"] = (row["objective"] - ref["J_star"]) / ref["J_star"]
            bound = ref.get("bound")
            row["epsilon_max"] = (row["objective"] - bound) / bound if bound and bound > 0 else None
        out.append(row)
    return out


def _summarise(runs: list[dict[str, Any]]) -> Entry:
    finished = [r for r in runs if r["status"] in FINISHED]
    failed = len(runs) - len(finished)
    if not finished:
        last = runs[-1] if runs else None
        cpu = (last.get("cpu_seconds") or last.get("wall_seconds")) if last else None
        return Entry(last, len(runs), failed, cpu, None, "!", None, None)
    ordered = sorted(finished, key=lambda r: (r.get("cpu_seconds") or 0.0))
    row = ordered[(len(ordered) - 1) // 2]
    cpus = [r["cpu_seconds"] for r in finished if r.get("cpu_seconds") is not None]
    cpu = statistics.median(cpus) if cpus else None
    if row.get("objective") is None:
        return Entry(row, len(runs), failed, cpu, None, "-", None, None)
    if row["m"] == 1:
        value = row.get("mip_gap")
        if row["status"] == "optimal" and value is None:
            value = 0.0
        mark = "*" if row["status"] != "optimal" else ""
        return Entry(row, len(runs), failed, cpu, value, mark, row["J_r"], row["J_o"])
    mark = "" if row.get("J_star_status") == "optimal" else "~"
    if row.get("epsilon") is None:
        mark = "?"
    return Entry(row, len(runs), failed, cpu, row.get("epsilon"), mark, row["J_r"], row["J_o"], row.get("epsilon_max"))


def table_entries(rows: Sequence[dict[str, Any]], all_rows: Sequence[dict[str, Any]] | None = None
                  ) -> tuple[list[tuple[str, int]], list[str], dict[tuple[str, int, str], Entry]]:
    """Row labels ``(domain label, m)``, robot models, and the entry of each (label, m, model)."""
    rows = with_epsilon(rows, all_rows)
    variants = {(r["backend"], r["encoding"], r["slicing"], r.get("config_name")) for r in rows}

    def label(r: dict[str, Any]) -> str:
        if len(variants) <= 1:
            return r["domain"]
        variant = r.get("config_name") or f"{r['backend']}/{r['encoding']}/{r['slicing']}"
        return f"{r['domain']} ({variant})"

    labels: list[tuple[str, int]] = []
    models: list[str] = []
    grouped: dict[tuple[str, int, str], list[dict[str, Any]]] = {}
    for r in rows:
        key = (label(r), int(r["m"]))
        if key not in labels:
            labels.append(key)
        model = r.get("robot_model") or "scene"
        if model not in models:
            models.append(model)
        grouped.setdefault((key[0], key[1], model), []).append(r)
    order = {name: i for i, name in enumerate(dict.fromkeys(lbl for lbl, _ in labels))}
    labels.sort(key=lambda k: (order[k[0]], k[1]))
    models.sort(key=lambda m: (m != "single_integrator", m != "double_integrator", m))
    return labels, models, {k: _summarise(v) for k, v in grouped.items()}


def _num(value: float | None, digits: int = 2) -> str:
    if value is None:
        return "-"
    if abs(value) >= 1e5:
        return f"{value:.3g}"
    return f"{value:.{digits}f}"


def _cells(entry: Entry | None) -> list[str]:
    if entry is None:
        return ["", "", "", ""]
    if entry.mark == "!":
        status = entry.row["status"] if entry.row else "failed"
        return [_num(entry.cpu), status, "-", "-"]
    gap = "-" if entry.gap_or_epsilon is None else _num(entry.gap_or_epsilon) + entry.mark
    if entry.mark == "-":
        gap = "no sol."
    elif entry.mark == "?":
        gap = "no J*"
    return [_num(entry.cpu), gap, _num(entry.J_r), _num(entry.J_o)]


HEADERS = ("CPU [s]", "Gap/eps", "J_r [m^2]", "J_o [m^2]")


def format_table(rows: Sequence[dict[str, Any]], all_rows: Sequence[dict[str, Any]] | None = None,
                 markdown: bool = False) -> str:
    """Table 1 as aligned text (or a Markdown table)."""
    labels, models, entries = table_entries(rows, all_rows)
    if not labels:
        return "no runs in the store"
    header = ["domain", "m"] + [f"{h} {_short(m)}" if len(models) > 1 else h for m in models for h in HEADERS]
    body = []
    previous = None
    for name, m in labels:
        line = [name if name != previous else "", str(m)]
        previous = name
        for model in models:
            line += _cells(entries.get((name, m, model)))
        body.append(line)
    if markdown:
        out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" if i < 1 else "---:" for i in range(len(header))) + "|"]
        out += ["| " + " | ".join(c.replace("|", "\\|") for c in line) + " |" for line in body]
        return "\n".join(out)
    widths = [max(len(header[i]), *(len(line[i]) for line in body)) for i in range(len(header))]
    lines = []
    if len(models) > 1:
        group = 4 * 2 + sum(widths[2 + i] for i in range(4)) + 6
        left = sum(widths[:2]) + 2
        title = " " * left + "  ".join(MODEL_TITLES.get(m, m).center(group) for m in models)
        lines.append(title.rstrip())
    lines.append("  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in enumerate(zip(header, widths))))
    lines.append("-" * len(lines[-1]))
    for line in body:
        lines.append("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(line, widths))))
    lines.append(LEGEND)
    return "\n".join(lines)


LEGEND = ("Gap/eps: MIP gap for m = 1, epsilon = (J^s - J*)/J* for m > 1.  * stopped at the time limit;  "
          "~ J* not proven optimal (best solution of any run);  no J*: no solution at all;  failed runs show their status.")


def _short(model: str) -> str:
    return {"single_integrator": "SI", "double_integrator": "DI"}.get(model, model)


def format_details(rows: Sequence[dict[str, Any]], all_rows: Sequence[dict[str, Any]] | None = None,
                   markdown: bool = False) -> str:
    """One line per run: status, objective, gap, epsilon, moved obstacles and total displacement, times."""
    rows = with_epsilon(rows, all_rows)
    header = ["domain", "m", "model", "slicing", "status", "J", "J_r", "J_o", "gap", "eps", "eps_max", "moved",
              "disp [m]", "CPU [s]", "wall [s]", "binaries"]
    body = []
    for r in rows:
        body.append([r["domain"], str(r["m"]), _short(r.get("robot_model") or "-"), r["slicing"], r["status"],
                     _num(r.get("objective"), 3), _num(r.get("J_r")), _num(r.get("J_o"), 3), _num(r.get("mip_gap"), 3),
                     _num(r.get("epsilon")), _num(r.get("epsilon_max")),
                     "-" if r.get("moved") is None else str(r["moved"]), _num(r.get("displacement")),
                     _num(r.get("cpu_seconds"), 1), _num(r.get("wall_seconds"), 1),
                     "-" if r.get("binaries") is None else str(r["binaries"])])
    if markdown:
        out = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] * len(header)) + "|"]
        return "\n".join(out + ["| " + " | ".join(line) + " |" for line in body])
    widths = [max(len(header[i]), *(len(line[i]) for line in body)) if body else len(header[i]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(line, widths)) for line in body]
    return "\n".join(lines)


def select_rows(all_rows: Iterable[dict[str, Any]], keys: set[str] | None) -> list[dict[str, Any]]:
    """The rows of the given cell keys (all when ``keys`` is None)."""
    return [r for r in all_rows if keys is None or r["cell_key"] in keys]
