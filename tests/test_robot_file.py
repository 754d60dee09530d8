"""Robot files (issue 2): validation and its messages, the presets' values, immutability,
``with_values``.

Bad files are written into ``tmp_path`` by editing the text of a good file, so each case
differs from a valid file by exactly the fault under test.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

import scarasim
from scarasim.model.robot import PRESET_DIR

DEG = math.pi / 180.0

KINEMATIC_TOML = """\
name = "mini"

[geometry]
L1 = 0.25
L2 = 0.15
d1 = 0.0
d4 = 0.0

[limits]
theta1_deg = [-175.0, 175.0]
theta2_deg = [-150.0, 150.0]
d3 = [0.0, 0.075]
theta4_deg = [-360.0, 360.0]
"""

#: A complete robot file written out here (not read from the preset, so that edits to the
#: preset's comments cannot break the text substitutions below).  Every edited line is unique.
FULL_TOML = KINEMATIC_TOML.replace('name = "mini"', 'name = "full"\ngravity = 9.81') + """
[links.main_arm]
mass = 2.0
com = 0.125
inertia = 0.0104

[links.fore_arm]
mass = 1.2
com = 0.075
inertia = 0.00225

[links.quill]
mass = 0.4
inertia = 2.0e-5

[drives.1]
Vs = 24.0
R = 3.5
L = 1.3e-3
Ke = 0.047
KT = 0.047
Jm = 3.3e-6
B = 1.0e-6
gear_ratio = 90.0
efficiency = 0.9
Jg = 1.0e-6

[drives.2]
Vs = 24.0
R = 3.6
L = 1.3e-3
Ke = 0.047
KT = 0.047
Jm = 3.3e-6
B = 1.0e-6
gear_ratio = 220.0
efficiency = 0.85
Jg = 1.0e-6
stator_mass = 0.35

[drives.3]
Vs = 24.0
R = 3.7
L = 1.3e-3
Ke = 0.047
KT = 0.047
Jm = 3.3e-6
B = 1.0e-6
worm_wheel_diameter = 0.030
efficiency = 1.0
Jg = 0.0
stator_mass = 0.36

