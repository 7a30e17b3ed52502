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


def test_ipopt_option_file_lives_in_a_private_folder_for_the_block_only() -> None:
    with ipopt_option_file() as first, ipopt_option_file() as second:
        path = Path(first)
        assert path.read_text() == IPOPT_OPTIONS and "mumps_pivot_order 0" in IPOPT_OPTIONS
        assert first != second  # two solves at once never share the file
        assert path.parent.stat().st_mode & 0o777 == 0o700  # no other user can place a file or link there
    assert not path.exists() and not path.parent.exists()  # removed when the block ends


def test_ipopt_option_file_is_removed_when_the_block_fails() -> None:
    with pytest.raises(RuntimeError), ipopt_option_file() as name:
        raise RuntimeError("solve failed")
    assert not Path(name).parent.exists()


def test_both_scip_routes_read_the_same_definitions() -> None:
    """The scip and cvxpy backends take SCIP's statuses and the Ipopt file from modcore.solver_support only."""
    import modcore_plugins.backends.cvxpy as cvxpy_backend
    import modcore_plugins.backends.scip.backend as scip

    assert scip.scip_verdict is scip_verdict and cvxpy_backend.scip_verdict is scip_verdict
    assert cvxpy_backend._scip_defaults("/x/ipopt.opt") == {"scip_params": {"nlpi/ipopt/optfile": "/x/ipopt.opt"}}
    assert cvxpy_backend._scip_defaults(None) == {}
    assert not hasattr(scip, "_STOPPED") and not hasattr(cvxpy_backend, "_SCIP_LIMITS")
