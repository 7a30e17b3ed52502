"""The benchmark harness: ``modcore bench`` (the paper's Table 1, Figs. 5-6, sweeps).

* :mod:`~modcore.bench.matrix` -- the matrix of runs (TOML or flags) and its cells;
* :mod:`~modcore.bench.runner` -- every run in a child process, on a local pool
  or a Dask cluster, with timeouts and progress;
* :mod:`~modcore.bench.store` -- the SQLite store (append-only) and CSV export;
* :mod:`~modcore.bench.report` -- the Table 1 layout;
* :mod:`~modcore.bench.figures` -- the Figs. 5/6 grid and the trade-off chart;
* :mod:`~modcore.bench.compare` -- named configurations against a reference
  (``--compare``; the tables of ``benchmarks/encodings.py``).

The scripts under ``benchmarks/`` are front-ends of the same runner
(:func:`~modcore.bench.runner.run_cells`): none starts a process of its own.

Nothing here imports a solver: runs go through :class:`modcore.Planner` in
their own process.
"""

from modcore.bench.matrix import Cell, Matrix, load_matrix, matrix_from_dict
from modcore.bench.report import format_table
from modcore.bench.runner import run_isolated, run_matrix
from modcore.bench.store import Store

__all__ = ["Cell", "Matrix", "Store", "format_table", "load_matrix", "matrix_from_dict", "run_isolated", "run_matrix"]
