"""ROS 2 description files: the URDF with a ``<ros2_control>`` block, a YAML side file with
what URDF cannot carry, and the URDF rules the ROS tools enforce.

:func:`urdf_ros2` is :func:`export.urdf` (links, inertias, visual and collision shapes) with the
ROS 1 ``<transmission>``/``hardwareInterface`` elements replaced by one ``<ros2_control
type="system">`` block: a placeholder hardware plugin (``mock_components/GenericSystem``, which
echoes commands as states; put your driver's plugin there), and per drive a ``<joint>`` with one
command interface (position, velocity or effort, its ``min``/``max`` from the joint's limits)
and the state interfaces position and velocity.  theta4 is left out unless the robot file
has ``[drives.4]``; then it is a fourth joint (a real plant: engines/export_plant.py).

:func:`side_file` is YAML with the rotor parameters, gear ratios, motor constants and gains
(the numbers of docs/model.md's drive equations that URDF has no element for); for a real
plant also drive 4, the transmission G, the rotors' inertia matrix G^T diag(Jr) G (the armature
URDF cannot carry), the payload and the spline.
:func:`urdf_problems` checks a URDF's structure: unique link and joint names, one root, a tree,
limits on non-continuous moving joints, ros2_control joints that exist.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.sax.saxutils import quoteattr

from ..common.errors import InputError, MissingDataError
from . import export, export_plant

COMMAND_INTERFACES = ("position", "velocity", "effort")
HARDWARE_PLACEHOLDER = "mock_components/GenericSystem"


def _command_range(robot, j: int, command: str) -> tuple[float, float]:
    from ..model.drives import drive_limits, joint_drive_limits

    if command == "position":
        return tuple(export._limits(robot)[j])
    lim = (joint_drive_limits(robot) if export_plant.is_plant(robot)
           else drive_limits(robot))[j]
    if command == "velocity":
        vel = robot.limits.velocity
        v = vel[j] if vel is not None else lim.no_load_speed
        return (-v, v)
    return (-lim.stall_force, lim.stall_force)


def ros2_control_lines(robot, command: str = "effort") -> list[str]:
    """The ``<ros2_control>`` block (indented for inside ``<robot>``)."""
    if command not in COMMAND_INTERFACES:
        raise InputError(f"command interface '{command}'; allowed: "
                         f"{', '.join(COMMAND_INTERFACES)}")
    lines = [
        f'  <ros2_control name={quoteattr(robot.name)} type="system">',
        "    " + export._comment("placeholder plugin (commands echoed as states): put the "
                                 "plugin of your drives' hardware interface here"),
        f"    <hardware><plugin>{HARDWARE_PLACEHOLDER}</plugin></hardware>",
    ]
    for j in range(export_plant.driven_joints(robot)):
        lo, hi = _command_range(robot, j, command)
        lines += [
            f'    <joint name="{export.JOINTS[j]}">',
            f'      <command_interface name="{command}">',
            f'        <param name="min">{export._f(lo)}</param>',
            f'        <param name="max">{export._f(hi)}</param>',
            "      </command_interface>",
            '      <state_interface name="position"/>',
            '      <state_interface name="velocity"/>',
            "    </joint>",
        ]
    lines.append("  </ros2_control>")
    return lines


def urdf_ros2(robot, command: str = "effort") -> str:
    """URDF text with a ``<ros2_control>`` block in place of the ``<transmission>`` elements."""
    _require_drives(robot)
    block = ros2_control_lines(robot, command)
    text = export.urdf(robot, transmissions=False)
    head, tail = text.rsplit("</robot>", 1)
    return head + "\n".join(block) + "\n</robot>" + tail


def _require_drives(robot) -> None:
    if robot.links is None or robot.drives is None:
        raise MissingDataError(
            f"robot '{robot.name}' ({robot.source}) has no [links]/[drives]: ros2_control and "
            "the side file describe the drives; export a plain URDF for kinematics only")


def _yaml_value(x) -> str:
    if isinstance(x, str):
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return export._f(x)


def side_file(robot) -> str:
    """YAML with each drive's rotor, transmission and motor constants, its joint-side
    armature and damping, and the controller gains."""
    from ..common.version import __version__
    from ..model.drives import drive_constants, drive_limits, joint_drive_limits
    from ..model.dynamics import rotor_armature

    _require_drives(robot)
    lines = [f"# drives of robot '{robot.name}' ({robot.source}), written by scarasim "
             f"{__version__}: what URDF cannot carry.  SI units; per joint (theta1, theta2: "
             "rad; d3: m).",
             "# k = motor speed / joint speed (gear ratio; 2 / D rad/m for the worm wheel); "
             "armature = (Jm + Jg) k^2; damping = B k^2 (docs/model.md).",
             f"robot: {_yaml_value(robot.name)}", "drives:"]
    ctl = robot.controller
    plant = export_plant.is_plant(robot)
    limits = joint_drive_limits(robot) if plant else drive_limits(robot)
    drives = list(robot.drives) + ([robot.plant.drive4] if len(limits) == 4 else [])
    for j, (d, lim) in enumerate(zip(drives, limits)):
        c = drive_constants(d)
        values = {"k": d.k, "gear_ratio": d.gear_ratio, "worm_wheel_diameter":
                  d.worm_wheel_diameter, "Jm": d.Jm, "Jg": d.Jg, "Jr": d.Jr, "B": d.B,
                  "armature": rotor_armature(d), "damping": c.damping, "R": d.R, "L": d.L,
                  "KT": d.KT, "Ke": d.Ke, "efficiency": d.efficiency, "Vs": d.Vs,
                  "force_per_amp": c.force_per_amp, "stall_force": lim.stall_force,
                  "no_load_speed": lim.no_load_speed, "stator_mass": d.stator_mass}
        if plant:  # at the joint through G (with a spline, G33 is not the gear ratio)
            values.update(export_plant.joint_side_values(robot, j))
        if ctl is not None:
            gains = (ctl.kp[j], ctl.kd[j], ctl.ki[j]) if j < 3 else _gains4(robot)
            values.update(zip(("kp", "kd", "ki"), gains))
        lines.append(f"  {export.JOINTS[j]}:")
        lines += [f"    {k}: {_yaml_value(v)}" for k, v in values.items() if v is not None]
    lines += export_plant.side_file_lines(robot, _yaml_value)
    return "\n".join(lines) + "\n"


def _gains4(robot) -> tuple:
    g = robot.plant.gains4
    return (None, None, None) if g is None else (g.kp, g.kd, g.ki)


def urdf_problems(text: str) -> list[str]:
    """What breaks the URDF rules tools enforce (empty when none): unique link and joint
    names, one root link, a tree (each link the child of at most one joint, parents and
    children that exist), limits on revolute and prismatic joints, and ros2_control joints
    that are URDF joints."""
    root = ET.fromstring(text.split("?>", 1)[1] if text.lstrip().startswith("<?xml") else text)
    links = [e.get("name") for e in root.findall("link")]
    joints = root.findall("joint")
    names = [j.get("name") for j in joints]
    problems = [f"duplicate link name '{n}'" for n in sorted(set(links)) if links.count(n) > 1]
    problems += [f"duplicate joint name '{n}'" for n in sorted(set(names)) if names.count(n) > 1]
    children: dict[str, int] = {}
    for j in joints:
        parent, child = j.find("parent").get("link"), j.find("child").get("link")
        for role, link in (("parent", parent), ("child", child)):
            if link not in links:
                problems.append(f"joint '{j.get('name')}': {role} link '{link}' does not exist")
        children[child] = children.get(child, 0) + 1
        if j.get("type") in ("revolute", "prismatic"):
            lim = j.find("limit")
            if lim is None or lim.get("lower") is None or lim.get("upper") is None:
                problems.append(f"joint '{j.get('name')}' ({j.get('type')}) has no "
                                "lower/upper limit")
    problems += [f"link '{n}' is the child of {k} joints" for n, k in children.items() if k > 1]
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        problems.append(f"{len(roots)} root links ({', '.join(roots)}); a URDF has one")
    else:
        problems += [f"link '{n}' is not reachable from the root '{roots[0]}'"
                     for n in links if n not in _reachable(roots[0], joints)]
    for rc in root.findall("ros2_control"):
        problems += [f"ros2_control joint '{j.get('name')}' is not a URDF joint"
                     for j in rc.findall("joint") if j.get("name") not in names]
    return problems


def _reachable(root: str, joints) -> set[str]:
    below: dict[str, list[str]] = {}
    for j in joints:
        below.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
    seen, todo = {root}, [root]
    while todo:
        for child in below.get(todo.pop(), []):
            if child not in seen:
                seen.add(child)
                todo.append(child)
    return seen
