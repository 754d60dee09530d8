"""URDF and MJCF descriptions of a robot, for Pinocchio, MuJoCo, ROS tools and viewers.

Both files describe the bodies of docs/model.md "Rigid-body dynamics", in the same frames:

=============== ======================================= =========================================
body            joint (parent, origin, axis)             inertial
=============== ======================================= =========================================
motor1_stator   fixed on the base                        drives.1.stator_mass (does not move)
main_arm        theta1: base, (0, 0, d1), +z             m1 at (r1, 0, 0), Izz = J1
motor2_stator   fixed on main_arm at (L1, 0, 0)          point mass mm2 (the elbow)
fore_arm        theta2: main_arm, (L1, 0, 0), +z         m2 at (r2, 0, 0), Izz = J2
motor3_stator   fixed on fore_arm at (L2, 0, 0)          point mass mm3 (does not move with d3)
quill           d3: fore_arm, (L2, 0, 0), -z (grows      m3 - TOOL_MASS on the axis, Izz = J3 -
                downward)                                TOOL_INERTIA
tool            theta4: quill, (0, 0, -d4) turned by     TOOL_MASS, TOOL_INERTIA (see below)
                Rx(pi), axis -z of the tool frame
=============== ======================================= =========================================

The ``tool`` frame is eq. 5's tool frame: rotation Rz(theta1 + theta2 + theta4) Rx(pi) (tool z
down), origin (L1 c1 + L2 c12, L1 s1 + L2 s12, d1 - d3 - d4); the MJCF also has a site ``tool``
there.  All joint axes are vertical, so the horizontal-axis inertias (Ixx, Iyy) never enter the
dynamics; they are written as a slender rod along the link (Ixx = Izz / 10, Iyy = Izz) so that
the inertia tensors are physical.

theta4 carries no dynamics in scarasim, but MuJoCo rejects a moving body whose mass or inertia
is below 1e-15.  The tool therefore gets TOOL_MASS and TOOL_INERTIA, *taken from the quill* so
that the sums are the robot file's: the tool's centre of mass is on the quill axis, so the mass
moves exactly as the quill's, and with theta4 at rest the inertia turns with theta1 + theta2 as
J3 does.  The three driven joints then see the robot file's dynamics exactly; a free theta4
(Pinocchio ABA, MuJoCo forward dynamics) changes them by at most TOOL_INERTIA / M22, about 1e-13
relative.  Inertias below INERTIA_FLOOR (a robot file may give J = 0) are raised to it for the
same reason.

Drives (rotor_coupling=False, the engines' model of a rotor): the rotor inertia reflected through
the transmission, Jr k^2 (Jr = Jm + Jg, k = gr or 2/D), is the joint's ``armature``; the motor's
viscous friction, B k^2, is the joint's ``damping``.  URDF has no armature: it is written in a
``<transmission>`` per drive (``mechanicalReduction`` = k, and a ``rotorInertia`` element, kg m^2
on the motor side), from which :func:`urdf_armature` reads it back.  The MJCF has one MuJoCo
``dcmotor`` actuator per drive (MuJoCo >= 3.12) whose on-board controller reproduces scarasim's
PD law exactly (see :func:`dcmotor_controls`), or plain ``motor`` actuators (force = ctrl at the
joint) for older MuJoCo.

A real plant (``[drives.4]`` or ``[payload]``) changes the URDF's bodies and adds drive 4:
engines/export_plant.py.  Numbers are written with ``repr`` (shortest round-trip), so a file
reads back to the same floats.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from ..common.errors import InputError, MissingDataError
from ..model.drives import drive_constants, drive_limits, joint_drive_limits
from ..model.dynamics import rotor_armature
from ..model import rigid4
from . import export_plant

#: Mass (kg) and inertia (kg m^2) given to the tool body and taken from the quill (see above).
TOOL_MASS = 1e-9
TOOL_INERTIA = 1e-14
#: Smallest inertia written for a moving body, kg m^2 (MuJoCo's mjMINVAL is 1e-15).
INERTIA_FLOOR = 1e-13
#: MuJoCo version whose dcmotor has the input signatures and torque-space gains used here.
DCMOTOR_MIN_MUJOCO = (3, 12)

JOINTS = ("theta1", "theta2", "d3", "theta4")
ACTUATOR_KINDS = ("dcmotor", "motor", "none")


def _f(x: float) -> str:
    """A float as the shortest string that reads back to the same float."""
    x = float(x)
    if not math.isfinite(x):
        raise InputError(f"cannot export a non-finite value {x!r}")
    return repr(x + 0.0)  # + 0.0 turns -0.0 into 0.0


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _comment(text: str) -> str:
    """An XML comment; '--' is not allowed inside one."""
    return "<!-- " + text.replace("--", "- -") + " -->"


def _bodies(robot) -> dict:
    """Masses, centres of mass and inertias of the exported bodies (SI)."""
    robot.require_dynamics()
    lk, drv = robot.links, robot.drives
    m3 = lk.quill.mass
    tool_mass = min(TOOL_MASS, 0.5 * m3)
    J3 = lk.quill.inertia
    tool_inertia = TOOL_INERTIA
    quill_inertia = max(J3 - tool_inertia, INERTIA_FLOOR)

    def rod(J):
        J = max(J, INERTIA_FLOOR)
        return (max(J / 10.0, INERTIA_FLOOR), J, J)

    return {
        "motor1_stator": dict(mass=drv[0].stator_mass, com=(0.0, 0.0, 0.0), inertia=(0.0,) * 3),
        "main_arm": dict(mass=lk.main_arm.mass, com=(lk.main_arm.com, 0.0, 0.0),
                         inertia=rod(lk.main_arm.inertia)),
        "motor2_stator": dict(mass=drv[1].stator_mass, com=(0.0, 0.0, 0.0), inertia=(0.0,) * 3),
        "fore_arm": dict(mass=lk.fore_arm.mass, com=(lk.fore_arm.com, 0.0, 0.0),
                         inertia=rod(lk.fore_arm.inertia)),
        "motor3_stator": dict(mass=drv[2].stator_mass, com=(0.0, 0.0, 0.0), inertia=(0.0,) * 3),
        "quill": dict(mass=m3 - tool_mass, com=(0.0, 0.0, 0.0), inertia=(quill_inertia,) * 3),
        "tool": dict(mass=tool_mass, com=(0.0, 0.0, 0.0), inertia=(tool_inertia,) * 3),
    }


def _drive_numbers(robot) -> list[dict]:
    """Per drive: k, armature Jr k^2, damping B k^2, and the motor constants."""
    return [dict(k=d.k, Jr=d.Jr, armature=rotor_armature(d),
                 damping=drive_constants(d).damping, drive=d) for d in robot.drives]


def _limits(robot) -> list[tuple[float, float]]:
    lim = robot.limits
    return [lim.theta1, lim.theta2, lim.d3, lim.theta4]


def _header(robot, fmt: str) -> list[str]:
    from ..common.version import __version__

    lines = [
        _comment(f"{fmt} of robot '{robot.name}' ({robot.source}), written by scarasim "
                 f"{__version__}; SI units (m, kg, s, rad)."),
        _comment("Bodies and frames: scarasim's docs/model.md, section 5. Joint order theta1, "
                 "theta2, d3, theta4; d3 grows downward (prismatic along -z). The frame 'tool' is eq. 5's "
                 "tool frame: Rz(theta1 + theta2 + theta4) Rx(pi), tool z down."),
    ]
    if fmt == "URDF" and export_plant.is_plant(robot):
        lines.append(_comment(
            "Rotors as the engines model them (rotor_coupling=False): each drive's "
            "<transmission> has rotorInertia Jr and mechanicalReduction G_jj (armature Jr G_jj^2; "
            "URDF has no armature element: the side file has the rotors' full inertia matrix), "
            "motor friction as joint damping B G_jj^2."))
    elif robot.links is not None and robot.drives is not None:
        lines.append(_comment(
            "Rotors as the engines model them (scarasim rotor_coupling=False): armature Jr k^2 "
            "per driven joint, motor friction as joint damping B k^2. The tool's mass "
            f"{TOOL_MASS:g} kg and inertia {TOOL_INERTIA:g} kg m^2 are taken from the quill "
            "(theta4 has no dynamics; MuJoCo needs a mass)."))
    return lines


# --------------------------------------------------------------------------- URDF


def urdf(robot, *, transmissions: bool = True) -> str:
    """The robot as URDF text (links with inertias and, for RViz, visual and collision shapes
    (:func:`link_shapes`), joints with axes and limits, a ``tool`` link).

    A robot without ``[links]``/``[drives]`` gives a kinematic URDF (no inertials, no
    transmissions).  ``transmissions=False`` leaves out the ROS 1 ``<transmission>`` elements
    (export_ros2.py puts a ``<ros2_control>`` block in their place).

    >>> from scarasim import load_robot
    >>> text = urdf(load_robot("paper"))
    >>> '<link name="tool">' in text and 'type="prismatic"' in text
    True
    """
    g = robot.geometry
    dyn = robot.links is not None and robot.drives is not None
    plant = export_plant.is_plant(robot)  # rigid4's bodies, drive 4 (engines/export_plant.py)
    bodies = _bodies(robot) if dyn else None
    drives = _drive_numbers(robot) if dyn else None
    if plant:
        bodies = export_plant.plant_bodies(robot, bodies)
        n_driven = export_plant.driven_joints(robot)
        limits, damping = joint_drive_limits(robot), export_plant.joint_damping(robot)
    elif dyn:
        n_driven, limits, damping = 3, drive_limits(robot), [d["damping"] for d in drives]
    vel = robot.limits.velocity
    lines = ['<?xml version="1.0"?>']
    lines += _header(robot, "URDF")
    if not dyn:
        lines.append(_comment("kinematics only: the robot file has no [links]/[drives]"))
    if plant:
        lines.append(_comment("real plant (docs/model.md section 12): the quill, the tool and "
                              "the payload turn with theta1 + theta2 + theta4, so the tool link "
                              "carries the quill's mass and inertia; a payload link sits on it"))
    lines.append(f"<robot name={quoteattr(robot.name)}>")

    shapes = link_shapes(robot)

    def link(name):
        lines.append(f'  <link name="{name}">')
        lines.extend(_shape_lines(*shapes[name]))
        if not dyn or name == "base" or bodies[name] is None:  # no inertial: no mass
            lines.append("  </link>")
            return
        b = bodies[name]
        ixx, iyy, izz = b["inertia"]
        lines.extend([
            "    <inertial>",
            f'      <origin xyz="{_v(*b["com"])}" rpy="0 0 0"/>',
            f'      <mass value="{_f(b["mass"])}"/>',
            f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" '
            f'izz="{_f(izz)}"/>',
            "    </inertial>",
            "  </link>",
        ])

    def fixed(name, parent, xyz):
        lines.extend([
            f'  <joint name="{name}_mount" type="fixed">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{name}"/>',
            f'    <origin xyz="{_v(*xyz)}" rpy="0 0 0"/>',
            "  </joint>",
        ])

    def moving(j, kind, parent, child, xyz, rpy, axis):
        lo, hi = _limits(robot)[j]
        driven = dyn and j < n_driven
        if driven:
            lim = limits[j]
            effort = lim.stall_force
            velocity = vel[j] if vel is not None else lim.no_load_speed
        else:  # theta4 without [drives.4]: no drive in scarasim
            effort = 0.0
            velocity = vel[j] if vel is not None else 0.0
        lines.extend([
            f'  <joint name="{JOINTS[j]}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f'    <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>',
            f'    <axis xyz="{_v(*axis)}"/>',
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" '
            f'velocity="{_f(velocity)}"/>',
        ])
        if driven:
            lines.append(f'    <dynamics damping="{_f(damping[j])}" friction="0"/>')
        lines.append("  </joint>")

    lines.extend(_materials())
    link("base")
    if dyn:
        link("motor1_stator")
        fixed("motor1_stator", "base", (0.0, 0.0, 0.0))
    link("main_arm")
    moving(0, "revolute", "base", "main_arm", (0.0, 0.0, g.d1), (0.0, 0.0, 0.0), (0, 0, 1))
    if dyn:
        link("motor2_stator")
        fixed("motor2_stator", "main_arm", (g.L1, 0.0, 0.0))
    link("fore_arm")
    moving(1, "revolute", "main_arm", "fore_arm", (g.L1, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 1))
    if dyn:
        link("motor3_stator")
        fixed("motor3_stator", "fore_arm", (g.L2, 0.0, 0.0))
    link("quill")
    moving(2, "prismatic", "fore_arm", "quill", (g.L2, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, -1))
    link("tool")
    # Rx(pi) turns the tool z axis down (eq. 5); about the turned frame's -z (= base +z) theta4
    # adds to phi = theta1 + theta2 + theta4.
    moving(3, "revolute", "quill", "tool", (0.0, 0.0, -g.d4), (math.pi, 0.0, 0.0), (0, 0, -1))
    for name, parent, xyz in export_plant.fixed_links(robot, bodies) if plant else ():
        link(name)
        fixed(name, parent, xyz)
    if plant and export_plant.coupling_note(robot):
        lines.append("  " + _comment(export_plant.coupling_note(robot)))
    if dyn and transmissions:
        rows = (export_plant.transmission_rows(robot) if plant else
                [(d["k"], d["Jr"], "rad/m (worm wheel, 2/D)" if j == 2 else "(gear ratio)")
                 for j, d in enumerate(drives)])
        for j, (k, Jr, unit) in enumerate(rows):
            lines += [
                f'  <transmission name="drive{j + 1}">',
                "    <type>transmission_interface/SimpleTransmission</type>",
                f'    <joint name="{JOINTS[j]}">',
                "      <hardwareInterface>hardware_interface/EffortJointInterface"
                "</hardwareInterface>",
                "    </joint>",
                f'    <actuator name="motor{j + 1}">',
                f"      {_comment('motor speed / joint speed ' + unit)}",
                f"      <mechanicalReduction>{_f(k)}</mechanicalReduction>",
                f"      {_comment('Jm + Jg, kg m^2, motor side: armature = rotorInertia k^2')}",
                f"      <rotorInertia>{_f(Jr)}</rotorInertia>",
                "    </actuator>",
                "  </transmission>",
            ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


#: Visual materials of the URDF: (name, rgba).
MATERIALS = (("scarasim_arm", "0.85 0.55 0.15 1"), ("scarasim_motor", "0.25 0.25 0.28 1"),
             ("scarasim_steel", "0.75 0.75 0.78 1"))


def link_shapes(robot) -> dict[str, tuple[str, tuple[float, float, float], str]]:
    """(geometry element, origin xyz, material) of each link's visual and collision shape.

    A robot file gives lengths (L1, L2, d1, d4), not widths: the arms are boxes of width
    w = 0.12 max(L1, L2) spanning joint to joint (plus w / 2 beyond each), the pedestal a
    cylinder up to the shoulder (at least w tall), the motors cylinders standing on the arms,
    the quill a cylinder down to the tool point and the tool a short bit ending there.
    """
    g = robot.geometry
    w = 0.12 * max(g.L1, g.L2)
    t = w / 2.0  # arm thickness
    pedestal = max(g.d1, w)
    quill = g.d4 + w / 2.0

    def box(x, y, z):
        return f'<box size="{_v(x, y, z)}"/>'

    def cyl(r, length):
        return f'<cylinder radius="{_f(r)}" length="{_f(length)}"/>'

    motor = cyl(w / 3.0, w)
    on_arm = (0.0, 0.0, t / 2.0 + w / 2.0)
    return {
        "base": (cyl(w, pedestal), (0.0, 0.0, g.d1 - pedestal / 2.0), "scarasim_steel"),
        "motor1_stator": (motor, (0.0, 0.0, g.d1 - pedestal - w / 2.0), "scarasim_motor"),
        "main_arm": (box(g.L1 + w, w, t), (g.L1 / 2.0, 0.0, 0.0), "scarasim_arm"),
        "motor2_stator": (motor, on_arm, "scarasim_motor"),
        "fore_arm": (box(g.L2 + w, 0.8 * w, t), (g.L2 / 2.0, 0.0, 0.0), "scarasim_arm"),
        "motor3_stator": (motor, on_arm, "scarasim_motor"),
        "motor4_stator": (motor, (-0.7 * w, 0.0, on_arm[2]), "scarasim_motor"),  # beside 3
        "payload": (box(w / 2.0, w / 2.0, w / 2.0), (0.0, 0.0, 0.0), "scarasim_motor"),
        "quill": (cyl(w / 5.0, quill), (0.0, 0.0, w / 2.0 - quill / 2.0), "scarasim_steel"),
        # the tool frame's z points down: the bit reaches up from the tool point (-z)
        "tool": (cyl(w / 10.0, w / 2.0), (0.0, 0.0, -w / 4.0), "scarasim_steel"),
    }


def _materials() -> list[str]:
    return [f'  <material name="{n}"><color rgba="{rgba}"/></material>' for n, rgba in MATERIALS]


def _shape_lines(geometry: str, xyz, material: str) -> list[str]:
    origin = f'<origin xyz="{_v(*xyz)}" rpy="0 0 0"/>'
    return [f"    <visual>{origin}<geometry>{geometry}</geometry>"
            f'<material name="{material}"/></visual>',
            f"    <collision>{origin}<geometry>{geometry}</geometry></collision>"]


def urdf_armature(text: str) -> np.ndarray:
    """Armature Jr k^2 (4,) per joint read from a URDF written by :func:`urdf` (0 for theta4).

    Pinocchio's URDF parser knows no armature; verification reads it from the file's
    ``<transmission>`` elements so that it, too, comes from the exported text.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    out = np.zeros(4)
    for tr in root.findall("transmission"):
        joint = tr.find("joint").get("name")
        act = tr.find("actuator")
        k = float(act.findtext("mechanicalReduction"))
        Jr = float(act.findtext("rotorInertia"))
        out[JOINTS.index(joint)] = Jr * k * k
    return out


