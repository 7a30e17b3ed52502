"""modcore.solver_support: SCIP's status names and the Ipopt option file, one definition for both SCIP routes."""

from __future__ import annotations

from pathlib import Path

import pytest

from modcore.solver_support import IPOPT_OPTIONS, SCIP_LIMIT_STATUSES, ipopt_option_file, scip_verdict


@pytest.mark.parametrize(("status", "verdict"), [
    ("optimal", "optimal"), ("infeasible", "infeasible"), ("timelimit", "limit"), ("gaplimit", "limit"),
    ("primallimit", "limit"), ("duallimit", "limit"), ("userinterrupt", "limit"),
    ("unbounded", None), ("inforunbd", None), ("unknown", None), ("", None),
])
def test_scip_verdict(status: str, verdict: str | None) -> None:
    assert scip_verdict(status) == verdict


def test_limits_are_never_a_proof() -> None:
    assert not {"optimal", "infeasible"} & SCIP_LIMIT_STATUSES


def test_ipopt_option_file_is_written_once_with_the_workaround() -> None:
    path = Path(ipopt_option_file())
    assert path.read_text() == IPOPT_OPTIONS and "mumps_pivot_order 0" in IPOPT_OPTIONS
    assert ipopt_option_file() == str(path)


def test_both_scip_routes_read_the_same_definitions() -> None:
    """The scip and cvxpy backends take SCIP's statuses and the Ipopt file from modcore.solver_support only."""
    import modcore_plugins.backends.cvxpy as cvxpy_backend
    import modcore_plugins.backends.scip.backend as scip

    assert scip.scip_verdict is scip_verdict and cvxpy_backend.scip_verdict is scip_verdict
    assert cvxpy_backend._scip_defaults() == {"scip_params": {"nlpi/ipopt/optfile": ipopt_option_file()}}
    assert not hasattr(scip, "_STOPPED") and not hasattr(cvxpy_backend, "_SCIP_LIMITS")
