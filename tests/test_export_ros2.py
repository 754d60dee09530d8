"""ROS 2 description: visual and collision shapes, the <ros2_control> block, the YAML side file,
and the URDF rules tools enforce (checked here, and shown to catch broken files)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from scarasim import cli, load_robot
from scarasim.engines import export, export_ros2
from scarasim.model.dynamics import rotor_armature

ASYM = Path(__file__).parent / "data" / "asym.toml"
ROBOTS = ["paper", str(ASYM)]


def _root(text):
    return ET.fromstring(text.split("?>", 1)[1])


@pytest.mark.parametrize("name", ROBOTS + ["cobra600"])
def test_plain_urdf_follows_the_rules_and_every_link_has_shapes(name):
    robot = load_robot(name)
    text = export.urdf(robot)
    assert export_ros2.urdf_problems(text) == []
    root = _root(text)
    for link in root.findall("link"):
        assert link.find("visual/geometry") is not None, link.get("name")
        assert link.find("collision/geometry") is not None, link.get("name")
        assert link.find("visual/material").get("name") in {m for m, _ in export.MATERIALS}
    assert {m.get("name") for m in root.findall("material")} == {m for m, _ in export.MATERIALS}


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("command", export_ros2.COMMAND_INTERFACES)
def test_ros2_control_urdf_follows_the_rules(name, command):
    robot = load_robot(name)
    text = export_ros2.urdf_ros2(robot, command)
    assert export_ros2.urdf_problems(text) == []
    root = _root(text)
    assert root.find("transmission") is None and "hardwareInterface" not in text
    rc = root.findall("ros2_control")
    assert len(rc) == 1 and rc[0].get("type") == "system" and rc[0].get("name") == robot.name
    assert rc[0].findtext("hardware/plugin") == export_ros2.HARDWARE_PLACEHOLDER
    joints = rc[0].findall("joint")
    assert [j.get("name") for j in joints] == ["theta1", "theta2", "d3"]
    for j in joints:
        assert [c.get("name") for c in j.findall("command_interface")] == [command]
        assert [s.get("name") for s in j.findall("state_interface")] == ["position", "velocity"]


def _range(rc_joint):
    params = {p.get("name"): float(p.text) for p in rc_joint.findall("command_interface/param")}
    return params["min"], params["max"]


def test_ros2_control_limits_by_hand():
    """Position: the joint limits; effort: the stall force gr eta KT Vs / R; velocity: the
    robot file's speed limits, or the no-load speed."""
    robot = load_robot("paper")
    rc = {c: _root(export_ros2.urdf_ros2(robot, c)).find("ros2_control")
          for c in export_ros2.COMMAND_INTERFACES}
    j1 = {c: rc[c].find("joint[@name='theta1']") for c in rc}
    assert _range(j1["position"]) == pytest.approx((-175 * math.pi / 180, 175 * math.pi / 180),
                                                   abs=1e-15)
    assert _range(rc["position"].find("joint[@name='d3']")) == (0.0, 0.075)
    stall = 90 * 0.9 * 0.047 * 24 / 3.5
    assert _range(j1["effort"]) == pytest.approx((-stall, stall), rel=1e-14)
    vel = robot.limits.velocity
    if vel is not None:
        assert _range(j1["velocity"]) == (-vel[0], vel[0])
    else:  # no-load speed at the joint: Vs / (Ke k + (R/(eta KT k)) B k^2) ... from drive_limits
        from scarasim.model.drives import drive_limits

        v = drive_limits(robot)[0].no_load_speed
        assert _range(j1["velocity"]) == (-v, v) and 0 < v < 24 / (0.047 * 90)


def test_urdf_with_ros2_control_loads_in_pinocchio_with_the_robots_kinematics():
    pin = pytest.importorskip("pinocchio")
    robot = load_robot(str(ASYM))
    text = export_ros2.urdf_ros2(robot)
    model = pin.buildModelFromXML(text)
    data = model.createData()
    fid = model.getFrameId("tool")
    rng = np.random.default_rng(3)
    lo, hi = np.array(robot.limits.lower), np.array(robot.limits.upper)
    for q in rng.uniform(lo, hi, (20, 4)):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(data.oMf[fid].homogeneous, robot.fk(q), atol=1e-12)


def test_shapes_sit_on_the_bodies_in_pinocchio():
    """Pinocchio reads the visual shapes: the main arm's box is centred halfway along the arm,
    the quill's cylinder ends at the tool point, at random configurations."""
    pin = pytest.importorskip("pinocchio")
    robot = load_robot(str(ASYM))
    text = export.urdf(robot)
    model = pin.buildModelFromXML(text)
    geom = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)
    data, gdata = model.createData(), None
    gdata = geom.createData()
    by_name = {o.name: k for k, o in enumerate(geom.geometryObjects)}
    g = robot.geometry
    for q in np.random.default_rng(4).uniform(robot.limits.lower, robot.limits.upper, (10, 4)):
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        arm = gdata.oMg[by_name["main_arm_0"]].translation
        np.testing.assert_allclose(arm, [g.L1 / 2 * math.cos(q[0]), g.L1 / 2 * math.sin(q[0]),
                                         g.d1], atol=1e-12)
        k = by_name["quill_0"]
        bottom = gdata.oMg[k].translation[2] - geom.geometryObjects[k].geometry.halfLength
        assert bottom == pytest.approx(robot.fk(q)[2, 3], abs=1e-12)


