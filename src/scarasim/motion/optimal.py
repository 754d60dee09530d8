"""Time-optimal references: jerk-limited point to point (ruckig) and along a path (toppra).

Both are optional dependencies (``pip install 'scarasim[motion]'``); a missing one is a
one-line :class:`MissingDataError` saying what to install.  Each planner returns a plain
:class:`Reference`, so its result plugs into ``simulate`` like any other.

* :func:`jerk_limited`: ruckig's time-optimal, synchronized state-to-state motion under
  per-joint velocity, acceleration and jerk limits, from rest to rest.  Its profile is
  piecewise cubic in time (constant jerk in each of 7 phases); the reference takes every
  joint's phase boundaries as breaks, and a quintic Hermite piece through the exact (q, q', q'')
  at both ends of a cubic stretch is that cubic, so the reference is ruckig's trajectory to
  rounding.  :func:`jerk_limited_through` chains such moves through via points, at rest at each
  (ruckig's open-source version does not plan through intermediate waypoints with speed).
* :func:`time_optimal_path`: toppra's time-optimal parameterization s(t) of a Cartesian path
  (motion/cartesian.py: lines, arcs) under joint velocity and acceleration limits and the
  drives' force limits, on the exact IK of the path (q, q_s, q_ss by eq. 28-41).  toppra holds
  s'' constant between grid points; the reference is a quintic Hermite through the exact joint
  (q, q', q'') at the grid points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common.errors import InputError, MissingDataError, SimulationError
from .cartesian import _branch_sign, _path_rates, refuse_if_bad
from .reference import Reference, check_q, check_time, concatenate
from .trajectory import quintic_hermite_coefficients, rate_limits

#: Without explicit jerk limits: jerk = acceleration / JERK_RAMP_S (the acceleration ramps up
#: in 50 ms, a usual setting of industrial SCARA controllers).
JERK_RAMP_S = 0.05
#: Share of each drive's stall force that time_optimal_path may plan with: the rest stays for
#: the controller's corrections and the back-EMF at speed (the stall force is a standstill value).
DRIVE_FORCE_SHARE = 0.8


def _ruckig():
    try:
        import ruckig
    except ImportError:
        raise MissingDataError("jerk-limited motion needs ruckig: pip install "
                               "'scarasim[motion]' (or pip install ruckig)") from None
    return ruckig


def _toppra():
    try:
        import toppra
    except ImportError:
        raise MissingDataError("time-optimal paths need toppra: pip install "
                               "'scarasim[motion]' (or pip install toppra)") from None
    return toppra


def _positive_vector(value, name: str) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (4,) or not np.all(np.isfinite(v)) or not np.all(v > 0):
        raise InputError(f"{name} must be four positive finite numbers (theta1, theta2, d3, "
                         f"theta4); got {np.asarray(value).tolist()}")
    return v


def jerk_limited(robot, q_start, q_end, *, velocity=None, acceleration=None, jerk=None,
                 t_final: float | None = None) -> Reference:
    """Time-optimal jerk-limited move from rest at q_start to rest at q_end (all four joints
    synchronized), under the robot's [limits] velocity and acceleration unless given."""
    rk = _ruckig()
    q0 = check_q(robot, q_start, "start configuration")
    q1 = check_q(robot, q_end, "end configuration")
    v, a = rate_limits(robot, velocity, acceleration)
    j = _positive_vector(jerk, "jerk") if jerk is not None else a / JERK_RAMP_S
    inp = rk.InputParameter(4)
    inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
    inp.current_velocity = inp.current_acceleration = [0.0] * 4
    inp.target_velocity = inp.target_acceleration = [0.0] * 4
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = v.tolist(), a.tolist(), j.tolist()
    if np.allclose(q0, q1, rtol=0.0, atol=1e-12):
        raise InputError("start and end configurations are the same: nothing to plan")
    traj = rk.Trajectory(4)
    result = rk.Ruckig(4).calculate(inp, traj)
    if result not in (rk.Result.Working, rk.Result.Finished):
        raise SimulationError(f"ruckig could not plan the move: {result}")
    cuts = {0.0, traj.duration}
    for profile in traj.profiles[0]:
        cuts.update(np.cumsum(profile.t).tolist())
    breaks = np.array(sorted(c for c in cuts if 0.0 <= c <= traj.duration))
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > 1e-12])]
    breaks[-1] = traj.duration
    p, pd, pdd = (np.array(x) for x in zip(*(traj.at_time(float(t)) for t in breaks)))
    coefs = quintic_hermite_coefficients(p[:-1], pd[:-1], pdd[:-1], p[1:], pd[1:], pdd[1:],
                                         np.diff(breaks)[:, None])
    coefs = np.moveaxis(coefs, 0, 1)  # (m, 6, 4)
    T = traj.duration
    return Reference(breaks=breaks, coefs=coefs, q_start=q0, kind="jerk-limited",
                     t_final=T if t_final is None else check_time(t_final, "end time"))


