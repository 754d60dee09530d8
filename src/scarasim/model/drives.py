"""DC servo motors (eq. 45-48) and transmissions (eq. 49-51) (docs/model.md "Drives").

Parameters of one drive (a :class:`scarasim.model.robot.Drive`):

======  =====================================  =========
Vs      supply voltage (the clamp of the PD)    V
R, L    armature resistance, inductance         ohm, H
Ke, KT  back-EMF and torque constants           V s/rad, N m/A
Jm, Jg  rotor and gearbox inertia (motor side)  kg m^2
B       viscous friction at the motor shaft     N m s/rad
k       motor speed / joint speed: gr, or 2/D    -, rad/m
eta     transmission efficiency on KT i          -
======  =====================================  =========

Equations, per driven joint with armature current i::

    L di/dt = V - R i - Ke w          w = k q'   (motor speed relative to its stator)
    T_em    = KT i                    (47)
    Q       = k (eta KT i - B k q')   (generalized force on the joint: N m, or N for the quill)

Backlash, Coulomb friction, gear compliance and the amplifier's current limit are options of a
real plant (model/plant.py, docs/model.md section 12); not modelled: brush drop, temperature.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..common.errors import InputError
from .dynamics import inertia_coefficients, inverse_dynamics

# ---------------------------------------------------------------- motor (eq. 45-48)


def current_rate(drive, V, i, omega):
    """di/dt = (V - R i - Ke omega) / L, A/s (eq. 45-46); omega is the motor speed, rad/s."""
    return (V - drive.R * i - drive.Ke * omega) / drive.L


def motor_torque(drive, i):
    """Electromagnetic torque T = KT i, N m (eq. 47)."""
    return drive.KT * i


def back_emf(drive, omega):
    """Back-EMF Ke omega, V (eq. 46)."""
    return drive.Ke * omega


# ---------------------------------------------------------------- transmission (eq. 49-51)


def motor_speed(drive, qd):
    """Motor speed relative to its stator, k q', rad/s (eq. 49; eq. 51 for the worm wheel)."""
    return drive.k * qd


class DriveConstants(NamedTuple):
    """A drive's constants at its joint (eq. 45-51), read here by the closed loop
    (sim/kernel.py), the inverse drive model and the exports: ``Q = force_per_amp i - damping q'``,
    back-EMF ``emf_per_speed q'``.  The rotor's armature is dynamics.rotor_armature."""

    force_per_amp: float  # k eta KT, N m/A (N/A for the quill)
    damping: float  # B k^2, N m s/rad (N s/m)
    emf_per_speed: float  # Ke k, V s/rad (V s/m)


def drive_constants(drive) -> DriveConstants:
    """The :class:`DriveConstants` of one drive (a :class:`scarasim.model.robot.Drive`)."""
    return DriveConstants(force_per_amp=drive.k * drive.efficiency * drive.KT,
                          damping=drive.B * drive.k ** 2, emf_per_speed=drive.Ke * drive.k)


def joint_force(drive, i, qd):
    """Generalized force the drive puts on its joint, k (eta KT i - B k q') (N m or N)."""
    c = drive_constants(drive)
    return c.force_per_amp * i - c.damping * qd


def reflected_inertia(drive, J_load):
    """Inertia seen at the motor shaft, Jm + J_load / k^2 (eq. 50), kg m^2."""
    return drive.Jm + J_load / drive.k ** 2


def worm_wheel_motor_speed(D, d3_dot):
    """Motor speed that moves the quill at d3' through a worm wheel of diameter D: 2 d3' / D
    (eq. 51), rad/s."""
    return 2.0 * d3_dot / D


def worm_wheel_force(D, torque, efficiency=1.0):
    """Axial force on the quill from a motor torque through the worm wheel, eta T 2 / D, N."""
    return efficiency * torque * 2.0 / D


# ---------------------------------------------------------------- datasheet numbers


@dataclass(frozen=True)
class DriveLimits:
    """What a drive can do at its joint, from the robot file (units: rad/s or m/s; N m or N)."""

    joint: int
    no_load_speed: float  # joint speed at Vs with no load (friction B included)
    stall_force: float  # generalized force at Vs, standing still (eta KT Vs / R times k)
    stall_current: float  # Vs / R, A
    unit_speed: str
    unit_force: str


