"""URDF and MJCF export: the files parse, load in Pinocchio and MuJoCo, and say what the robot
file says (hand arithmetic from the raw file values), with the tool frame of eq. 5."""

from __future__ import annotations

import math
from pathlib import Path
import xml.etree.ElementTree as ET
import numpy as np
import pytest

from scarasim import cli, load_robot
from scarasim.engines import export
from scarasim.common.errors import InputError, MissingDataError

ASYM_TOML = (Path(__file__).parent / "data" / "asym.toml").read_text()


@pytest.fixture(scope="module")
def asym(tmp_path_factory):
    path = tmp_path_factory.mktemp("robots") / "asym.toml"
    path.write_text(ASYM_TOML)
    return load_robot(path)


@pytest.fixture(scope="module", params=["paper", "asym"])
def robot(request, asym):
    return load_robot("paper") if request.param == "paper" else asym


def _joint(root, name):
    # URDF joints are children of <robot> (<transmission> names them too); MJCF's are nested
    joints = root.findall("joint") if root.tag == "robot" else root.iter("joint")
    (j,) = [j for j in joints if j.get("name") == name]
    return j


def _floats(text):
    return [float(x) for x in text.split()]


# ------------------------------------------------------------------------------ URDF


def test_urdf_paper_by_hand():
    """Armature, damping and limits of the paper robot, computed here from docs/model.md's table."""
    root = ET.fromstring(export.urdf(load_robot("paper")))
    assert root.tag == "robot"
    assert {link.get("name") for link in root.iter("link")} >= {
        "base", "main_arm", "motor2_stator", "fore_arm", "motor3_stator", "quill", "tool"}
    # Jr k^2: (3.3e-6 + 1e-6) 90^2, (3.3e-6 + 1e-6) 220^2, 3.3e-6 (2 / 0.03)^2
    np.testing.assert_allclose(export.urdf_armature(export.urdf(load_robot("paper"))),
                               [0.03483, 0.20812, 0.0146666666666667, 0.0], rtol=1e-13)
    # B k^2 = 1e-6 k^2
    damping = [float(_joint(root, n).find("dynamics").get("damping"))
               for n in ("theta1", "theta2", "d3")]
    np.testing.assert_allclose(damping, [0.0081, 0.0484, 0.00444444444444444], rtol=1e-13)
    lim = _joint(root, "theta1").find("limit")
    assert float(lim.get("lower")) == pytest.approx(-175 * math.pi / 180, abs=1e-15)
    assert float(_joint(root, "d3").find("limit").get("upper")) == 0.075
    # stall force of drive 1 at the joint: gr eta KT Vs / R = 90 * 0.9 * 0.047 * 24 / 3.5
    assert float(lim.get("effort")) == pytest.approx(90 * 0.9 * 0.047 * 24 / 3.5, rel=1e-14)


def test_urdf_joints_as_in_the_robot_file(robot):
    root = ET.fromstring(export.urdf(robot))
    data = robot.to_dict()
    types = {"theta1": "revolute", "theta2": "revolute", "d3": "prismatic", "theta4": "revolute"}
    axes = {"theta1": [0, 0, 1], "theta2": [0, 0, 1], "d3": [0, 0, -1], "theta4": [0, 0, -1]}
    for n, (lo, hi) in zip(export.JOINTS, zip(robot.limits.lower, robot.limits.upper)):
        j = _joint(root, n)
        assert j.get("type") == types[n]
        assert _floats(j.find("axis").get("xyz")) == axes[n]
        assert float(j.find("limit").get("lower")) == lo  # repr round-trips exactly
        assert float(j.find("limit").get("upper")) == hi
    g = data["geometry"]
    assert _floats(_joint(root, "theta1").find("origin").get("xyz")) == [0, 0, g.get("d1", 0)]
    assert _floats(_joint(root, "theta2").find("origin").get("xyz")) == [g["L1"], 0, 0]
    assert _floats(_joint(root, "d3").find("origin").get("xyz")) == [g["L2"], 0, 0]
    assert _floats(_joint(root, "motor2_stator_mount").find("origin").get("xyz")) == [g["L1"], 0, 0]
    assert _floats(_joint(root, "motor3_stator_mount").find("origin").get("xyz")) == [g["L2"], 0, 0]


