"""The URDF of a real plant (engines/export_plant.py): payload body, drive 4, the rotors.

Pinocchio reads the exported text and its mass matrix and gravity equal rigid4's (bodies, the
rotors excluded) at random poses; the transmissions, ros2_control joints and side file against
hand values; the URDF rules stay green."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scarasim import load_robot
from scarasim.engines import export, export_plant, export_ros2
from scarasim.model import rigid4


def _variant(**payload):
    """scara-600 with another payload: an offset with dy != 0 tells the frames' signs apart."""
    data = load_robot("scara600").to_dict()
    data["payload"].update(payload)
    from scarasim import robot_from_dict

    return robot_from_dict(data, source="variant")


def _no_drive4_payload():
    """The paper robot with a payload only: theta4 kinematic, the payload a body all the same."""
    from scarasim import robot_from_dict

    data = load_robot("paper").to_dict()
    data["payload"] = {"mass": 0.7, "offset": [-0.01, 0.03], "inertia": 1e-3}
    return robot_from_dict(data, source="paper+payload")


ROBOTS = {"scara600": load_robot("scara600"),
          "offset": _variant(offset=[0.03, -0.025], dz=0.01, inertia=0.002),
          "paper+payload": _no_drive4_payload()}
_PIN = {}


def _pinocchio(name):
    pin = pytest.importorskip("pinocchio")
    if name not in _PIN:
        model = pin.buildModelFromXML(export.urdf(ROBOTS[name]))
        _PIN[name] = (pin, model, model.createData())
    return _PIN[name]


def _bodies_M(robot, q):
    """rigid4's M without any rotor."""
    return (rigid4.mass_matrix(robot, q, rotor_coupling=False)
            - rigid4.rotor_mass(robot, rotor_coupling=False, rigid=True)[:4, :4])


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(sorted(ROBOTS)),
       u=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4))
def test_pinocchio_mass_matrix_and_gravity_of_the_urdf_equal_rigid4s(name, u):
    robot = ROBOTS[name]
    pin, model, data = _pinocchio(name)
    lo, hi = np.array(robot.limits.lower), np.array(robot.limits.upper)
    q = lo + np.array(u) * (hi - lo)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    ref = _bodies_M(robot, q)
    assert np.max(np.abs(M - ref)) <= 1e-9 * np.max(np.abs(ref))
    g = pin.rnea(model, data, q, np.zeros(4), np.zeros(4))
    np.testing.assert_allclose(g, rigid4.bias(robot, q, np.zeros(4)), rtol=0, atol=1e-9)


def test_an_offset_payload_makes_the_urdfs_M_depend_on_theta4():
    pin, model, data = _pinocchio("offset")
    a, b = (pin.crba(model, data, np.array([0.2, 0.7, 0.05, t])) for t in (0.0, 1.0))
    assert abs(a[0, 0] - b[0, 0]) > 1e-3


def test_payload_link_by_hand():
    """scara-600: 2 kg at (0.02, 0) in the phi frame, dz = 0.05 below the flange, d4 = 0: in
    the URDF's tool frame (z down, y flipped) at (0.02, -0.0, 0.05), Jp = 0.005."""
    root = ET.fromstring(export.urdf(ROBOTS["scara600"]).split("?>", 1)[1])
    mount = root.find("joint[@name='payload_mount']")
    assert mount.find("parent").get("link") == "tool" and mount.get("type") == "fixed"
    assert [float(x) for x in mount.find("origin").get("xyz").split()] == [0.02, 0.0, 0.05]
    pay = root.find("link[@name='payload']/inertial")
    assert float(pay.find("mass").get("value")) == 2.0
    assert float(pay.find("inertia").get("izz")) == 0.005
    masses = [float(m.get("value")) for m in root.iter("mass")]
    lk = ROBOTS["scara600"].links
    # arms 6 + 3, quill 0.8 (on the tool), stators 1.5 + 0.8 + 0.8, payload 2
    assert sum(masses) == pytest.approx(6.0 + 3.0 + 0.8 + 1.5 + 0.8 + 0.8 + 2.0, rel=1e-15)
    assert root.find("link[@name='quill']/inertial") is None
    assert float(root.find("link[@name='tool']/inertial/mass").get("value")) == lk.quill.mass