def jerk_limited_through(robot, points, **limits) -> Reference:
    """Jerk-limited moves through ``points`` (n, 4) one after another, at rest at each."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != 4:
        raise InputError(f"points must be at least two configurations of four joints; got "
                         f"shape {pts.shape}")
    t_final = limits.pop("t_final", None)
    moves = [jerk_limited(robot, a, b, **limits) for a, b in zip(pts[:-1], pts[1:])]
    return concatenate(moves, kind="jerk-limited", t_final=t_final)


# --------------------------------------------------------------------------- toppra


class _ExactPath:
    """A Cartesian path as toppra's geometric path: exact IK and its s-derivatives."""

    def __init__(self, robot, path, sign: float):
        self.robot, self.path, self.sign = robot, path, sign

    def __call__(self, s, order: int = 0):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        out = _path_rates(self.robot, self.path, np.clip(s, 0.0, 1.0), self.sign)[order]
        return out

    dof = 4
    path_interval = np.array([0.0, 1.0])
    waypoints = None

    def eval(self, s):
        return self(s, 0)

    def evald(self, s):
        return self(s, 1)

    def evaldd(self, s):
        return self(s, 2)


def drive_force_limits(robot, share: float = DRIVE_FORCE_SHARE) -> np.ndarray:
    """``share`` of each drive's stall force at its joint (N m, N m, N), (3,)."""
    from ..model.drives import drive_limits

    return np.array([share * d.stall_force for d in drive_limits(robot)])


def _joint_force_demand(robot):
    """(q, q', q'') -> the electromagnetic force each drive must give at its joint (4,),
    theta4 (kinematic, undriven) 0: the rigid body with rotors plus the drive's own friction."""
    from ..model.drives import drive_constants

    damping = np.array([drive_constants(d).damping for d in robot.drives])

    def demand(q, qd, qdd):
        tau = robot.inverse_dynamics(q, qd, qdd)
        return np.r_[tau + damping * np.asarray(qd)[:3], 0.0]
    return demand


@dataclass(frozen=True)
class OptimalPath:
    """A time-optimal reference along a path and its duration (s)."""

    reference: Reference
    duration: float
    gridpoints: int


def time_optimal_path(robot, path, *, elbow: str = "pos", velocity=None, acceleration=None,
                      force_limits="drives", gridpoints: int = 400,
                      t_final: float | None = None) -> OptimalPath:
    """Fastest traversal of ``path`` (from rest to rest) under the joint velocity and
    acceleration limits and, unless ``force_limits=None``, the drives' force limits
    (``"drives"``: :data:`DRIVE_FORCE_SHARE` of the stall force; or three numbers, SI)."""
    ta = _toppra()
    import toppra.algorithm as algo
    import toppra.constraint as con

    sign = _branch_sign(elbow)
    refuse_if_bad(robot, path, elbow=elbow)
    v, a = rate_limits(robot, velocity, acceleration)
    if not (isinstance(gridpoints, (int, np.integer)) and 20 <= gridpoints <= 20000):
        raise InputError(f"gridpoints must be an integer from 20 to 20000; got {gridpoints!r}")
    constraints = [con.JointVelocityConstraint(np.c_[-v, v]),
                   con.JointAccelerationConstraint(np.c_[-a, a])]
    if force_limits is not None:
        robot.require_dynamics()
        f = drive_force_limits(robot) if isinstance(force_limits, str) and \
            force_limits == "drives" else np.asarray(force_limits, dtype=float).reshape(-1)
        if f.shape != (3,) or not np.all(np.isfinite(f)) or not np.all(f > 0):
            raise InputError(f"force_limits must be 'drives', None or three positive numbers "
                             f"(N m, N m, N); got {force_limits!r}")
        lim = np.c_[-np.r_[f, 1e9], np.r_[f, 1e9]]
        constraints.append(con.JointTorqueConstraint(_joint_force_demand(robot), lim,
                                                     np.zeros(4)))
    geo = _ExactPath(robot, path, sign)
    grid = np.linspace(0.0, 1.0, gridpoints + 1)
    ta.setup_logging("WARNING")
    solver = algo.TOPPRA(constraints, geo, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    sd = solver.compute_parameterization(0.0, 0.0)[1]  # s' at the grid points
    if sd is None or not np.all(np.isfinite(sd)):
        raise SimulationError("toppra found no feasible time scaling for this path and limits")
    return _reference_from_scaling(robot, geo, grid, np.maximum(sd, 0.0) ** 2, t_final)


def _reference_from_scaling(robot, geo, s, sd2, t_final) -> OptimalPath:
    """The joint reference of s(t) with s'^2 = sd2 at the grid points and s'' constant between
    them (toppra's parameterization): quintic Hermite pieces through exact (q, q', q'')."""
    sd = np.sqrt(sd2)
    ds = np.diff(s)
    dt = 2.0 * ds / (sd[:-1] + sd[1:])  # constant s'' on each interval
    sdd = (sd2[1:] - sd2[:-1]) / (2.0 * ds)
    q, q_s, q_ss = _path_rates(geo.robot, geo.path, s, geo.sign)  # one IK pass for all three
    qd = q_s * sd[:, None]
    # per piece: its own (constant) s'' at both ends; q'' = q_ss s'^2 + q_s s''
    acc0 = q_ss[:-1] * sd2[:-1, None] + q_s[:-1] * sdd[:, None]
    acc1 = q_ss[1:] * sd2[1:, None] + q_s[1:] * sdd[:, None]
    coefs = quintic_hermite_coefficients(q[:-1], qd[:-1], acc0, q[1:], qd[1:], acc1, dt[:, None])
    breaks = np.concatenate([[0.0], np.cumsum(dt)])
    T = float(breaks[-1])
    if not math.isfinite(T):
        raise SimulationError("toppra's time scaling does not reach the end of the path")
    ref = Reference(breaks=breaks, coefs=np.moveaxis(coefs, 0, 1), q_start=q[0],
                    kind="time-optimal", t_final=T if t_final is None
                    else check_time(t_final, "end time"))
    return OptimalPath(ref, T, len(s) - 1)
