"""Robot files: physically impossible values refused, unusual ones warned, unreadable files named.

Also the command-line reports that go with them: `robot check` lists the warnings, `robot show`
tells a PID from a PD, `fk` outside the joint limits says so.
"""

from __future__ import annotations

import json

import pytest

import scarasim
from scarasim import cli
from scarasim.cli.schema import schema_of


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def paper():
    return scarasim.load_robot("paper")


# Each of these passed `robot check` and then simulated "successfully" or overflowed.
IMPOSSIBLE = [
    ("drives.1.Vs", 1e300, "[drives.1] Vs = 1e+300: must be <= 10000 V"),
    ("links.main_arm.mass", 1e200, "[links.main_arm] mass = 1e+200: must be <= 10000 kg"),
    ("drives.2.Jm", 1e-300, "[drives.2] Jm = 1e-300: must be >= 1e-12 kg m^2"),
    ("geometry.L2", 1e-300, "[geometry] L2 = 1e-300: must be >= 0.0001 m"),
    ("geometry.L1", 1e300, "[geometry] L1 = 1e+300: must be <= 100 m"),
    ("links.fore_arm.com", 1e308, "[links.fore_arm] com = 1e+308: must be <= 100 m"),
    ("limits.d3", [0.0, 1e9], "[limits] d3 = [0.0, 1000000000.0]: must lie within [-100, 100] m"),
    ("controller.kp.1", 1e12, "must be 3 finite numbers >= 0 and <= 1e+09 (V/rad, V/rad, V/m)"),
    ("drives.3.worm_wheel_diameter", 5e-324, "[drives.3] worm_wheel_diameter = 5e-324: "
                                             "must be >= 0.0001 m"),
    ("drives.1.efficiency", 1.5, "[drives.1] efficiency = 1.5: must be <= 1"),
]


@pytest.mark.parametrize("key, value, message", IMPOSSIBLE, ids=[c[0] for c in IMPOSSIBLE])
def test_impossible_values_are_refused(paper, key, value, message):
    if isinstance(value, list):
        data = paper.to_dict()
        data["limits"]["d3"] = value
        make = lambda: scarasim.robot_from_dict(data, source="r.toml")  # noqa: E731
    else:
        make = lambda: paper.with_values({key: value})  # noqa: E731
    with pytest.raises(scarasim.RobotFileError) as err:
        make()
    assert message in str(err.value)


def test_bounds_are_in_the_json_schema():
    drive = schema_of("robot")["properties"]["drives"]["properties"]["1"]["properties"]
    assert drive["Vs"]["maximum"] == 1e4 and drive["Jm"]["minimum"] == 1e-12
    assert "usually 3 .. 1000" in drive["Vs"]["description"]
    kp = schema_of("robot")["properties"]["controller"]["properties"]["kp"]
    assert kp["items"]["maximum"] == 1e9


def test_presets_have_no_warnings():
    assert scarasim.load_robot("paper").warnings == ()
    assert scarasim.load_robot("cobra600").warnings == ()


def test_unusual_values_are_allowed_and_warned(paper):
    r = paper.with_values({"drives.1.Vs": 2000.0, "links.fore_arm.com": 0.2})
    assert r.drives[0].Vs == 2000.0
    text = " | ".join(r.warnings)
    assert "[drives.1] Vs = 2000.0: unusual: real machines have 3 .. 1000 V" in text
    assert "[links.fore_arm] com = 0.2: beyond the link's length 0.15 m" in text
    assert len(r.warnings) == 2
    assert r == paper.with_values({"drives.1.Vs": 2000.0, "links.fore_arm.com": 0.2})


def test_stator_mass_on_drive_1_is_warned_as_having_no_effect(paper):
    r = paper.with_values({"drives.1.stator_mass": 0.5})
    assert r.warnings == (f"{paper.source} (modified): [drives.1] stator_mass = 0.5: no effect: "
                          "motor 1 sits on the base (stator_mass counts on drives 2 and 3)",)
    # and indeed none: the mass matrix is the paper's
    q = [0.3, 0.7, 0.01]
    assert (r.mass_matrix(q) == paper.mass_matrix(q)).all()


def test_robot_check_lists_the_warnings(tmp_path, capsys, paper):
    text = (scarasim.model.robot.PRESET_DIR / "paper.toml").read_text()
    path = tmp_path / "hot.toml"
    path.write_text(text.replace("Vs = 24.0", "Vs = 2400.0", 1))
    code, out, err = run(["robot", "check", path], capsys)
    lines = out.splitlines()
    assert code == 0 and err == ""
    assert lines[0] == f"{path}: ok, robot 'paper' (kinematics, dynamics, closed loop)"
    assert lines[1].startswith(f"warning: {path}: [drives.1] Vs = 2400.0: unusual")
    assert lines[2] == "1 warning(s): the file is valid, but check these values"
    code, out, _ = run(["robot", "check", scarasim.model.robot.PRESET_DIR / "paper.toml"], capsys)
    assert code == 0 and len(out.splitlines()) == 1


@pytest.mark.parametrize("command", [["robot", "check", "{file}"],
                                     ["drill", "{file}", "--out", "{out}"]])
def test_binary_files_are_named_not_a_traceback(tmp_path, capsys, command):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"name = \"\xff\xfe\x00\x01\"\n")
    argv = [a.format(file=path, out=tmp_path / "out") for a in command]
    code, out, err = run(argv, capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and f"{path}: not a text (UTF-8) file" in err, err


def test_robot_show_tells_pid_from_pd(tmp_path, capsys):
    text = (scarasim.model.robot.PRESET_DIR / "paper.toml").read_text()
    path = tmp_path / "pid.toml"
    path.write_text(text.replace('[controller]\n', '[controller]\ntype = "pid"\n'
                                 'ki = [100.0, 200.0, 60000.0]\ngravity_feedforward = true\n', 1))
    code, out, _ = run(["robot", "show", path], capsys)
    line = [x for x in out.splitlines() if x.startswith("controller:")][0]
    assert code == 0
    assert line == ("controller: PID, kp = [600.0, 1200.0, 3000.0], kd = [10.0, 30.0, 60.0], "
                    "ki = [100.0, 200.0, 60000.0], anti-windup clamping; feed-forward of gravity")
    code, out, _ = run(["robot", "show", "paper"], capsys)
    assert "controller: PD, kp = [600.0, 1200.0, 3000.0], kd = [10.0, 30.0, 60.0]\n" in out


def test_fk_outside_the_limits_warns_and_flags(capsys):
    code, out, err = run(["fk", "200", "0", "0", "0", "--deg", "--json"], capsys)
    data = json.loads(out)
    assert code == 0 and data["within_limits"] is False
    assert data["violations"] == ["theta1 = 200 deg outside [-175, 175] deg"]
    assert err == ("scarasim fk: warning: theta1 = 200 deg outside [-175, 175] deg (outside the "
                   "joint limits)\n")
    code, out, err = run(["fk", "0.1", "0.2", "0.01", "0"], capsys)
    assert code == 0 and err == "" and out.startswith("x = ")
    code, out, err = run(["fk", "0.1", "0.2", "0.01", "0", "--json"], capsys)
    assert json.loads(out)["within_limits"] is True and "violations" not in json.loads(out)
