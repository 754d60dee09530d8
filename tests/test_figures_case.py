"""The figures of one run (issue 20, Figures): the reference path the deviation is measured
from, the tracking-error figure, one legend wording, titles; --figure-format and --dpi."""

from __future__ import annotations

import json

import numpy as np
import pytest

from scarasim import cli


@pytest.fixture(scope="module")
def runs():
    import scarasim
    from scarasim.motion import scenarios
    from scarasim.sim.simulation import kinematic_run, simulate

    robot = scarasim.load_robot("paper")
    out = {}
    for mode in ("quintic", "step"):
        ref = scenarios.paper_reference(robot, "paper-3", mode=mode)
        closed = simulate(robot, ref, dt_out=5e-3)
        out[mode] = (robot, ref, closed, kinematic_run(robot, ref, t_end=closed.t[-1],
                                                       dt_out=5e-3))
    return out


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def _figures(run, names=None):
    from scarasim.views import plotting

    robot, ref, closed, kin = run
    data = plotting.case_data(closed, kin, robot, ref)
    return plotting.draw_case(data, "t", names or plotting.CASE_FIGURES)


def _xy_mm(robot, q):
    return 1e3 * np.asarray(robot.fk(q))[:2, 3]


def _tool_path(run):
    """(axes, its lines by label, the label of the reference path) of the tool-path figure."""
    (ax,) = _figures(run, ["tool_path"])["tool_path.png"].axes
    lines = _lines(ax)
    return ax, lines, next(k for k in lines if k.startswith("reference path"))