def test_urdf_masses_sum_to_the_robot_file(robot):
    """Every body of docs/model.md's table is in the file (the stators too), and nothing else."""
    root = ET.fromstring(export.urdf(robot))
    masses = {link.get("name"): float(link.find("inertial/mass").get("value"))
              for link in root.iter("link") if link.find("inertial") is not None}
    d = robot.to_dict()
    lk, dr = d["links"], d["drives"]
    assert masses["main_arm"] == lk["main_arm"]["mass"]
    assert masses["fore_arm"] == lk["fore_arm"]["mass"]
    assert masses["motor2_stator"] == dr["2"]["stator_mass"]
    assert masses["motor3_stator"] == dr["3"]["stator_mass"]
    assert masses["quill"] + masses["tool"] == pytest.approx(lk["quill"]["mass"], rel=1e-15)
    assert masses["tool"] <= 1e-9
    total = (lk["main_arm"]["mass"] + lk["fore_arm"]["mass"] + lk["quill"]["mass"]
             + dr["1"].get("stator_mass", 0.0) + dr["2"]["stator_mass"] + dr["3"]["stator_mass"])
    assert sum(masses.values()) == pytest.approx(total, rel=1e-14)
    com = _floats(root.find("link[@name='main_arm']/inertial/origin").get("xyz"))
    assert com == [lk["main_arm"]["com"], 0, 0]
    izz = float(root.find("link[@name='fore_arm']/inertial/inertia").get("izz"))
    assert izz == lk["fore_arm"]["inertia"]


def test_urdf_armature_is_jr_k2(robot):
    d = robot.to_dict()["drives"]
    k = [d["1"]["gear_ratio"], d["2"]["gear_ratio"], 2.0 / d["3"]["worm_wheel_diameter"]]
    jr = [d[s]["Jm"] + d[s].get("Jg", 0.0) for s in ("1", "2", "3")]
    np.testing.assert_allclose(export.urdf_armature(export.urdf(robot))[:3],
                               [j * kk ** 2 for j, kk in zip(jr, k)], rtol=1e-14)


def test_urdf_kinematics_only_robot():
    root = ET.fromstring(export.urdf(load_robot("cobra600")))
    assert root.find("link[@name='tool']") is not None
    assert not list(root.iter("inertial")) and not list(root.iter("transmission"))


def test_pinocchio_tool_frame_by_hand():
    """theta1 = 90 deg, theta2 = 0, d3 = 0.03, theta4 = 30 deg: the tool is at (0, L1 + L2,
    d1 - d3 - d4) with x axis at phi = 120 deg and z down (eq. 5), written out here."""
    pin = pytest.importorskip("pinocchio")
    robot = load_robot("paper").with_values({"geometry.d1": 0.1, "geometry.d4": 0.02})
    model = pin.buildModelFromXML(export.urdf(robot))
    data = model.createData()
    q = np.array([math.pi / 2, 0.0, 0.03, math.pi / 6])
    pin.framesForwardKinematics(model, data, q)
    T = data.oMf[model.getFrameId("tool")].homogeneous
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    expected = np.array([[c, s, 0, 0.0], [s, -c, 0, 0.4], [0, 0, -1, 0.1 - 0.03 - 0.02],
                         [0, 0, 0, 1]])
    np.testing.assert_allclose(T, expected, atol=1e-15)


def test_pinocchio_fk_equals_robot_fk(robot):
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromXML(export.urdf(robot))
    data = model.createData()
    assert [model.names[i] for i in range(1, model.njoints)] == list(export.JOINTS)
    np.testing.assert_array_equal(model.lowerPositionLimit, robot.limits.lower)
    rng = np.random.default_rng(3)
    fid = model.getFrameId("tool")
    for q in rng.uniform(robot.limits.lower, robot.limits.upper, size=(50, 4)):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(data.oMf[fid].homogeneous, robot.fk(q), rtol=0, atol=1e-14)


# ------------------------------------------------------------------------------ MJCF


def test_mjcf_paper_by_hand():
    root = ET.fromstring(export.mjcf(load_robot("paper")))
    arm = [float(_joint(root, n).get("armature")) for n in ("theta1", "theta2", "d3")]
    np.testing.assert_allclose(arm, [0.03483, 0.20812, 0.0146666666666667], rtol=1e-13)
    damp = [float(_joint(root, n).get("damping")) for n in ("theta1", "theta2", "d3")]
    np.testing.assert_allclose(damp, [0.0081, 0.0484, 0.00444444444444444], rtol=1e-13)
    motors = root.findall("actuator/dcmotor")
    assert [m.get("joint") for m in motors] == ["theta1", "theta2", "d3"]
    assert [float(m.get("gear")) for m in motors] == pytest.approx([90, 220, 2 / 0.03], rel=1e-15)
    m1 = motors[0]
    assert float(m1.get("resistance")) == 3.5
    assert _floats(m1.get("motorconst")) == [0.047, 0.047]
    assert _floats(m1.get("inductance")) == [1.3e-3, 0.0]
    kp, ki, kd, slew, imax, vmax = _floats(m1.get("controller"))
    # torque-space gains: Kp K / (R k) = 600 * 0.047 / (3.5 * 90); (Kd + K k) K / (R k)
    assert kp == pytest.approx(600 * 0.047 / (3.5 * 90), rel=1e-14)
    assert kd == pytest.approx((10 + 0.047 * 90) * 0.047 / (3.5 * 90), rel=1e-14)
    assert (ki, slew, imax, vmax) == (0.0, 0.0, 0.0, 24.0)
    assert root.find(".//site[@name='tool']") is not None


