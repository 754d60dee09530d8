"""The standard SCARA cycle of datasheets: up, across, down, and back, as fast as the limits
allow, simulated in closed loop.

The industry's figure (Epson, Yamaha, Omron, ...) is the time of a round trip of 25 mm up,
300 mm across and 25 mm down, and back.  Here:

* the 300 mm chord lies at the middle of the reachable radius, symmetric about the x axis
  (or centred on a given point), at the bottom of a stroke of ``height`` from the top;
* each of the six segments is a time-optimal joint move from rest to rest: jerk-limited through
  ruckig when it is installed, the trapezoid of motion/trajectory.py otherwise (the cycle says
  which), under the robot's [limits] velocity and acceleration;
* at each end the reference dwells; the tool's settling time there is the time from the
  reference's arrival until the tool stays within ``band`` (0.02 mm) of its target;
* cycle time = planned motion + settling at both ends (a controller that starts the next move
  once "in position");
* currents: peak, and RMS over that cycle time (the motion and the settling, the dwells
  beyond settling left out), against the drives' ``rated_current`` when the robot file gives
  one; time at the supply voltage per drive;
* the robot file's ``[datasheet]`` cycle time, when it gives one, beside the simulated one
  (and their ratio; the datasheet's payload is reported, not applied).

A payload (kg) sits on the tool axis: it adds to the quill's mass (a point mass on the axis has
no own inertia about it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..common.errors import InputError, JointLimitError, MissingDataError, UnreachableError
from ..model import kinematics
from ..model.robot_file import datasheet

#: The datasheet figures: 25 mm up and down, 300 mm across.
HEIGHT_M = 0.025
WIDTH_M = 0.300
#: Settled: the tool within 0.02 mm of its target (a usual "in position" window).
BAND_M = 2e-5
DWELL_S = 0.6


@dataclass(frozen=True)
class CycleResult:
    robot: str
    payload_kg: float
    planner: str  # "jerk-limited (ruckig)" or "trapezoidal"
    ends: tuple  # the two tool targets (x, y, z), m
    planned_motion_s: float
    settling_s: tuple[float, float]  # at the far end, back home (nan: not within the dwell)
    end_error_mm: tuple[float, float]  # tool's distance from its target at each dwell's end
    cycle_time_s: float
    peak_current_a: tuple[float, float, float]
    rms_current_a: tuple[float, float, float]
    rated_current_a: tuple  # per drive, None where the robot file gives none
    time_at_voltage_limit_s: tuple[float, float, float]
    datasheet: object = None  # model.robot_file.Datasheet, or None
    file_payload_kg: float = 0.0  # the robot file's own [payload] mass, carried besides
    result: object = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        plain = lambda v: None if isinstance(v, float) and not math.isfinite(v) else v  # noqa
        return {"robot": self.robot, "payload_kg": self.payload_kg, "planner": self.planner,
                "ends_m": [list(map(float, e)) for e in self.ends],
                "planned_motion_s": self.planned_motion_s,
                "settling_time_s": plain(max(self.settling_s)),
                "settling_times_s": [plain(s) for s in self.settling_s],
                "end_error_mm": list(self.end_error_mm),
                "cycle_time_s": plain(self.cycle_time_s),
                "peak_current_a": list(self.peak_current_a),
                "rms_current_a": list(self.rms_current_a),
                "rated_current_a": list(self.rated_current_a),
                "within_rated_current": [None if r is None else bool(i <= r) for i, r in
                                         zip(self.rms_current_a, self.rated_current_a)],
                "time_at_voltage_limit_s": list(self.time_at_voltage_limit_s),
                **self._datasheet_dict(plain)}

    @property
    def payloads_match(self) -> bool:
        """Whether this run carries the payload the datasheet quotes its cycle at (1 g)."""
        carried = self.payload_kg + self.file_payload_kg
        return self.datasheet is not None and abs(carried - self.datasheet.payload_kg) <= 1e-3

    @property
    def datasheet_ratio(self) -> float | None:
        """Simulated cycle time over the datasheet's (None: no datasheet, not settled, or
        another payload than the datasheet's: the two would not be the same cycle)."""
        if not self.payloads_match or not math.isfinite(self.cycle_time_s):
            return None
        return self.cycle_time_s / self.datasheet.standard_cycle_s

    def _datasheet_dict(self, plain) -> dict:
        sheet = self.datasheet
        if sheet is None:
            return {"datasheet_cycle_time_s": None}
        return {"datasheet_cycle_time_s": sheet.standard_cycle_s,
                "datasheet_payload_kg": sheet.payload_kg, "datasheet_source": sheet.source,
                "carried_payload_kg": self.payload_kg + self.file_payload_kg,
                "payloads_match": self.payloads_match,
                "cycle_time_over_datasheet": self.datasheet_ratio}


