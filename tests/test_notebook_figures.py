"""Figures for notebooks: importing scarasim never switches matplotlib's backend nor loads
pyplot (Jupyter's inline plots keep working), and every figure has a form returning the Figure."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

_IMPORT_ALL = textwrap.dedent("""
    import importlib, json, pkgutil, sys
    import matplotlib
    matplotlib.use("svg")   # what a notebook or a script chose before importing scarasim
    before = matplotlib.rcParams["backend"]
    import scarasim
    names = [m.name for m in pkgutil.walk_packages(scarasim.__path__, "scarasim.")]
    for name in names:
        importlib.import_module(name)
    print(json.dumps({"modules": names, "before": before,
                      "backend": matplotlib.get_backend(),
                      "rc_backend": matplotlib.rcParams["backend"],
                      "pyplot": "matplotlib.pyplot" in sys.modules}))
""")


def test_importing_every_module_keeps_the_backend_and_never_loads_pyplot():
    out = subprocess.run([sys.executable, "-c", _IMPORT_ALL], capture_output=True, text=True,
                         timeout=300, check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"scarasim.views.plotting", "scarasim.views.drill_plotting",
            "scarasim.views.sweep_plotting", "scarasim.views.animation"} <= set(seen["modules"])
    assert seen["before"] == "svg"
    assert seen["backend"] == "svg" and seen["rc_backend"] == "svg"
    assert seen["pyplot"] is False


@pytest.fixture(scope="module")
def paper_runs():
    import scarasim
    from scarasim.motion import scenarios
    from scarasim.sim.simulation import kinematic_run, simulate

    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-1")
    closed = simulate(robot, ref, dt_out=5e-3)
    kin = kinematic_run(robot, ref, t_end=closed.t[-1], dt_out=5e-3)
    return robot, closed, kin


def test_workspace_figure_is_a_figure_with_the_drawn_axes(paper_runs):
    from matplotlib.figure import Figure

    from scarasim.views import plotting

    robot = paper_runs[0]
    fig = plotting.workspace_figure(robot)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert ax.get_xlabel() == "x [m]" and robot.name in ax.get_title()
    assert tuple(fig.get_size_inches()) == (6.5, 6.5)


def test_case_figures_return_the_four_named_figures(paper_runs):
    from matplotlib.figure import Figure

    from scarasim.views import plotting

    robot, closed, kin = paper_runs
    figs = plotting.case_figures(closed, kin, robot, "case 1")
    assert list(figs) == ["joint_angles.png", "tool_path.png", "tool_xy_time.png", "drives.png"]
    assert all(isinstance(f, Figure) for f in figs.values())
    top = figs["joint_angles.png"].axes[0]
    drawn = {line.get_label(): line for line in top.get_lines()}
    np.testing.assert_array_equal(drawn["theta1 closed loop"].get_ydata(), closed["q1"])
    assert figs["drives.png"].get_suptitle() == "case 1"


def test_sweep_figure_returns_the_figure_with_its_title():
    from scarasim.views import sweep_plotting

    rows = [{"status": "ok", "k": float(k), "m": float(k) ** 2} for k in (1, 2, 3)]
    fig = sweep_plotting.figure(sweep_plotting.plot_metric_vs_parameter, title="m over k",
                                rows=rows, key="k", metric="m")
    (ax,) = fig.axes
    assert ax.get_title() == "m over k"
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), [1.0, 4.0, 9.0])


def test_plate_figure_has_the_plate_and_both_error_axes():
    from pathlib import Path

    from scarasim.jobs import drilling
    from scarasim.views import drill_plotting

    job = drilling.load_job(Path(__file__).resolve().parents[1] / "examples" / "drill_job.toml")
    result = drilling.simulate_job(job)
    fig = drill_plotting.plate_figure(result)
    plate, ax_xy, ax_depth = fig.axes
    assert plate.get_xlabel() == "x [mm]" and job.name in plate.get_title()
    assert ax_xy.get_ylabel() == "x-y error [µm]"
    assert [p.get_height() for p in ax_xy.patches] == pytest.approx(
        [max(h.xy_error_mm * 1e3, 1e-6) for h in result.holes])
    assert ax_depth.get_xlabel() == "hole (drilling order)"