# --------------------------------------------------------------------------- MJCF


def dcmotor_gains(robot) -> list[tuple[float, float]]:
    """Torque-space (kp, kd) of MuJoCo's dcmotor controller that give scarasim's PD voltage.

    MuJoCo's dcmotor (>= 3.12) commands the motor torque
    ``tau = kp (u_pos - l) + kd (u_vel - l') + u_ff`` on the actuator length l = k q and drives
    ``v = (R/K) tau + K l'`` (back-EMF compensation), clamped at Vmax.  scarasim drives
    ``V = Kp (q_ref - q) + Kd (q_ref' - q')``.  They agree for ``kp = Kp K / (R k)``,
    ``kd = (Kd + K k) K / (R k)`` and the controls of :func:`dcmotor_controls`.
    """
    robot.require_controller()
    out = []
    for j, d in enumerate(robot.drives):
        K = math.sqrt(d.KT * d.Ke)  # MuJoCo's single motor constant
        kp, kd = robot.controller.kp[j], robot.controller.kd[j]
        out.append((kp * K / (d.R * d.k), (kd + K * d.k) * K / (d.R * d.k)))
    return out


def dcmotor_controls(robot, q_ref, qd_ref) -> np.ndarray:
    """ctrl (..., 9) of the exported dcmotor actuators for joint references q_ref, qd_ref (..., 3).

    Per drive, input = "pos vel ff": ``(k q_ref, k q_ref', -K^2 k q_ref' / R)``; the
    feed-forward cancels the controller's back-EMF compensation at the reference speed, so that
    the drive voltage is exactly scarasim's ``Kp e + Kd e'`` (before the clamp at Vs).
    """
    q_ref = np.asarray(q_ref, float)[..., :3]
    qd_ref = np.asarray(qd_ref, float)[..., :3]
    parts = []
    for j, d in enumerate(robot.drives):
        K = math.sqrt(d.KT * d.Ke)
        parts += [d.k * q_ref[..., j], d.k * qd_ref[..., j],
                  -K * K * d.k * qd_ref[..., j] / d.R]
    return np.stack(parts, axis=-1)


