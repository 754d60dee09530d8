"""Robot parameters: TOML robot files, their validation, the built-in presets.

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
``[controller]``    type "pd" (default) or "pid"; kp, kd, ki: three gains each (V/rad, V/rad, V/m;
                    V s/rad ...; V/(rad s) ...); anti_windup "clamping" (default),
                    "back-calculation" (gain kb, 1/s) or "none"; gravity_feedforward and
                    force_feedforward (true/false: add the voltage that holds gravity / the
                    known external force, e.g. the drilling thrust)
``gravity``         top-level, m/s^2 (default 9.81)

Only ``[geometry]`` and ``[limits]`` are required: such a robot serves kinematics; dynamics asks
for the missing sections by name.  Loading validates every key and reports the first problem
with the file, the key, the value and what is allowed.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..common.errors import MissingDataError, RobotFileError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

PRESET_DIR = Path(__file__).with_name("presets")
JOINT_NAMES = ("theta1", "theta2", "d3", "theta4")


def preset_names() -> list[str]:
    """Names of the built-in robot presets."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


# --------------------------------------------------------------------------- parameter classes


@dataclass(frozen=True)
class Geometry:
    """Arm lengths L1, L2 and offsets d1 (arm plane height), d4 (tool length), in m."""

    L1: float
    L2: float
    d1: float = 0.0
    d4: float = 0.0


@dataclass(frozen=True)
class JointLimits:
    """[min, max] per joint in SI units (rad, rad, m, rad)."""

    theta1: tuple[float, float]
    theta2: tuple[float, float]
    d3: tuple[float, float]
    theta4: tuple[float, float]
    velocity: tuple[float, float, float, float] | None = None  # max |qd|, SI
    acceleration: tuple[float, float, float, float] | None = None  # max |qdd|, SI

    @property
    def lower(self) -> tuple[float, float, float, float]:
        return (self.theta1[0], self.theta2[0], self.d3[0], self.theta4[0])

    @property
    def upper(self) -> tuple[float, float, float, float]:
        return (self.theta1[1], self.theta2[1], self.d3[1], self.theta4[1])


@dataclass(frozen=True)
class Link:
    """A rigid link: mass (kg), centre-of-mass distance from its joint (m), inertia (kg m^2)
    about its own vertical axis through the centre of mass."""

    mass: float
    com: float
    inertia: float


@dataclass(frozen=True)
class Links:
    main_arm: Link
    fore_arm: Link
    quill: Link  # com unused: the quill sits on the fore-arm end


@dataclass(frozen=True)
class Drive:
    """One DC servo drive: motor (eq. 45-48) and transmission (eq. 49-51).

    Exactly one of ``gear_ratio`` and ``worm_wheel_diameter`` is set; ``k`` is the ratio of
    motor speed to joint speed either way (gr, or 2/D for the worm wheel: eq. 51).
    """

    Vs: float  # supply voltage, V
    R: float  # armature resistance, ohm
    L: float  # armature inductance, H
    Ke: float  # back-EMF constant, V s/rad
    KT: float  # torque constant, N m/A
    Jm: float  # rotor inertia, kg m^2
    B: float  # viscous friction at the motor shaft, N m s/rad
    efficiency: float  # eta, applied to the electromagnetic torque
    Jg: float  # gearbox inertia referred to the motor side, kg m^2
    stator_mass: float = 0.0  # kg, the motor body riding on the arm (drives 2, 3)
    gear_ratio: float | None = None
    worm_wheel_diameter: float | None = None  # m

    @property
    def k(self) -> float:
        """Motor speed per unit joint speed: gr, or 2/D rad/m for the worm wheel (eq. 51)."""
        if self.gear_ratio is not None:
            return self.gear_ratio
        return 2.0 / self.worm_wheel_diameter

    @property
    def Jr(self) -> float:
        """Rotor inertia of motor plus gearbox input, kg m^2 (MODEL.md: Jr = Jm + Jg)."""
        return self.Jm + self.Jg


