"""Output paths: refused before the solve, written whole (temporary file, renamed), else to a named fallback.

The solve is replaced by a hand-made correct result (no solver): what is under test is what
happens to the paths before and after it.
"""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

import pytest

from conftest import go_around_scene, run_cli as run, straight_line_result
from modcore import atomic_write
from modcore.atomic_write import (OutputRefused, atomic_write_text, check_output_path, write_with_fallback)
from modcore.planner import Planner
from modcore.scenegen import scene_to_toml
from modcore.solver_support import IPOPT_OPTIONS, ipopt_option_file


@pytest.fixture()
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder with the scene, a config, a sub-folder and a read-only file; the current folder is ``cwd`` in it."""
    (tmp_path / "scene.toml").write_text(scene_to_toml(go_around_scene(), "test"))
    (tmp_path / "config.toml").write_text('backend = "scip"\n')
    (tmp_path / "folder").mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "cwd").mkdir()
    readonly = tmp_path / "readonly.json"
    readonly.write_text("keep")
    readonly.chmod(0o444)
    monkeypatch.chdir(tmp_path / "cwd")
    return tmp_path


@pytest.fixture()
def solves(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Planner.solve replaced by a correct hand-made result; the list records each call."""
    calls: list[str] = []

    def fake_solve(self, scene):  # type: ignore[no-untyped-def]
        calls.append(scene.name)
        result = straight_line_result(scene, through=False)
        result.mip_gap = 0.0
        return result

    monkeypatch.setattr(Planner, "solve", fake_solve)
    return calls


# ---- the check before any work ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("target", "kwargs", "message"),
    [
        ("folder", {}, "--x folder: is a folder"),
        ("missing/r.json", {}, "folder missing does not exist"),
        ("scene.toml", {"reading": ["scene.toml"]}, "is the input file scene.toml this command reads"),
        ("readonly.json", {}, "readonly.json: is read-only"),
        ("/dev/null", {}, "/dev/null: is not a regular file"),
        ("/dev/null", {"suffixes": [".png"]}, "/dev/null: is not a regular file"),
        ("f.gif", {"suffixes": [".png", ".pdf"]}, "unknown suffix '.gif'; use one of .png, .pdf"),
        ("", {}, "--x: an empty path"),
        ("scene.toml/x.json", {}, "scene.toml/x.json: scene.toml is a file, not a folder"),
    ],
)
def test_a_bad_output_path_is_refused_in_one_line(work: Path, target: str, kwargs: dict, message: str) -> None:
    os.chdir(work)
    with pytest.raises(OutputRefused) as caught:
        check_output_path(target, "--x", **kwargs)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_a_figure_without_a_suffix_becomes_png_and_a_good_path_is_kept(work: Path) -> None:
    assert check_output_path(work / "figure", "--plot", suffixes=[".png"]) == work / "figure.png"
    assert check_output_path(work / "out" / "r.json", "--json") == work / "out" / "r.json"
    assert check_output_path("r.json", "--json") == Path("r.json")  # the current folder


def test_the_input_is_recognised_through_another_spelling_and_a_link(work: Path) -> None:
    (work / "link.toml").symlink_to(work / "scene.toml")
    for spelling in (work / "folder" / ".." / "scene.toml", work / "link.toml"):
        with pytest.raises(OutputRefused, match="is the input file"):
            check_output_path(spelling, "--json", reading=[str(work / "scene.toml")])


# ---- written whole or not at all ------------------------------------------------------------------


def test_a_write_that_fails_midway_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "r.json"
    target.write_text("the old result")

    def half(path: Path) -> None:
        path.write_text("half a fi")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError):
        with atomic_write.atomic_output(target) as temporary:
            half(temporary)
    assert target.read_text() == "the old result"
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
    atomic_write_text(target, "new")
    assert target.read_text() == "new" and stat.S_IMODE(target.stat().st_mode) & 0o044  # not mkstemp's 0600


