"""The robot file: its schema (every key, unit and range) and its validation into parameters.

A robot file has these sections (SI units; angles in rad, or in degrees under a ``_deg`` key):

``[geometry]``      L1, L2 (arm lengths), d1 (arm plane height), d4 (tool length)
``[limits]``        theta1, theta2, theta4 as [min, max] (or theta1_deg ...), d3 as [min, max] m;
                    optional velocity and acceleration: four maxima (rad/s, rad/s, m/s, rad/s
                    and rad/s^2, rad/s^2, m/s^2, rad/s^2) for trajectory planning
``[links.main_arm]`` mass, com (r1, from joint 1), inertia (J1 about its own vertical axis)
``[links.fore_arm]`` mass, com (r2, from the elbow), inertia (J2)
``[links.quill]``    mass (m3, quill + tool), inertia (J3)
``[drives.1..3]``   motor: Vs, R, L, Ke, KT, Jm, B; transmission: gear_ratio (joints 1, 2) or
                    worm_wheel_diameter (joint 3), efficiency, Jg; stator_mass (drives 2 and 3:
                    the motor body riding on the arm)
``[controller]``    type "pd" (default), "pid", "cascade" or "computed-torque"; kp, kd, ki: three
                    gains each; anti_windup "clamping" (default), "back-calculation" (gain kb,
                    1/s) or "none"; gravity_feedforward and force_feedforward (true/false);
                    the sampled controllers' keys (sample_rate, ...): model/controller_file.py
``gravity``         top-level, m/s^2 (default 9.81)
``[datasheet]``     optional figures the robot's datasheet quotes: standard_cycle_s (the
                    25/300/25 mm cycle), the payload_kg it is quoted at, and its source; printed
                    beside the simulated ones (:func:`datasheet`, ``scarasim cycle``)
``[drives.4]``, ``[spline]``, ``[payload]`` and the plant keys of every drive (stiffness,
                    damping, backlash, coulomb, stribeck, current_limit, ratings): the options of
                    a real plant, model/plant.py (docs/model.md section 12)

Only ``[geometry]`` and ``[limits]`` are required: such a robot serves kinematics; dynamics asks
for the missing sections by name.  Every key is checked and the first problem reported with the
file, the key, the value and what is allowed (:class:`scarasim.common.schema.Reader`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

from ..common.errors import RobotFileError
from ..common.schema import (Boolean, Number, Range, Reader, String, Table, Vector)
from .controller_file import SERVO_FIELDS, read_servo
from .parameters import (ANTI_WINDUP, CONTROLLER_TYPES, Controller, Drive, Geometry,
                         JointLimits, Link, Links)
from .plant import (DRIVE4_GAINS, DRIVE_EXTRAS, DRIVE_EXTRAS_OFF, PAYLOAD, SPLINE, Payload,
                    PlantOptions, Spline, check_options, split_drive_values)

DEG = math.pi / 180.0
DEFAULT_KB = (10.0, 10.0, 10.0)  # back-calculation gain, 1/s, when the file gives none

# Bounds: what cannot be physical is refused (a 1e-300 m arm, a 1e300 V supply: they also
# overflow the arithmetic); "usual" is what real SCARAs and their servo drives have, and a value
# outside it is accepted with a warning (`scarasim robot check` lists them).
_LENGTH = dict(maximum=100.0, usual=(0.01, 3.0))
GEOMETRY = Table({
    "L1": Number("m", "main arm length, joint 1 to joint 2", positive=True, minimum=1e-4,
                 **_LENGTH),
    "L2": Number("m", "fore arm length, joint 2 to the quill axis", positive=True,
                 minimum=1e-4, **_LENGTH),
    "d1": Number("m", "height of the arm plane above the base", default=0.0, minimum=-100.0,
                 maximum=100.0, usual=(-3.0, 3.0)),
    "d4": Number("m", "tool length below the quill end", default=0.0, minimum=0.0,
                 maximum=100.0, usual=(0.0, 1.0)),
}, "arm lengths and offsets (eq. 5)")

_ANGLE_LIMITS = {}
for _j, _turn in (("theta1", 1.0), ("theta2", 1.0), ("theta4", 4.0)):
    _ANGLE_LIMITS[_j] = Range("rad", f"{_j} range (or {_j}_deg)", default=None, limit=100.0,
                              usual=(-_turn * 2 * math.pi, _turn * 2 * math.pi))
    _ANGLE_LIMITS[f"{_j}_deg"] = Range("deg", f"{_j} range in degrees", default=None,
                                       scale=DEG, limit=100.0 / DEG,
                                       usual=(-_turn * 360.0, _turn * 360.0))
LIMITS = Table({
    "theta1": _ANGLE_LIMITS["theta1"], "theta1_deg": _ANGLE_LIMITS["theta1_deg"],
    "theta2": _ANGLE_LIMITS["theta2"], "theta2_deg": _ANGLE_LIMITS["theta2_deg"],
    "d3": Range("m", "quill stroke, d3 grows downward", limit=100.0, usual=(-1.0, 2.0)),
    "theta4": _ANGLE_LIMITS["theta4"], "theta4_deg": _ANGLE_LIMITS["theta4_deg"],
    "velocity": Vector(4, "rad/s, rad/s, m/s, rad/s", "largest joint speeds, for planning",
                       default=None, positive=True, per="one per joint", maximum=1e4,
                       usual=(1e-3, 100.0)),
    "acceleration": Vector(4, "rad/s^2, rad/s^2, m/s^2, rad/s^2",
                           "largest joint accelerations, for planning", default=None,
                           positive=True, per="one per joint", maximum=1e6,
                           usual=(1e-3, 1e4)),
}, "joint ranges; one of theta_i and theta_i_deg for each angle",
    exactly_one=(("theta1", "theta1_deg"), ("theta2", "theta2_deg"), ("theta4", "theta4_deg")))


def _arm(doc: str, com: bool = True) -> Table:
    fields = {"mass": Number("kg", "mass", positive=True, minimum=1e-6, maximum=1e4,
                             usual=(0.005, 200.0))}
    if com:
        fields["com"] = Number("m", "centre of mass from the link's joint", minimum=0.0,
                               maximum=100.0, usual=(0.0, 3.0))
    fields["inertia"] = Number("kg m^2", "inertia about its own vertical axis", minimum=0.0,
                               maximum=1e4, usual=(0.0, 50.0))
    return Table(fields, doc)


LINKS = Table({
    "main_arm": _arm("link 1, turned by theta1"),
    "fore_arm": _arm("link 2, turned by theta2"),
    "quill": _arm("the quill with the tool (sits on the fore-arm end)", com=False),
}, "inertial data of the bodies", required=False)

# unit, description, hard [min, max], usual range
_MOTOR = dict(
    Vs=("V", "supply voltage", (1e-3, 1e4), (3.0, 1000.0)),
    R=("ohm", "armature resistance", (1e-6, 1e6), (0.01, 1000.0)),
    L=("H", "armature inductance", (1e-9, 10.0), (1e-6, 1.0)),
    Ke=("V s/rad", "back-EMF constant", (1e-6, 1e3), (1e-3, 10.0)),
    KT=("N m/A", "torque constant", (1e-6, 1e3), (1e-3, 10.0)),
    Jm=("kg m^2", "rotor inertia", (1e-12, 10.0), (1e-8, 1e-2)),
    B=("N m s/rad", "viscous friction at the motor shaft", (0.0, 1e3), (0.0, 1.0)),
)
DRIVE = Table({
    **{k: Number(u, doc, positive=k != "B", minimum=lo, maximum=hi, usual=usual)
       for k, (u, doc, (lo, hi), usual) in _MOTOR.items()},
    "gear_ratio": Number("", "motor turns per joint turn (joints 1, 2, 4; with [spline]: "
                             "motor turns per nut turn on 3 and 4)", default=None,
                         positive=True, minimum=1e-3, maximum=1e5, usual=(1.0, 1000.0)),
    "worm_wheel_diameter": Number("m", "worm wheel diameter (the quill, joint 3)",
                                  default=None, positive=True, minimum=1e-4, maximum=10.0,
                                  usual=(0.002, 0.5)),
    "efficiency": Number("", "transmission efficiency on the motor torque", positive=True,
                         maximum=1.0, usual=(0.3, 1.0)),
    "Jg": Number("kg m^2", "gearbox inertia at the motor side", default=0.0, minimum=0.0,
                 maximum=10.0, usual=(0.0, 1e-2)),
    "stator_mass": Number("kg", "motor body riding on the arm (drives 2, 3; drive 1's sits on "
                                "the base and has no effect)", default=0.0, minimum=0.0,
                          maximum=1e3, usual=(0.0, 50.0)),
    **DRIVE_EXTRAS,
}, "DC motor and transmission", exactly_one=(("gear_ratio", "worm_wheel_diameter"),))
DRIVE4 = Table({**DRIVE.fields, **DRIVE4_GAINS}, "drive of theta4 (optional: without it theta4 "
               "is kinematic) and its gains", exactly_one=DRIVE.exactly_one, required=False)
DRIVES = Table({**{str(j): DRIVE for j in (1, 2, 3)}, "4": DRIVE4},
               "drives of joints 1, 2, 3 (the quill) and optionally 4", required=False)


def _gains(unit: str, doc: str, maximum: float, usual: float, **kw) -> Vector:
    return Vector(3, unit, doc, minimum=0.0, maximum=maximum, usual=(0.0, usual),
                  per="one per driven joint", **kw)


CONTROLLER = Table({
    "type": String("pd (the paper's), pid, cascade or computed-torque", default="pd",
                   choices=CONTROLLER_TYPES),
    "kp": _gains("V/rad, V/rad, V/m", "proportional gains (pd, pid)", 1e9, 1e6, default=None),
    "kd": _gains("V s/rad, V s/rad, V s/m", "derivative gains (pd, pid)", 1e7, 1e4,
                 default=None),
    "ki": _gains("V/(rad s), V/(rad s), V/(m s)", "integral gains (type pid)", 1e11, 1e8,
                 default=None),
    "anti_windup": String("integrator handling while the voltage is clamped",
                          default="clamping", choices=ANTI_WINDUP),
    "kb": _gains("1/s", "back-calculation gains", 1e7, 1e4, default=DEFAULT_KB),
    "gravity_feedforward": Boolean("add the voltage that holds gravity", default=False),
    "force_feedforward": Boolean("add the voltage that holds the known external force",
                                 default=False),
    **SERVO_FIELDS,
}, "joint controller of the closed loop", required=False)

DATASHEET = Table({
    "standard_cycle_s": Number("s", "standard cycle time the datasheet quotes (25 mm up, 300 mm "
                                    "across, 25 mm down, and back)", positive=True,
                               maximum=1e3, usual=(0.1, 5.0)),
    "payload_kg": Number("kg", "payload at which the cycle time is quoted", default=0.0,
                         minimum=0.0, maximum=1e3, usual=(0.0, 100.0)),
    "source": String("where the figures come from (robot model, document, how sure)",
                     default=""),
}, "figures of the robot's datasheet, printed beside the simulated ones", required=False)


@dataclasses.dataclass(frozen=True)
class Datasheet:
    standard_cycle_s: float
    payload_kg: float = 0.0
    source: str = ""


ROBOT_FILE = Table({
    "name": String("robot name (default: the file name)", default=None),
    "description": String("one line about the robot", default=""),
    "gravity": Number("m/s^2", "gravitational acceleration", default=9.81, minimum=0.0,
                      maximum=100.0, usual=(9.7, 9.9)),
    "geometry": GEOMETRY,
    "limits": LIMITS,
    "links": LINKS,
    "drives": DRIVES,
    "controller": CONTROLLER,
    "spline": SPLINE,
    "payload": PAYLOAD,
    "datasheet": DATASHEET,
}, "a SCARA robot for scarasim")


def parse_robot(data: dict, source: str, default_name: str) -> dict[str, Any]:
    """Validate a parsed robot file in place (numbers normalized to float); return the
    keyword arguments of :class:`scarasim.model.robot.Robot`."""
    rd = Reader(source, RobotFileError, unknown_top="top level")
    top = rd.read(data, "", ROBOT_FILE)
    name = default_name if top["name"] is None else top["name"]

    geo = _section(rd, data, "", "geometry", GEOMETRY)
    geometry = Geometry(**geo)

    lim_data = rd.table(data, "", "limits")
    lim = _section(rd, data, "", "limits", LIMITS)
    limits = JointLimits(
        theta1=_angle_range(rd, lim_data, lim, "theta1"),
        theta2=_angle_range(rd, lim_data, lim, "theta2"),
        d3=lim["d3"], theta4=_angle_range(rd, lim_data, lim, "theta4"),
        velocity=lim["velocity"], acceleration=lim["acceleration"])

    links = None
    if "links" in data:
        lk = rd.table(data, "", "links")
        rd.only_keys(lk, "[links]", tuple(LINKS.fields))
        parts = {part: _section(rd, lk, "[links]", part, spec)
                 for part, spec in LINKS.fields.items()}
        links = Links(**{part: Link(v["mass"], v.get("com", 0.0), v["inertia"])
                         for part, v in parts.items()})

    drives, plant = None, None
    if "drives" in data:
        dr = rd.table(data, "", "drives")
        rd.only_keys(dr, "[drives]", tuple(DRIVES.fields))
        spline = _spline(rd, data)
        if spline is not None and "4" not in dr:
            raise rd.problem("[spline]", "needs [drives.4] (the spline nut's drive)")
        read = [_drive(rd, dr, j, spline) for j in (1, 2, 3, 4) if j < 4 or "4" in dr]
        drives = tuple(d for d, _, _ in read[:3])
        plant = _plant_options(rd, data, read, spline, drives)
    elif "spline" in data or "payload" in data:
        raise rd.problem("", "[spline] and [payload] need [drives] and [links]")

    controller = controller_values = None
    if "controller" in data:
        controller, controller_values = _controller(rd, data)
    if controller is not None and (links is None or drives is None):
        raise rd.problem("", "[controller] needs [links] and [drives] too")
    if controller is not None:
        controller = _with_servo(rd, data, controller, controller_values)
    if "datasheet" in data:
        _section(rd, data, "", "datasheet", DATASHEET)
    _warn_unusual_combinations(rd, geometry, links, drives)
    return dict(name=name, description=top["description"], geometry=geometry, limits=limits,
                links=links, drives=drives, controller=controller, gravity=top["gravity"],
                plant=plant, warnings=tuple(rd.warnings))


def datasheet(robot) -> Datasheet | None:
    """The robot file's [datasheet] figures (checked when the file was read), or None."""
    values = robot.to_dict().get("datasheet")
    if values is None:
        return None
    return Datasheet(values["standard_cycle_s"], values["payload_kg"], values.get("source", ""))