def _mujoco(robot, **kw):
    mujoco = pytest.importorskip("mujoco")
    return mujoco, mujoco.MjModel.from_xml_string(export.mjcf(robot, **kw))


def test_mujoco_loads_with_armature_damping_masses(robot):
    mujoco, model = _mujoco(robot)
    d = robot.to_dict()["drives"]
    k = [d["1"]["gear_ratio"], d["2"]["gear_ratio"], 2.0 / d["3"]["worm_wheel_diameter"]]
    jr = [d[s]["Jm"] + d[s].get("Jg", 0.0) for s in ("1", "2", "3")]
    np.testing.assert_allclose(model.dof_armature[:3], [j * kk ** 2 for j, kk in zip(jr, k)],
                               rtol=1e-14)
    np.testing.assert_allclose(model.dof_damping[:3],
                               [d[s]["B"] * kk ** 2 for s, kk in zip(("1", "2", "3"), k)],
                               rtol=1e-14)
    lk = robot.to_dict()["links"]
    total = (lk["main_arm"]["mass"] + lk["fore_arm"]["mass"] + lk["quill"]["mass"]
             + d["1"].get("stator_mass", 0.0) + d["2"]["stator_mass"] + d["3"]["stator_mass"])
    assert model.body_mass.sum() == pytest.approx(total, rel=1e-14)
    np.testing.assert_array_equal(model.jnt_range, np.column_stack([robot.limits.lower,
                                                                    robot.limits.upper]))
    np.testing.assert_array_equal(model.jnt_type, [3, 3, 2, 3])  # hinge, hinge, slide, hinge
    np.testing.assert_array_equal(model.jnt_axis, [[0, 0, 1], [0, 0, 1], [0, 0, -1], [0, 0, -1]])
    assert model.nu == 9 and model.na == 3  # three dcmotors: (pos, vel, ff), one current each
    assert model.opt.gravity[2] == -robot.gravity


def test_mujoco_fk_equals_robot_fk(robot):
    mujoco, model = _mujoco(robot)
    data = mujoco.MjData(model)
    site = model.site("tool").id
    rng = np.random.default_rng(4)
    for q in rng.uniform(robot.limits.lower, robot.limits.upper, size=(50, 4)):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        T = np.eye(4)
        T[:3, :3] = data.site_xmat[site].reshape(3, 3)
        T[:3, 3] = data.site_xpos[site]
        np.testing.assert_allclose(T, robot.fk(q), rtol=0, atol=1e-14)


def test_mujoco_dcmotor_current_rate_by_hand():
    """MuJoCo's dcmotor with the exported gains and controls gives the paper's drive law:
    L di/dt = clip(Kp e + Kd e', +-Vs) - R i - Ke k q' (docs/model.md "Drives"), numbers here."""
    mujoco, model = _mujoco(load_robot("paper"))
    data = mujoco.MjData(model)
    q = np.array([0.4, 1.1, 0.02, 0.0])
    qd = np.array([0.3, -0.2, 0.01, 0.0])
    e = np.array([0.01, -0.005, 0.001])  # small: no clamp (V = 6.1, -6.15, 3.3 V)
    ed = np.array([0.1, 0.05, -0.02])
    i = np.array([0.2, -0.1, 0.5])
    data.qpos[:], data.qvel[:], data.act[:] = q, qd, i
    data.ctrl[:] = export.dcmotor_controls(load_robot("paper"), q[:3] + e, qd[:3] + ed)
    mujoco.mj_forward(model, data)
    V = np.array([600 * 0.01 + 10 * 0.1, 1200 * -0.005 + 30 * 0.05, 3000 * 0.001 + 60 * -0.02])
    k = np.array([90.0, 220.0, 2 / 0.03])
    didt = (V - 3.5 * i - 0.047 * k * qd[:3]) / 1.3e-3
    np.testing.assert_allclose(data.act_dot, didt, rtol=1e-12)
    # the clamp: a large error drives +Vs = 24 V
    data.ctrl[:] = export.dcmotor_controls(load_robot("paper"), q[:3] + 1.0, qd[:3])
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.act_dot, (24.0 - 3.5 * i - 0.047 * k * qd[:3]) / 1.3e-3,
                               rtol=1e-12)


