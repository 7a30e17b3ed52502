"""Solver-free knowledge shared by the backends that drive one solver by different routes.

SCIP is driven directly (the ``scip`` backend, through pyscipopt) and
through cvxpy (the ``cvxpy`` backend with ``solver = "SCIP"``).  Both read
SCIP's status names the same way and pass Ipopt (SCIP's NLP heuristic) the
same option file, so that knowledge has one definition, here.  This module
imports no solver: it holds names and writes a text file, in a private
folder made for each solve and removed after it (never a fixed name in the
shared temporary folder, which two solves at once would share and anyone
could occupy or point elsewhere).

Public API
----------
:data:`SCIP_LIMIT_STATUSES`, :func:`scip_verdict`, :data:`IPOPT_OPTIONS`,
:func:`ipopt_option_file`.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path
from typing import Iterator, Literal

__all__ = ["IPOPT_OPTIONS", "SCIP_LIMIT_STATUSES", "ScipVerdict", "ipopt_option_file", "scip_verdict"]

ScipVerdict = Literal["optimal", "infeasible", "limit"]

SCIP_LIMIT_STATUSES = frozenset({
    "timelimit", "nodelimit", "totalnodelimit", "stallnodelimit", "gaplimit", "sollimit", "bestsollimit",
    "memlimit", "userinterrupt", "restartlimit", "primallimit", "duallimit",
})
"""SCIP statuses (``Model.getStatus()``) of a solve stopped by a limit: its incumbent, if any, is feasible, not proven."""

IPOPT_OPTIONS = "mumps_pivot_order 0\n"
"""Ipopt options that avoid a heap corruption inside MUMPS seen on some scenes here (SCIP's NLP heuristic)."""


def scip_verdict(status: str) -> ScipVerdict | None:
    """What a SCIP status says about the solve: proven optimal, proven infeasible, stopped by a limit, or None.

    Parameters
    ----------
    status
        SCIP's status name, as ``pyscipopt.Model.getStatus()`` returns it
        (``"optimal"``, ``"infeasible"``, ``"timelimit"``, ...).

    Returns
    -------
    str or None
        ``"optimal"``, ``"infeasible"``, ``"limit"`` (one of
        :data:`SCIP_LIMIT_STATUSES`), or None for anything else
        (``"unbounded"``, ``"inforunbd"``, ``"unknown"``, ...): the caller decides.
    """
    if status in ("optimal", "infeasible"):
        return status  # type: ignore[return-value]
    return "limit" if status in SCIP_LIMIT_STATUSES else None


@contextlib.contextmanager
def ipopt_option_file() -> Iterator[str]:
    """An Ipopt option file holding :data:`IPOPT_OPTIONS`, in a private folder that lives as long as the block.

    Use it around the whole solve (SCIP reads the file when its NLP
    heuristic first runs)::

        with ipopt_option_file() as optfile:
            scip.setParam("nlpi/ipopt/optfile", optfile)
            scip.optimize()

    The folder is made by :func:`tempfile.mkdtemp` (a new name, mode 0700,
    so no other user's file or link can stand in for it) and removed with
    the file when the block ends, however it ends.

    Yields
    ------
    str
        The file's path, for SCIP's parameter ``nlpi/ipopt/optfile``.
    """
    folder = Path(tempfile.mkdtemp(prefix="modcore-ipopt-"))
    try:
        path = folder / "ipopt.opt"
        path.write_text(IPOPT_OPTIONS, encoding="ascii")
        yield str(path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
