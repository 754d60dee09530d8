"""Sweep plots (issue 20, Figures): axis labels with names and units from one table, no
"best" marker where no value alone is best, and --figure-format / --dpi on sweep-plot."""

from __future__ import annotations

import numpy as np
import pytest

from scarasim.views import labels, sweep_plotting as sp


@pytest.mark.parametrize("key, label", [
    ("drives.1.gear_ratio", "gear ratio, joint 1 [-]"),
    ("peak_current_a.1", "peak current, motor 1 [A]"),
    ("controller.kp.1", "proportional gain kp, joint 1 [V/rad]"),
    ("controller.kp.3", "proportional gain kp, joint 3 [V/m]"),
    ("links.main_arm.mass", "main arm mass [kg]"),
    ("max_path_deviation_mm", "largest path deviation [mm]"),
    ("max_tracking_error_theta1_rad", "largest tracking error theta1 [rad]"),
    ("supply_energy_j", "supply energy [J]"),
    ("saturated_time_s.2", "time at the supply limit, motor 2 [s]"),
    ("no.such.key", "no.such.key"),
    ("n_steps", "n_steps"),
])
def test_axis_labels_name_and_unit(key, label):
    assert labels.axis_label(key) == label


def test_every_drive_and_link_number_takes_its_unit_from_the_robot_schema():
    from scarasim.model.robot_file import DRIVE, LINKS

    for name, field in DRIVE.fields.items():
        assert labels.axis_label(f"drives.2.{name}").endswith(f", joint 2 [{field.unit or '-'}]")
    for body, table in LINKS.fields.items():
        for name, field in table.fields.items():
            assert labels.axis_label(f"links.{body}.{name}").endswith(f" [{field.unit}]")


def test_value_text_puts_the_unit_after_the_value():
    assert labels.value_text("controller.kp.1", 600) == "proportional gain kp, joint 1 = 600 V/rad"
    assert labels.value_text("drives.1.gear_ratio", 90) == "gear ratio, joint 1 = 90"
    assert labels.value_text("odd", 1.5) == "odd = 1.5"


def _grid(values):
    return [{"status": "ok", "drives.1.gear_ratio": float(g), "controller.kp.1": float(k),
             "peak_current_a.1": float(v)}
            for (g, k), v in zip([(g, k) for k in (300, 600) for g in (30, 60, 90)], values)]


def _red_boxes(ax):
    return [p for p in ax.patches if not p.get_fill() and p.get_edgecolor()[:3] == (1, 0, 0)]


@pytest.mark.parametrize("values, best", [
    ([2.0, 1.0, 3.0, 4.0, 5.0, 6.0], (0, 1)),   # one best: cell (kp 300, gear 60)
    ([1.0] * 6, None),                           # all equal: no best
    ([1.0, 1.0, 3.0, 4.0, 5.0, 6.0], None),      # the smallest shared: no best
])
def test_heatmap_marks_a_best_cell_only_where_one_alone_is_best(values, best):
    ax = sp.plot_heatmap(_grid(values), "drives.1.gear_ratio", "controller.kp.1",
                         "peak_current_a.1")
    boxes = _red_boxes(ax)
    if best is None:
        assert boxes == []
    else:
        (box,) = boxes
        assert (box.get_y() + 0.5, box.get_x() + 0.5) == best
    assert ax.get_xlabel() == "gear ratio, joint 1 [-]"
    assert ax.get_ylabel() == "proportional gain kp, joint 1 [V/rad]"
    cbar = ax.figure.axes[-1]
    assert cbar.get_ylabel() == "peak current, motor 1 [A]"


def test_scatter_rings_no_best_where_every_value_is_equal():
    rows = [{"status": "ok", "a.b": float(i), "c.d": float(i * i), "m_mm": 1.0}
            for i in range(70)]
    ax = sp.plot_scatter(rows, "a.b", "c.d", "m_mm")
    assert not [t for t in ax.get_legend_handles_labels()[1] if t.startswith("best")]
    rows[5]["m_mm"] = 0.5
    ax = sp.plot_scatter(rows, "a.b", "c.d", "m_mm")
    (best,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("best")]
    assert best.get_label() == "best: m = 0.5 mm"
    assert np.ravel(best.get_data()).tolist() == [5.0, 25.0]


def test_metric_against_parameter_is_labelled(tmp_path):
    rows = _grid([2.0, 1.0, 3.0, 4.0, 5.0, 6.0])
    ax = sp.plot_metric_vs_parameter(rows, "drives.1.gear_ratio", "peak_current_a.1",
                                     others=["controller.kp.1"])
    assert ax.get_xlabel() == "gear ratio, joint 1 [-]"
    assert ax.get_ylabel() == "peak current, motor 1 [A]"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "proportional gain kp, joint 1 = 300 V/rad", "proportional gain kp, joint 1 = 600 V/rad"]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from pathlib import Path

    from scarasim.jobs import sweep

    src = Path(__file__).resolve().parents[1] / "examples" / "study_gear_vs_gain.toml"
    text = src.read_text().replace("values = [30, 45, 60, 90, 120, 160, 200]",
                                   "values = [60, 90]")
    path = tmp_path_factory.mktemp("study") / "study.toml"
    path.write_text(text.replace("values = [150, 300, 600, 1200, 2400]", "values = [300, 600]"))
    out = path.parent / "out"
    sweep.run_study(sweep.load_study(path), out, workers=1, progress=False)
    return out


def test_sweep_plot_writes_the_figure_format_at_the_dpi(study, capsys, tmp_path):
    from PIL import Image

    from scarasim import cli

    assert cli.main(["sweep-plot", str(study), "--metric", "peak_current_a.1",
                     "--figure-format", "svg"]) == 0
    assert (study / "plots" / "heatmap_peak_current_a.1.svg").read_bytes().startswith(b"<?xml")
    target = tmp_path / "one.png"
    assert cli.main(["sweep-plot", str(study), "--metric", "peak_current_a.1", "--out",
                     str(target), "--dpi", "40"]) == 0
    with Image.open(target) as im:
        assert im.size == (300, 220)  # 7.5 x 5.5 in at 40 dpi
    assert cli.main(["sweep-plot", str(study), "--metric", "peak_current_a.1", "--out",
                     str(tmp_path / "one.png"), "--figure-format", "pdf"]) == 2
    assert "--out " in capsys.readouterr().err
