"""Start-up: ``import modcore`` and the command line import numpy, scipy and shapely only when a command needs them."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

import modcore
from modcore.model import MIQPModel

HEAVY = ("numpy", "scipy", "scipy.sparse", "shapely", "pluggy", "importlib.metadata")


def _fresh(code: str) -> list[str]:
    """The heavy modules imported by ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_every_public_name_is_there_and_is_its_modules_own() -> None:
    homes = {"Status": "modcore.backend", "SolveConfig": "modcore.config", "load_config": "modcore.config",
             "ModcoreError": "modcore.errors", "Planner": "modcore.planner", "solve": "modcore.planner",
             "Result": "modcore.result", "ObstacleSpec": "modcore.scene", "RobotSpec": "modcore.scene",
             "Scene": "modcore.scene", "Weights": "modcore.scene", "load_scene": "modcore.scene_io",
             "Verification": "modcore.verify", "verify": "modcore.verify"}
    assert sorted(modcore.__all__) == sorted(homes)
    for name, home in homes.items():
        assert getattr(modcore, name) is getattr(importlib.import_module(home), name), name
        namespace: dict[str, object] = {}
        exec(f"from modcore import {name}", namespace)
        assert namespace[name] is getattr(modcore, name)
    assert set(modcore.__all__) <= set(dir(modcore))
    assert modcore.__version__


def test_a_function_named_like_its_submodule_stays_the_function() -> None:
    """``modcore.verify`` is the verifier function, whichever of the two is imported first."""
    code = ("import modcore.verify\nimport modcore\nfrom modcore import verify\n"
            "assert callable(verify) and verify is modcore.verify and verify.__name__ == 'verify', verify\n")
    assert "numpy" in _fresh(code)  # the verifier ran its imports; the asserts above ran in that interpreter
    assert callable(modcore.verify) and modcore.verify.__module__ == "modcore.verify"


def test_an_unknown_name_is_an_attribute_error() -> None:
    try:
        modcore.no_such_name  # type: ignore[attr-defined]  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("modcore.no_such_name did not raise")


def test_import_modcore_and_the_command_line_stay_light() -> None:
    assert _fresh("import modcore") == []
    assert _fresh("import modcore.cli\nmodcore.cli.build_parser()") == []
    schema_help = ("import contextlib, io, modcore.cli\n"
                   "with contextlib.redirect_stdout(io.StringIO()):\n"
                   "    try:\n"
                   "        modcore.cli.main(['schema', '--help'])\n"
                   "    except SystemExit:\n"
                   "        pass\n")
    assert _fresh(schema_help) == []


# ---- the model without scipy: the arrays a solve reads are the scipy matrices' own ---------------------


def _model_with_repeats() -> MIQPModel:
    """A model whose rows and P repeat entries (summed), with one repeat summing to zero, and an empty row."""
    import numpy as np

    m = MIQPModel()
    x = m.add_variables("x", (5,), lower=-3.0, upper=4.0)
    m.add_variables("b", (2,), binary=True)
    m.add_rows("pairs", [(1.0, x[:4]), (2.0, x[1:]), (-1.0, x[:4])], lower=0.0)  # x[:4] cancels: explicit zeros
    m.add_rows("again", [(0.5, x[[4, 0, 4]]), (1.5, x[[4, 2, 2]])], upper=[1.0, 2.0, 3.0])
    m.add_rows("empty", [], lower=-1.0)
    m.add_squares(x[[0, 2, 2]], [1.0, 0.5, 0.25])
    m.add_quadratic(np.array([0, 1, 3, 3]), np.array([1, 0, 3, 3]), [0.2, 0.2, 1.0, -1.0])  # P[3, 3] sums to 0
    m.add_linear(x[[1, 4]], [1.0, -2.0])
    m.add_constant(3.5)
    return m


def test_the_row_arrays_are_a_csr_matrixs_own() -> None:
    import numpy as np

    m = _model_with_repeats()
    a = m.A.tocsr()
    indptr, indices, data = m.row_arrays()
    np.testing.assert_array_equal(indptr, a.indptr)
    np.testing.assert_array_equal(indices, a.indices)
    np.testing.assert_array_equal(data, a.data)
    assert m.summary()["nonzeros"] == a.nnz and m.summary()["quadratic_nonzeros"] == m.P.nnz


def test_the_objective_without_scipy_is_the_matrix_objective() -> None:
    import numpy as np

    m = _model_with_repeats()
    np.testing.assert_allclose(m.p_diagonal(), m.P.diagonal(), rtol=0, atol=0)
    assert m.has_quadratic_objective and not m.is_separable  # the 0.2 pair is off the diagonal
    for x in np.random.default_rng(3).uniform(-3, 4, size=(5, m.n_variables)):
        assert m.objective_value(x) == pytest.approx(0.5 * x @ (m.P @ x) + m.q @ x + m.constant, rel=1e-13, abs=1e-13)
    only_zero = type(m)()
    y = only_zero.add_variables("y", (2,))
    only_zero.add_quadratic(y, y, [1.0, 0.0])
    only_zero.add_quadratic(y[:1], y[:1], -1.0)  # sums to zero: stored, but no quadratic objective
    assert only_zero.P.nnz == 2 and not only_zero.has_quadratic_objective and only_zero.is_separable


@pytest.mark.solver
def test_a_cplex_solve_imports_no_scipy(tmp_path: Path) -> None:
    """cplex reads the rows as arrays: its whole solve, verified and written, never imports scipy (0.1-0.15 s)."""
    import importlib.util
    import re

    if importlib.util.find_spec("cplex") is None:
        pytest.skip("cplex is not installed (pip install \"modcore[cplex]\")")
    fig2 = (Path(__file__).resolve().parents[1] / "examples" / "scenes" / "fig2.toml").read_text()
    scene = tmp_path / "fig2_t8.toml"  # small enough for the Community Edition
    scene.write_text(re.sub(r"(?m)^horizon\s*=\s*\d+", "horizon = 8", fig2, count=1))
    out = tmp_path / "result.json"
    code = ("import contextlib, io, modcore.cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    code = modcore.cli.main(['solve', {str(scene)!r}, '--backend', 'cplex', '--encoding', 'bigm',"
            f" '--time-limit', '20', '--json', {str(out)!r}, '--quiet'])\n"
            "assert code == 0, code\n")
    assert [m for m in _fresh(code) if m.startswith("scipy")] == []
    result = json.loads(out.read_text())
    assert result["status"] == "optimal" and result["verification"]["ok"] is True