def _warn_unusual_combinations(rd: Reader, geometry: Geometry, links, drives) -> None:
    if links is not None:
        for part, length in (("main_arm", geometry.L1), ("fore_arm", geometry.L2)):
            com = getattr(links, part).com
            if com > length:
                rd.warn(f"[links.{part}]", "com", com, f"beyond the link's length {length:g} m")
    if drives is not None and drives[0].stator_mass > 0:
        rd.warn("[drives.1]", "stator_mass", drives[0].stator_mass,
                "no effect: motor 1 sits on the base (stator_mass counts on drives 2 and 3)")


def _section(rd: Reader, data: Mapping, where: str, key: str, spec: Table) -> dict[str, Any]:
    table = rd.table(data, where, key, required=spec.required)
    inner = f"[{where[1:-1]}.{key}]" if where else f"[{key}]"
    values = rd.read(table, inner, spec)
    # store normalized values (numbers with their defaults, given vectors) so that
    # Robot.to_dict() round-trips as floats and with_values can address defaulted keys
    for k, f in spec.fields.items():
        if isinstance(f, Number) and values[k] is not None:
            table[k] = values[k]
        elif isinstance(f, Vector) and k in table:
            table[k] = list(values[k])
    return values


def _angle_range(rd: Reader, raw: Mapping, values: Mapping, key: str) -> tuple[float, float]:
    has_rad, has_deg = key in raw, f"{key}_deg" in raw
    if has_rad and has_deg:
        raise rd.problem("", f"[limits] gives both {key} and {key}_deg; give one")
    if not (has_rad or has_deg):
        raise rd.missing("[limits]", key, f"required: [min, max] in rad (or {key}_deg in "
                                          "degrees)")
    return values[f"{key}_deg"] if has_deg else values[key]


