"""Animations (issue 6): frames and sizes of a GIF, the drawn tool point against FK, the CLI."""

from __future__ import annotations

import io
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from scarasim.views import animation
from scarasim import cli
from scarasim.motion import scenarios
from scarasim.common.errors import InputError, ScarasimError
from scarasim.sim.simulation import kinematic_run

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"


@pytest.fixture(scope="module")
def paper3(paper):
    """Paper case 3 (quintic over 1.5 s, to 2.5 s) as a kinematic run, and its reference."""
    ref = scenarios.paper_reference(paper, "paper-3")
    return kinematic_run(paper, ref), ref


def _cli(argv):
    return cli.main(argv)


# --------------------------------------------------------------------------- geometry


def test_skeleton_points_by_hand(paper, cobra):
    # theta1 = 30 deg, theta2 = 90 deg: elbow at L1 (cos 30, sin 30); the fore arm points at
    # 120 deg, so the wrist is elbow + L2 (cos 120, sin 120)
    q = [math.radians(30), math.radians(90), 0.02, math.radians(10)]
    s = animation.robot_skeleton(paper, q)
    c30, s30 = math.sqrt(3) / 2, 0.5
    elbow = (0.25 * c30, 0.25 * s30, 0.0)
    wrist = (elbow[0] + 0.15 * -0.5, elbow[1] + 0.15 * c30, 0.0)
    assert s["shoulder"].tolist() == [0.0, 0.0, 0.0]
    assert s["elbow"] == pytest.approx(elbow, abs=1e-15)
    assert s["wrist"] == pytest.approx(wrist, abs=1e-15)
    assert s["flange"] == pytest.approx((wrist[0], wrist[1], -0.02), abs=1e-15)
    assert s["tool"] == pytest.approx(paper.fk(q)[:3, 3], abs=1e-15)
    # quill rod: stroke 0.075 m + 10 % of L2 = 0.09 m above the flange
    assert s["quill_top"][2] - s["flange"][2] == pytest.approx(0.09)
    assert s["tool_axis"] == pytest.approx((math.cos(math.radians(130)),
                                            math.sin(math.radians(130))))
    # Cobra 600: arm plane at d1 = 0.387 m, so the tool is at 0.387 - d3
    sc = animation.robot_skeleton(cobra, [0.0, 0.0, 0.1, 0.0])
    assert sc["elbow"] == pytest.approx((0.325, 0.0, 0.387))
    assert sc["tool"] == pytest.approx((0.6, 0.0, 0.287))
    batch = animation.robot_skeleton(paper, np.zeros((5, 4)))
    assert batch["tool"].shape == (5, 3) and batch["tool_axis"].shape == (5, 2)


def test_frame_times_by_hand():
    t = animation.frame_times(0.0, 2.5, 10)
    assert t.size == 26 and t[-1] == pytest.approx(2.5) and t[1] == pytest.approx(0.1)
    assert animation.frame_times(0.0, 2.5, 4).size == 11  # 0, 0.25, ..., 2.5
    assert animation.frame_times(0.0, 1.0, 3).size == 4  # 0, 1/3, 2/3, 1
    with pytest.raises(InputError, match="positive"):
        animation.frame_times(0.0, 1.0, 0)
    with pytest.raises(InputError, match="lower --fps"):
        animation.frame_times(0.0, 1000.0, 120)


# --------------------------------------------------------------------------- GIF


def test_gif_frames_size_and_timing(paper, paper3, tmp_path):
    run, _ = paper3
    out = tmp_path / "paper3.gif"
    bar = io.StringIO()
    written = animation.animate(run, paper, out, fps=4, view="both", size=(320, 240),
                                progress=bar)
    assert written == out
    from PIL import Image

    with Image.open(out) as img:
        assert img.format == "GIF"
        assert img.size == (320, 240)
        assert img.n_frames == 11  # 2.5 s at 4 frames/s, both ends included
        assert img.info["duration"] == 250  # ms per frame: real-time playback
        img.seek(10)
        last = np.asarray(img.convert("RGB"))
        img.seek(0)
        first = np.asarray(img.convert("RGB"))
    assert last.shape == (240, 320, 3)
    assert np.any(first != last)  # the robot moved
    assert "11/11 frames" in bar.getvalue()
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def _pixel_centroid(rgb: np.ndarray, color: str) -> tuple[float, float]:
    target = np.array([int(color[i:i + 2], 16) for i in (1, 3, 5)])
    rows, cols = np.nonzero(np.all(rgb == target, axis=-1))
    assert rows.size > 0, f"no pixel of colour {color} on the frame"
    return float(cols.mean()), float(rows.mean())


