"""Plant options of a robot file: a driven theta4, a ball-screw spline, a payload, and per drive
flexibility, backlash, Coulomb/Stribeck friction, a current limit and ratings (issue #13).

Every option is off unless the robot file gives it; a robot with none of them has
``Robot.plant is None`` and runs the paper's loop (sim/kernel.py) unchanged.  With any of them
the closed loop runs sim/plant_kernel.py (docs/model.md "Real plants").

Sections and keys (SI units):

``[drives.4]``   a drive for theta4 (the keys of [drives.1..3]) plus its gains kp, kd (ki)
``[spline]``     lead (m per revolution of the screw nut relative to the spline nut),
                 compensate (true: the joint references are mapped to motor references)
``[payload]``    mass, offset = [dx, dy] (from the tool axis, tool frame), dz, inertia
per drive        stiffness (N m/rad or N/m at the joint), damping, backlash (total gap at the
                 joint), coulomb, stribeck (breakaway torque, N m at the motor shaft),
                 stribeck_velocity, friction_velocity (rad/s at the motor), current_limit,
                 rated_current (A), rated_speed (rad/s at the motor)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..common.schema import Boolean, Number, Table, Vector

#: keys every [drives.N] may add to the paper's drive (all optional, all off by default)
DRIVE_EXTRAS = {
    "stiffness": Number("N m/rad (N/m for d3)", "gear stiffness at the joint: the two-mass "
                        "(flexible-joint) model", default=None, positive=True, maximum=1e9,
                        usual=(10.0, 1e7)),
    "damping": Number("N m s/rad (N s/m)", "gear damping at the joint (with stiffness; default 0)",
                      default=None, minimum=0.0, maximum=1e6, usual=(0.0, 1e4)),
    "backlash": Number("rad (m for d3)", "total gear gap at the joint (with stiffness; default 0)",
                       default=None, minimum=0.0, maximum=0.1, usual=(0.0, 0.01)),
    "coulomb": Number("N m", "Coulomb friction torque at the motor shaft (default 0)", default=None,
                      minimum=0.0, maximum=100.0, usual=(0.0, 1.0)),
    "stribeck": Number("N m", "breakaway (static) friction torque at the motor shaft, "
                       ">= coulomb (default: coulomb)", default=None, minimum=0.0, maximum=100.0,
                       usual=(0.0, 1.0)),
    "stribeck_velocity": Number("rad/s", "Stribeck velocity at the motor shaft (default 1)",
                                default=None,
                                positive=True, maximum=1e4, usual=(0.01, 100.0)),
    "friction_velocity": Number("rad/s", "regularization of the friction's sign at the motor "
                                "shaft: tanh(w / friction_velocity) (default 0.1)", default=None,
                                positive=True, minimum=1e-6, maximum=100.0,
                                usual=(1e-3, 10.0)),
    "current_limit": Number("A", "amplifier peak current: it lowers the voltage to hold |i| "
                            "at most this", default=None, positive=True, maximum=1e4,
                            usual=(0.1, 200.0)),
    "rated_current": Number("A", "motor's rated (continuous) current, for the summary",
                            default=None, positive=True, maximum=1e4, usual=(0.05, 100.0)),
    "rated_speed": Number("rad/s", "motor's rated speed, for the summary", default=None,
                          positive=True, maximum=1e5, usual=(10.0, 2000.0)),
}
#: the gains of joint 4's controller live in [drives.4]
DRIVE4_GAINS = {
    "kp": Number("V/rad", "proportional gain of joint 4", minimum=0.0, maximum=1e9,
                 usual=(0.0, 1e6)),
    "kd": Number("V s/rad", "derivative gain of joint 4", minimum=0.0, maximum=1e7,
                 usual=(0.0, 1e4)),
    "ki": Number("V/(rad s)", "integral gain of joint 4 (default 0)", default=None,
                 minimum=0.0, maximum=1e11, usual=(0.0, 1e8)),
}
SPLINE = Table({
    "lead": Number("m/rev", "ball-screw lead: stroke per turn of the screw nut relative to the "
                   "spline nut", positive=True, minimum=1e-5, maximum=1.0,
                   usual=(1e-3, 0.05)),
    "compensate": Boolean("map the joint references to motor references (the coupling "
                          "compensation of real controllers)", default=True),
}, "ball-screw spline: drive 3 turns the screw nut, drive 4 the spline nut", required=False)
PAYLOAD = Table({
    "mass": Number("kg", "payload mass", minimum=0.0, maximum=1e3, usual=(0.0, 50.0)),
    "offset": Vector(2, "m", "centre of mass from the tool axis, in the tool frame",
                     default=(0.0, 0.0), minimum=-10.0, maximum=10.0, per="dx, dy",
                     usual=(-0.5, 0.5)),
    "dz": Number("m", "centre of mass below the tool flange (no effect on the dynamics: all "
                 "axes are vertical)", default=0.0, minimum=-10.0, maximum=10.0,
                 usual=(-0.5, 0.5)),
    "inertia": Number("kg m^2", "inertia about its own vertical axis", default=0.0,
                      minimum=0.0, maximum=1e3, usual=(0.0, 1.0)),
}, "payload (part and gripper) carried by the tool, turning with theta1 + theta2 + theta4",
    required=False)


@dataclass(frozen=True)
class DriveExtras:
    """The plant keys of one drive (see :data:`DRIVE_EXTRAS`); all None/0 = the paper's drive."""

    stiffness: float | None = None
    damping: float = 0.0
    backlash: float = 0.0
    coulomb: float = 0.0
    stribeck: float | None = None
    stribeck_velocity: float = 1.0
    friction_velocity: float = 0.1
    current_limit: float | None = None
    rated_current: float | None = None
    rated_speed: float | None = None

    @property
    def flexible(self) -> bool:
        return self.stiffness is not None

    @property
    def breakaway(self) -> float:
        """Static friction torque at the motor shaft, N m (the Coulomb level without stribeck)."""
        return self.coulomb if self.stribeck is None else self.stribeck

    @property
    def active(self) -> bool:
        """Whether anything here changes the dynamics (the ratings only inform the summary)."""
        return (self.flexible or self.coulomb > 0 or self.breakaway > 0
                or self.current_limit is not None)