[controller]
kp = [600.0, 1200.0, 3000.0]
kd = [10.0, 30.0, 60.0]
"""


def edited(base: str, old: str, new: str) -> str:
    """``base`` with the single occurrence of ``old`` replaced by ``new``."""
    assert base.count(old) == 1, f"{old!r} occurs {base.count(old)} times"
    return base.replace(old, new)


def write(tmp_path: Path, text: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def load_error(path) -> str:
    with pytest.raises(scarasim.RobotFileError) as ei:
        scarasim.load_robot(path)
    return str(ei.value)


# =========================================================================== good files


def test_minimal_kinematic_file_loads(tmp_path):
    robot = scarasim.load_robot(write(tmp_path, KINEMATIC_TOML))
    assert robot.name == "mini"
    assert robot.geometry == scarasim.model.robot.Geometry(L1=0.25, L2=0.15, d1=0.0, d4=0.0)
    assert robot.links is None and robot.drives is None and robot.controller is None
    assert robot.gravity == 9.81  # default
    assert robot.source == str(tmp_path / "robot.toml")


def test_full_file_loads(tmp_path):
    # the base of the bad-file cases is valid: each case below differs from it by one fault
    robot = scarasim.load_robot(write(tmp_path, FULL_TOML))
    assert robot.name == "full"
    assert robot.drives[2].k == pytest.approx(2 / 0.030)
    assert robot.drives[1].efficiency == 0.85 and robot.drives[2].stator_mass == 0.36
    assert robot.controller.kd == (10.0, 30.0, 60.0)


def test_defaults_and_name_from_file_stem(tmp_path):
    text = KINEMATIC_TOML.replace('name = "mini"\n', "").replace("d1 = 0.0\n", "")
    robot = scarasim.load_robot(write(tmp_path, text, "my_arm.toml"))
    assert robot.name == "my_arm"
    assert robot.geometry.d1 == 0.0


def test_limits_in_radians(tmp_path):
    text = edited(KINEMATIC_TOML, "theta2_deg = [-150.0, 150.0]", "theta2 = [-2.5, 2.5]")
    robot = scarasim.load_robot(write(tmp_path, text))
    assert robot.limits.theta2 == (-2.5, 2.5)


def test_integers_accepted_as_numbers(tmp_path):
    text = edited(KINEMATIC_TOML, "L1 = 0.25", "L1 = 1")
    robot = scarasim.load_robot(write(tmp_path, text))
    assert robot.geometry.L1 == 1.0 and isinstance(robot.geometry.L1, float)


# =========================================================================== bad files
# Each case: (id, base text, old, new, substrings the message must contain).  The file path is
# always checked in addition.

BAD_CASES = [
    # ---- a missing key
    ("missing-L2", KINEMATIC_TOML, "L2 = 0.15\n", "",
     ["[geometry] L2", "missing", "required: a number m"]),
    ("missing-d3-limit", KINEMATIC_TOML, "d3 = [0.0, 0.075]\n", "",
     ["[limits] d3", "missing", "[min, max] in m"]),
    ("missing-theta1-limit", KINEMATIC_TOML, "theta1_deg = [-175.0, 175.0]\n", "",
     ["[limits] theta1", "missing", "theta1_deg in degrees"]),
    ("missing-section-limits", KINEMATIC_TOML,
     "[limits]\ntheta1_deg = [-175.0, 175.0]\ntheta2_deg = [-150.0, 150.0]\nd3 = [0.0, 0.075]\n"
     "theta4_deg = [-360.0, 360.0]\n", "", ["section [limits] missing"]),
    ("missing-link-mass", FULL_TOML, "mass = 1.2\n", "",
     ["[links.fore_arm] mass", "missing", "kg"]),
    ("missing-motor-R", FULL_TOML, "R = 3.5\n", "", ["[drives.1] R", "missing", "ohm"]),
    # ---- a wrong type
    ("string-for-L1", KINEMATIC_TOML, "L1 = 0.25", 'L1 = "0.25"',
     ["[geometry] L1", "'0.25'", "must be a finite number m"]),
    ("bool-for-L2", KINEMATIC_TOML, "L2 = 0.15", "L2 = true",
     ["[geometry] L2", "True", "must be a finite number"]),
    ("string-in-range", KINEMATIC_TOML, "d3 = [0.0, 0.075]", 'd3 = ["0", 0.075]',
     ["[limits] d3", "['0', 0.075]", "two finite numbers in m"]),
    ("three-in-range", KINEMATIC_TOML, "theta2_deg = [-150.0, 150.0]",
     "theta2_deg = [-150.0, 0.0, 150.0]",
     ["[limits] theta2_deg", "[-150.0, 0.0, 150.0]", "[min, max], two finite numbers in deg"]),
    ("table-for-number", KINEMATIC_TOML, "L1 = 0.25", "L1 = { value = 0.25 }",
     ["[geometry] L1", "{'value': 0.25}", "must be a finite number"]),
    ("number-for-table", KINEMATIC_TOML,
     'name = "mini"\n\n[geometry]\nL1 = 0.25\nL2 = 0.15\nd1 = 0.0\nd4 = 0.0\n',
     'name = "mini"\ngeometry = 3\n', ["geometry = 3", "must be a table"]),
    ("string-for-mass", FULL_TOML, "mass = 0.4", 'mass = "heavy"',
     ["[links.quill] mass", "'heavy'", "must be a finite number kg"]),
    ("inf-for-gravity", FULL_TOML, "gravity = 9.81", "gravity = inf",
     ["gravity", "inf", "must be a finite number"]),
    ("gains-of-two", FULL_TOML, "kp = [600.0, 1200.0, 3000.0]", "kp = [600.0, 1200.0]",
     ["[controller] kp", "[600.0, 1200.0]", "numbers >= 0", "one per driven joint"]),
    # ---- a non-positive length or mass
    ("zero-L1", KINEMATIC_TOML, "L1 = 0.25", "L1 = 0.0",
     ["[geometry] L1", "= 0.0", "must be > 0 m"]),
    ("negative-L2", KINEMATIC_TOML, "L2 = 0.15", "L2 = -0.15",
     ["[geometry] L2", "= -0.15", "must be > 0 m"]),
    ("negative-d4", KINEMATIC_TOML, "d4 = 0.0", "d4 = -0.01",
     ["[geometry] d4", "= -0.01", "must be >= 0 m"]),
    ("zero-mass", FULL_TOML, "mass = 2.0", "mass = 0.0",
     ["[links.main_arm] mass", "= 0.0", "must be > 0 kg"]),
    ("negative-mass", FULL_TOML, "mass = 1.2", "mass = -1.2",
     ["[links.fore_arm] mass", "= -1.2", "must be > 0 kg"]),
    ("negative-inertia", FULL_TOML, "inertia = 2.0e-5", "inertia = -2.0e-5",
     ["[links.quill] inertia", "= -2e-05", "must be >= 0 kg m^2"]),
    ("zero-gear-ratio", FULL_TOML, "gear_ratio = 90.0", "gear_ratio = 0.0",
     ["[drives.1] gear_ratio", "= 0.0", "must be > 0"]),
    ("zero-worm-wheel", FULL_TOML, "worm_wheel_diameter = 0.030", "worm_wheel_diameter = 0.0",
     ["[drives.3] worm_wheel_diameter", "= 0.0", "must be > 0 m"]),
    ("efficiency-above-1", FULL_TOML, "efficiency = 0.85",
     "efficiency = 1.5", ["[drives.2] efficiency", "= 1.5", "must be <= 1"]),
    ("negative-gravity", FULL_TOML, "gravity = 9.81", "gravity = -9.81",
     ["gravity", "= -9.81", "must be >= 0"]),
    # ---- a limit range with min >= max
    ("theta1-reversed", KINEMATIC_TOML, "theta1_deg = [-175.0, 175.0]",
     "theta1_deg = [175.0, -175.0]",
     ["[limits] theta1_deg", "[175.0, -175.0]", "min must be < max (deg)"]),
    ("d3-empty", KINEMATIC_TOML, "d3 = [0.0, 0.075]", "d3 = [0.05, 0.05]",
     ["[limits] d3", "[0.05, 0.05]", "min must be < max (m)"]),
    ("theta4-rad-reversed", KINEMATIC_TOML, "theta4_deg = [-360.0, 360.0]", "theta4 = [1.0, -1.0]",
     ["[limits] theta4", "[1.0, -1.0]", "min must be < max (rad)"]),
    # ---- an unknown key (the value is checked separately below)
    ("unknown-geometry-key", KINEMATIC_TOML, "d4 = 0.0", "d4 = 0.0\nL3 = 0.1",
     ["unknown key 'L3'", "[geometry]", "allowed: L1, L2, d1, d4"]),
    ("unknown-top-key", KINEMATIC_TOML, 'name = "mini"', 'name = "mini"\ncolour = "red"',
     ["unknown key 'colour'", "top level", "allowed: name"]),
    ("unknown-limits-key", KINEMATIC_TOML, "d3 = [0.0, 0.075]",
     "d3 = [0.0, 0.075]\ntheta3 = [0.0, 1.0]", ["unknown key 'theta3'", "[limits]", "theta4_deg"]),
    # [drives.4] is the optional theta4 drive since issue #13: the first unknown one is 5
    ("unknown-drive", FULL_TOML, "[controller]", "[drives.5]\nVs = 24.0\n\n[controller]",
     ["unknown key '5'", "[drives]", "allowed: 1, 2, 3, 4"]),
    ("unknown-link-key", FULL_TOML, "inertia = 2.0e-5", "inertia = 2.0e-5\ncom = 0.1",
     ["unknown key 'com'", "[links.quill]", "allowed: mass, inertia"]),
    ("unknown-motor-key", FULL_TOML, "Jg = 0.0\n", "Kv = 1.0\nJg = 0.0\n",
     ["unknown key 'Kv'", "[drives.3]", "worm_wheel_diameter"]),
    # ---- structural rules
    ("both-theta1-and-deg", KINEMATIC_TOML, "theta1_deg = [-175.0, 175.0]",
     "theta1_deg = [-175.0, 175.0]\ntheta1 = [-3.0, 3.0]",
     ["[limits]", "both theta1 and theta1_deg", "give one"]),
    ("drive3-gear-ratio", FULL_TOML, "worm_wheel_diameter = 0.030", "gear_ratio = 66.0",
     ["[drives.3] gear_ratio", "worm wheel", "give worm_wheel_diameter in m"]),
    ("drive1-worm-wheel", FULL_TOML, "gear_ratio = 90.0", "worm_wheel_diameter = 0.03",
     ["[drives.1] worm_wheel_diameter", "rotary", "give gear_ratio"]),
    ("drive2-both-transmissions", FULL_TOML, "gear_ratio = 220.0",
     "gear_ratio = 220.0\nworm_wheel_diameter = 0.03",
     ["[drives.2]", "exactly one of gear_ratio", "worm_wheel_diameter"]),
    ("controller-without-drives", KINEMATIC_TOML, 'name = "mini"',
     'name = "mini"\n[controller]\nkp = [1.0, 1.0, 1.0]\nkd = [1.0, 1.0, 1.0]',
     ["[controller] needs [links] and [drives]"]),
]


@pytest.mark.parametrize("case_id, base, old, new, expected", BAD_CASES,
                         ids=[c[0] for c in BAD_CASES])
def test_bad_file_message(tmp_path, case_id, base, old, new, expected):
    path = write(tmp_path, edited(base, old, new))
    msg = load_error(path)
    assert str(path) in msg
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"
    assert "\n" not in msg  # one line: the CLI prints it as is


def test_unknown_key_message_names_value(tmp_path):
    path = write(tmp_path, edited(KINEMATIC_TOML, "d4 = 0.0", "d4 = 0.0\nL3 = 0.123"))
    assert "0.123" in load_error(path)


def test_invalid_toml(tmp_path):
    path = write(tmp_path, KINEMATIC_TOML + "\nL1 = \n")
    msg = load_error(path)
    assert str(path) in msg and "not valid TOML" in msg and "line" in msg


def test_duplicate_key_is_invalid_toml(tmp_path):
    path = write(tmp_path, edited(KINEMATIC_TOML, "L2 = 0.15", "L2 = 0.15\nL2 = 0.2"))
    assert "not valid TOML" in load_error(path)


def test_nonexistent_path(tmp_path):
    path = tmp_path / "nowhere" / "robot.toml"
    msg = load_error(path)
    assert str(path) in msg and "no such file" in msg


def test_unknown_preset_lists_presets():
    msg = load_error("no_such_robot")
    assert "'no_such_robot'" in msg and "no such file" in msg
    assert "paper" in msg and "cobra600" in msg


def test_directory_is_not_a_robot_file(tmp_path):
    msg = load_error(tmp_path)
    assert str(tmp_path) in msg and "no such file" in msg


def test_robot_file_error_is_scarasim_and_value_error(tmp_path):
    with pytest.raises(scarasim.ScarasimError):
        scarasim.load_robot(tmp_path / "x.toml")
    with pytest.raises(ValueError):
        scarasim.load_robot(tmp_path / "x.toml")


def test_robot_from_dict_validates_too():
    with pytest.raises(scarasim.RobotFileError, match=r"<dict>: \[geometry\] L1 = -1.0"):
        scarasim.robot_from_dict({"geometry": {"L1": -1.0, "L2": 0.1},
                                  "limits": {"theta1": [-1, 1], "theta2": [-1, 1],
                                             "d3": [0, 1], "theta4": [-1, 1]}})


# =========================================================================== presets


def test_preset_names():
    assert set(scarasim.preset_names()) >= {"paper", "cobra600"}


def test_paper_preset_has_model_md_values(paper):
    # docs/model.md "The paper robot": given values
    g = paper.geometry
    assert (g.L1, g.L2, g.d1, g.d4) == (0.25, 0.15, 0.0, 0.0)
    assert paper.limits.d3 == (0.0, 0.075)
    for d in paper.drives:  # three identical motors
        assert (d.Vs, d.Jm, d.Ke, d.KT, d.R, d.L) == (24.0, 3.3e-6, 0.047, 0.047, 3.5, 1.3e-3)
        assert d.B == 1.0e-6  # assumed
    d1, d2, d3 = paper.drives
    assert (d1.gear_ratio, d2.gear_ratio) == (90.0, 220.0)
    assert (d1.k, d2.k) == (90.0, 220.0)
    assert d3.gear_ratio is None and d3.worm_wheel_diameter == 0.030
    assert d3.k == pytest.approx(2 / 0.030)  # eq. 51: 66.666... rad/m
    assert d3.k == pytest.approx(66.6666666667, abs=1e-9)
    # assumed: links (J = m L^2 / 12: 2.0 * 0.0625 / 12 = 0.0104166667, 1.2 * 0.0225 / 12 = 0.00225)
    lk = paper.links
    assert (lk.main_arm.mass, lk.main_arm.com) == (2.0, 0.125)
    assert lk.main_arm.inertia == pytest.approx(0.0104166667, abs=1e-10)
    assert (lk.fore_arm.mass, lk.fore_arm.com) == (1.2, 0.075)
    assert lk.fore_arm.inertia == pytest.approx(0.00225, abs=1e-15)
    assert (lk.quill.mass, lk.quill.inertia) == (0.4, 2.0e-5)
    # stator masses mm2, mm3 (drive 1's motor sits on the base)
    assert (d1.stator_mass, d2.stator_mass, d3.stator_mass) == (0.0, 0.35, 0.35)
    assert (d1.Jg, d2.Jg, d3.Jg) == (1.0e-6, 1.0e-6, 0.0)
    assert (d1.efficiency, d2.efficiency, d3.efficiency) == (0.9, 0.9, 1.0)
    assert d1.Jr == pytest.approx(3.3e-6 + 1.0e-6)
    assert paper.controller.kp == (600.0, 1200.0, 3000.0)
    assert paper.controller.kd == (10.0, 30.0, 60.0)
    assert paper.gravity == 9.81
    # limits in degrees, converted: 175 deg = 3.0543261910 rad, 150 deg = 2.6179938780 rad,
    # 360 deg = 6.2831853072 rad
    lim = paper.limits
    assert lim.theta1 == (pytest.approx(-3.0543261910), pytest.approx(3.0543261910))
    assert lim.theta2 == (pytest.approx(-2.6179938780), pytest.approx(2.6179938780))
    assert lim.theta4 == (pytest.approx(-6.2831853072), pytest.approx(6.2831853072))
    assert lim.lower == (lim.theta1[0], lim.theta2[0], 0.0, lim.theta4[0])
    assert lim.upper == (lim.theta1[1], lim.theta2[1], 0.075, lim.theta4[1])
    paper.require_dynamics()
    paper.require_controller()


def test_cobra600_preset(cobra):
    g = cobra.geometry
    assert (g.L1, g.L2, g.d1, g.d4) == (0.325, 0.275, 0.387, 0.0)
    lim = cobra.limits
    assert lim.d3 == (0.0, 0.21)
    # 105 deg = 1.8325957146, 157.5 deg = 2.7488935719, 180 deg = pi = 3.1415926536
    assert lim.theta1 == (pytest.approx(-1.8325957146), pytest.approx(1.8325957146))
    assert lim.theta2 == (pytest.approx(-2.7488935719), pytest.approx(2.7488935719))
    assert lim.theta4 == (pytest.approx(-3.1415926536), pytest.approx(3.1415926536))
    assert cobra.links is None and cobra.drives is None and cobra.controller is None
    with pytest.raises(scarasim.MissingDataError) as ei:
        cobra.require_dynamics()
    msg = str(ei.value)
    assert "[links]" in msg and "[drives]" in msg and "cobra600" in msg
    with pytest.raises(scarasim.MissingDataError, match=r"\[links\]"):
        cobra.require_controller()


def test_controller_required_separately(tmp_path):
    text = FULL_TOML[: FULL_TOML.index("[controller]")]
    robot = scarasim.load_robot(write(tmp_path, text))
    robot.require_dynamics()
    with pytest.raises(scarasim.MissingDataError, match=r"\[controller\]"):
        robot.require_controller()


def test_preset_by_path_equals_preset_by_name(paper):
    assert scarasim.load_robot(PRESET_DIR / "paper.toml") == paper
    assert scarasim.load_robot(str(PRESET_DIR / "cobra600.toml")) == scarasim.load_robot("cobra600")


def test_to_dict_round_trips(paper, cobra):
    for robot in (paper, cobra):
        again = scarasim.robot_from_dict(robot.to_dict())
        assert again == robot
    # to_dict is a copy
    d = paper.to_dict()
    d["geometry"]["L1"] = 99.0
    assert paper.geometry.L1 == 0.25 and paper.to_dict()["geometry"]["L1"] == 0.25


# =========================================================================== immutability


def test_robot_is_immutable(paper):
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.name = "other"
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.geometry.L1 = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.drives[1].gear_ratio = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.links.quill.mass = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.limits.d3 = (0.0, 1.0)
    with pytest.raises(TypeError):
        paper.drives[0] = paper.drives[1]  # a tuple
    assert paper.geometry.L1 == 0.25 and paper.drives[1].gear_ratio == 220.0


# =========================================================================== with_values


def test_with_values_returns_new_robot(paper):
    new = paper.with_values({"drives.2.gear_ratio": 100})
    assert new is not paper
    assert new.drives[1].gear_ratio == 100.0 and new.drives[1].k == 100.0
    assert paper.drives[1].gear_ratio == 220.0  # the old one is unchanged
    assert paper.to_dict()["drives"]["2"]["gear_ratio"] == 220.0
    # nothing else changed
    assert new.drives[0] == paper.drives[0] and new.drives[2] == paper.drives[2]
    assert new.geometry == paper.geometry and new.links == paper.links
    assert new != paper


def test_with_values_several_and_list_index(paper):
    new = paper.with_values({"links.quill.mass": 0.5, "controller.kp.1": 700.0,
                             "geometry.L2": 0.2, "limits.theta1_deg.2": 170.0})
    assert new.links.quill.mass == 0.5
    assert new.controller.kp == (700.0, 1200.0, 3000.0)
    assert new.geometry.L2 == 0.2
    assert new.limits.theta1 == (pytest.approx(-175 * DEG), pytest.approx(170 * DEG))
    assert paper.controller.kp == (600.0, 1200.0, 3000.0) and paper.geometry.L2 == 0.15


@pytest.mark.parametrize("key, expected", [
    ("drives.2.gear_ration", ["'gear_ration'", "[drives.2]", "gear_ratio"]),
    ("drives.5.gear_ratio", ["drives.5.gear_ratio", "'5'"]),
    ("nonsense", ["nonsense"]),
    ("controller.kp.4", ["controller.kp.4", "1..3"]),
    ("controller.kp.0", ["controller.kp.0", "1..3"]),
    ("geometry.L1.x", ["geometry.L1.x", "below a number"]),
])
def test_with_values_bad_key(paper, key, expected):
    with pytest.raises(scarasim.RobotFileError) as ei:
        paper.with_values({key: 1.0})
    for part in expected:
        assert part in str(ei.value)
    assert paper.drives[1].gear_ratio == 220.0


def test_with_values_bad_value_is_validated(paper):
    with pytest.raises(scarasim.RobotFileError, match=r"\[drives.2\] gear_ratio = -1.0: must be > 0"):
        paper.with_values({"drives.2.gear_ratio": -1.0})
    with pytest.raises(scarasim.RobotFileError, match=r"L1 = 'long'"):
        paper.with_values({"geometry.L1": "long"})


def test_with_values_sets_defaulted_section_keys(tmp_path):
    # d4, Jg and stator_mass have defaults inside their sections; with_values can set them even
    # when the file leaves them out
    text = KINEMATIC_TOML.replace("d4 = 0.0\n", "")
    robot = scarasim.load_robot(write(tmp_path, text))
    assert robot.with_values({"geometry.d4": 0.02}).geometry.d4 == 0.02
    assert scarasim.load_robot("paper").with_values(
        {"drives.1.stator_mass": 0.1}).drives[0].stator_mass == 0.1


def test_with_values_sets_defaulted_gravity(cobra):
    # cobra600.toml has no `gravity = ...`: the default 9.81 can still be replaced
    assert cobra.gravity == 9.81
    new = cobra.with_values({"gravity": 1.62})
    assert new.gravity == 1.62 and cobra.gravity == 9.81


def test_an_unusual_controller_value_is_warned_about_once():
    from scarasim import load_robot, robot_from_dict

    data = load_robot("paper").to_dict()
    data["controller"]["kp"] = [2e6, 1200.0, 3000.0]
    robot = robot_from_dict(data)
    hits = [w for w in robot.warnings if "kp" in w]
    assert len(hits) == 1, robot.warnings