def _drive(rd: Reader, drives: Mapping, joint: int, spline):
    """(Drive, DriveExtras, joint-4 gains or None) of [drives.N]."""
    sec = f"[drives.{joint}]"
    v = _section(rd, drives, "[drives]", str(joint), DRIVE4 if joint == 4 else DRIVE)
    has_gr, has_d = v["gear_ratio"] is not None, v["worm_wheel_diameter"] is not None
    if has_gr == has_d:
        raise rd.problem("", f"{sec} needs exactly one of gear_ratio (rotary joints) and "
                             "worm_wheel_diameter (m, the quill)")
    if joint == 3 and spline is not None:
        if not has_gr:
            raise rd.problem("", f"{sec} worm_wheel_diameter: with [spline] drive 3 turns the "
                                 "screw nut; give gear_ratio (motor turns per nut turn)")
    elif joint == 3 and has_gr:
        raise rd.problem("", f"{sec} gear_ratio: the quill (d3) is driven through a worm "
                             "wheel; give worm_wheel_diameter in m")
    if joint != 3 and has_d:
        raise rd.problem("", f"{sec} worm_wheel_diameter: joint {joint} is rotary; give "
                             "gear_ratio")
    base, extras, gains = split_drive_values(v)
    return Drive(**base), extras, gains