def _failing_replace(monkeypatch: pytest.MonkeyPatch, error: int) -> None:
    def replace(source, destination):  # type: ignore[no-untyped-def]
        raise OSError(error, os.strerror(error), str(destination))

    monkeypatch.setattr(atomic_write.os, "replace", replace)


def test_a_failed_final_write_goes_to_a_named_fallback(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    _failing_replace(monkeypatch, errno.ENOSPC)
    written = write_with_fallback(tmp_path / "sub.json", lambda p: p.write_text("{}"), "result")
    assert written.fallback and written.path.parent == tmp_path and written.path.name.startswith("modcore-result-sub-")
    assert written.path.read_text() == "{}" and "No space left on device" in written.error
    assert "saved instead to" in written.describe("result", tmp_path / "sub.json")
    assert not (tmp_path / "sub.json").exists()


def test_the_fallback_tries_the_next_folder_and_says_so_when_none_takes_it(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    _failing_replace(monkeypatch, errno.EROFS)
    second = tmp_path / "second"
    second.mkdir()
    written = write_with_fallback(tmp_path / "r.json", lambda p: p.write_text("x"), "result",
                                  fallback_dirs=[tmp_path / "missing", second])
    assert written.path.parent == second and written.path.read_text() == "x"
    with pytest.raises(OSError):
        write_with_fallback(tmp_path / "r.json", lambda p: p.write_text("x"), "result",
                            fallback_dirs=[tmp_path / "missing"])


# ---- the commands ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--json", "{W}/folder"], "--json {W}/folder: is a folder"),
        (["--json", "{W}/scene.toml"], "is the input file"),
        (["--config", "{W}/config.toml", "--json", "{W}/config.toml"], "is the input file {W}/config.toml"),
        (["--json", "{W}/readonly.json"], "is read-only"),
        (["--json", "/dev/null"], "is not a regular file"),
        (["--plot", "{W}/f.gif"], "unknown suffix '.gif'"),
        (["--plot", "{W}/folder"], "is a folder"),
        (["--json", "{W}/x.png", "--plot", "{W}/x.png"], "the same file as --json"),
    ],
)
def test_solve_refuses_a_bad_output_before_solving(work: Path, solves: list[str], flags: list[str],
                                                  message: str) -> None:
    flags = [f.replace("{W}", str(work)) for f in flags]
    code, stdout, stderr = run(["solve", str(work / "scene.toml"), *flags])
    assert code == 2 and stdout == "" and solves == []
    assert len(stderr.strip().splitlines()) == 1 and message.replace("{W}", str(work)) in stderr, stderr
    assert (work / "scene.toml").read_text().startswith("#") and (work / "readonly.json").read_text() == "keep"


def test_solve_writes_the_result_and_names_the_figure_it_wrote(work: Path, solves: list[str]) -> None:
    code, stdout, stderr = run(["solve", str(work / "scene.toml"), "--json", "r.json", "--plot", "figure"])
    assert code == 0, stderr
    assert "result written to r.json" in stdout and "figure written to figure.png" in stdout
    assert (work / "cwd" / "figure.png").read_bytes().startswith(b"\x89PNG")
    assert run(["verify", str(work / "scene.toml"), "r.json", "--quiet"])[0] == 0
    assert sorted(p.name for p in (work / "cwd").iterdir()) == ["figure.png", "r.json"]