def test_four_transmissions_with_the_spline_reduction_by_hand():
    """Drive 3 turns the screw nut: G33 = n3 2 pi / lead = 1.5 * 2 pi / 0.02; drive 4: 10.
    The armature read back is Jr G_jj^2; the spline's coupling is said in a comment."""
    text = export.urdf(ROBOTS["scara600"])
    arm = export.urdf_armature(text)
    g33 = 1.5 * 2 * math.pi / 0.02
    np.testing.assert_allclose(arm, [7e-5 * 80 ** 2, 2.4e-5 * 50 ** 2, 8e-6 * g33 ** 2,
                                     8e-6 * 10 ** 2], rtol=1e-14)
    assert "ball-screw spline: motor 3 turns the screw nut by" in text
    assert "rotor_inertia_matrix" in text
    root = ET.fromstring(text.split("?>", 1)[1])
    t4 = root.find("joint[@name='theta4']")
    # stall torque k eta KT Vs / R = 10 * 0.8 * 0.06 * 48 / 2; damping B k^2 = 5e-6 * 100
    assert float(t4.find("limit").get("effort")) == pytest.approx(11.52, rel=1e-14)
    assert float(t4.find("dynamics").get("damping")) == pytest.approx(5e-4, rel=1e-14)
    d3 = root.find("joint[@name='d3']")
    assert float(d3.find("limit").get("effort")) == pytest.approx(
        g33 * 0.85 * 0.06 * 48 / 2, rel=1e-14)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_plant_urdfs_follow_the_rules(name):
    robot = ROBOTS[name]
    assert export_ros2.urdf_problems(export.urdf(robot)) == []
    text = export_ros2.urdf_ros2(robot)
    assert export_ros2.urdf_problems(text) == []
    joints = [j.get("name") for j in
              ET.fromstring(text.split("?>", 1)[1]).findall("ros2_control/joint")]
    assert joints == list(export.JOINTS[:export_plant.driven_joints(robot)])


def test_ros2_control_theta4_joint_and_side_file():
    yaml = pytest.importorskip("yaml")
    robot = ROBOTS["scara600"]
    root = ET.fromstring(export_ros2.urdf_ros2(robot).split("?>", 1)[1])
    params = root.findall("ros2_control/joint[@name='theta4']/command_interface/param")
    assert [float(p.text) for p in params] == pytest.approx([-11.52, 11.52], rel=1e-14)
    side = yaml.safe_load(export_ros2.side_file(robot))
    t4 = side["drives"]["theta4"]
    assert (t4["k"], t4["kp"], t4["kd"]) == (10.0, 60.0, 1.5)
    assert t4["armature"] == pytest.approx(8e-6 * 100, rel=1e-14)
    assert side["drives"]["d3"]["k"] == pytest.approx(1.5 * 2 * math.pi / 0.02, rel=1e-14)
    J = np.array(side["plant"]["rotor_inertia_matrix"])
    G = np.array(side["plant"]["transmission"])
    jr = [7e-5, 2.4e-5, 8e-6, 8e-6]
    np.testing.assert_allclose(J, G.T @ np.diag(jr) @ G, rtol=1e-14)
    assert J[2, 3] == pytest.approx(8e-6 * 1.5 * 2 * math.pi / 0.02 * 1.5, rel=1e-14)
    assert side["plant"]["payload"] == {"mass": 2.0, "offset": [0.02, 0.0], "dz": 0.05,
                                        "inertia": 0.005}
    assert side["plant"]["spline"] == {"lead": 0.02, "compensate": True}


def test_paper_like_robots_keep_their_urdf():
    """Without a plant the file is the paper's layout: no payload, three transmissions, the
    tool's tiny mass taken from the quill."""
    text = export.urdf(load_robot("paper"))
    assert "payload" not in text and text.count("<transmission ") == 3
    assert "taken from the quill" in text
    assert "plant:" not in export_ros2.side_file(load_robot("paper"))


def test_cli_writes_the_plant_urdf_and_side_file(tmp_path, capsys):
    from scarasim.cli.main import main

    out = tmp_path / "s600.urdf"
    assert main(["export", "urdf", "--robot", "scara600", "--ros2-control", "--out",
                 str(out)]) == 0
    assert out.read_text() == export_ros2.urdf_ros2(ROBOTS["scara600"])
    assert "rotor_inertia_matrix" in (tmp_path / "s600.drives.yaml").read_text()