def _check_length(value, name: str, low: float, high: float, what: str = "a length",
                  unit: str = "m") -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and low < value <= high):
        raise InputError(f"{name} must be {what} in ({low:g}, {high:g}] {unit}; got {value!r}")
    return float(value)


def cycle_ends(robot, width: float, center=None, elbow: str = "pos"):
    """The chord's two ends (x, y) and their joint angles (theta1, theta2) on ``elbow``."""
    w = kinematics.workspace(robot)
    if center is None:
        r = max(0.5 * (w.r_min + w.r_max), math.hypot(0.0, width / 2) + 1e-3)
        c = math.sqrt(max(r * r - (width / 2) ** 2, 0.0))
        center = (c, 0.0)
    cx, cy = (float(v) for v in center)
    ends = [(cx, cy - width / 2), (cx, cy + width / 2)]
    sols = []
    for x, y in ends:
        try:
            sol = kinematics.ik(robot, [x, y, robot.geometry.d1 - robot.geometry.d4, 0.0],
                                elbow=elbow)[0]
        except (UnreachableError, JointLimitError):
            raise InputError(f"the cycle's end ({x:.4g}, {y:.4g}) m is outside the reach of "
                             f"{robot.name} (radius {w.r_min:.4g} to {w.r_max:.4g} m): give a "
                             f"shorter --width or another --center") from None
        sols.append(np.asarray(sol.q, dtype=float)[:2])
    return ends, sols


def _segments(robot, ends_q, height: float):
    lo = robot.limits.d3[0]
    down = lo + height
    a, b = ends_q
    pts = [np.r_[a, down, 0.0], np.r_[a, lo, 0.0], np.r_[b, lo, 0.0], np.r_[b, down, 0.0],
           np.r_[b, lo, 0.0], np.r_[a, lo, 0.0], np.r_[a, down, 0.0]]
    return pts


def _move(robot, q0, q1):
    from ..motion.optimal import jerk_limited

    try:
        return jerk_limited(robot, q0, q1), "jerk-limited (ruckig)"
    except MissingDataError as exc:  # ruckig not installed (or the robot lacks rate limits)
        if "ruckig" not in str(exc):
            raise
    from ..motion.trajectory import point_to_point

    return point_to_point(robot, q0, q1), "trapezoidal"


def _rated_currents(robot) -> tuple:
    """Drives 1-3's ``rated_current`` (A) from the robot file's plant keys, None where absent."""
    if robot.plant is None:
        return (None, None, None)
    return tuple(e.rated_current for e in robot.plant.extras[:3])


def _file_payload(robot) -> float:
    payload = None if robot.plant is None else robot.plant.payload
    return 0.0 if payload is None else payload.mass