@dataclass(frozen=True)
class Payload:
    mass: float
    offset: tuple[float, float] = (0.0, 0.0)
    dz: float = 0.0
    inertia: float = 0.0


@dataclass(frozen=True)
class Spline:
    lead: float  # m per revolution
    compensate: bool = True

    @property
    def rad_per_m(self) -> float:
        """Screw-nut turn per metre of stroke, 2 pi / lead."""
        return 2.0 * math.pi / self.lead


@dataclass(frozen=True)
class Gains4:
    kp: float
    kd: float
    ki: float = 0.0


@dataclass(frozen=True)
class PlantOptions:
    """What a robot file adds to the paper's plant.  ``drive4`` is a Drive (or None: theta4
    stays kinematic); ``extras`` has one DriveExtras per drive 1..4."""

    drive4: Any = None
    gains4: Gains4 | None = None
    spline: Spline | None = None
    payload: Payload | None = None
    extras: tuple[DriveExtras, DriveExtras, DriveExtras, DriveExtras] = (DriveExtras(),) * 4

    @property
    def changes_dynamics(self) -> bool:
        return (self.drive4 is not None or self.spline is not None
                or self.payload is not None or any(e.active for e in self.extras))


def split_drive_values(values: Mapping[str, Any]) -> tuple[dict, DriveExtras, Gains4 | None]:
    """A read [drives.N] table's values as (paper Drive keys, DriveExtras, joint-4 gains)."""
    base = {k: v for k, v in values.items() if k not in DRIVE_EXTRAS and k not in DRIVE4_GAINS}
    # absent keys read as None (so that to_dict() of a paper-like file gains no keys)
    extras = DriveExtras(**{k: values[k] for k in DRIVE_EXTRAS if values.get(k) is not None})
    gains = None
    if "kp" in values:
        gains = Gains4(values["kp"], values["kd"], values.get("ki") or 0.0)
    return base, extras, gains


def check_options(rd, opts: PlantOptions, drives) -> None:
    """Rules across keys, each a one-line error naming the section."""
    for j, e in enumerate(opts.extras, 1):
        sec = f"[drives.{j}]"
        if e.backlash > 0 and not e.flexible:
            raise rd.problem(sec, "backlash needs stiffness (the two-mass gear model)")
        if e.damping > 0 and not e.flexible:
            raise rd.problem(sec, "damping (of the gear) needs stiffness")
        if e.stribeck is not None and e.stribeck < e.coulomb:
            raise rd.problem(sec, f"stribeck = {e.stribeck:g} N m is below coulomb = "
                                  f"{e.coulomb:g} N m; the breakaway torque is at least the "
                                  "Coulomb level")
    if opts.spline is not None:
        if opts.drive4 is None:
            raise rd.problem("[spline]", "needs [drives.4] (the spline nut's drive)")
        for j in (3, 4):
            if opts.extras[j - 1].flexible:
                raise rd.problem(f"[drives.{j}]", "stiffness is not supported on the spline's "
                                                  "drives (3 and 4)")
    if opts.extras[3].flexible and opts.drive4 is None:
        raise rd.problem("[drives.4]", "missing: stiffness on joint 4 needs its drive")


DRIVE_EXTRAS_OFF = DriveExtras()