def _spline(rd: Reader, data: Mapping) -> Spline | None:
    if "spline" not in data:
        return None
    v = _section(rd, data, "", "spline", SPLINE)
    return Spline(lead=v["lead"], compensate=v["compensate"])


def _plant_options(rd: Reader, data: Mapping, read, spline, drives) -> PlantOptions | None:
    """The plant options (model/plant.py), or None when the file gives none of them."""
    payload = None
    if "payload" in data:
        v = _section(rd, data, "", "payload", PAYLOAD)
        payload = Payload(mass=v["mass"], offset=v["offset"], dz=v["dz"], inertia=v["inertia"])
    extras = tuple(r[1] for r in read) + ((DRIVE_EXTRAS_OFF,) if len(read) == 3 else ())
    opts = PlantOptions(drive4=read[3][0] if len(read) == 4 else None,
                        gains4=read[3][2] if len(read) == 4 else None, spline=spline,
                        payload=payload, extras=extras)
    check_options(rd, opts, drives)
    if not opts.changes_dynamics and not any(e.rated_current or e.rated_speed for e in extras):
        return None
    return opts


def _controller(rd: Reader, data: Mapping) -> tuple[Controller, Mapping]:
    """The continuous controller and the [controller] values read (each warned about once)."""
    c = rd.table(data, "", "controller")
    rd.only_keys(c, "[controller]", tuple(CONTROLLER.fields))
    ctype = rd.value(c, "[controller]", "type", CONTROLLER.fields["type"])
    if ctype == "pid" and "ki" not in c:
        raise rd.problem("", "[controller] type = 'pid' needs ki (three gains, V/(rad s), "
                             "V/(rad s), V/(m s))")
    if ctype == "pd" and "ki" in c:
        raise rd.problem("", "[controller] ki is given but type is 'pd'; set type = 'pid' or "
                             "remove ki")
    v = _section(rd, data, "", "controller", CONTROLLER)
    return Controller(kp=v["kp"] or (0.0,) * 3, kd=v["kd"] or (0.0,) * 3, type=v["type"],
                      ki=v["ki"] or (0.0,) * 3,
                      anti_windup=v["anti_windup"], kb=v["kb"],
                      gravity_feedforward=v["gravity_feedforward"],
                      force_feedforward=v["force_feedforward"]), v


def _with_servo(rd: Reader, data: Mapping, ctl: Controller, values: Mapping) -> Controller:
    """The controller with its sampled settings (model/controller_file.py), checked."""
    servo = read_servo(rd, data["controller"], values, CONTROLLER)
    return dataclasses.replace(ctl, servo=servo)