def drive_limits(robot) -> list[DriveLimits]:
    """No-load speed and stall force of each drive at its joint.

    No-load: Vs = R i + Ke w and eta KT i = B w (no force on the joint: Q = 0) give
    w = Vs eta KT / (eta KT Ke + R B); joint speed w / k.

    >>> from scarasim import load_robot
    >>> [round(d.stall_force, 3) for d in drive_limits(load_robot("paper"))]
    [26.105, 63.813, 21.486]
    """
    robot.require_dynamics()
    return [one_drive_limits(d, j, d.k) for j, d in enumerate(robot.drives, 1)]


def joint_drive_limits(robot) -> list[DriveLimits]:
    """:func:`drive_limits` through a real plant's transmission (model/rigid4.py: drive 3's
    screw reduction with a spline), with drive 4 when the robot file has [drives.4]; the same
    as drive_limits for a robot without plant options."""
    if robot.plant is None:
        return drive_limits(robot)
    from .rigid4 import all_drives, transmission

    G = transmission(robot)
    drives = [d for d in all_drives(robot) if d is not None]
    return [one_drive_limits(d, j, G[j - 1, j - 1]) for j, d in enumerate(drives, 1)]


def one_drive_limits(d, joint: int, k: float) -> DriveLimits:
    """:class:`DriveLimits` of one drive whose motor turns k rad per unit of its joint
    (``Drive.k``; with a spline, the motor speed per unit of its own joint alone)."""
    w = d.Vs * d.efficiency * d.KT / (d.efficiency * d.KT * d.Ke + d.R * d.B)
    return DriveLimits(joint=joint, no_load_speed=w / k,
                       stall_force=k * d.efficiency * d.KT * d.Vs / d.R,
                       stall_current=d.Vs / d.R, unit_speed="m/s" if joint == 3 else "rad/s",
                       unit_force="N" if joint == 3 else "N m")


def quill_holding(robot) -> tuple[float, float]:
    """(current A, voltage V) that hold the quill still against gravity.

    Q3 = k3 eta3 KT i3 must balance the gravity term -m3 g of tau3, so
    i3 = -m3 g / (k3 eta3 KT) (negative: the drive pulls the quill up) and V = R i3.

    >>> from scarasim import load_robot
    >>> [round(v, 4) for v in quill_holding(load_robot("paper"))]
    [-1.2523, -4.3832]
    """
    robot.require_dynamics()
    d = robot.drives[2]
    if robot.plant is not None:  # a real plant: the payload too, the screw's ratio (12.3)
        from .rigid4 import MG, body_coefficients, transmission

        k = transmission(robot)[2, 2]
        i = -body_coefficients(robot)[MG] / (k * d.efficiency * d.KT)
        return i, d.R * i
    i = -inertia_coefficients(robot).gravity / drive_constants(d).force_per_amp
    return i, d.R * i


# ---------------------------------------------------------------- inverse drive model


@dataclass(frozen=True)
class DriveDemand:
    """What the drives must deliver along a joint trajectory (arrays of shape (N, 3))."""

    t: np.ndarray  # (N,)
    tau: np.ndarray  # joint forces, N m / N
    current: np.ndarray  # armature currents, A
    motor_speed: np.ndarray  # rad/s, relative to the stator
    voltage: np.ndarray  # armature voltages, V
    supply_voltage: np.ndarray  # (3,) Vs per drive
    exceeds: tuple[tuple[int, float, float], ...]  # (joint 1..3, t_start, t_end) with |V| > Vs

    @property
    def feasible(self) -> bool:
        return not self.exceeds


def evenly_spaced(t: np.ndarray) -> bool:
    """Whether the times t are exactly evenly spaced, as np.gradient tests it (False for fewer
    than two)."""
    dx = np.diff(t)
    return bool(dx.size and (dx == dx[0]).all())