@pytest.mark.parametrize("view", ["top", "side", "both"])
def test_drawn_tool_point_matches_fk(paper, paper3, view):
    run, ref = paper3
    anim = animation.RobotAnimation(paper, run, view=view, fps=10, size=(640, 480)
                                    if view != "both" else (1000, 500))
    try:
        for k in (0, 7, 13, 25):
            t_k = 0.1 * k
            # independent: the reference polynomial at the frame time, through robot.fk
            T = paper.fk(ref.evaluate(t_k)[0])
            rgb = anim.rgb(k)
            for name, ax in anim.axes.items():
                u = (T[0, 3], T[1, 3] if name == "top" else T[2, 3])  # (x, y) or (x, z)
                data = anim.artists[name]["tool"].get_data()
                assert (data[0][0], data[1][0]) == pytest.approx(u, abs=1e-9), (name, k)
                # the marker's pixels sit where the axes put the FK point
                px, py = ax.transData.transform(u)
                cx, cy = _pixel_centroid(rgb, animation.TOOL_COLOR)
                if len(anim.axes) == 2:  # two markers: take the one on this axes' side
                    half = rgb.shape[1] // 2
                    part = rgb[:, :half] if name == "top" else rgb[:, half:]
                    cx, cy = _pixel_centroid(part, animation.TOOL_COLOR)
                    cx += 0 if name == "top" else half
                assert cx == pytest.approx(px - 0.5, abs=1.5), (name, k)
                assert cy == pytest.approx(rgb.shape[0] - py - 0.5, abs=1.5), (name, k)
        if view == "both":
            ARTIFACTS.mkdir(exist_ok=True)
            from PIL import Image

            Image.fromarray(anim.rgb(13)).save(ARTIFACTS / "animation_frame_both.png")
    finally:
        anim.close()


def test_3d_view_tool_point_matches_fk(paper, paper3, tmp_path):
    run, ref = paper3
    anim = animation.RobotAnimation(paper, run, view="3d", fps=10)
    try:
        anim.draw(9)
        x, y, z = (v[0] for v in anim.artists["3d"]["tool"].get_data_3d())
        assert (x, y, z) == pytest.approx(paper.fk(ref.evaluate(0.9)[0])[:3, 3], abs=1e-9)
        assert anim.rgb().shape == (560, 640, 3)
    finally:
        anim.close()


def test_quill_travel_shows_in_side_view(paper, tmp_path):
    # a plunge of the quill by 60 mm: the drawn flange and tool follow d3 down
    from scarasim.motion import trajectory

    ref = trajectory.quintic(paper, [0.3, 1.2, 0.0, 0.0], [0.3, 1.2, 0.06, 0.0], 1.0)
    run = kinematic_run(paper, ref)
    anim = animation.RobotAnimation(paper, run, view="side", fps=5)
    try:
        anim.draw(anim.n_frames - 1)
        (x0, x1), (z0, z1) = anim.artists["side"]["quill"].get_data()
        assert z1 == pytest.approx(-0.06, abs=1e-12)  # flange at d1 - d3
        assert z0 == pytest.approx(-0.06 + 0.09, abs=1e-12)  # rod length 0.09 m
        assert anim.artists["side"]["tool"].get_data()[1][0] == pytest.approx(-0.06, abs=1e-12)
    finally:
        anim.close()


# --------------------------------------------------------------------------- bad inputs


def test_bad_inputs(paper, paper3, tmp_path, monkeypatch):
    run, _ = paper3
    with pytest.raises(InputError, match="view must be one of"):
        animation.animate(run, paper, tmp_path / "a.gif", view="front", progress=False)
    with pytest.raises(InputError, match=r"\.gif or \.mp4"):
        animation.animate(run, paper, tmp_path / "a.avi", progress=False)
    with pytest.raises(InputError, match="64 .. 4096"):
        animation.animate(run, paper, tmp_path / "a.gif", size=(10, 10), progress=False)
    with pytest.raises(InputError, match="no columns"):
        animation.animate({"t": np.arange(3.0)}, paper, tmp_path / "a.gif", progress=False)
    cols = {n: np.array(run[n]) for n in ("t", "q1", "q2", "q3", "q4")}
    cols["q2"][5] = np.nan
    with pytest.raises(InputError, match="NaN"):
        animation.animate(cols, paper, tmp_path / "a.gif", progress=False)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(animation.FFmpegMissingError, match="apt-get install ffmpeg"):
        animation.animate(run, paper, tmp_path / "a.mp4", progress=False)
    assert not list(tmp_path.iterdir())  # nothing written by any of them


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_mp4_through_ffmpeg(paper, paper3, tmp_path):
    import subprocess

    run, _ = paper3
    out = animation.animate(run, paper, tmp_path / "a.mp4", fps=4, view="top", size=(320, 320),
                            progress=False)
    probe = shutil.which("ffprobe")
    assert out.stat().st_size > 1000
    if probe:
        p = subprocess.run([probe, "-v", "error", "-count_frames", "-select_streams", "v:0",
                            "-show_entries", "stream=nb_read_frames,width,height", "-of",
                            "json", str(out)], capture_output=True, text=True, check=True)
        stream = json.loads(p.stdout)["streams"][0]
        assert (stream["width"], stream["height"], int(stream["nb_read_frames"])) == (320, 320, 11)


# --------------------------------------------------------------------------- command line