def test_a_result_whose_write_fails_after_the_solve_is_saved_and_verifies(work: Path, solves: list[str],
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    _failing_replace(monkeypatch, errno.ENOSPC)
    code, stdout, stderr = run(["solve", str(work / "scene.toml"), "--json", str(work / "out" / "r.json"), "--quiet"])
    assert code == 0 and solves == ["go_around"]
    line = stderr.strip()
    assert line.startswith("modcore: warning: result NOT written to") and "No space left on device" in line
    saved = Path(line.rsplit("saved instead to ", 1)[1])
    assert saved.parent == work / "cwd" and saved.suffix == ".json"
    assert run(["verify", str(work / "scene.toml"), str(saved), "--quiet"])[0] == 0


def test_scene_output_is_checked_first_and_written_whole(work: Path) -> None:
    base = ["scene", "random", "--obstacles", "2", "--seed", "3"]
    code, _, stderr = run([*base, "-o", str(work / "folder")])
    assert code == 2 and "-o" in stderr and "is a folder" in stderr
    code, stdout, _ = run([*base, "-o", "s.toml"])
    assert code == 0 and stdout.startswith("scene written to s.toml")
    assert run(["solve", "s.toml", "--json", "s.toml"])[0] == 2  # the scene being read is never overwritten


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--store", "{W}/folder"], "--store {W}/folder: is a folder"),
        (["--store", "{W}/config.toml"], "is not an SQLite file"),
        (["--store", "{W}/scene.toml/runs.db"], "is a file, not a folder"),
        (["--store", "{W}/runs.db", "--csv", "{W}/folder"], "--csv {W}/folder: is a folder"),
        (["--store", "{W}/runs.db", "--csv", "{W}/scene.toml"], "is the input file"),
        (["--store", "{W}/runs.db", "--csv", "{W}/runs.db"], "is the input file"),
        (["--store", "{W}/runs.db", "--figures", "{W}/scene.toml"], "exists and is not a folder"),
    ],
)
def test_bench_refuses_a_bad_store_csv_or_figures_folder_before_any_run(work: Path, flags: list[str], message: str,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    import modcore.bench.runner as runner

    monkeypatch.setattr(runner, "run_matrix", lambda *a, **k: pytest.fail("a run started"))
    flags = [f.replace("{W}", str(work)) for f in flags]
    code, stdout, stderr = run(["bench", "--scene", str(work / "scene.toml"), *flags])
    assert code == 2 and len(stderr.strip().splitlines()) == 1, stderr
    assert message.replace("{W}", str(work)) in stderr, stderr


# ---- no fixed temporary names -----------------------------------------------------------------------


def test_the_ipopt_option_file_lives_in_a_private_folder_for_one_solve() -> None:
    with ipopt_option_file() as first, ipopt_option_file() as second:
        assert first != second
        folder = Path(first).parent
        assert Path(first).read_text() == IPOPT_OPTIONS
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700 and folder.name.startswith("modcore-ipopt-")
    assert not Path(first).parent.exists() and not Path(second).parent.exists()
    with pytest.raises(RuntimeError), ipopt_option_file() as third:
        raise RuntimeError("the solve failed")
    assert not Path(third).parent.exists()


def test_nothing_in_the_core_or_plugins_uses_a_fixed_temporary_name() -> None:
    root = Path(__file__).resolve().parents[1]
    for folder in ("modcore", "plugins"):
        for path in (root / folder).rglob("*.py"):
            text = path.read_text()
            assert "gettempdir()) /" not in text and "modcore-ipopt.opt" not in text, path


def test_a_result_of_the_cli_is_json_with_the_spec_keys(work: Path, solves: list[str]) -> None:
    run(["solve", str(work / "scene.toml"), "--json", "r.json", "--quiet"])
    data = json.loads((work / "cwd" / "r.json").read_text())
    assert {"scene", "status", "objective", "displacements", "tau"} <= set(data)


def test_bench_figures_that_cannot_be_written_are_one_line_and_name_the_store(work: Path,
                                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    import modcore.bench.figures as figures

    def full_disk(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(figures, "write_figures", full_disk)
    code, _, stderr = run(["bench", "--report-only", "--store", str(work / "runs.db"), "--figures", str(work / "figs")])
    assert code == 2 and len(stderr.strip().splitlines()) == 1, stderr
    assert "No space left on device" in stderr and f"every run is in {work / 'runs.db'}" in stderr