def time_derivative(f: np.ndarray, t: np.ndarray, *, uniform: bool | None = None) -> np.ndarray:
    """df/dt along axis 0 by second-order differences (one-sided at the ends), bit for bit
    np.gradient(f, t, axis=0, edge_order=2).  ``uniform``: whether to take its formula for
    evenly spaced times (None: whether t is, as np.gradient decides).  A block of a longer run
    passes the run's choice, so that its rows equal the run's: a short block's spacing can be
    exactly even where the whole run's is not."""
    dx = np.diff(t)
    if uniform is None:
        uniform = evenly_spaced(t)
    if uniform:
        return np.gradient(f, dx[0], axis=0, edge_order=2)
    shape = (-1,) + (1,) * (f.ndim - 1)
    out = np.empty_like(f, dtype=float)
    dx1, dx2 = dx[:-1], dx[1:]  # np.gradient's uneven formulas, term for term
    a = (-(dx2) / (dx1 * (dx1 + dx2))).reshape(shape)
    b = ((dx2 - dx1) / (dx1 * dx2)).reshape(shape)
    c = (dx1 / (dx2 * (dx1 + dx2))).reshape(shape)
    out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    dx1, dx2 = dx[0], dx[1]
    out[0] = (-(2. * dx1 + dx2) / (dx1 * (dx1 + dx2)) * f[0] + (dx1 + dx2) / (dx1 * dx2) * f[1]
              + -dx1 / (dx2 * (dx1 + dx2)) * f[2])
    dx1, dx2 = dx[-2], dx[-1]
    out[-1] = ((dx2) / (dx1 * (dx1 + dx2)) * f[-3] + -(dx2 + dx1) / (dx1 * dx2) * f[-2]
               + (2. * dx2 + dx1) / (dx2 * (dx1 + dx2)) * f[-1])
    return out


def drive_demand(robot, t, q, qd, qdd, *, rotor_coupling: bool = True,
                 external_force=None, uniform_spacing: bool | None = None) -> DriveDemand:
    """Inverse drive model: torques, currents, motor speeds and voltages a trajectory needs.

    For each sample, tau = M qdd + bias - f_ext; the current from Q = tau,
    i = (tau + B k^2 q') / (k eta KT); V = R i + L di/dt + Ke k q' with di/dt by second-order
    finite differences in t.  ``exceeds`` lists the intervals where |V| > Vs.

    Parameters
    ----------
    t : (N,) strictly increasing, s;  q, qd, qdd : (N, 3) or (N, 4)
    external_force : (N, 3) or (3,), optional, generalized force applied by the environment
    uniform_spacing : di/dt's formula for evenly spaced t or not (:func:`time_derivative`)
    """
    robot.require_dynamics()
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 3 or not np.all(np.diff(t) > 0):
        raise InputError("t must be a strictly increasing 1-D array of at least 3 samples")
    arrays = []
    for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
        a = np.asarray(a, dtype=float)
        if a.shape not in ((t.size, 3), (t.size, 4)):
            raise InputError(f"{name} must have shape ({t.size}, 3) or ({t.size}, 4); "
                             f"got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} contains NaN or infinite values")
        arrays.append(a[:, :3])
    q, qd, qdd = arrays
    if external_force is not None:
        f = np.asarray(external_force, dtype=float)
        if f.shape not in ((3,), (t.size, 3)):
            raise InputError(f"external_force must have shape (3,) or ({t.size}, 3); "
                             f"got {f.shape}")
        if not np.all(np.isfinite(f)):
            raise InputError("external_force contains NaN or infinite values")
        external_force = f
    tau = inverse_dynamics(robot, q, qd, qdd, rotor_coupling=rotor_coupling)
    if external_force is not None:
        tau = tau - np.broadcast_to(np.asarray(external_force, float), tau.shape)
    c = [drive_constants(d) for d in robot.drives]
    force_per_amp = np.array([x.force_per_amp for x in c])
    damping = np.array([x.damping for x in c])
    k = np.array([d.k for d in robot.drives])
    R = np.array([d.R for d in robot.drives])
    L = np.array([d.L for d in robot.drives])
    Ke = np.array([d.Ke for d in robot.drives])
    Vs = np.array([d.Vs for d in robot.drives])
    current = (tau + damping * qd) / force_per_amp
    omega = k * qd
    di = time_derivative(current, t, uniform=uniform_spacing)
    V = R * current + L * di + Ke * omega
    exceeds = []
    for j in range(3):
        over = np.abs(V[:, j]) > Vs[j]
        if not over.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], over.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            exceeds.append((j + 1, float(t[a]), float(t[b - 1])))
    return DriveDemand(t=t, tau=tau, current=current, motor_speed=omega, voltage=V,
                       supply_voltage=Vs, exceeds=tuple(exceeds))