def mjcf(robot, *, actuators: str = "dcmotor", timestep: float = 1e-4) -> str:
    """The robot as MuJoCo MJCF text.

    Parameters
    ----------
    robot : Robot with [links] and [drives] ([controller] too for dcmotor gains)
    actuators : "dcmotor" (MuJoCo >= 3.12: R, L, K, gear, on-board PD and the +-Vs clamp),
        "motor" (force actuators, ctrl = generalized force at the joint, any MuJoCo) or "none"
    timestep : s, written in <option> (integrator RK4)

    >>> from scarasim import load_robot
    >>> text = mjcf(load_robot("paper"))
    >>> '<site name="tool"' in text and text.count("<dcmotor ") == 3
    True
    """
    if actuators not in ACTUATOR_KINDS:
        raise InputError(f"actuators = '{actuators}': allowed {', '.join(ACTUATOR_KINDS)}")
    if robot.links is None or robot.drives is None:
        raise MissingDataError(
            f"robot '{robot.name}' ({robot.source}) has no [links]/[drives]: MuJoCo needs masses; "
            "add them (see `scarasim robot show paper`) or export URDF for kinematics only")
    if not (math.isfinite(timestep) and timestep > 0):
        raise InputError(f"timestep must be a positive number of seconds; got {timestep}")
    g = robot.geometry
    bodies = _bodies(robot)
    drives = _drive_numbers(robot)
    limits = _limits(robot)

    def inertial(name, indent):
        b = bodies[name]
        return (f'{" " * indent}<inertial pos="{_v(*b["com"])}" mass="{_f(b["mass"])}" '
                f'diaginertia="{_v(*b["inertia"])}"/>')

    def joint(j, kind, axis, indent):
        lo, hi = limits[j]
        extra = ""
        if j < 3:
            extra = (f' armature="{_f(drives[j]["armature"])}" '
                     f'damping="{_f(drives[j]["damping"])}"')
        return (f'{" " * indent}<joint name="{JOINTS[j]}" type="{kind}" axis="{axis}" '
                f'limited="true" range="{_v(lo, hi)}"{extra}/>')

    vis = 'contype="0" conaffinity="0" group="1"'
    lines = []
    lines += _header(robot, "MJCF")
    lines += [
        f"<mujoco model={quoteattr('scarasim-' + robot.name)}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="false"/>',
        f'  <option gravity="0 0 {_f(-robot.gravity)}" integrator="RK4" timestep="{_f(timestep)}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <worldbody>",
        '    <body name="motor1_stator" pos="0 0 0">',
        inertial("motor1_stator", 6),
        "    </body>",
        f'    <body name="main_arm" pos="{_v(0.0, 0.0, g.d1)}">',
        joint(0, "hinge", "0 0 1", 6),
        inertial("main_arm", 6),
        f'      <geom type="capsule" fromto="0 0 0 {_f(g.L1)} 0 0" size="0.02" {vis}/>',
        f'      <body name="motor2_stator" pos="{_v(g.L1, 0.0, 0.0)}">',
        inertial("motor2_stator", 8),
        "      </body>",
        f'      <body name="fore_arm" pos="{_v(g.L1, 0.0, 0.0)}">',
        joint(1, "hinge", "0 0 1", 8),
        inertial("fore_arm", 8),
        f'        <geom type="capsule" fromto="0 0 0 {_f(g.L2)} 0 0" size="0.015" {vis}/>',
        f'        <body name="motor3_stator" pos="{_v(g.L2, 0.0, 0.0)}">',
        inertial("motor3_stator", 10),
        "        </body>",
        f'        <body name="quill" pos="{_v(g.L2, 0.0, 0.0)}">',
        joint(2, "slide", "0 0 -1", 10),  # d3 grows downward
        inertial("quill", 10),
        f'          <geom type="cylinder" fromto="0 0 0.05 0 0 {_f(-g.d4)}" size="0.01" {vis}/>',
        # quat (0 1 0 0) = Rx(pi): tool z down (eq. 5); theta4 about the tool's -z = base +z
        f'          <body name="tool" pos="{_v(0.0, 0.0, -g.d4)}" quat="0 1 0 0">',
        joint(3, "hinge", "0 0 -1", 12),
        inertial("tool", 12),
        '            <site name="tool" pos="0 0 0" size="0.005"/>',
        "          </body>",
        "        </body>",
        "      </body>",
        "    </body>",
        "  </worldbody>",
    ]
    if actuators != "none":
        lines.append("  <actuator>")
        if actuators == "dcmotor":
            lines += _dcmotor_lines(robot, drives)
        else:
            lines.append("    " + _comment("ctrl = generalized force at the joint (N m, N m, N); "
                                          "the motors' electrical part is not in this file"))
            for j in range(3):
                lines.append(f'    <motor name="drive{j + 1}" joint="{JOINTS[j]}" gear="1"/>')
        lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def _dcmotor_lines(robot, drives) -> list[str]:
    lines = ["    " + _comment(
        "MuJoCo dcmotor (>= 3.12) per drive: gear k, resistance R, inductance L, motorconst "
        "KT Ke; input 'pos vel ff' with ctrl = (k q_ref, k q_ref', -K^2 k q_ref' / R) and the "
        "gains below reproduce scarasim's V = clip(Kp e + Kd e', +-Vs) exactly. Rotor inertia "
        "and friction are on the joints (armature, damping).")]
    gains = dcmotor_gains(robot) if robot.controller is not None else None
    for j, dn in enumerate(drives):
        d = dn["drive"]
        if d.efficiency != 1.0 or d.KT != d.Ke:
            lines.append("    " + _comment(
                f"drive {j + 1}: efficiency {d.efficiency:g} and KT = {d.KT:g}, Ke = {d.Ke:g}: "
                "MuJoCo uses one motor constant K = sqrt(KT Ke) for torque and back-EMF and has "
                "no efficiency, so this actuator has eta = 1 and K = sqrt(KT Ke)"))
        common = (f'name="drive{j + 1}" joint="{JOINTS[j]}" gear="{_f(dn["k"])}" '
                  f'resistance="{_f(d.R)}" motorconst="{_v(d.KT, d.Ke)}" '
                  f'inductance="{_v(d.L, 0.0)}"')
        if gains is None:
            lines.append(f'    <dcmotor {common} ctrllimited="true" '
                         f'ctrlrange="{_v(-d.Vs, d.Vs)}"/>  ' + _comment("ctrl = voltage, V"))
        else:
            kp, kd = gains[j]
            lines.append(f'    <dcmotor {common} input="pos vel ff" '
                         f'controller="{_v(kp, 0.0, kd, 0.0, 0.0, d.Vs)}"/>')
    return lines