def test_side_file_carries_the_drives():
    yaml = pytest.importorskip("yaml")
    robot = load_robot(str(ASYM))
    data = yaml.safe_load(export_ros2.side_file(robot))
    assert data["robot"] == robot.name and list(data["drives"]) == ["theta1", "theta2", "d3"]
    arm = export.urdf_armature(export.urdf(robot))
    raw = robot.to_dict()["drives"]
    for j, (name, d) in enumerate(data["drives"].items()):
        drv = robot.drives[j]
        assert d["k"] == drv.k and d["Jm"] == raw[str(j + 1)]["Jm"] and d["R"] == drv.R
        assert d["armature"] == rotor_armature(drv) == pytest.approx(arm[j], rel=1e-15)
        assert d["kp"] == robot.controller.kp[j]
    assert data["drives"]["d3"]["worm_wheel_diameter"] == raw["3"]["worm_wheel_diameter"]
    assert data["drives"]["d3"]["k"] == 2.0 / raw["3"]["worm_wheel_diameter"]


def _broken(text, edit):
    root = _root(text)
    edit(root)
    return ET.tostring(root, encoding="unicode")


def _rename_joint(root, old, new):
    root.find(f"joint[@name='{old}']").set("name", new)


@pytest.mark.parametrize("edit, expected", [
    (lambda r: r.find("link[@name='tool']").set("name", "quill"), "duplicate link name 'quill'"),
    (lambda r: _rename_joint(r, "theta2", "theta1"), "duplicate joint name 'theta1'"),
    (lambda r: r.remove(r.find("joint[@name='theta4']")), "2 root links"),
    (lambda r: r.find("joint[@name='d3']").remove(r.find("joint[@name='d3']/limit")),
     "joint 'd3' (prismatic) has no lower/upper limit"),
    (lambda r: r.find("ros2_control/joint").set("name", "shoulder"),
     "ros2_control joint 'shoulder' is not a URDF joint"),
    (lambda r: r.find("joint[@name='d3']/parent").set("link", "nowhere"),
     "parent link 'nowhere' does not exist"),
    (lambda r: r.find("joint[@name='theta4']/child").set("link", "quill"),
     "is the child of 2 joints"),
])
def test_the_rule_check_catches_broken_files(edit, expected):
    text = _broken(export_ros2.urdf_ros2(load_robot("paper")), edit)
    problems = export_ros2.urdf_problems(text)
    assert any(expected in p for p in problems), problems


def test_rule_check_catches_a_cycle():
    """Two links each the child of the other: one root, but they hang off nothing."""
    text = """<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="fixed"><parent link="b"/><child link="c"/></joint>
      <joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"""
    problems = export_ros2.urdf_problems(text)
    assert any("not reachable from the root 'a'" in p for p in problems)


def test_cli_ros2_control_writes_urdf_and_side_file(tmp_path, capsys):
    out = tmp_path / "paper.urdf"
    assert cli.main(["export", "urdf", "--ros2-control", "--command-interface", "velocity",
                     "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    side = tmp_path / "paper.drives.yaml"
    assert "wrote" in printed and str(side) in printed
    assert out.read_text() == export_ros2.urdf_ros2(load_robot("paper"), "velocity")
    assert side.read_text() == export_ros2.side_file(load_robot("paper"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper.drives.yaml", "paper.urdf"]
    other = tmp_path / "drives.yaml"
    assert cli.main(["export", "urdf", "--side-file", str(other)]) == 0  # URDF to stdout
    assert other.read_text() == side.read_text()
    assert "<transmission" in capsys.readouterr().out


@pytest.mark.parametrize("argv, text", [
    (["export", "mjcf", "--ros2-control"], "--ros2-control applies to urdf only"),
    (["export", "urdf", "--command-interface", "position"], "needs --ros2-control"),
    (["export", "urdf", "--robot", "cobra600", "--ros2-control"], "[links]"),
])
def test_cli_ros2_errors(argv, text, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert text in err and len(err.strip().splitlines()) == 1


def test_export_mjcf_of_a_real_plant_is_the_plant_model(tmp_path, capsys):
    """`scarasim export mjcf` of scara-600 writes plant_mjcf: four actuators, loads in MuJoCo."""
    mujoco = pytest.importorskip("mujoco")
    from scarasim import load_robot
    from scarasim.cli.main import main
    from scarasim.engines.export import plant_mjcf

    out = tmp_path / "s600.xml"
    assert main(["export", "mjcf", "--robot", "scara600", "--out", str(out)]) == 0
    assert out.read_text() == plant_mjcf(load_robot("scara600"))
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nu == 4
    assert main(["export", "mjcf", "--robot", "scara600", "--actuators", "motor"]) == 2
    assert "real plant" in capsys.readouterr().err
