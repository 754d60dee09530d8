"""The parts of a real plant (docs/model.md section 12) in the URDF: payload, drive 4, rotors.

A robot with ``[drives.4]`` or ``[payload]`` exports its bodies as ``rigid4`` has them: the
quill (m3, J3), the tool and the payload turn with phi = theta1 + theta2 + theta4, so the
``tool`` link (after theta4) carries the quill's mass and inertia and the prismatic ``quill``
link none; a ``payload`` link is fixed on the tool at the payload's centre of mass with its mass
and inertia; motor 4's stator rides at the fore-arm end (``motor4_stator``).  The payload's
offset (dx, dy) is in the frame that turns with phi, z up (rigid4's angle alpha =
atan2(dy, dx)); the URDF's tool frame has z down (Rx(pi)), so the payload sits at
(dx, -dy, dz - d4) in it (dz below the flange, the tool point d4 below it).

Drives: theta4 gets drive 4's ``<transmission>`` (or its ros2_control joint) and, as the other
joints, its effort and speed limits and the motor friction as ``<dynamics damping>``, all
through the transmission G (``rigid4.transmission``: with a ball-screw spline drive 3 turns the
screw nut by G33 d3' + G34 theta4').  URDF has no armature: each rotor's reflected inertia
Jr G_jj^2 is the ``rotorInertia`` of its transmission (:func:`export.urdf_armature` reads it
back); what a diagonal cannot carry, the spline's coupling G^T diag(Jr) G off the diagonal,
is said in a comment and written in the side file (:func:`side_file_lines`).
"""

from __future__ import annotations

import numpy as np

from ..model import rigid4


def is_plant(robot) -> bool:
    """Whether the robot's bodies are rigid4's (a driven theta4 or a payload)."""
    opts = robot.plant
    return (robot.links is not None and robot.drives is not None and opts is not None
            and (opts.drive4 is not None or opts.payload is not None))


def driven_joints(robot) -> int:
    """3, or 4 with [drives.4]."""
    return 4 if robot.plant is not None and robot.plant.drive4 is not None else 3


def joint_damping(robot) -> list[float]:
    """Per driven joint: the motor's viscous friction seen at its joint, B G_jj^2."""
    G = rigid4.transmission(robot)
    drives = rigid4.all_drives(robot)[:driven_joints(robot)]
    return [d.B * G[j, j] ** 2 for j, d in enumerate(drives)]


def joint_side_values(robot, j: int) -> dict:
    """Drive j's side-file numbers at its own joint through G_jj: k, armature, damping,
    force per amp."""
    k = float(rigid4.transmission(robot)[j, j])
    d = rigid4.all_drives(robot)[j]
    return dict(k=k, armature=d.Jr * k * k, damping=d.B * k * k,
                force_per_amp=k * d.efficiency * d.KT)


def plant_bodies(robot, bodies: dict) -> dict:
    """export._bodies' table changed for rigid4's bodies (see the module doc)."""
    lk, opts, g = robot.links, robot.plant, robot.geometry
    out = dict(bodies)
    out["quill"] = None  # no inertial: nothing on it stays off phi
    out["tool"] = dict(mass=lk.quill.mass, com=(0.0, 0.0, 0.0),
                       inertia=(lk.quill.inertia,) * 3)
    if opts.drive4 is not None:
        out["motor4_stator"] = dict(mass=opts.drive4.stator_mass, com=(0.0, 0.0, 0.0),
                                    inertia=(0.0,) * 3)
    pay = opts.payload
    if pay is not None:
        out["payload"] = dict(mass=pay.mass, com=(0.0, 0.0, 0.0), inertia=(pay.inertia,) * 3,
                              at=(pay.offset[0], -pay.offset[1], pay.dz - g.d4))
    return out


def fixed_links(robot, bodies) -> list[tuple[str, str, tuple[float, float, float]]]:
    """(link, parent, origin) of the fixed links a real plant adds: stator 4, the payload."""
    out = []
    if "motor4_stator" in bodies:
        out.append(("motor4_stator", "fore_arm", (robot.geometry.L2, 0.0, 0.0)))
    if "payload" in bodies:
        out.append(("payload", "tool", bodies["payload"]["at"]))
    return out


def transmission_rows(robot) -> list[tuple[float, float, str]]:
    """Per driven joint: (G_jj, Jr, what G_jj is) for its ``<transmission>``."""
    G = rigid4.transmission(robot)
    drives = rigid4.all_drives(robot)[:driven_joints(robot)]
    spline = robot.plant is not None and robot.plant.spline is not None
    units = ["(gear ratio)", "(gear ratio)",
             "rad/m (screw nut through the spline: n3 2 pi / lead)" if spline
             else "rad/m (worm wheel, 2/D)", "(gear ratio)"]
    return [(G[j, j], d.Jr, units[j]) for j, d in enumerate(drives)]


def coupling_note(robot) -> str | None:
    """The comment on what the transmissions' diagonal misses (None: nothing)."""
    if robot.plant is None or robot.plant.spline is None:
        return None
    G = rigid4.transmission(robot)
    return (f"ball-screw spline: motor 3 turns the screw nut by {float(G[2, 2])!r} d3' + "
            f"{float(G[2, 3])!r} "
            "theta4' (rad/m, rad/rad), so rotor 3 adds Jr3 G33 G34 between d3 and theta4 and "
            "Jr3 G34^2 to theta4; URDF carries only the diagonal Jr G_jj^2 (rotorInertia k^2): "
            "the full G^T diag(Jr) G is the side file's rotor_inertia_matrix")


def rotor_inertia_matrix(robot) -> np.ndarray:
    """G^T diag(Jr) G (4, 4): the rotors' inertia at the joints, rotor coupling off."""
    return rigid4.rotor_mass(robot, rotor_coupling=False, rigid=True)[:4, :4]


def side_file_lines(robot, fmt) -> list[str]:
    """The side file's ``plant:`` section (``fmt``: a number's YAML text)."""
    if not is_plant(robot) and (robot.plant is None or robot.plant.spline is None):
        return []
    opts = robot.plant
    rows = lambda M: [f"    - [{', '.join(fmt(x) for x in row)}]" for row in M]  # noqa: E731
    lines = ["plant:",
             "  # joints theta1, theta2, d3, theta4; motor speeds = transmission @ joint speeds",
             "  transmission:", *rows(rigid4.transmission(robot)),
             "  # the rotors' inertia at the joints (kg m^2, kg), rotor coupling off: the "
             "armature URDF has no element for",
             "  rotor_inertia_matrix:", *rows(rotor_inertia_matrix(robot))]
    if opts.payload is not None:
        p = opts.payload
        lines += ["  payload:", f"    mass: {fmt(p.mass)}",
                  f"    offset: [{fmt(p.offset[0])}, {fmt(p.offset[1])}]",
                  f"    dz: {fmt(p.dz)}", f"    inertia: {fmt(p.inertia)}"]
    if opts.spline is not None:
        lines += ["  spline:", f"    lead: {fmt(opts.spline.lead)}",
                  f"    compensate: {'true' if opts.spline.compensate else 'false'}"]
    return lines
