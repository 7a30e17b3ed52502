"""Two solves started at once in one folder both succeed: no temporary name is shared or fixed (issue 18.3)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import VALID_SCENE_TOML

pytest.importorskip("pyscipopt")


@pytest.mark.solver
def test_two_solves_at_once_in_one_folder_both_succeed(tmp_path: Path) -> None:
    (tmp_path / "scene.toml").write_text(VALID_SCENE_TOML)
    private_tmp = tmp_path / "tmp"
    private_tmp.mkdir()
    (private_tmp / "modcore-ipopt.opt").mkdir()  # the old fixed name, occupied: it broke every SCIP solve
    (private_tmp / "modcore-ipopt.opt" / "ipopt.opt").symlink_to("/etc/passwd")
    env = {**os.environ, "TMPDIR": str(private_tmp)}
    command = [sys.executable, "-m", "modcore.cli", "solve", "scene.toml", "--time-limit", "60", "--quiet"]
    runs = [subprocess.Popen([*command, "--json", f"{name}.json"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for name in ("a", "b")]
    outcomes = [run.communicate(timeout=300) for run in runs]
    for run, (stdout, stderr) in zip(runs, outcomes):
        assert run.returncode == 0, stderr
        assert "Traceback" not in stderr
    for name in ("a", "b"):
        verified = subprocess.run([sys.executable, "-m", "modcore.cli", "verify", "scene.toml", f"{name}.json"],
                                  cwd=tmp_path, capture_output=True, text=True)
        assert verified.returncode == 0, verified.stdout + verified.stderr
    assert sorted(p.name for p in private_tmp.iterdir()) == ["modcore-ipopt.opt"]  # every private folder removed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.json", "scene.toml", "tmp"]