CONTROLLER_TYPES = ("pd", "pid")
ANTI_WINDUP = ("clamping", "back-calculation", "none")


@dataclass(frozen=True)
class Controller:
    """Per-joint gains (MODEL.md "Controller and closed loop": the paper's PD is the default).

    PID adds ``ki`` on the integral of the joint error, with anti-windup while the voltage is
    clamped: "clamping" stops integrating when that would push deeper into saturation,
    "back-calculation" bleeds the integral by ``kb (V - V_unclamped)``.  The feed-forward
    flags add the voltage whose current holds gravity (the quill) and the known external force.
    """

    kp: tuple[float, float, float]
    kd: tuple[float, float, float]
    type: str = "pd"
    ki: tuple[float, float, float] = (0.0, 0.0, 0.0)
    anti_windup: str = "clamping"
    kb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity_feedforward: bool = False
    force_feedforward: bool = False


@dataclass(frozen=True)
class Robot:
    """A SCARA robot's parameters, immutable.  State (q, qd, ...) is always passed in."""

    name: str
    geometry: Geometry
    limits: JointLimits
    links: Links | None = None
    drives: tuple[Drive, Drive, Drive] | None = None
    controller: Controller | None = None
    gravity: float = 9.81
    description: str = ""
    source: str = field(default="<dict>", compare=False)
    _data: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    # -- data access -------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The validated robot file as a plain nested dict (a copy)."""
        return _copy_plain(self._data)

    def with_values(self, values: Mapping[str, float]) -> "Robot":
        """A new robot with some values replaced by dotted key.

        ``drives.2.gear_ratio``, ``links.quill.mass``, ``controller.kp.1`` (lists are indexed
        from 1, as joints are numbered).  The result is validated like a file.

        >>> r = load_robot("paper").with_values({"drives.1.gear_ratio": 100})
        >>> r.drives[0].gear_ratio
        100.0
        """
        data = self.to_dict()
        for key, value in values.items():
            _set_dotted(data, key, value, self.source)
        return robot_from_dict(data, source=f"{self.source} (modified)")

    def require_dynamics(self) -> None:
        """Raise MissingDataError naming the sections dynamics needs and this robot lacks."""
        missing = [s for s, v in (("[links]", self.links), ("[drives]", self.drives)) if v is None]
        if missing:
            raise MissingDataError(
                f"robot '{self.name}' ({self.source}) has no inertial data for dynamics: "
                f"add the section(s) {', '.join(missing)} (see `scarasim robot show paper`)"
            )

    def require_controller(self) -> None:
        self.require_dynamics()
        if self.controller is None:
            raise MissingDataError(
                f"robot '{self.name}' ({self.source}) has no [controller] section: "
                "add kp and kd (three gains each) to simulate it in closed loop"
            )

    # -- kinematics (kinematics.py) ------------------------------------------------------------

    def fk(self, q):
        """Tool pose T04 (eq. 5); see :func:`scarasim.model.kinematics.fk`."""
        from . import kinematics

        return kinematics.fk(self, q)

    def tool_pose(self, q):
        """(x, y, z, phi) of the tool; see :func:`scarasim.model.kinematics.tool_pose`."""
        from . import kinematics

        return kinematics.tool_pose(self, q)

    def ik(self, target, *, elbow: str = "both"):
        """Closed-form IK (eq. 10-27); see :func:`scarasim.model.kinematics.ik`."""
        from . import kinematics

        return kinematics.ik(self, target, elbow=elbow)

    def jacobian(self, q):
        """Analytic Jacobian of (x, y, z, phi); see :func:`scarasim.model.kinematics.jacobian`."""
        from . import kinematics

        return kinematics.jacobian(self, q)

    def ik_velocity(self, q, xd):
        """Joint velocities for a tool velocity (eq. 28-37)."""
        from . import kinematics

        return kinematics.ik_velocity(self, q, xd)

    def ik_acceleration(self, q, qd, xdd):
        """Joint accelerations for a tool acceleration (eq. 38-41)."""
        from . import kinematics

        return kinematics.ik_acceleration(self, q, qd, xdd)

    def within_limits(self, q):
        """Boolean (...,) mask: every joint of q within its limits."""
        from . import kinematics

        return kinematics.within_limits(self, q)

    # -- dynamics (dynamics.py) ----------------------------------------------------------------

    def mass_matrix(self, q, *, rotor_coupling: bool = True):
        """M(q), 3x3 over (theta1, theta2, d3); see :func:`scarasim.model.dynamics.mass_matrix`."""
        from . import dynamics

        return dynamics.mass_matrix(self, q, rotor_coupling=rotor_coupling)

    def bias(self, q, qd):
        """Coriolis, centrifugal and gravity terms; see :func:`scarasim.model.dynamics.bias`."""
        from . import dynamics

        return dynamics.bias(self, q, qd)

    def inverse_dynamics(self, q, qd, qdd, *, rotor_coupling: bool = True):
        """Joint forces tau = M qdd + bias; see :func:`scarasim.model.dynamics.inverse_dynamics`."""
        from . import dynamics

        return dynamics.inverse_dynamics(self, q, qd, qdd, rotor_coupling=rotor_coupling)

    def forward_dynamics(self, q, qd, tau, *, rotor_coupling: bool = True):
        """Joint accelerations for joint forces; see :func:`scarasim.model.dynamics.forward_dynamics`."""
        from . import dynamics

        return dynamics.forward_dynamics(self, q, qd, tau, rotor_coupling=rotor_coupling)

    def paper_coefficients(self, q):
        """The paper's b11 ... b34 (eq. 42-44); see :func:`scarasim.model.dynamics.paper_coefficients`."""
        from . import dynamics

        return dynamics.paper_coefficients(self, q)


