"""``modcore bench --dask``: a small matrix on a ``dask.distributed.LocalCluster``.

The Dask extra (``pip install modcore[dask]``) is part of the ``test`` extra,
so this test runs in CI; each Dask task runs its cell in a child process, as
the local pool does.
"""

from __future__ import annotations

import contextlib
import io
import sqlite3
from pathlib import Path

import pytest
from distributed import LocalCluster

from modcore.bench import runner
from modcore.cli import main
from test_bench import TINY_SCENE


@pytest.mark.solver
def test_bench_runs_a_small_matrix_on_a_dask_local_cluster(tmp_path: Path) -> None:
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY_SCENE)
    db = tmp_path / "bench.sqlite"
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None) as cluster:
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["bench", "--scene", str(scene), "--slices", "1,2", "--time-limit", "20",
                         "--store", str(db), "--dask", cluster.scheduler_address])
    assert code == 0, err.getvalue()
    assert f"on dask {cluster.scheduler_address}" in err.getvalue()
    assert "[2/2] done" in err.getvalue()
    assert "CPU [s]" in out.getvalue() and "Gap/eps" in out.getvalue()
    rows = sqlite3.connect(db).execute("SELECT m, status, objective, cpu_seconds FROM runs ORDER BY m").fetchall()
    assert [r[0] for r in rows] == [1, 2]
    assert rows[0][1] == "optimal" and rows[1][1] == "feasible"
    assert rows[1][2] >= rows[0][2] - 1e-6  # J^s >= J*
    assert all(r[3] > 0 for r in rows)


def test_bench_dask_reports_an_unreachable_scheduler_in_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runner, "DASK_CONNECT_SECONDS", 2.0)
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY_SCENE)
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(["bench", "--scene", str(scene), "--time-limit", "5", "--store", str(tmp_path / "b.sqlite"),
                     "--dask", "tcp://127.0.0.1:9", "--quiet"])
    assert code == 2
    assert "cannot reach the scheduler" in err.getvalue()