def test_mujoco_other_actuator_kinds():
    mujoco, model = _mujoco(load_robot("paper"), actuators="motor")
    assert model.nu == 3 and model.na == 0
    np.testing.assert_array_equal(model.actuator_gear[:, 0], [1, 1, 1])
    _, model = _mujoco(load_robot("paper"), actuators="none")
    assert model.nu == 0


def test_mjcf_needs_dynamics_and_valid_options():
    with pytest.raises(MissingDataError, match=r"\[links\]"):
        export.mjcf(load_robot("cobra600"))
    with pytest.raises(InputError, match="actuators"):
        export.mjcf(load_robot("paper"), actuators="servo")
    with pytest.raises(InputError, match="timestep"):
        export.mjcf(load_robot("paper"), timestep=0.0)
    with pytest.raises(InputError, match="timestep"):
        export.mjcf(load_robot("paper"), timestep=float("nan"))


def test_mjcf_notes_what_dcmotor_cannot_represent(asym):
    text = export.mjcf(asym)
    assert "drive 2: efficiency 0.93 and KT = 0.044, Ke = 0.041" in text
    ET.fromstring(text)  # the comment is valid XML


def test_tool_mass_is_what_mujoco_needs_and_negligible():
    """The tool's mass and inertia (taken from the quill) clear MuJoCo's lower bound on moving
    bodies, and the tool adds nothing to the driven joints' inertia matrix beyond 1e-12."""
    mujoco = pytest.importorskip("mujoco")
    assert export.TOOL_MASS > mujoco.mjMINVAL and export.TOOL_INERTIA > mujoco.mjMINVAL
    robot = load_robot("paper")
    model = mujoco.MjModel.from_xml_string(export.mjcf(robot))
    data = mujoco.MjData(model)
    data.qpos[:] = [0.3, 1.2, 0.02, 0.0]
    mujoco.mj_forward(model, data)
    M = np.zeros((4, 4))
    try:  # MuJoCo >= 3.3: mj_fullM(m, d, dst); older: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, data, M)
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)
    np.testing.assert_allclose(M[:3, :3], robot.mass_matrix([0.3, 1.2, 0.02, 0.0],
                                                            rotor_coupling=False),
                               rtol=1e-12, atol=1e-15)
    assert M[3, 3] == pytest.approx(export.TOOL_INERTIA, rel=1e-9)  # theta4: the tool alone


# ------------------------------------------------------------------------------ CLI


def test_cli_export_stdout(capsys):
    assert cli.main(["export", "urdf"]) == 0
    out = capsys.readouterr().out
    assert ET.fromstring(out.split("?>", 1)[1]).get("name") == "paper"


def test_cli_export_writes_atomically(tmp_path, capsys):
    out = tmp_path / "sub" / "paper.xml"
    assert cli.main(["export", "mjcf", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert out.read_text() == export.mjcf(load_robot("paper"))
    assert sorted(p.name for p in out.parent.iterdir()) == ["paper.xml"]  # no temp file left


def test_cli_export_bad_robot_leaves_file_alone(tmp_path, capsys):
    out = tmp_path / "robot.urdf"
    out.write_text("old")
    bad = tmp_path / "bad.toml"
    bad.write_text(ASYM_TOML.replace("L1 = 0.31", "L1 = -0.31"))
    assert cli.main(["export", "urdf", "--robot", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "L1" in err and "Traceback" not in err
    assert out.read_text() == "old"
    assert cli.main(["export", "urdf", "--robot", str(tmp_path / "none.toml")]) == 2
    assert cli.main(["export", "mjcf", "--robot", "cobra600"]) == 2
    assert "[links]" in capsys.readouterr().err


def test_cli_export_argument_errors(tmp_path, capsys):
    assert cli.main(["export", "urdf", "--actuators", "motor"]) == 2
    assert "mjcf only" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli.main(["export", "sdf"])
    assert exc.value.code == 2
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["export", "urdf", "--out", str(blocker / "a.urdf")]) == 2


def test_cli_export_help_lists_formats(capsys):
    with pytest.raises(SystemExit):
        cli.main(["export", "--help"])
    assert "urdf" in capsys.readouterr().out


def test_asym_toml_is_the_test_robot():
    """The asymmetric robot of these tests differs from the paper's in every section."""
    import tomllib

    from scarasim.model.robot import robot_from_dict

    asym = robot_from_dict(tomllib.loads(ASYM_TOML))
    paper = load_robot("paper")
    assert asym.geometry != paper.geometry and asym.links != paper.links
    assert all(a != p for a, p in zip(asym.drives, paper.drives))
    assert asym.controller.kp != paper.controller.kp