# --------------------------------------------------------------------------- loading


def load_robot(name_or_path: str | Path) -> Robot:
    """Load a preset by name (``paper``, ``cobra600``) or a robot TOML file by path.

    >>> robot = load_robot("paper")
    >>> robot.geometry.L1, robot.drives[1].gear_ratio
    (0.25, 220.0)
    """
    text = str(name_or_path)
    path = Path(text)
    if text in preset_names() and not path.is_file():
        path = PRESET_DIR / f"{text}.toml"
    elif not path.is_file():
        hint = "" if text.endswith(".toml") else f", nor a preset ({', '.join(preset_names())})"
        raise RobotFileError(f"robot '{text}': no such file{hint}")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot read: {exc.strerror}") from None
    return robot_from_dict(data, source=str(path), default_name=path.stem)


def robot_from_dict(data: Mapping[str, Any], *, source: str = "<dict>",
                    default_name: str = "robot") -> Robot:
    """Validate a robot description (the parsed TOML) and build a :class:`Robot`."""
    v = _Validator(source)
    data = _copy_plain(dict(data))
    v.only_keys(data, "", ("name", "description", "gravity", "geometry", "limits", "links",
                           "drives", "controller"))
    name = v.string(data, "", "name", default_name)
    description = v.string(data, "", "description", "")
    gravity = v.number(data, "", "gravity", default=9.81, minimum=0.0)

    geo = v.table(data, "", "geometry")
    v.only_keys(geo, "geometry", ("L1", "L2", "d1", "d4"))
    geometry = Geometry(
        L1=v.number(geo, "geometry", "L1", positive=True, unit="m"),
        L2=v.number(geo, "geometry", "L2", positive=True, unit="m"),
        d1=v.number(geo, "geometry", "d1", default=0.0, unit="m"),
        d4=v.number(geo, "geometry", "d4", default=0.0, minimum=0.0, unit="m"),
    )

    lim = v.table(data, "", "limits")
    limits = JointLimits(
        theta1=v.angle_range(lim, "theta1"),
        theta2=v.angle_range(lim, "theta2"),
        d3=v.range_(lim, "limits", "d3", unit="m"),
        theta4=v.angle_range(lim, "theta4"),
        velocity=(v.vector(lim, "limits", "velocity", 4, positive=True,
                           unit="rad/s, rad/s, m/s, rad/s") if "velocity" in lim else None),
        acceleration=(v.vector(lim, "limits", "acceleration", 4, positive=True,
                               unit="rad/s^2, rad/s^2, m/s^2, rad/s^2")
                      if "acceleration" in lim else None),
    )
    v.only_keys(lim, "limits", ("theta1", "theta1_deg", "theta2", "theta2_deg", "d3",
                                "theta4", "theta4_deg", "velocity", "acceleration"))

    links = None
    if "links" in data:
        lk = v.table(data, "", "links")
        v.only_keys(lk, "links", ("main_arm", "fore_arm", "quill"))
        parts = {}
        for part, needs_com in (("main_arm", True), ("fore_arm", True), ("quill", False)):
            sec = f"links.{part}"
            t = v.table(lk, "links", part)
            v.only_keys(t, sec, ("mass", "com", "inertia") if needs_com else ("mass", "inertia"))
            parts[part] = Link(
                mass=v.number(t, sec, "mass", positive=True, unit="kg"),
                com=v.number(t, sec, "com", minimum=0.0, unit="m") if needs_com else 0.0,
                inertia=v.number(t, sec, "inertia", minimum=0.0, unit="kg m^2"),
            )
        links = Links(**parts)

    drives = None
    if "drives" in data:
        dr = v.table(data, "", "drives")
        v.only_keys(dr, "drives", ("1", "2", "3"))
        drives = tuple(v.drive(v.table(dr, "drives", str(j)), j) for j in (1, 2, 3))

    controller = None
    if "controller" in data:
        c = v.table(data, "", "controller")
        v.only_keys(c, "controller", ("type", "kp", "kd", "ki", "anti_windup", "kb",
                                      "gravity_feedforward", "force_feedforward"))
        ctype = v.choice(c, "controller", "type", CONTROLLER_TYPES, "pd")
        if ctype == "pid" and "ki" not in c:
            raise RobotFileError(f"{source}: [controller] type = 'pid' needs ki (three gains, "
                                 "V/(rad s), V/(rad s), V/(m s))")
        if ctype == "pd" and "ki" in c:
            raise RobotFileError(f"{source}: [controller] ki is given but type is 'pd'; "
                                 "set type = 'pid' or remove ki")
        controller = Controller(
            kp=v.vector3(c, "controller", "kp", minimum=0.0, unit="V/rad, V/rad, V/m"),
            kd=v.vector3(c, "controller", "kd", minimum=0.0, unit="V s/rad, V s/rad, V s/m"),
            type=ctype,
            ki=(v.vector3(c, "controller", "ki", minimum=0.0,
                          unit="V/(rad s), V/(rad s), V/(m s)") if "ki" in c else (0.0,) * 3),
            anti_windup=v.choice(c, "controller", "anti_windup", ANTI_WINDUP, "clamping"),
            kb=(v.vector3(c, "controller", "kb", minimum=0.0, unit="1/s")
                if "kb" in c else (10.0, 10.0, 10.0)),
            gravity_feedforward=v.boolean(c, "controller", "gravity_feedforward", False),
            force_feedforward=v.boolean(c, "controller", "force_feedforward", False),
        )
    if controller is not None and (links is None or drives is None):
        raise RobotFileError(f"{source}: [controller] needs [links] and [drives] too")

    return Robot(name=name, description=description, geometry=geometry, limits=limits,
                 links=links, drives=drives, controller=controller, gravity=gravity,
                 source=source, _data=data)