# ------------------------------------------------------------------ a real plant (issue #13)

#: kg, kg m^2: MuJoCo's floor for a massless body (changes M by ~1e-15 relative)
TINY = 1e-15


def _plant_inertial(mass: float, pos, izz: float) -> str:
    i = max(izz, TINY)  # about x, y too (MuJoCo's triangle rule); no effect on vertical axes
    return (f'<inertial pos="{_f(pos[0])} {_f(pos[1])} {_f(pos[2])}" '
            f'mass="{_f(max(mass, TINY))}" diaginertia="{_f(i)} {_f(i)} {_f(i)}"/>')


def plant_mjcf(robot, *, timestep: float = 1e-4) -> str:
    """MJCF of a real plant (docs/model.md 12.2, a robot with [drives.4]): the bodies with the
    payload, every rotor as armature Jr k^2 (the spline's screw rotor as the armature of a fixed
    tendon G33 d3 + G34 theta4), rotor coupling off as the engines model rotors, and one motor
    actuator per drive whose ctrl is the motor's shaft torque (N m: gear k_j, drive 3 through
    the tendon with a spline).  No limits, no tool frame flip: a model of the dynamics."""
    if robot.plant is None or robot.plant.drive4 is None:
        raise InputError(f"robot '{robot.name}': plant_mjcf needs [drives.4] (a real plant); "
                         "export the paper-like robot with mjcf()")
    lk, g, opts = robot.links, robot.geometry, robot.plant
    d2, d3 = robot.drives[1], robot.drives[2]
    d4, pay = opts.drive4, opts.payload
    G = rigid4.transmission(robot)
    jr = rigid4.rotor_inertias(robot)
    arm = [jr[0] * G[0, 0] ** 2, jr[1] * G[1, 1] ** 2,
           0.0 if opts.spline is not None else jr[2] * G[2, 2] ** 2, jr[3] * G[3, 3] ** 2]
    mp = pay.mass if pay is not None else 0.0
    dx, dy = pay.offset if pay is not None else (0.0, 0.0)
    tendon = ""
    if opts.spline is not None:
        tendon = (f'<tendon><fixed name="screw" armature="{_f(jr[2])}"><joint joint="d3" '
                  f'coef="{_f(G[2, 2])}"/><joint joint="theta4" coef="{_f(G[2, 3])}"/></fixed>'
                  '</tendon>')
    ends = d3.stator_mass + (d4.stator_mass if d4 is not None else 0.0)
    screw = ('joint="d3"' if opts.spline is None else 'tendon="screw"',
             G[2, 2] if opts.spline is None else 1.0)
    targets = [('joint="theta1"', G[0, 0]), ('joint="theta2"', G[1, 1]), screw,
               ('joint="theta4"', G[3, 3])]
    motors = "".join(f'<motor name="drive{j + 1}" {target} gear="{_f(gear)}"/>'
                     for j, (target, gear) in enumerate(targets))
    return f"""<mujoco model={quoteattr('scarasim-plant-' + robot.name)}>
<option gravity="0 0 {_f(-robot.gravity)}" integrator="RK4" timestep="{_f(timestep)}"/>
<worldbody><body name="main">
  <joint name="theta1" type="hinge" axis="0 0 1" armature="{_f(arm[0])}"/>
  {_plant_inertial(lk.main_arm.mass, (lk.main_arm.com, 0, 0), lk.main_arm.inertia)}
  <body name="stator2" pos="{_f(g.L1)} 0 0">
    {_plant_inertial(d2.stator_mass, (0, 0, 0), 0)}</body>
  <body name="fore" pos="{_f(g.L1)} 0 0">
    <joint name="theta2" type="hinge" axis="0 0 1" armature="{_f(arm[1])}"/>
    {_plant_inertial(lk.fore_arm.mass, (lk.fore_arm.com, 0, 0), lk.fore_arm.inertia)}
    <body name="stators" pos="{_f(g.L2)} 0 0">{_plant_inertial(ends, (0, 0, 0), 0)}</body>
    <body name="quill" pos="{_f(g.L2)} 0 0">
      <joint name="d3" type="slide" axis="0 0 -1" armature="{_f(arm[2])}"/>
      {_plant_inertial(0.0, (0, 0, 0), 0)}
      <body name="tool">
        <joint name="theta4" type="hinge" axis="0 0 1" armature="{_f(arm[3])}"/>
        {_plant_inertial(lk.quill.mass, (0, 0, 0), lk.quill.inertia)}
        <site name="tool" pos="0 0 {_f(-g.d4)}" size="0.005"/>
        <body name="payload" pos="{_f(dx)} {_f(dy)} 0">
          {_plant_inertial(mp, (0, 0, 0), pay.inertia if pay is not None else 0)}</body>
      </body></body></body></body></worldbody>{tendon}<actuator>{motors}</actuator></mujoco>
"""