def test_step_tool_path_draws_the_straight_joint_line_it_is_measured_from(runs):
    robot, ref, closed, _ = runs["step"]
    ax, lines, label = _tool_path(runs["step"])
    assert "straight joint-space line" in label
    path = np.column_stack(lines[label].get_data())
    q0, q1 = ref.q_start, ref.q_end
    # independent: robot.fk at the ends and the middle of the joint-space line
    np.testing.assert_allclose(path[0], _xy_mm(robot, q0), atol=1e-9)
    np.testing.assert_allclose(path[-1], _xy_mm(robot, q1), atol=1e-9)
    np.testing.assert_allclose(path[len(path) // 2], _xy_mm(robot, (q0 + q1) / 2), atol=1e-9)
    # the start marker is where the closed loop starts, apart from the end marker
    start = np.ravel(lines["start"].get_data())
    end = np.ravel(lines["end"].get_data())
    np.testing.assert_allclose(start, 1e3 * np.array([closed["x"][0], closed["y"][0]]),
                               atol=1e-9)
    assert np.hypot(*(start - end)) > 100.0
    assert f"{closed.summary['max_path_deviation_mm']:.3g} mm" in ax.get_title()


def test_quintic_tool_path_says_it_is_the_kinematic_path(runs):
    robot, ref, _, kin = runs["quintic"]
    _, lines, label = _tool_path(runs["quintic"])
    assert "kinematic" in label
    x, y = lines[label].get_data()
    t_mid = 0.75  # the quintic's middle: robot.fk of the reference there lies on the path
    p = _xy_mm(robot, ref.evaluate(t_mid)[0])
    assert np.min(np.hypot(x - p[0], y - p[1])) < 1e-3  # mm: 2001 samples of the path


def test_tracking_error_figure_shows_the_errors_in_mrad_and_the_deviation(runs):
    robot, ref, closed, _ = runs["quintic"]
    fig = _figures(runs["quintic"], ["tracking_error"])["tracking_error.png"]
    joints, deviation, quill = fig.axes
    assert joints.get_ylabel() == "joint error [mrad]"
    th1 = _lines(joints)["theta1_ref - theta1"].get_ydata()
    np.testing.assert_array_equal(th1, 1e3 * (closed["q1_ref"] - closed["q1"]))
    assert np.max(np.abs(th1)) == pytest.approx(
        1e3 * closed.summary["max_tracking_error_theta1_rad"], rel=1e-12)
    # the paper-3 path deviation (0.25 mm) is drawn in mm; its largest value is the summary's
    assert deviation.get_ylabel() == "path deviation [mm]"
    (dev,) = [ln for ln in deviation.get_lines() if ln.get_label().startswith("tool point")]
    assert np.max(dev.get_ydata()) == pytest.approx(closed.summary["max_path_deviation_mm"],
                                                    rel=1e-9)
    # independent of the compiled kernel: the distance at one sample to a dense path by fk
    k = int(np.argmax(dev.get_ydata()))
    # (points 2.5 um apart: the nearest is within 0.01 um of the true distance; the summary's
    # path is a polyline of 2001 samples, up to 0.5 mm apart where the quintic is fastest: its
    # chords cut the curve by a few tenths of a um)
    q = ref.evaluate(np.linspace(0.0, 1.5, 200001))[0]
    dense = 1e3 * robot.tool_pose(q)[:, :2]
    np.testing.assert_allclose([_xy_mm(robot, qi) for qi in q[::20000]], dense[::20000],
                               atol=1e-9)  # tool_pose agrees with robot.fk
    p = 1e3 * np.array([closed["x"][k], closed["y"][k]])
    assert dev.get_ydata()[k] == pytest.approx(np.min(np.hypot(*(dense - p).T)), abs=5e-4)
    assert quill.get_ylabel() == "quill error [mm]"
    # the quill sags 1.461 mm under gravity with PD alone (README): the summary's sign
    d3 = _lines(quill)["d3_ref - d3 (quill)"].get_ydata()
    assert d3[-1] == pytest.approx(1e3 * closed.summary["final_error_d3_m"], rel=1e-12)
    assert d3[-1] == pytest.approx(-1.461, abs=5e-4)


def test_small_deviations_are_drawn_in_micrometres(runs):
    from scarasim.views import plotting

    robot, ref, closed, kin = runs["quintic"]
    data = plotting.case_data(closed, kin, robot, ref)
    data["deviation"] = data["deviation"] * 1e-2  # 2.5 um at most
    fig = plotting.draw_case(data, "t", ["tracking_error"])["tracking_error.png"]
    assert fig.axes[1].get_ylabel() == "path deviation [µm]"


def test_one_legend_wording_and_titles_without_robot_colon_case(runs):
    from scarasim.views import plotting, report

    title = report.run_title("paper", "paper-1", "quintic")
    assert title == "paper-1, quintic move (robot paper)"
    assert report.run_title("cobra600", "motion", "step") == "motion, set-point step (robot cobra600)"
    for fig in _figures(runs["step"]).values():
        labels = [t.get_text() for ax in fig.axes if ax.get_legend()
                  for t in ax.get_legend().get_texts()]
        assert not [x for x in labels if "Simulink" in x or "solid model" in x]
        kinematic = {x for x in labels if x.startswith("kinematic")}
        assert kinematic <= {plotting.KIN_LABEL}


@pytest.mark.parametrize("fmt, magic", [("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_simulate_figure_format_writes_every_figure_in_that_format(tmp_path, capsys, fmt,
                                                                    magic):
    from scarasim.views import report

    out = tmp_path / "run"
    assert cli.main(["simulate", "paper-1", "--t-end", "0.3", "--t-move", "0.2", "--dt-out",
                     "0.01", "--out", str(out), "--figure-format", fmt]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"timeseries.csv", "kinematic.csv", "summary.json",
                     *(f"{n}.{fmt}" for n in report.FIGURE_NAMES)}
    assert all((out / f"{n}.{fmt}").read_bytes().startswith(magic) for n in report.FIGURE_NAMES)
    # a folder holding such a run is a run folder: a png run replaces it whole
    assert cli.main(["simulate", "paper-1", "--t-end", "0.3", "--t-move", "0.2", "--dt-out",
                     "0.01", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == set(report.RUN_FILES)


def test_dpi_sets_the_pixel_size(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "run"
    assert cli.main(["simulate", "paper-1", "--t-end", "0.3", "--t-move", "0.2", "--dt-out",
                     "0.01", "--out", str(out), "--dpi", "50"]) == 0
    with Image.open(out / "tool_xy_time.png") as im:
        assert im.size == (350, 210)  # 7 x 4.2 in at 50 dpi


@pytest.mark.parametrize("args, match", [
    (["--figure-format", "jpg"], "invalid choice: 'jpg'"),
    (["--dpi", "5"], "--dpi: allowed 20 to 1200; got 5"),
    (["--dpi", "x"], "not a whole number"),
])
def test_bad_figure_options_exit_2_with_one_line(tmp_path, capsys, args, match):
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "paper-1", "--out", str(tmp_path / "r"), *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err
    assert not (tmp_path / "r").exists()


def test_the_parser_default_dpi_is_the_figures_default():
    from scarasim.cli import simulate
    from scarasim.views import plotting, report

    assert simulate.CASE_DPI == plotting.CASE_DPI
    assert report.FIGURE_NAMES == plotting.CASE_FIGURES


def test_workspace_figure_format_must_agree_with_the_suffix(tmp_path, capsys):
    target = tmp_path / "ws.png"
    assert cli.main(["workspace", "paper", "--plot", str(target), "--figure-format", "svg"]) == 2
    err = capsys.readouterr().err
    assert err == (f"scarasim workspace: error: --plot {target}: must end in .svg "
                   "(--figure-format svg)\n")
    assert list(tmp_path.iterdir()) == []
    assert cli.main(["workspace", "paper", "--plot", str(tmp_path / "ws.svg"),
                     "--figure-format", "svg"]) == 0
    assert cli.main(["workspace", "paper", "--plot", str(target), "--dpi", "40"]) == 0
    from PIL import Image

    with Image.open(target) as im:
        assert im.size == (260, 260)  # 6.5 x 6.5 in at 40 dpi


def test_demo_writes_its_figures_in_the_format_asked(tmp_path, capsys):
    from scarasim.views import report

    out = tmp_path / "demo"
    assert cli.main(["demo", "--quiet", "--modes", "step", "--out", str(out),
                     "--figure-format", "pdf", "--dpi", "60"]) == 0
    for case in ("paper-1-step", "paper-2-step", "paper-3-step"):
        names = {p.name for p in (out / case).iterdir()}
        assert {f"{n}.pdf" for n in report.FIGURE_NAMES} <= names
        assert not [n for n in names if n.endswith(".png")]
        summary = json.loads((out / case / "summary.json").read_text())
        assert summary["title"] == f"{case[:-5]}, set-point step (robot paper)"
        assert summary["figures"] == [f"{n}.pdf" for n in report.FIGURE_NAMES]
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no staging left