class _Validator:
    """Checks values of a parsed robot file; every message names file, key, value, allowed."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, section: str, key: str, value: Any, allowed: str) -> RobotFileError:
        where = f"[{section}] {key}" if section else key
        shown = "missing" if value is _MISSING else f"= {value!r}"
        return RobotFileError(f"{self.source}: {where} {shown}: {allowed}")

    def only_keys(self, table: Mapping, section: str, allowed: tuple[str, ...]) -> None:
        for key in table:
            if key not in allowed:
                where = f"[{section}]" if section else "top level"
                raise RobotFileError(f"{self.source}: unknown key '{key}' (= {table[key]!r}) "
                                     f"in {where}; allowed: {', '.join(allowed)}")

    def table(self, data: Mapping, section: str, key: str) -> dict:
        sec = f"{section}.{key}" if section else key
        if key not in data:
            raise RobotFileError(f"{self.source}: section [{sec}] missing")
        value = data[key]
        if not isinstance(value, dict):
            raise self.fail(section, key, value, "must be a table")
        return value

    def string(self, data: Mapping, section: str, key: str, default: str) -> str:
        value = data.get(key, default)
        if not isinstance(value, str):
            raise self.fail(section, key, value, "must be a string")
        return value

    def number(self, data: Mapping, section: str, key: str, *, default: Any = None,
               positive: bool = False, minimum: float | None = None,
               maximum: float | None = None, unit: str = "") -> float:
        value = data.get(key, _MISSING if default is None else default)
        u = f" {unit}" if unit else ""
        if value is _MISSING:
            raise self.fail(section, key, value, f"required: a number{u}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(section, key, value, f"must be a finite number{u}")
        value = float(value)
        if positive and not value > 0:
            raise self.fail(section, key, value, f"must be > 0{u}")
        if minimum is not None and value < minimum:
            raise self.fail(section, key, value, f"must be >= {minimum:g}{u}")
        if maximum is not None and value > maximum:
            raise self.fail(section, key, value, f"must be <= {maximum:g}{u}")
        if section:  # store the normalized value so to_dict() round-trips as floats
            data[key] = value  # type: ignore[index]
        return value

    def range_(self, data: Mapping, section: str, key: str, *, unit: str,
               scale: float = 1.0, source_key: str | None = None) -> tuple[float, float]:
        skey = source_key or key
        value = data.get(skey, _MISSING)
        if value is _MISSING:
            raise self.fail(section, skey, value, f"required: [min, max] in {unit}")
        if (not isinstance(value, list) or len(value) != 2
                or any(isinstance(x, bool) or not isinstance(x, (int, float))
                       or not math.isfinite(x) for x in value)):
            raise self.fail(section, skey, value, f"must be [min, max], two finite numbers in {unit}")
        lo, hi = float(value[0]), float(value[1])
        if not lo < hi:
            raise self.fail(section, skey, value, f"min must be < max ({unit})")
        return lo * scale, hi * scale

    def angle_range(self, data: Mapping, key: str) -> tuple[float, float]:
        has_rad, has_deg = key in data, f"{key}_deg" in data
        if has_rad and has_deg:
            raise RobotFileError(f"{self.source}: [limits] gives both {key} and {key}_deg; "
                                 "give one")
        if has_deg:
            return self.range_(data, "limits", key, unit="deg", scale=math.pi / 180.0,
                               source_key=f"{key}_deg")
        if not has_rad:
            raise RobotFileError(f"{self.source}: [limits] {key} missing: required: [min, max] "
                                 f"in rad (or {key}_deg in degrees)")
        return self.range_(data, "limits", key, unit="rad")

    def choice(self, data: Mapping, section: str, key: str, allowed: tuple[str, ...],
               default: str) -> str:
        value = data.get(key, default)
        if value not in allowed:
            raise self.fail(section, key, value, f"must be one of {', '.join(allowed)}")
        return value

    def boolean(self, data: Mapping, section: str, key: str, default: bool) -> bool:
        value = data.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(section, key, value, "must be true or false")
        return value

    def vector(self, data: Mapping, section: str, key: str, n: int, *, minimum: float = 0.0,
               positive: bool = False, unit: str) -> tuple[float, ...]:
        value = data.get(key, _MISSING)
        ok = (isinstance(value, list) and len(value) == n
              and all(not isinstance(x, bool) and isinstance(x, (int, float))
                      and math.isfinite(x) and x >= minimum and (x > 0 or not positive)
                      for x in value))
        if not ok:
            what = "> 0" if positive else f">= {minimum:g}"
            per = "one per driven joint" if n == 3 else "one per joint"
            raise self.fail(section, key, value, f"must be {n} numbers {what} ({unit}), {per}")
        data[key] = [float(x) for x in value]  # type: ignore[index]
        return tuple(float(x) for x in value)

    def vector3(self, data: Mapping, section: str, key: str, *, minimum: float,
                unit: str) -> tuple[float, float, float]:
        return self.vector(data, section, key, 3, minimum=minimum, unit=unit)  # type: ignore

    def drive(self, t: dict, joint: int) -> Drive:
        sec = f"drives.{joint}"
        motor_keys = ("Vs", "R", "L", "Ke", "KT", "Jm", "B")
        allowed = motor_keys + ("gear_ratio", "worm_wheel_diameter", "efficiency", "Jg",
                                "stator_mass")
        self.only_keys(t, sec, allowed)
        units = dict(Vs="V", R="ohm", L="H", Ke="V s/rad", KT="N m/A", Jm="kg m^2",
                     B="N m s/rad")
        vals = {k: self.number(t, sec, k, positive=k not in ("B",), minimum=0.0, unit=units[k])
                for k in motor_keys}
        has_gr, has_d = "gear_ratio" in t, "worm_wheel_diameter" in t
        if has_gr == has_d:
            raise RobotFileError(f"{self.source}: [{sec}] needs exactly one of gear_ratio "
                                 "(rotary joints) and worm_wheel_diameter (m, the quill)")
        if joint == 3 and has_gr:
            raise RobotFileError(f"{self.source}: [{sec}] gear_ratio: the quill (d3) is driven "
                                 "through a worm wheel; give worm_wheel_diameter in m")
        if joint != 3 and has_d:
            raise RobotFileError(f"{self.source}: [{sec}] worm_wheel_diameter: joint {joint} "
                                 "is rotary; give gear_ratio")
        gr = self.number(t, sec, "gear_ratio", positive=True) if has_gr else None
        dia = self.number(t, sec, "worm_wheel_diameter", positive=True, unit="m") if has_d else None
        return Drive(
            **vals,
            efficiency=self.number(t, sec, "efficiency", positive=True, maximum=1.0),
            Jg=self.number(t, sec, "Jg", default=0.0, minimum=0.0, unit="kg m^2"),
            stator_mass=self.number(t, sec, "stator_mass", default=0.0, minimum=0.0, unit="kg"),
            gear_ratio=gr,
            worm_wheel_diameter=dia,
        )


_MISSING = object()


def _copy_plain(obj):
    """Copy of a parsed TOML tree (dicts, lists, scalars): deepcopy without its memo, faster."""
    if isinstance(obj, dict):  # plain dict check: typing.Mapping's isinstance is slow
        return {k: _copy_plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_copy_plain(v) for v in obj]
    return obj


def _set_dotted(data: dict, key: str, value: Any, source: str) -> None:
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or not 1 <= int(part) <= len(node):
                raise RobotFileError(f"{source}: key '{key}': '{part}' must be an index "
                                     f"1..{len(node)}")
            if last:
                node[int(part) - 1] = value
            else:
                node = node[int(part) - 1]
        elif isinstance(node, dict):
            if part not in node and not last:
                raise RobotFileError(f"{source}: key '{key}': no '{part}' here; "
                                     f"have: {', '.join(map(str, node))}")
            if last:  # a new key is allowed here; validation rejects unknown ones
                node[part] = value
            else:
                node = node[part]
        else:
            raise RobotFileError(f"{source}: key '{key}': '{part}' goes below a number")