def _settling(t, err, start: float, stop: float, band: float) -> float:
    """Time after ``start`` from which err stays <= band until ``stop`` (nan: never)."""
    sel = (t >= start) & (t <= stop)
    tt, ee = t[sel], err[sel]
    outside = np.flatnonzero(ee > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == len(tt) - 1:
        return math.nan
    return float(tt[last + 1] - start)


def standard_cycle(robot, *, payload: float = 0.0, height: float = HEIGHT_M,
                   width: float = WIDTH_M, center=None, elbow: str = "pos",
                   dwell: float = DWELL_S, band: float = BAND_M,
                   dt_out: float = 2e-4) -> CycleResult:
    """Plan, simulate and measure the standard cycle (see the module doc)."""
    from ..motion.reference import concatenate, hold
    from ..sim.simulation import simulate

    robot.require_controller()
    if not (isinstance(payload, (int, float)) and math.isfinite(payload)
            and 0.0 <= payload <= 1000.0):
        raise InputError(f"payload must be a mass in [0, 1000] kg; got {payload!r}")
    stroke = robot.limits.d3[1] - robot.limits.d3[0]
    height = _check_length(height, "height", 0.0, stroke)
    width = _check_length(width, "width", 0.0, 2 * kinematics.workspace(robot).r_max)
    dwell = _check_length(dwell, "dwell", 0.0, 60.0, "a time", "s")
    if payload:
        robot = robot.with_values({"links.quill.mass": robot.links.quill.mass + payload})
    ends, ends_q = cycle_ends(robot, width, center, elbow)
    pts = _segments(robot, ends_q, height)
    moves, planner = [], ""
    for k, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        ref, planner = _move(robot, a, b)
        moves.append(ref)
        if k in (2, 5):  # the far end, and home again
            moves.append(hold(robot, b, dwell))
    ref = concatenate(moves, kind="standard cycle")
    T = [m.breaks[-1] - m.breaks[0] for m in moves]
    arrive_far = sum(T[:3])
    leave_far = arrive_far + dwell
    arrive_home = leave_far + sum(T[4:7])
    res = simulate(robot, ref, dt_out=dt_out, raise_on_failure=True)
    t = res.t
    tool = np.column_stack([res["x"], res["y"], res["z"]])
    target_far = kinematics.tool_pose(robot, pts[3])[:3]
    target_home = kinematics.tool_pose(robot, pts[6])[:3]
    err_far = np.linalg.norm(tool - target_far, axis=1)
    err_home = np.linalg.norm(tool - target_home, axis=1)
    s_far = _settling(t, err_far, arrive_far, leave_far, band)
    s_home = _settling(t, err_home, arrive_home, arrive_home + dwell, band)
    end_error = (float(np.interp(leave_far, t, err_far)) * 1e3, float(err_home[-1]) * 1e3)
    planned = sum(T) - 2 * dwell
    cycle = planned + s_far + s_home
    span = (t <= arrive_far + (s_far if math.isfinite(s_far) else dwell)) | (
        (t >= leave_far) & (t <= arrive_home + (s_home if math.isfinite(s_home) else dwell)))
    cur = np.column_stack([res[f"i{j}"] for j in (1, 2, 3)])
    volt = np.column_stack([res[f"v{j}"] for j in (1, 2, 3)])
    dt = np.gradient(t)
    vs = np.array([d.Vs for d in robot.drives])
    at_limit = tuple(float(np.sum(dt[np.abs(volt[:, j]) >= vs[j] * (1 - 1e-9)]))
                     for j in range(3))
    w = dt * span
    rms = tuple(float(math.sqrt(np.sum(w * cur[:, j] ** 2) / np.sum(w))) for j in range(3))
    return CycleResult(
        robot=robot.name, payload_kg=float(payload), planner=planner,
        ends=(tuple(target_home), tuple(target_far)), planned_motion_s=float(planned),
        settling_s=(s_far, s_home), end_error_mm=end_error, cycle_time_s=float(cycle),
        peak_current_a=tuple(float(np.max(np.abs(cur[:, j]))) for j in range(3)),
        rms_current_a=rms,
        rated_current_a=_rated_currents(robot),
        time_at_voltage_limit_s=at_limit,
        datasheet=datasheet(robot), file_payload_kg=_file_payload(robot), result=res)
