"""The bench's SQLite store: one row per run, appended, never overwritten.

Every run (finished, failed, killed or crashed) is one row of table ``runs``
with its configuration (the cell, as columns and as JSON), the outcome
(``status``: a solver status, or ``killed`` / ``crashed`` / ``error``),
objective, ``J_r``, ``J_o``, gap, bound, ``epsilon`` against the group's
``J*`` at the time it was stored (:func:`reference_from_rows`), wall and CPU time, the
model size, the machine, the scene as run (TOML) and the result (zlib'd
JSON, for figures).  The anytime fields of the solve that gave the answer
(:class:`~modcore.backend.BackendResult`'s ``root_bound``, first incumbent,
``incumbents`` as JSON, :func:`stored_incumbents`), ``verified``, the answer's
``build_seconds``, the child's ``elapsed_seconds`` and the configuration's
name are columns too; a store written before they existed gains them
(empty) when opened.

Table ``progress`` holds the anytime curve of every run as the Planner
reported it (:class:`modcore.progress.Progress`): one row per ``(run_id,
seconds)`` with ``kind``, ``incumbent``, ``bound``, ``gap`` and the
``window``/``n_windows``/``round`` the strategy was in, ``seconds`` counted
from the start of the run's whole solve (:data:`PROGRESS_COLUMNS`).  It is
laid out as OMPL's Planner Arena draws its progress plots: ``SELECT seconds,
incumbent, bound FROM progress WHERE run_id = ? ORDER BY seconds`` is one
run's curve (:meth:`Store.progress_rows`).  A sliced run's incumbents are
its windows' (``window`` says which); ``kind = 'solve_end'`` is the joined
answer.  A killed or crashed run keeps the rows it sent before it died.  A re-run of a matrix skips cells that have a finished
row (:data:`FINISHED`); reports recompute ``epsilon`` from the whole store.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import os
import sqlite3
import tomllib
import zlib
from pathlib import Path
from typing import Any, Iterable, Sequence

from modcore.bench.matrix import Cell

FINISHED = ("optimal", "feasible", "infeasible", "no_solution")
"""Outcomes of a run that is done: the solver ran to its end or to its limit."""

FAILED = ("error", "killed", "crashed")
"""Outcomes of a run that did not complete; a re-run tries such a cell again."""

_COLUMNS: tuple[tuple[str, str], ...] = (
    ("sweep", "TEXT"), ("cell_key", "TEXT"), ("started_at", "TEXT"), ("finished_at", "TEXT"),
    ("scene", "TEXT"), ("scene_file", "TEXT"), ("scene_hash", "TEXT"), ("domain", "TEXT"),
    ("backend", "TEXT"), ("encoding", "TEXT"), ("slicing", "TEXT"), ("m", "INTEGER"),
    ("robot_model", "TEXT"), ("alpha_o", "REAL"), ("time_limit", "REAL"), ("repeat", "INTEGER"),
    ("config", "TEXT"), ("status", "TEXT"), ("objective", "REAL"), ("J_r", "REAL"), ("J_o", "REAL"),
    ("mip_gap", "REAL"), ("best_bound", "REAL"), ("epsilon", "REAL"), ("J_star", "REAL"),
    ("J_star_status", "TEXT"), ("solve_seconds", "REAL"), ("wall_seconds", "REAL"), ("cpu_seconds", "REAL"),
    ("variables", "INTEGER"), ("binaries", "INTEGER"), ("rows", "INTEGER"), ("moved", "INTEGER"),
    ("displacement", "REAL"), ("nodes", "INTEGER"), ("message", "TEXT"), ("machine", "TEXT"),
    ("scene_toml", "TEXT"), ("result", "BLOB"),
    ("config_name", "TEXT"), ("root_bound", "REAL"), ("first_incumbent_seconds", "REAL"),
    ("first_incumbent_objective", "REAL"), ("incumbents", "TEXT"), ("verified", "INTEGER"),
    ("build_seconds", "REAL"), ("elapsed_seconds", "REAL"),
)
COLUMNS = tuple(name for name, _ in _COLUMNS)
CSV_COLUMNS = tuple(c for c in COLUMNS if c not in ("result", "scene_toml"))
"""Columns written by :meth:`Store.export_csv` (the trajectory blob and scene text are left out)."""


PROGRESS_COLUMNS: tuple[tuple[str, str], ...] = (
    ("seconds", "REAL"), ("kind", "TEXT"), ("incumbent", "REAL"), ("bound", "REAL"), ("gap", "REAL"),
    ("window", "INTEGER"), ("n_windows", "INTEGER"), ("round", "INTEGER"), ("source", "TEXT"),
)
"""Columns of table ``progress`` beside ``run_id`` (the ``runs`` row): one Progress event each."""

MAX_PROGRESS_ROWS = 5000
"""At most this many progress rows are kept per run (the first, the last and evenly spaced ones between)."""


def progress_row(event: Any) -> dict[str, Any]:
    """A :class:`modcore.progress.Progress` as a row of table ``progress`` (``seconds`` its ``elapsed``)."""
    return {"seconds": round(float(event.elapsed), 6), "kind": event.kind, "incumbent": event.incumbent,
            "bound": event.bound, "gap": event.gap, "window": event.window, "n_windows": event.n_windows,
            "round": event.round, "source": event.source}


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


class Store:
    """An SQLite file of bench runs (created with its table when missing)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if self.path.parent and not self.path.parent.exists():
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(str(self.path), timeout=30.0)
        self.db.row_factory = sqlite3.Row
        columns = ", ".join(f'"{n}" {t}' for n, t in _COLUMNS)
        with self.db:
            self.db.execute(f"CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY AUTOINCREMENT, {columns})")
            self.db.execute("CREATE INDEX IF NOT EXISTS runs_cell ON runs (cell_key)")
            progress = ", ".join(f'"{n}" {t}' for n, t in PROGRESS_COLUMNS)
            self.db.execute(f"CREATE TABLE IF NOT EXISTS progress (run_id INTEGER REFERENCES runs (id), {progress})")
            self.db.execute("CREATE INDEX IF NOT EXISTS progress_run ON progress (run_id, seconds)")
            present = {row[1] for row in self.db.execute("PRAGMA table_info(runs)")}
            for name, kind in _COLUMNS:  # a store from an older modcore gains the new columns
                if name not in present:
                    self.db.execute(f'ALTER TABLE runs ADD COLUMN "{name}" {kind}')

    def close(self) -> None:
        """Close the database."""
        self.db.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- writing ------------------------------------------------------------------------
    def add(self, cell: Cell, record: dict[str, Any], sweep: str = "", started_at: str | None = None) -> int:
        """Append one run; ``epsilon`` is filled against the group's ``J*`` so far."""
        row: dict[str, Any] = {
            "sweep": sweep, "cell_key": cell.key, "started_at": started_at or _now(), "finished_at": _now(),
            "scene": cell.scene_name, "scene_file": cell.scene_file, "scene_hash": cell.scene_hash,
            "domain": cell.domain, "backend": cell.backend, "encoding": cell.encoding, "slicing": cell.slicing,
            "m": cell.slices, "robot_model": record.get("robot_model") or cell.robot_model,
            "alpha_o": cell.alpha_o, "time_limit": cell.time_limit, "repeat": cell.repeat,
            "config": json.dumps(cell.to_dict(), sort_keys=True),
        }
        for key in ("status", "objective", "J_r", "J_o", "mip_gap", "best_bound", "solve_seconds", "wall_seconds",
                    "cpu_seconds", "variables", "binaries", "rows", "moved", "displacement", "nodes", "message",
                    "scene_toml", "root_bound", "first_incumbent_seconds", "first_incumbent_objective",
                    "build_seconds", "elapsed_seconds"):
            row[key] = record.get(key)
        row["config_name"] = cell.config_name or None
        row["incumbents"] = None if record.get("incumbents") is None else json.dumps(record["incumbents"])
        row["verified"] = None if record.get("verified") is None else int(bool(record["verified"]))
        row["machine"] = json.dumps(record.get("machine") or {}, sort_keys=True)
        blob = record.get("result")
        row["result"] = bytes.fromhex(blob) if isinstance(blob, str) else blob
        if cell.slices > 1 and row["objective"] is not None:
            star = self.reference(cell)
            if star is not None:
                row["J_star"], row["J_star_status"] = star["J_star"], star["status"]
                row["epsilon"] = (row["objective"] - star["J_star"]) / star["J_star"]
        names = ", ".join(f'"{k}"' for k in row)
        marks = ", ".join("?" for _ in row)
        with self.db:
            cursor = self.db.execute(f"INSERT INTO runs ({names}) VALUES ({marks})", list(row.values()))
            run_id = cursor.lastrowid
            assert run_id is not None  # an INSERT always sets it
            self._add_progress(run_id, record.get("progress") or [])
        return run_id

    def _add_progress(self, run_id: int, rows: Sequence[dict[str, Any]]) -> None:
        """Store a run's progress rows (thinned to :data:`MAX_PROGRESS_ROWS`), inside the caller's transaction."""
        if len(rows) > MAX_PROGRESS_ROWS:
            step = (len(rows) - 1) / (MAX_PROGRESS_ROWS - 1)
            rows = [rows[round(i * step)] for i in range(MAX_PROGRESS_ROWS)]
        names = [n for n, _ in PROGRESS_COLUMNS]
        columns = ", ".join(f'"{n}"' for n in ["run_id", *names])
        marks = ", ".join("?" for _ in range(len(names) + 1))
        self.db.executemany(f"INSERT INTO progress ({columns}) VALUES ({marks})",
                            [[run_id, *(r.get(n) for n in names)] for r in rows if isinstance(r, dict)])

    # ---- reading ------------------------------------------------------------------------
    def rows(self, where: str = "", params: Sequence[Any] = ()) -> list[dict[str, Any]]:
        """Runs as dicts in insertion order (``where`` an SQL condition on the columns)."""
        sql = "SELECT * FROM runs" + (f" WHERE {where}" if where else "") + " ORDER BY id"
        rows = [dict(r) for r in self.db.execute(sql, tuple(params))]
        for row in rows:  # a run on the scene's own model: name it from the scene as run
            if row.get("robot_model") is None and row.get("scene_toml"):
                row["robot_model"] = _scene_model(row["scene_toml"])
        return rows

    def progress_rows(self, run_id: int | None = None) -> list[dict[str, Any]]:
        """Rows of table ``progress`` (one run's, or all), by run and time: a Planner Arena-style anytime table."""
        where, params = ("WHERE run_id = ?", (run_id,)) if run_id is not None else ("", ())
        sql = f"SELECT * FROM progress {where} ORDER BY run_id, seconds, rowid"
        return [dict(r) for r in self.db.execute(sql, params)]

    def finished_keys(self) -> set[str]:
        """Cell keys that have a finished run."""
        marks = ", ".join("?" for _ in FINISHED)
        return {r[0] for r in self.db.execute(f"SELECT DISTINCT cell_key FROM runs WHERE status IN ({marks})", FINISHED)}

    def reference(self, cell: Cell) -> dict[str, Any] | None:
        """``J*`` of the cell's group so far (see :func:`reference_from_rows`)."""
        marks = ", ".join("?" for _ in FINISHED)
        candidates = [r for r in self.rows(f"scene_hash = ? AND backend = ? AND encoding = ? AND status IN ({marks})",
                                           (cell.scene_hash, cell.backend, cell.encoding, *FINISHED))
                      if _same_group(r, cell)]
        return reference_from_rows(candidates)

    def export_csv(self, path: str | Path, rows: Iterable[dict[str, Any]] | None = None) -> int:
        """Write runs (all by default) to a CSV file; returns the number of rows."""
        rows = list(self.rows() if rows is None else rows)
        with open(path, "w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=("id",) + CSV_COLUMNS, extrasaction="ignore")
            writer.writeheader()
            for r in rows:
                writer.writerow(r)
        return len(rows)


def _scene_model(text: str) -> str | None:
    try:
        model = tomllib.loads(text)["robot"]["model"]
    except (KeyError, TypeError, tomllib.TOMLDecodeError):
        return None
    return model if isinstance(model, str) else None


def _same_group(row: dict[str, Any], cell: Cell) -> bool:
    config = json.loads(row["config"] or "{}")
    return (config.get("robot_model") == cell.robot_model and config.get("alpha_o") == cell.alpha_o
            and config.get("robot_overrides", {}) == dict(cell.robot_overrides))


def reference_from_rows(rows: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """``J*`` of one group (same scene, backend, encoding, robot model, weights) from its finished runs.

    With an ``m = 1`` run proven optimal, ``J*`` is its objective (``optimal``).
    Otherwise ``J*`` is the best objective of any run of the group, sliced ones
    included (every joined trajectory is a verified solution of the whole
    problem), marked ``best known``: it is an upper bound on the optimum, so
    epsilon against it is a lower bound on the true epsilon.  ``bound`` is the
    best dual bound of the group's exact (``m = 1``) runs, a lower bound on the
    optimum (a window's bound is not); epsilon against it is an upper bound.
    """
    with_objective = [r for r in rows if r.get("objective") is not None]
    exact = [r for r in rows if r.get("m") == 1]
    optimal = [r for r in exact if r["status"] == "optimal" and r.get("objective") is not None]
    bounds = [r["best_bound"] for r in exact if r.get("best_bound") is not None]
    if optimal:
        best = min(optimal, key=lambda r: r["objective"])
        return {"J_star": best["objective"], "status": "optimal", "bound": best["objective"]}
    if not with_objective:
        return None
    best = min(with_objective, key=lambda r: r["objective"])
    return {"J_star": best["objective"], "status": "best known", "bound": max(bounds) if bounds else None}


def stored_incumbents(row: dict[str, Any]) -> list[tuple[float, float]]:
    """A run's incumbent trace ``(seconds since its answer's solve began, objective)``; [] when none was kept."""
    text = row.get("incumbents")
    return [(float(t), float(j)) for t, j in json.loads(text)] if text else []


def decode_result(row: dict[str, Any]) -> dict[str, Any] | None:
    """The stored result object of a run (None if it has none)."""
    blob = row.get("result")
    if not blob:
        return None
    return json.loads(zlib.decompress(blob).decode())
