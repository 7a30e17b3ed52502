"""``python -m mypy modcore`` is clean (issue 17.5): the core's type hints, which it ships (``py.typed``), hold.

The configuration is ``[tool.mypy]`` in ``pyproject.toml``.  mypy's cache goes to pytest's cache folder
(``.pytest_cache``, so a second run takes seconds), or to a temporary folder when pytest's cache is off:
never into the repository's top folder.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MYPY_TIMEOUT = 600.0
"""A cold run takes ~20 s of CPU; the timeout only stops a hung run."""


def _cache_dir(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    """pytest's persistent cache folder for mypy, or ``tmp_path`` under ``-p no:cacheprovider``."""
    cache = getattr(request.config, "cache", None)
    return Path(cache.mkdir("mypy")) if cache is not None else tmp_path / "mypy_cache"


def test_mypy_is_clean_on_the_core(request: pytest.FixtureRequest, tmp_path: Path) -> None:
    """mypy with the project's configuration finds no error in ``modcore/``; its report is shown when it does."""
    pytest.importorskip("mypy", reason="mypy is not installed (it is in the test extra: pip install -e '.[test]')")
    command = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
               "--cache-dir", str(_cache_dir(request, tmp_path)), "modcore"]
    run = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=MYPY_TIMEOUT)
    assert run.returncode == 0, (
        f"`python -m mypy modcore` exited {run.returncode}; fix the errors (a `# type: ignore[code]` only "
        f"with its reason, where a fix would change behaviour):\n{run.stdout}{run.stderr}"
    )
    assert "Success: no issues found" in run.stdout, run.stdout + run.stderr