def test_cli_animate_run_dir(tmp_path, capsys):
    run_dir = tmp_path / "run"
    assert cli.main(["simulate", "paper-3", "--t-end", "1.0", "--t-move", "0.8", "--out",
                     str(run_dir), "--no-figures", "--dt-out", "0.002"]) == 0
    capsys.readouterr()
    out = tmp_path / "anim.gif"
    assert _cli(["animate", str(run_dir), "--out", str(out), "--fps", "5", "--view", "top",
                 "--size", "300x300"]) == 0
    captured = capsys.readouterr()
    assert f"wrote {out}" in captured.out and "6/6 frames" in captured.err
    from PIL import Image

    with Image.open(out) as img:
        assert (img.size, img.n_frames) == ((300, 300), 6)  # 1.0 s at 5 frames/s


def test_cli_animate_errors(tmp_path, capsys):
    assert _cli(["animate", str(tmp_path / "nowhere"), "--out", str(tmp_path / "a.gif")]) == 2
    assert "no such folder" in capsys.readouterr().err
    (tmp_path / "run").mkdir()
    assert _cli(["animate", str(tmp_path / "run"), "--out", str(tmp_path / "a.gif")]) == 2
    assert "no timeseries.csv" in capsys.readouterr().err
    (tmp_path / "run" / "timeseries.csv").write_text("t,q1,q2\n0,0,0\n")
    assert _cli(["animate", str(tmp_path / "run"), "--out", str(tmp_path / "a.gif")]) == 2
    assert "lacks the column(s) q3, q4" in capsys.readouterr().err
    (tmp_path / "run" / "timeseries.csv").write_text(
        "t,q1,q2,q3,q4\n0,0.1,1,0,0\n0.5,0.2,1,0,0\n")
    assert _cli(["animate", str(tmp_path / "run"), "--out", str(tmp_path / "a.gif")]) == 2
    assert "names no robot" in capsys.readouterr().err
    (tmp_path / "run" / "summary.json").write_text(json.dumps({"robot": "my-own-arm"}))
    assert _cli(["animate", str(tmp_path / "run"), "--out", str(tmp_path / "a.gif")]) == 2
    assert "give --robot" in capsys.readouterr().err
    assert _cli(["animate", str(tmp_path / "run"), "--out", str(tmp_path / "a.gif"),
                 "--robot", "paper", "--quiet", "--fps", "4"]) == 0
    assert capsys.readouterr().err == ""
    with pytest.raises(SystemExit) as exc:
        _cli(["animate", str(tmp_path / "run"), "--out", "a.gif", "--fps", "0"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit):
        _cli(["animate", str(tmp_path / "run"), "--out", "a.gif", "--size", "big"])
    assert issubclass(animation.FFmpegMissingError, ScarasimError)


# --------------------------------------------------------------------------- layout, blitting


def test_3d_view_has_a_few_readable_z_ticks_and_its_label_inside_the_frame(paper, paper3):
    run, _ = paper3
    anim = animation.RobotAnimation(paper, run, view="3d", fps=10)
    try:
        anim.rgb(0)
        ax = anim.axes["3d"]
        z0, z1 = ax.get_zlim()
        ticks = [t for t in ax.get_zticks() if z0 <= t <= z1]
        assert 2 <= len(ticks) <= 4
        assert ax.get_zlabel() == "z [m]"
        renderer = anim.fig.canvas.get_renderer()
        box, frame = ax.zaxis.label.get_window_extent(renderer), anim.fig.bbox
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 <= frame.y1
        # the tick labels do not overlap one another
        labels = [t.get_window_extent(renderer) for t in ax.zaxis.get_ticklabels()
                  if t.get_text() and z0 <= t.get_position()[1] <= z1]
        for a, b in zip(labels, labels[1:]):
            assert not a.overlaps(b)
    finally:
        anim.close()


def test_both_view_fills_its_right_half(paper, paper3):
    run, _ = paper3
    anim = animation.RobotAnimation(paper, run, view="both", fps=10)
    try:
        rgb = anim.rgb(10)
        right = rgb[:, rgb.shape[1] // 2:]
        drawn_rows = np.any(np.any(right < 245, axis=-1), axis=-1)
        # the old layout left the lower 35 % of the right half white; now a chart is there
        rows = np.flatnonzero(drawn_rows)
        assert rows[-1] > 0.9 * len(drawn_rows)
        assert np.max(np.diff(rows)) < 0.12 * len(drawn_rows)  # no wide white band
    finally:
        anim.close()


@pytest.mark.parametrize("view", ["both", "3d"])
def test_a_blitted_frame_equals_the_frame_drawn_whole(paper, paper3, view):
    run, _ = paper3
    moving = animation.RobotAnimation(paper, run, view=view, fps=10)
    fresh = animation.RobotAnimation(paper, run, view=view, fps=10)
    try:
        for k in (0, 5, 13, 20):  # frames over a background restored each time
            moving.rgb(k)
        blitted = moving.rgb(13)
        whole = fresh.rgb(13)  # its first frame: the whole figure drawn, then the movers
        np.testing.assert_array_equal(blitted, whole)
        assert np.any(moving.rgb(0) != blitted)  # the readout and the robot changed
    finally:
        moving.close()
        fresh.close()
