"""The standard cycle: its geometry, the planned moves against hand values, settling, currents."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("ruckig")

from scarasim import load_robot  # noqa: E402
from scarasim.common.errors import InputError  # noqa: E402
from scarasim.jobs.cycle import BAND_M, standard_cycle  # noqa: E402
from scarasim.motion.optimal import jerk_limited  # noqa: E402


@pytest.fixture(scope="module")
def held():
    """The paper robot with gravity feed-forward: its quill settles on target."""
    return load_robot("paper").with_values({"controller.gravity_feedforward": True})


@pytest.fixture(scope="module")
def cycle(held):
    return standard_cycle(held)


def test_the_vertical_move_takes_the_hand_computed_jerk_limited_time(held):
    """25 mm with j = a / 0.05 s = 100 m/s^3, a = 5 m/s^2, v = 0.5 m/s: without cruise or a
    constant-acceleration phase h = 2 j t1^3, t1 = (h / 2j)^(1/3) = 0.05 s (a reaches j t1 =
    5 exactly; the peak speed j t1^2 = 0.25 m/s stays below v): T = 4 t1 = 0.2 s."""
    ref = jerk_limited(held, [0.0, 1.0, 0.025, 0.0], [0.0, 1.0, 0.0, 0.0])
    assert ref.breaks[-1] == pytest.approx(0.2, rel=1e-9)


def test_geometry_and_planned_time(cycle, held):
    home, far = (np.array(e) for e in cycle.ends)
    assert np.linalg.norm(far - home) == pytest.approx(0.3, abs=1e-12)
    assert home[2] == pytest.approx(held.geometry.d1 - held.geometry.d4 - 0.025, abs=1e-12)
    r = np.hypot(home[0], home[1])
    assert r == pytest.approx(np.hypot(far[0], far[1]), abs=1e-12)
    # six moves: 2 x (up 0.2 s + across + down 0.2 s)
    from scarasim.jobs.cycle import cycle_ends
    _, (qa, qb) = cycle_ends(held, 0.3)
    across = jerk_limited(held, np.r_[qa, 0, 0], np.r_[qb, 0, 0]).breaks[-1]
    assert cycle.planned_motion_s == pytest.approx(2 * (0.4 + across), rel=1e-9)


def test_settling_is_where_the_tool_enters_the_band_for_good(cycle):
    res = cycle.result
    assert all(0.0 < s < 0.6 for s in cycle.settling_s)
    assert cycle.cycle_time_s == pytest.approx(cycle.planned_motion_s + sum(cycle.settling_s))
    far = np.array(cycle.ends[1])
    tool = np.column_stack([res["x"], res["y"], res["z"]])
    err = np.linalg.norm(tool - far, axis=1)
    arrive = cycle.planned_motion_s / 2
    t = res.t
    after = (t >= arrive + cycle.settling_s[0] - 1e-9) & (t <= arrive + 0.6)
    assert np.all(err[after] <= BAND_M)
    just_before = (t < arrive + cycle.settling_s[0] - 1e-4) & (t > arrive)  # samples: 0.2 ms
    assert err[just_before][-1] > BAND_M
    assert cycle.end_error_mm[0] < BAND_M * 1e3


def test_currents_are_the_runs(cycle):
    res = cycle.result
    for j in range(3):
        assert cycle.peak_current_a[j] == pytest.approx(np.max(np.abs(res[f"i{j + 1}"])))
        assert 0.0 < cycle.rms_current_a[j] <= cycle.peak_current_a[j]
    assert cycle.time_at_voltage_limit_s == (0.0, 0.0, 0.0)


def test_a_payload_loads_the_quill_drive_by_its_weight(held):
    """At rest at an end, with gravity feed-forward, i3 holds (m3 + m) g: the payload adds
    m g / (k3 eta3 KT) amps (hand value)."""
    c = standard_cycle(held, payload=0.5)
    d = held.drives[2]
    extra = 0.5 * 9.81 / (d.k * d.efficiency * d.KT)
    i3_home = c.result["i3"][-1]
    i3_bare = standard_cycle(held).result["i3"][-1]
    assert i3_home - i3_bare == pytest.approx(-extra, rel=1e-3)


def test_the_pd_droop_is_reported_not_hidden():
    c = standard_cycle(load_robot("paper"))
    assert all(math.isnan(s) for s in c.settling_s) and math.isnan(c.cycle_time_s)
    assert c.end_error_mm[0] == pytest.approx(1.461, abs=5e-3)  # droop V_hold / Kp3
    assert c.to_dict()["cycle_time_s"] is None


@pytest.mark.parametrize("kw, match", [
    (dict(width=2.0), "width must be a length"),
    (dict(center=(0.39, 0.0)), "outside the reach"),
    (dict(height=0.2), "height must be a length"),
    (dict(payload=-1.0), "payload must be a mass"),
    (dict(dwell=math.inf), "dwell"),
])
def test_bad_input(held, kw, match):
    with pytest.raises(InputError, match=match):
        standard_cycle(held, **kw)


def test_cycle_command_json(capsys):
    from scarasim.cli.main import main

    assert main(["cycle", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("cycle_time_s", "settling_time_s", "rms_current_a", "peak_current_a"):
        assert key in d
    assert len(d["rms_current_a"]) == 3
    assert main(["cycle", "--center", "0.39", "0"]) == 2
    assert "outside the reach" in capsys.readouterr().err


def test_scara600_currents_against_its_ratings():
    """scara-600's file rates its drives (A): the cycle's verdict compares the RMS with them."""
    robot = load_robot("scara600")
    c = standard_cycle(robot)
    rated = [e.rated_current for e in robot.plant.extras[:3]]
    assert list(c.rated_current_a) == rated and all(r is not None for r in rated)
    d = c.to_dict()
    assert d["within_rated_current"] == [i <= r for i, r in zip(c.rms_current_a, rated)]
    assert all(math.isfinite(s) for s in c.settling_s)


# ---------------------------------------------------------------- the datasheet's cycle time

def _with_sheet(sheet: dict):
    from scarasim.model.robot import robot_from_dict

    data = load_robot("paper").to_dict()
    data["datasheet"] = sheet
    return robot_from_dict(data, source="r.toml")


def test_scara600_file_gives_the_datasheet_cycle_and_paper_none():
    from scarasim.model.robot import PRESET_DIR
    from scarasim.model.robot_file import Datasheet, datasheet

    sheet = datasheet(load_robot("scara600"))
    assert sheet.standard_cycle_s == 0.4 and sheet.payload_kg == 2.0
    assert "LS6-B602" in sheet.source and "check" in sheet.source
    assert datasheet(load_robot("paper")) is None
    assert "datasheet" not in (PRESET_DIR / "paper.toml").read_text()
    assert datasheet(_with_sheet({"standard_cycle_s": 1})) == Datasheet(1.0, 0.0, "")


@pytest.mark.parametrize("sheet, message", [
    ({"standard_cycle_s": -0.4}, "r.toml: [datasheet] standard_cycle_s = -0.4: must be > 0 s"),
    ({"standard_cycle_s": "fast"}, "[datasheet] standard_cycle_s = 'fast': must be a finite "
                                   "number s"),
    ({}, "[datasheet] standard_cycle_s missing: required: a number s"),
    ({"standard_cycle_s": 0.4, "payload_kg": -2}, "[datasheet] payload_kg = -2: must be >= 0"),
    ({"standard_cycle_s": 0.4, "source": 3}, "[datasheet] source = 3: must be a string"),
    ({"standard_cycle_s": 0.4, "cycle": 1}, "unknown key 'cycle' in [datasheet]; allowed: "
                                            "standard_cycle_s, payload_kg, source"),
])
def test_bad_datasheet_values_are_one_line_errors(sheet, message):
    from scarasim.common.errors import RobotFileError

    with pytest.raises(RobotFileError) as err:
        _with_sheet(sheet)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_unusual_datasheet_cycle_is_warned_about():
    assert any("standard_cycle_s" in w and "unusual" in w
               for w in _with_sheet({"standard_cycle_s": 20.0}).warnings)


def test_datasheet_in_the_json_schema():
    from scarasim.common.schema import json_schema
    from scarasim.model.robot_file import ROBOT_FILE

    sheet = json_schema(ROBOT_FILE)["properties"]["datasheet"]
    assert sheet["required"] == ["standard_cycle_s"]
    assert sheet["properties"]["standard_cycle_s"]["exclusiveMinimum"] == 0


def test_cycle_prints_the_datasheet_time_and_the_ratio(capsys):
    from scarasim.cli.main import main

    assert main(["cycle", "--robot", "scara600", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["datasheet_cycle_time_s"] == 0.4 and d["datasheet_payload_kg"] == 2.0
    assert d["carried_payload_kg"] == 2.0  # the file's own [payload]
    assert d["cycle_time_over_datasheet"] == pytest.approx(d["cycle_time_s"] / 0.4, rel=1e-12)
    assert main(["cycle", "--robot", "scara600", "--payload", "0.5"]) == 0
    text = capsys.readouterr().out
    line = next(s for s in text.splitlines() if "datasheet cycle" in s)
    # another payload than the datasheet's: quoted, not compared
    assert line == ("  datasheet cycle     0.4000 s at 2 kg (this run carries 2.5 kg); not "
                    "compared: another payload")
    assert "source: Epson LS6-B602 class" in text
    assert main(["cycle", "--robot", "scara600"]) == 0
    text = capsys.readouterr().out
    line = next(s for s in text.splitlines() if "datasheet cycle" in s)
    cyc = float(next(s for s in text.splitlines() if "cycle time" in s).split()[2])
    assert line.startswith("  datasheet cycle     0.4000 s at 2 kg (this run carries 2 kg); "
                           "simulated / datasheet = ")
    assert float(line.rsplit("=", 1)[1]) == pytest.approx(cyc / 0.4, abs=1e-3)
    assert main(["cycle", "--robot", "scara600", "--payload", "0.5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["payloads_match"] is False and d["cycle_time_over_datasheet"] is None


def test_a_dwell_is_checked_as_a_time(capsys):
    from scarasim.cli.main import main

    assert main(["cycle", "--robot", "scara600", "--dwell", "0"]) == 2
    assert "dwell must be a time in (0, 60] s; got 0.0" in capsys.readouterr().err


def test_no_datasheet_no_line(capsys):
    from scarasim.cli.main import main

    assert main(["cycle", "--robot", "paper", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["datasheet_cycle_time_s"] is None
    assert main(["cycle", "--robot", "paper"]) == 0
    assert "datasheet" not in capsys.readouterr().out
