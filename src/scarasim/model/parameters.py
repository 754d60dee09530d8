"""The robot's parameters as immutable values: geometry, limits, links, drives, controller.

Built from a robot file by :mod:`scarasim.model.robot_file`; SI units throughout.
"""

from __future__ import annotations

from dataclasses import dataclass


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
        """Rotor inertia of motor plus gearbox input, kg m^2 (docs/model.md: Jr = Jm + Jg)."""
        return self.Jm + self.Jg


CONTROLLER_TYPES = ("pd", "pid", "cascade", "computed-torque")
ANTI_WINDUP = ("clamping", "back-calculation", "none")


@dataclass(frozen=True)
class Controller:
    """Per-joint gains (docs/model.md "Controller and closed loop": the paper's PD is the default).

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
    #: sampled control (model/controller_file.ServoSettings); None: the continuous PD/PID
    servo: object = None
