"""Plant options in the robot file (model/plant.py): one-line errors for bad input, the
scara-600 preset, the spline's compensation, the ringing metrics and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

import scarasim
from scarasim import cli
from scarasim.motion.trajectory import quintic
from scarasim.sim.plant_run import ringing
from scarasim.sim.simulation import simulate

from test_plant_rigid import DRIVE4, plant_robot


BAD = [
    ({"drives.1.backlash": 1e-3}, "[drives.1]: backlash needs stiffness"),
    ({"drives.2.damping": 1.0}, "[drives.2]: damping (of the gear) needs stiffness"),
    ({"drives.1.coulomb": 0.05, "drives.1.stribeck": 0.01},
     "stribeck = 0.01 N m is below coulomb = 0.05 N m"),
    ({"drives.3.current_limit": -2.0}, "[drives.3] current_limit = -2.0: must be > 0 A"),
    ({"drives.1.stiffness": 0.0}, "[drives.1] stiffness = 0.0: must be > 0"),
    ({"drives.2.friction_velocity": 1e-9}, "friction_velocity = 1e-09: must be >= 1e-06"),
]


@pytest.mark.parametrize("values, message", BAD, ids=[m[:30] for _, m in BAD])
def test_bad_plant_values_are_one_line_errors(paper, values, message):
    with pytest.raises(scarasim.RobotFileError) as err:
        paper.with_values(values)
    assert message in str(err.value) and "\n" not in str(err.value)


def _dict_with(paper, **sections):
    d = paper.to_dict()
    for k, v in sections.items():
        if k == "drive4":
            d["drives"]["4"] = v
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("sections, message", [
    (dict(spline={"lead": 0.02}), "[spline]: needs [drives.4]"),
    (dict(drive4=dict(DRIVE4), spline={"lead": 0.02}),
     "[drives.3] worm_wheel_diameter: with [spline] drive 3 turns the screw nut"),
    (dict(payload={"mass": -1.0}), "[payload] mass = -1.0: must be >= 0 kg"),
    (dict(payload={"mass": 1.0, "offset": [0.1]}), "[payload] offset = [0.1]: must be 2"),
    (dict(drive4={**DRIVE4, "worm_wheel_diameter": 0.02, "gear_ratio": None}), "[drives.4]"),
    (dict(drive4={k: v for k, v in DRIVE4.items() if k != "kp"}), "[drives.4] kp missing"),
])
def test_bad_plant_sections_are_one_line_errors(paper, sections, message):
    d = _dict_with(paper, **sections)
    if "drive4" in sections and sections["drive4"].get("gear_ratio", 1) is None:
        del d["drives"]["4"]["gear_ratio"]
    with pytest.raises(scarasim.RobotFileError) as err:
        scarasim.robot_from_dict(d, source="r.toml")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_paper_has_no_plant_and_to_dict_gains_no_keys(paper):
    assert paper.plant is None
    assert set(paper.to_dict()["drives"]["1"]) == {"Vs", "R", "L", "Ke", "KT", "Jm", "B",
                                                   "gear_ratio", "efficiency", "Jg",
                                                   "stator_mass"}


def test_scara600_preset_loads_without_warnings_and_uses_every_option():
    robot = scarasim.load_robot("scara600")
    assert robot.name == "scara-600" and robot.warnings == ()
    opts = robot.plant
    assert opts.drive4 is not None and opts.spline.lead == 0.02 and opts.payload.mass == 2.0
    assert opts.extras[0].flexible and opts.extras[1].flexible and opts.extras[0].backlash > 0
    assert all(e.current_limit and e.coulomb > 0 for e in opts.extras)
    assert robot.geometry.L1 + robot.geometry.L2 == pytest.approx(0.6)


def test_scara600_move_runs_and_reports_the_plant_summary():
    robot = scarasim.load_robot("scara600")
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [1.2, -0.6, 0.1, 2.0], 0.6, t_final=1.2)
    res = simulate(robot, ref)
    s = res.summary
    assert res.success and s["plant"] is True
    assert len(s["current_limited_time_s"]) == 4 and len(s["peak_motor_speed_rad_s"]) == 4
    assert s["residual_vibration_mm"] > 0.02  # the harmonic drives ring after the move
    assert 0.0 < s["ring_settling_time_s"] < 0.6
    assert abs(res["q4"][-1] - 2.0) < 1e-3 and abs(res["q3"][-1] - 0.1) < 1e-4
    assert s["rms_current_within_rating"] == [True, True, True, True]


def test_spline_without_compensation_moves_the_quill_when_the_tool_turns(paper):
    """Turning theta4 alone: with compensation the screw nut follows and d3 stays put; without
    it, motor 3 holds the screw nut, so the shaft strokes lead/(2 pi) per radian of theta4."""
    lead = 0.02
    robot = plant_robot(paper, spline=lead, payload=None).with_values(
        {"controller.gravity_feedforward": True})
    off = robot.with_values({"spline.compensate": False})
    ref = quintic(robot, [0.0, 0.0, 0.02, 0.0], [0.0, 0.0, 0.02, 1.0], 0.5, t_final=1.5)
    with_comp, without = simulate(robot, ref), simulate(off, ref)
    assert abs(with_comp["q3"][-1] - 0.02) < 1e-4
    # the stroke follows the turn: d3 - 0.02 = -lead/(2 pi) theta4 (screw nut held)
    assert without["q3"][-1] - 0.02 == pytest.approx(-lead / (2 * np.pi) * without["q4"][-1],
                                                     rel=2e-2)


def test_ringing_by_hand():
    t = np.linspace(0.0, 2.0, 2001)
    tool = np.zeros((t.size, 3))
    after = t >= 1.0
    tool[after, 0] = 1e-4 * np.exp(-(t[after] - 1.0) / 0.1) * np.cos(60 * (t[after] - 1.0))
    r = ringing(t, tool, 1.0)
    assert r["residual_vibration_mm"] == pytest.approx(0.1, rel=1e-4)  # from the last sample
    # |x| <= 0.1 mm exp(-s / 0.1) is below 0.02 mm after s = 0.1 ln 5 = 0.161 s
    assert 0.12 < r["ring_settling_time_s"] <= 0.161


def test_cli_simulate_with_the_scara600_writes_the_plant_columns(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["simulate", "--robot", "scara600", "--from", "0", "30", "0", "0",
                     "--to", "40", "-20", "0.05", "90", "--deg", "--t-move", "0.5",
                     "--settle", "0.3", "--out", str(out), "--no-figures"])
    assert code == 0, capsys.readouterr().err
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert {"i4", "v4", "tau4", "p1", "w1", "limited1"} <= set(header)
    summary = json.loads((out / "summary.json").read_text())
    assert "residual_vibration_mm" in json.dumps(summary)


def test_cli_drives_lists_drive_4_the_plant_options_and_the_screw_holding(capsys):
    assert cli.main(["drives", "scara600"]) == 0
    out = capsys.readouterr().out
    # (m3 + mp) g / (n3 2 pi / lead eta3 KT3) = 2.8 * 9.81 / (1.5 * 2 pi / 0.02 * 0.85 * 0.06)
    hold = 2.8 * 9.81 / (1.5 * 2 * np.pi / 0.02 * 0.85 * 0.06)
    assert f"current {-hold:.4g} A" in out
    assert "\n  4 " in out and "plant options" in out and "3e+04" in out
