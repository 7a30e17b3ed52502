"""``--animate``: one frame per step with robot and obstacles where the plan has them; bad paths refused before work."""

from __future__ import annotations


import numpy as np
import pytest
from PIL import Image

from conftest import run_cli as run
from modcore.animate import AnimationFrames, animation_path, ffmpeg_path, write_animation
from modcore.atomic_write import OutputRefused
from modcore.scenegen import scene_to_toml
from test_plot_figures import HORIZON, pushed_case


def test_the_gif_has_one_frame_per_step(tmp_path):
    scene, result = pushed_case()
    path = tmp_path / "plan.gif"
    assert write_animation(scene, result, path, dpi=40) == HORIZON
    with Image.open(path) as image:
        assert image.format == "GIF" and image.n_frames == HORIZON


def test_each_frame_puts_robot_and_obstacles_where_the_plan_has_them():
    scene, result = pushed_case()
    frames = AnimationFrames(scene, result)
    try:
        for k in (0, 2, HORIZON - 1):
            frames.draw(k)
            robot = frames.robot.get_xy()
            assert (robot[:, 0].min() + robot[:, 0].max()) / 2 == pytest.approx(result.robot[k, 0])
            body = next(b for b, _, _, name, _ in frames.obstacles if name.get_text() == "P")
            ys = body.get_xy()[:, 1]
            assert (ys.min() + ys.max()) / 2 == pytest.approx(result.obstacles["P"][k, 1])
            assert (body.get_facecolor()[:3] == pytest.approx((0.0, 1.0, 1.0))) == (k >= 2)  # cyan once pushed
            noise = next(b for b, _, _, name, _ in frames.obstacles if name.get_text() == "N")
            assert noise.get_facecolor()[:3] != pytest.approx((0.0, 1.0, 1.0))  # 4 mm is not a push
            assert f"step {k + 1} of {HORIZON}" in frames.ax.get_title()
        labels = [t.get_text() for t in frames.figure.legends[0].get_texts()]
        for expected in ("robot footprint", "robot path so far", "obstacle moved > 1 cm", "obstacle, not moved yet",
                         "fixed obstacle", "robot bounds box", "start", "goal"):
            assert expected in labels
    finally:
        frames.close()


@pytest.mark.parametrize("target, fragment", [("plan.avi", "suffix '.avi'"), ("plan", "no suffix"),
                                              ("plan.png", "suffix '.png'")])
def test_an_animation_path_without_gif_or_mp4_is_refused(tmp_path, target, fragment):
    with pytest.raises(OutputRefused, match="--animate") as refused:
        animation_path(str(tmp_path / target))
    assert fragment in str(refused.value) and ".gif or .mp4" in str(refused.value)
    assert animation_path(str(tmp_path / "plan.gif")) == tmp_path / "plan.gif"


def test_solve_refuses_a_bad_animate_suffix_before_solving(tmp_path, monkeypatch):
    import modcore.planner

    def no_solve(self, scene):  # type: ignore[no-untyped-def]
        raise AssertionError("the solve started")

    monkeypatch.setattr(modcore.planner.Planner, "solve", no_solve)
    scene, _ = pushed_case()
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text(scene_to_toml(scene), encoding="utf-8")
    code, out, err = run(["solve", str(scene_file), "--animate", str(tmp_path / "plan.avi")])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("modcore: error: --animate") and "'.avi'" in err
    assert list(tmp_path.iterdir()) == [scene_file]


def test_plot_command_animates_a_result_file(tmp_path):
    scene, result = pushed_case()
    scene_file, result_file = tmp_path / "scene.toml", tmp_path / "result.json"
    scene_file.write_text(scene_to_toml(scene), encoding="utf-8")
    result_file.write_text(result.to_json(), encoding="utf-8")
    code, out, err = run(["plot", str(scene_file), str(result_file), str(tmp_path / "plan.png"),
                          "--animate", str(tmp_path / "plan.gif")])
    assert code == 0, err
    assert f"animation written to {tmp_path / 'plan.gif'}" in out and "figure written to" in out
    with Image.open(tmp_path / "plan.gif") as image:
        assert image.n_frames == HORIZON
    code, _, err = run(["plot", str(scene_file), str(result_file), "--animate", str(tmp_path / "plan.webm")])
    assert code == 2 and "'.webm'" in err and err.count("\n") == 1
    code, _, err = run(["plot", str(scene_file), str(result_file)])
    assert code == 2 and "--animate" in err and err.count("\n") == 1


@pytest.mark.skipif(ffmpeg_path() is None, reason="no ffmpeg: neither on the PATH nor imageio-ffmpeg (modcore[video])")
def test_the_mp4_has_one_frame_per_step(tmp_path):
    import subprocess

    scene, result = pushed_case()
    path = tmp_path / "plan.mp4"
    assert write_animation(scene, result, path, dpi=40) == HORIZON
    probe = subprocess.run([ffmpeg_path(), "-i", str(path), "-map", "0:v:0", "-c", "copy", "-f", "null", "-"],
                           capture_output=True, text=True, timeout=60)
    frames = [line for line in probe.stderr.splitlines() if line.startswith("frame=")]
    assert frames and int(frames[-1].split("frame=")[1].split()[0]) == HORIZON


def test_frame_positions_follow_the_result_arrays():
    """The animation's robot path so far is the result's first k + 1 positions."""
    scene, result = pushed_case()
    frames = AnimationFrames(scene, result)
    try:
        frames.draw(4)
        xs, ys = frames.travelled.get_data()
        assert np.allclose(xs, result.robot[:5, 0]) and np.allclose(ys, result.robot[:5, 1])
    finally:
        frames.close()


def test_an_mp4_without_ffmpeg_is_refused_naming_the_extra(tmp_path, monkeypatch):
    import modcore.animate

    monkeypatch.setattr(modcore.animate, "ffmpeg_path", lambda: None)
    with pytest.raises(OutputRefused) as refused:
        animation_path(str(tmp_path / "plan.mp4"))
    assert "needs ffmpeg" in str(refused.value) and 'pip install "modcore[video]"' in str(refused.value)
    assert "\n" not in str(refused.value)
