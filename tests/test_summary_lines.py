"""``modcore solve``'s summary means what it says: obstacles named as moved above a threshold, every solve's time."""

from __future__ import annotations

import argparse
import contextlib
import io

import pytest

from modcore.cli import main
from modcore.cli.solve import moved_line, summary, time_line
from modcore.config import DEFAULT_MOVED_THRESHOLD, SolveConfig, config_from_dict, load_config
from modcore.errors import ConfigError
from test_plot_figures import pushed_case

NO_FILES = argparse.Namespace(json=None, plot=None)


def test_the_default_threshold_is_a_centimetre_well_above_solver_tolerance():
    from modcore.verify import DEFAULT_TOLERANCE

    assert DEFAULT_MOVED_THRESHOLD == 0.01 and DEFAULT_MOVED_THRESHOLD >= 1000 * DEFAULT_TOLERANCE
    assert SolveConfig().moved_threshold == DEFAULT_MOVED_THRESHOLD


def test_moved_names_only_the_pushes_above_the_threshold_and_counts_the_rest():
    _, result = pushed_case(noise=0.004)  # P pushed 1 m, N moved 4 mm, F and K fixed (not moved at all)
    assert moved_line(result) == "moved: P by 1 m; 1 obstacle moved < 1 cm (not named; --moved-threshold)"
    assert moved_line(result, 0.001) == "moved: P by 1 m, N by 0.004 m"
    assert moved_line(result, 1.5) == ("moved: none by more than 1.5 m; 2 obstacles moved < 1.5 m "
                                       "(not named; --moved-threshold)")
    _, still = pushed_case(noise=0.0)
    still.obstacles["P"][:] = still.obstacles["P"][0]
    assert moved_line(still) == "moved: none by more than 1 cm"


def test_the_summary_uses_the_threshold_it_is_given():
    scene, result = pushed_case(noise=0.004)
    assert "  moved: P by 1 m; 1 obstacle moved < 1 cm" in summary(scene, result, NO_FILES)
    assert "  moved: P by 1 m, N by 0.004 m\n" in summary(scene, result, NO_FILES, moved_threshold=0.001)


def test_the_time_line_states_the_strategy_the_exact_solve_and_the_total():
    scene, result = pushed_case()
    assert time_line(result) == "time: 1.50 s uniform m=2"
    result.extra["J_star_seconds"] = 3.25
    assert time_line(result) == "time: 1.50 s uniform m=2 + 3.25 s exact solve (--compare-exact) = 4.75 s"
    line = time_line(result, {"solve": 4.9, "total": 5.31})
    assert line.startswith("time: 1.50 s uniform m=2 + 3.25 s exact solve (--compare-exact); 5.31 s total wall time")
    text = summary(scene, result, NO_FILES, timing={"solve": 4.9, "total": 5.31})
    assert text.splitlines()[0].startswith("scene 'pushes': feasible in 1.50 s sliced + 3.25 s exact = 4.75 s")
    assert "  " + line in text.splitlines()


def test_moved_threshold_is_a_config_key_and_a_flag_checked_for_its_domain(tmp_path):
    assert config_from_dict({"moved-threshold": 0.05}).moved_threshold == 0.05
    path = tmp_path / "config.toml"
    path.write_text("moved_threshold = 0.2\n", encoding="utf-8")
    assert load_config(path).moved_threshold == 0.2
    for bad, why in ((-0.1, "must be >= 0 metres"), ("1 cm", "must be a finite number"), (float("nan"), "finite")):
        with pytest.raises(ConfigError, match="moved_threshold") as refused:
            config_from_dict({"moved_threshold": bad}, "cfg.toml")
        assert why in str(refused.value) and str(refused.value).startswith("cfg.toml: moved_threshold:")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(["solve", str(path), "--moved-threshold", "-1"])
        except SystemExit as exc:
            code = exc.code
    assert code == 2 and "--moved-threshold" in err.getvalue()
