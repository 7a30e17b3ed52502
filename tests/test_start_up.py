"""Start-up: ``import modcore`` and the command line import numpy, scipy and shapely only when a command needs them."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import modcore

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
