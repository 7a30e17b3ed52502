"""Every option validated up front with its domain (issue 18.4); the time limit covers the whole command (18.5)."""

from __future__ import annotations

import contextlib
import io
import time
from pathlib import Path

import pytest

from conftest import VALID_SCENE_TOML, make_scene, write_scene
from modcore.backend import BackendResult, Status
from modcore.cli import main
from modcore.config import SolveConfig
from modcore.errors import ConfigError, SceneError
from modcore.options import COMMON_SOLVE_OPTIONS, SEED_MAX, declaration_problems, solve_option_spec
from modcore.plugin import default_registry
from modcore.planner import Planner
from modcore.scene_io import load_scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenes"


def run(argv: list[str]) -> tuple[int, str]:
    """``modcore ARGV`` in this process: exit code and stderr."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = int(exc.code or 0)
    return code, err.getvalue()


def _one_line(stderr: str, *fragments: str) -> None:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.mark.parametrize(
    ("flags", "fragments"),
    [
        (["--threads", "100000"], ["--threads", "<= 1024"]),
        (["--seed", "99999999999"], ["--seed", f"<= {SEED_MAX}"]),
        (["--time-limit", "1e300"], ["--time-limit", "<= 1e+09"]),
        (["--mip-gap", "1e300"], ["--mip-gap", "<= 1e+20"]),
        (["--threads", "65"], ["threads (--threads)", "[1, 64]", "backend 'scip'"]),
        (["--threads", "257", "--backend", "cpsat"], ["threads (--threads)", "[1, 256]", "backend 'cpsat'"]),
        (["--max-model-size", "-1"], ["--max-model-size", ">= 0"]),
    ],
)
def test_an_option_outside_its_domain_exits_2_naming_it_and_its_range(tmp_path: Path, flags: list[str],
                                                                      fragments: list[str]) -> None:
    scene = write_scene(tmp_path, VALID_SCENE_TOML)
    code, stderr = run(["solve", str(scene), *flags])
    assert code == 2
    _one_line(stderr, "modcore: error:", *fragments)


def test_a_config_file_is_held_to_the_same_domains(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, VALID_SCENE_TOML)
    for text, fragment in (("threads = 100000\n", "threads: must be an int in [1, 1024]"),
                           ("seed = 99999999999\n", "seed: must be an int in [0, 2147483647]"),
                           ("time_limit = 1e300\n", "time_limit: must be a finite float in (0, 1e+09]")):
        config = tmp_path / "config.toml"
        config.write_text(text)
        code, stderr = run(["solve", str(scene), "--config", str(config)])
        assert code == 2
        _one_line(stderr, str(config), fragment)


def test_an_unknown_flag_names_the_command_once(tmp_path: Path) -> None:
    scene = write_scene(tmp_path, VALID_SCENE_TOML)
    code, stderr = run(["solve", str(scene), "--colour", "red"])
    assert code == 2
    _one_line(stderr, "unrecognized arguments: --colour red", "(see 'modcore solve --help')")
    code, stderr = run(["--colour"])
    assert code == 2 and "modcore modcore" not in stderr
    _one_line(stderr, "(see 'modcore --help')")


def test_the_python_api_refuses_a_backend_domain_before_any_build() -> None:
    with pytest.raises(ConfigError, match=r"threads \(--threads\) must be an int in \[1, 64\] for backend 'scip'"):
        Planner(SolveConfig(threads=65))
    with pytest.raises(ConfigError, match="seed: must be an int in"):
        SolveConfig(seed=2**31)
    Planner(SolveConfig(threads=64, seed=SEED_MAX, time_limit=1e9))  # the edges are accepted


def test_every_backend_declares_sound_solve_domains_inside_the_common_ones() -> None:
    registry = default_registry()
    for name in registry.names("backend"):
        cls = registry.entries["backend"][name].cls
        spec = solve_option_spec(cls)
        assert set(COMMON_SOLVE_OPTIONS) <= set(spec), name
        holder = type("Holder", (), {"option_spec": spec})
        assert declaration_problems(holder) == [], (name, declaration_problems(holder))
        for key, common in COMMON_SOLVE_OPTIONS.items():
            own = spec[key]
            assert (own.high or own.below or float("inf")) <= (common.high or common.below or float("inf")), (name, key)


def test_scip_accepts_the_edges_of_its_declared_domains() -> None:
    pyscipopt = pytest.importorskip("pyscipopt")
    spec = solve_option_spec(default_registry().get("backend", "scip"))
    model = pyscipopt.Model()
    model.hideOutput()
    model.setParam("lp/threads", spec["threads"].high)
    model.setParam("randomization/randomseedshift", spec["seed"].high)
    model.setParam("limits/time", spec["time_limit"].high)
    model.setParam("limits/gap", spec["mip_gap"].high)


# ---- the time limit covers the whole command -----------------------------------------------------------
class RecordingPlanner(Planner):
    """A Planner whose backend call records the time limit it is given and finds nothing (no solver runs)."""

    def __init__(self, config: SolveConfig) -> None:
        super().__init__(config)
        self.limits: list[float | None] = []

    def _call_backend(self, built, options, backend=None):  # type: ignore[no-untyped-def, override]
        self.limits.append(options.time_limit)
        return BackendResult(Status.NO_SOLUTION, message="recorded")


def test_each_window_gets_what_is_left_of_the_whole_limit() -> None:
    scene = make_scene(horizon=9)
    planner = RecordingPlanner(SolveConfig(time_limit=30.0, slices=2))
    planner.solve(scene)
    assert planner.limits and all(limit is not None and 0 < limit <= 30.0 for limit in planner.limits)
    assert planner.remaining_seconds() is None  # the deadline ends with the solve
    planner.limits.clear()
    planner._deadline = time.perf_counter() + 2.0  # noqa: SLF001 - as if 28 s were spent already
    planner.solve_window(scene, time_limit=30.0)
    assert planner.limits[0] <= 2.0


def test_a_build_that_uses_up_the_limit_ends_cleanly_without_the_solver(monkeypatch: pytest.MonkeyPatch) -> None:
    import modcore.planner

    real_build = modcore.planner.build_model

    def slow_build(*args, **kwargs):  # type: ignore[no-untyped-def]
        time.sleep(0.5)  # a build slower than the whole limit
        return real_build(*args, **kwargs)

    monkeypatch.setattr(modcore.planner, "build_model", slow_build)
    planner = RecordingPlanner(SolveConfig(time_limit=0.2))
    result = planner.solve(make_scene())
    assert result.status is Status.NO_SOLUTION and not result.has_solution
    assert "time limit reached before the solver started" in result.message
    assert planner.limits == []


def test_a_model_that_cannot_be_built_in_the_limit_is_refused_up_front() -> None:
    scene = load_scene(EXAMPLES / "corridor.toml").replace(horizon=20000)
    with pytest.raises(SceneError) as info:
        RecordingPlanner(SolveConfig(time_limit=0.1, max_model_size=0)).solve(scene)
    assert info.value.key == "horizon" and "too large to build in the time limit" in str(info.value)
