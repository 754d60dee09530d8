"""The drilling job: from a list of holes to a simulated cycle with its accuracy and time.

A job file (TOML) names the robot, the plate (surface height, safe height), the holes
(x, y, depth), the plunge (feed rate, dwell at the bottom, retract speed), the rapid moves
(profile and limits), the thrust of the drill while it is below the surface (constant, plus a
part proportional to the feed rate) and the controller (keys of the robot file's
``[controller]`` that replace the robot's).  See ``examples/drill_job.toml``.

For each hole the cycle is: rapid move at safe height (a synchronized joint move, only theta1,
theta2 and theta4 turn), settle, approach (down to ``approach`` above the surface), plunge at
the feed rate against the thrust, dwell, retract to safe height.  The hole order is as given or
optimized for the shortest cycle (``order = "shortest"``: nearest neighbour plus 2-opt on the
rapid-move times).  The whole cycle runs as one closed-loop simulation with the thrust as an
external force on d3 (``simulate(..., thrust=(d3_surface, F0, C))``).

Heights are tool-point z values of the robot's base frame (z = d1 - d3 - d4, MODEL.md eq. 5):
the quill stroke d3 in [d3_min, d3_max] reaches z in [d1 - d4 - d3_max, d1 - d4 - d3_min].
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..motion import trajectory
from ..common.errors import InputError, JointLimitError, ScarasimError, UnreachableError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ORDERS = ("given", "shortest")
CONTROLLER_TYPES = ("pd", "pid")
#: Integral gains used by ``controller="pid"`` when neither the job nor the robot gives ki:
#: only the quill, whose thrust and gravity are the constant loads a PD cannot hold.
#: ki3 / kp3 = 20 1/s: the integral settles in about 0.25 s, well inside a plunge.
DEFAULT_PID_KI = (0.0, 0.0, 60000.0)
#: Integrator tolerances of the cycle simulation.  The thrust switches on where the tool
#: meets the plate, and a PD quill that cannot yet push through rests on the surface there (a
#: sliding mode): at simulate's default atol that costs some 10^5 steps per hole.  Ten times
#: that atol keeps every per-hole error within 1e-6 mm of a run at rtol 1e-9 (tests) with a
#: seventh of the steps.
CYCLE_RTOL = 1e-7
CYCLE_ATOL_SCALE = 10.0


class JobError(InputError):
    """A drilling job that cannot run: a bad key, an unreachable hole, too much thrust ..."""


# --------------------------------------------------------------------------- the job


@dataclass(frozen=True)
class Hole:
    """A hole of the job: position of its centre on the plate and its depth (m)."""

    number: int  # 1-based, as listed in the job file
    x: float
    y: float
    depth: float


@dataclass(frozen=True)
class Job:
    """A validated drilling job.  ``robot`` is the job's robot with the job's
    ``[controller]`` keys applied."""

    name: str
    source: str
    robot: Any  # scarasim.Robot
    holes: tuple[Hole, ...]
    elbow: str = "pos"
    order: str = "given"
    surface_z: float = 0.0  # m, plate surface (tool-point z)
    safe_z: float = 0.0  # m, height of the rapid moves
    approach: float = 0.002  # m above the surface where the plunge starts
    feed: float = 0.01  # m/s, plunge speed
    dwell: float = 0.2  # s at the bottom
    retract_speed: float | None = None  # m/s; None: the rapid limit of d3
    rapid_profile: str = "trapezoidal"
    rapid_velocity: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    rapid_acceleration: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    settle: float = 0.0  # s at safe height after each rapid move
    thrust_force: float = 0.0  # N, F0
    thrust_per_feed: float = 0.0  # N s/m, C
    home: tuple[float, float] | None = None  # (x, y); None: above the first listed hole
    return_home: bool = False
    theta4: float = 0.0  # rad, tool angle joint, held
    tol_xy_mm: float = 0.05
    tol_depth_mm: float = 0.1
    max_saturation_fraction: float = 0.10
    dt_out: float = 1e-3  # s, output sample spacing
    #: the job's [controller] keys as (key, value) pairs, lists as tuples: immutable and
    #: picklable (sweeps send jobs to worker processes)
    controller: tuple[tuple[str, Any], ...] = ()

    @property
    def controller_overrides(self) -> dict[str, Any]:
        """The job's [controller] keys as a robot-file table (lists again)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.controller}

    @property
    def d3_surface(self) -> float:
        """Quill stroke at which the tool touches the plate, m."""
        g = self.robot.geometry
        return g.d1 - self.surface_z - g.d4

    def d3_at(self, z: float) -> float:
        """Quill stroke that puts the tool point at height z, m."""
        g = self.robot.geometry
        return g.d1 - z - g.d4


_TOP_KEYS = ("name", "robot", "elbow", "order", "home", "return_home", "theta4", "plate",
             "drilling", "rapid", "thrust", "controller", "tolerance", "output", "holes")


class _Reader:
    """Reads and checks job-file values; every message names the file, key, value, allowed."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, value: Any, allowed: str) -> JobError:
        shown = "missing" if value is _MISSING else f"= {value!r}"
        return JobError(f"{self.source}: {key} {shown}: {allowed}")

    def only(self, table: Mapping, where: str, allowed) -> None:
        for key in table:
            if key not in allowed:
                raise JobError(f"{self.source}: unknown key '{key}' in {where}; allowed: "
                               f"{', '.join(allowed)}")

    def table(self, data: Mapping, key: str, required: bool = True) -> dict:
        if key not in data:
            if required:
                raise JobError(f"{self.source}: section [{key}] missing")
            return {}
        value = data[key]
        if not isinstance(value, dict):
            raise self.fail(f"[{key}]", value, "must be a table")
        return value

    def number(self, data: Mapping, where: str, key: str, *, default: Any = None,
               positive: bool = False, minimum: float | None = None,
               maximum: float | None = None, unit: str = "") -> float:
        name = f"{where} {key}" if where else key
        value = data.get(key, _MISSING if default is None else default)
        u = f" {unit}" if unit else ""
        if value is _MISSING:
            raise self.fail(name, value, f"required: a number{u}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise self.fail(name, value, f"must be a finite number{u}")
        value = float(value)
        if positive and not value > 0:
            raise self.fail(name, value, f"must be > 0{u}")
        if minimum is not None and value < minimum:
            raise self.fail(name, value, f"must be >= {minimum:g}{u}")
        if maximum is not None and value > maximum:
            raise self.fail(name, value, f"must be <= {maximum:g}{u}")
        return value

    def choice(self, data: Mapping, where: str, key: str, allowed, default: str) -> str:
        value = data.get(key, default)
        if value not in allowed:
            name = f"{where} {key}" if where else key
            raise self.fail(name, value, f"must be one of {', '.join(allowed)}")
        return value

    def boolean(self, data: Mapping, where: str, key: str, default: bool) -> bool:
        value = data.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(f"{where} {key}" if where else key, value, "must be true or false")
        return value

    def vector(self, data: Mapping, where: str, key: str, n: int, *, positive: bool,
               unit: str) -> tuple[float, ...] | None:
        if key not in data:
            return None
        value = data[key]
        ok = (isinstance(value, list) and len(value) == n
              and all(not isinstance(x, bool) and isinstance(x, (int, float))
                      and math.isfinite(x) and (x > 0 or not positive) for x in value))
        if not ok:
            name = f"{where} {key}" if where else key
            raise self.fail(name, value, f"must be {n} finite numbers"
                                         f"{' > 0' if positive else ''} ({unit})")
        return tuple(float(x) for x in value)


_MISSING = object()


def load_job(path) -> Job:
    """Read and validate a job file (TOML).

    Every key is checked (an unknown key, a wrong type or a value out of range names the file,
    the key, the value and what is allowed); then the holes are checked against the robot:
    reachable on the job's elbow branch within the joint limits, and inside the quill stroke
    from the safe height down to the bottom of the hole; and the thrust against what the quill
    drive can push at the feed rate.  All of it before anything is simulated.
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise JobError(f"job file '{path}': no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise JobError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise JobError(f"{path}: cannot read: {exc.strerror}") from None
    return job_from_dict(data, source=str(path), base_dir=path.parent)


def job_from_dict(data: Mapping[str, Any], *, source: str = "<job>",
                  base_dir: Path | None = None) -> Job:
    """Validate a parsed job description (see :func:`load_job`)."""
    from ..model.robot import load_robot, preset_names

    rd = _Reader(source)
    rd.only(data, "the top level", _TOP_KEYS)
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise rd.fail("name", name, "must be a string")
    robot_ref = data.get("robot", "paper")
    if not isinstance(robot_ref, str):
        raise rd.fail("robot", robot_ref, f"must be a preset name ({', '.join(preset_names())}) "
                                          "or a robot TOML file")
    if robot_ref not in preset_names() and base_dir is not None \
            and not Path(robot_ref).is_absolute():
        candidate = base_dir / robot_ref
        if candidate.is_file():
            robot_ref = str(candidate)
    try:
        robot = load_robot(robot_ref)
    except ScarasimError as exc:
        raise JobError(f"{source}: robot = {data.get('robot', 'paper')!r}: {exc}") from None
    try:
        robot.require_dynamics()
    except ScarasimError as exc:
        raise JobError(f"{source}: robot = {data.get('robot', 'paper')!r} cannot drill: "
                       f"{exc}") from None
    elbow = rd.choice(data, "", "elbow", ("pos", "neg"), "pos")
    order = rd.choice(data, "", "order", ORDERS, "given")
    theta4 = rd.number(data, "", "theta4", default=0.0, unit="rad")
    return_home = rd.boolean(data, "", "return_home", False)
    home = None
    if "home" in data:
        home = rd.vector(data, "", "home", 2, positive=False, unit="x, y in m")

    plate = rd.table(data, "plate")
    rd.only(plate, "[plate]", ("surface_z", "safe_z", "approach"))
    surface_z = rd.number(plate, "[plate]", "surface_z", unit="m (tool-point z of the plate top)")
    safe_z = rd.number(plate, "[plate]", "safe_z", unit="m (tool-point z of the rapid moves)")
    if not safe_z > surface_z:
        raise rd.fail("[plate] safe_z", safe_z, f"must be above the plate surface "
                                                f"surface_z = {surface_z:g} m")
    approach = rd.number(plate, "[plate]", "approach", default=0.002, minimum=0.0, unit="m")
    if approach > safe_z - surface_z:
        raise rd.fail("[plate] approach", approach, f"must be <= safe_z - surface_z = "
                                                    f"{safe_z - surface_z:g} m")

    dr = rd.table(data, "drilling")
    rd.only(dr, "[drilling]", ("feed", "dwell", "retract_speed"))
    feed = rd.number(dr, "[drilling]", "feed", positive=True, unit="m/s (plunge speed)")
    dwell = rd.number(dr, "[drilling]", "dwell", default=0.2, minimum=0.0, unit="s")
    retract = (rd.number(dr, "[drilling]", "retract_speed", positive=True, unit="m/s")
               if "retract_speed" in dr else None)

    rp = rd.table(data, "rapid", required=False)
    rd.only(rp, "[rapid]", ("profile", "velocity", "acceleration", "velocity_scale",
                            "acceleration_scale", "settle"))
    profile = rd.choice(rp, "[rapid]", "profile", trajectory.PROFILES, "trapezoidal")
    v_abs = rd.vector(rp, "[rapid]", "velocity", 4, positive=True,
                      unit="rad/s, rad/s, m/s, rad/s")
    a_abs = rd.vector(rp, "[rapid]", "acceleration", 4, positive=True,
                      unit="rad/s^2, rad/s^2, m/s^2, rad/s^2")
    v_scale = rd.number(rp, "[rapid]", "velocity_scale", default=1.0, positive=True, maximum=1.0)
    a_scale = rd.number(rp, "[rapid]", "acceleration_scale", default=1.0, positive=True,
                        maximum=1.0)
    settle = rd.number(rp, "[rapid]", "settle", default=0.0, minimum=0.0, unit="s")
    if v_abs is None or a_abs is None:
        try:
            v_rob, a_rob = trajectory.rate_limits(robot)
        except ScarasimError as exc:
            raise JobError(f"{source}: [rapid] velocity and acceleration not given and {exc}") \
                from None
        v_abs = tuple(v_rob) if v_abs is None else v_abs
        a_abs = tuple(a_rob) if a_abs is None else a_abs
    rapid_v = tuple(float(x) * v_scale for x in v_abs)
    rapid_a = tuple(float(x) * a_scale for x in a_abs)

    th = rd.table(data, "thrust", required=False)
    rd.only(th, "[thrust]", ("force", "per_feed"))
    f0 = rd.number(th, "[thrust]", "force", default=0.0, minimum=0.0, unit="N")
    c_feed = rd.number(th, "[thrust]", "per_feed", default=0.0, minimum=0.0, unit="N s/m")

    ctl = rd.table(data, "controller", required=False)
    robot = _with_controller(robot, ctl, source)

    tol = rd.table(data, "tolerance", required=False)
    rd.only(tol, "[tolerance]", ("xy_mm", "depth_mm", "saturation_fraction"))
    tol_xy = rd.number(tol, "[tolerance]", "xy_mm", default=0.05, positive=True, unit="mm")
    tol_depth = rd.number(tol, "[tolerance]", "depth_mm", default=0.1, positive=True, unit="mm")
    sat = rd.number(tol, "[tolerance]", "saturation_fraction", default=0.10, minimum=0.0,
                    maximum=1.0)
    out = rd.table(data, "output", required=False)
    rd.only(out, "[output]", ("dt",))
    dt_out = rd.number(out, "[output]", "dt", default=1e-3, positive=True, maximum=0.1, unit="s")

    raw_holes = data.get("holes", _MISSING)
    if not isinstance(raw_holes, list) or not raw_holes:
        raise rd.fail("[[holes]]", raw_holes, "at least one hole: [[holes]] tables with x, y "
                                               "(m) and depth (m)")
    holes = []
    for n, h in enumerate(raw_holes, start=1):
        where = f"hole {n}"
        if not isinstance(h, dict):
            raise rd.fail(where, h, "must be a table with x, y, depth")
        rd.only(h, f"[[holes]] {where}", ("x", "y", "depth"))
        holes.append(Hole(number=n, x=rd.number(h, where, "x", unit="m"),
                          y=rd.number(h, where, "y", unit="m"),
                          depth=rd.number(h, where, "depth", positive=True, unit="m")))
    job = Job(name=name, source=source, robot=robot, holes=tuple(holes), elbow=elbow,
              order=order, surface_z=surface_z, safe_z=safe_z, approach=approach, feed=feed,
              dwell=dwell, retract_speed=retract, rapid_profile=profile, rapid_velocity=rapid_v,
              rapid_acceleration=rapid_a, settle=settle, thrust_force=f0, thrust_per_feed=c_feed,
              home=home, return_home=return_home, theta4=theta4, tol_xy_mm=tol_xy,
              tol_depth_mm=tol_depth, max_saturation_fraction=sat, dt_out=dt_out,
              controller=tuple((k, tuple(v) if isinstance(v, list) else v)
                               for k, v in ctl.items()))
    check_job(job)
    return job


def _with_controller(robot, overrides: Mapping[str, Any], source: str, *,
                     type_override: str | None = None):
    """The robot with some [controller] keys replaced (validated like a robot file)."""
    from ..model.robot import robot_from_dict

    if not overrides and type_override is None:
        robot.require_controller()
        return robot
    data = robot.to_dict()
    ctl = dict(data.get("controller", {}))
    ctl.update(overrides)
    if type_override is not None:
        ctl["type"] = type_override
    # switching the type: a PD drops the robot's ki; a PID without ki gets DEFAULT_PID_KI
    if ctl.get("type", "pd") == "pd" and "ki" not in overrides:
        ctl.pop("ki", None)
    elif ctl.get("type") == "pid" and ("ki" not in ctl or not isinstance(ctl["ki"], list)
                                       or not any(float(k) > 0 for k in ctl["ki"])):
        if "ki" not in overrides:
            ctl["ki"] = list(DEFAULT_PID_KI)
    data["controller"] = ctl
    try:
        new = robot_from_dict(data, source=f"{source} [controller] on robot '{robot.name}'")
    except ScarasimError as exc:
        raise JobError(str(exc)) from None
    new.require_controller()
    return new


def quill_force_available(robot, speed: float) -> float:
    """Largest downward force (N) the quill drive produces while moving down at ``speed``
    (m/s): at the supply voltage, less the back-EMF and friction at that speed."""
    d = robot.drives[2]
    i = (d.Vs - d.Ke * d.k * speed) / d.R
    return d.k * d.efficiency * d.KT * i - d.B * d.k ** 2 * speed


def check_job(job: Job) -> None:
    """Every hole reachable and inside the quill stroke; the thrust within the quill drive.

    Raises JobError naming the hole (its number and position) or the field."""
    robot = job.robot
    lo, hi = robot.limits.d3
    d3_safe = job.d3_at(job.safe_z)
    if d3_safe < lo - 1e-12:
        raise JobError(f"{job.source}: [plate] safe_z = {job.safe_z:g} m needs d3 = "
                       f"{d3_safe:.6g} m, above the quill stroke [{lo:g}, {hi:g}] m "
                       f"(highest tool-point z: {job.robot.geometry.d1 - lo - job.robot.geometry.d4:g} m)")
    for hole in job.holes:
        d3_bottom = job.d3_at(job.surface_z - hole.depth)
        if d3_bottom > hi + 1e-12:
            raise JobError(f"{job.source}: hole {hole.number} (x = {hole.x:g}, y = {hole.y:g} m): "
                           f"depth = {hole.depth:g} m puts the tool at z = "
                           f"{job.surface_z - hole.depth:.6g} m, d3 = {d3_bottom:.6g} m, beyond "
                           f"the quill stroke [{lo:g}, {hi:g}] m (deepest: "
                           f"{hi - job.d3_surface:.6g} m below this plate)")
        hole_xy_configuration(job, hole.x, hole.y, what=f"hole {hole.number}")
    if job.home is not None:
        hole_xy_configuration(job, job.home[0], job.home[1], what="home")
    g = robot.gravity * robot.links.quill.mass
    thrust = job.thrust_force + job.thrust_per_feed * job.feed
    available = quill_force_available(robot, job.feed)
    if thrust - g > available:
        raise JobError(
            f"{job.source}: [thrust] force = {job.thrust_force:g} N + per_feed = "
            f"{job.thrust_per_feed:g} N s/m x feed {job.feed:g} m/s = {thrust:.4g} N is more than "
            f"the quill drive can push: at most {available:.4g} N at that feed (stall force "
            f"{quill_force_available(robot, 0.0):.4g} N at {robot.drives[2].Vs:g} V) plus the "
            f"quill's weight {g:.4g} N")


def hole_xy_configuration(job: Job, x: float, y: float, *, what: str) -> np.ndarray:
    """(theta1, theta2) of the tool over (x, y) on the job's elbow branch, within the limits."""
    robot = job.robot
    z = job.safe_z
    try:
        sols = robot.ik([x, y, z, 0.0], elbow=job.elbow)
    except (UnreachableError, JointLimitError) as exc:
        raise JobError(f"{job.source}: {what} (x = {x:g}, y = {y:g} m) is outside the workspace "
                       f"on elbow '{job.elbow}': {exc}") from None
    sol = sols[0]
    if not sol.within_limits:
        raise JobError(f"{job.source}: {what} (x = {x:g}, y = {y:g} m) is outside the workspace "
                       f"on elbow '{job.elbow}': {', '.join(sol.violations)}")
    from ..model.kinematics import SINGULAR_SIN_TOL

    if abs(math.sin(sol.q[1])) < 1e3 * SINGULAR_SIN_TOL:
        raise JobError(f"{job.source}: {what} (x = {x:g}, y = {y:g} m) sits at a singular "
                       f"configuration (theta2 = {sol.q[1]:.4g} rad: arm stretched or folded)")
    return np.array(sol.q[:2])


# --------------------------------------------------------------------------- hole order


def _rapid_time_matrix(job: Job, xy_q: np.ndarray) -> np.ndarray:
    """Rapid-move times (s) between all pairs of (theta1, theta2) configurations, (n, n):
    the closed forms of trajectory.point_to_point with the job's profile and limits."""
    v = np.asarray(job.rapid_velocity[:2])
    a = np.asarray(job.rapid_acceleration[:2])
    d = np.abs(xy_q[:, None, :] - xy_q[None, :, :])  # (n, n, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        if job.rapid_profile == "quintic":
            t = np.maximum(trajectory.QUINTIC_PEAK_VELOCITY * d / v,
                           np.sqrt(trajectory.QUINTIC_PEAK_ACCELERATION * d / a))
            return np.max(t, axis=-1)
        v_s = np.min(np.where(d > 0, v / d, np.inf), axis=-1)
        a_s = np.min(np.where(d > 0, a / d, np.inf), axis=-1)
        tri = v_s * v_s / a_s >= 1.0
        t = np.where(tri, 2.0 / np.sqrt(a_s), 1.0 / v_s + v_s / a_s)
    return np.where(np.isfinite(t), t, 0.0)


def route_cost(cost: np.ndarray, order, *, start: int, end: int | None = None) -> float:
    """Sum of cost[a, b] along start -> order[0] -> ... -> order[-1] (-> end)."""
    seq = [start, *order] + ([end] if end is not None else [])
    return float(sum(cost[a, b] for a, b in zip(seq[:-1], seq[1:])))


def _two_opt(cost: np.ndarray, order: list[int], start: int, end: int | None) -> list[int]:
    """2-opt on an open route from a fixed start (and optionally a fixed end): reverse
    stretches while that shortens the route.  Never lengthens it."""
    order = list(order)
    n = len(order)
    improved = True
    while improved:
        improved = False
        for i in range(n - 1):
            for j in range(i + 1, n):
                a = start if i == 0 else order[i - 1]
                b, c = order[i], order[j]
                dn = order[j + 1] if j + 1 < n else end
                before = cost[a, b] + (cost[c, dn] if dn is not None else 0.0)
                after = cost[a, c] + (cost[b, dn] if dn is not None else 0.0)
                if after < before - 1e-12:
                    order[i:j + 1] = order[i:j + 1][::-1]
                    improved = True
    return order


def shortest_order(cost: np.ndarray, *, start: int, end: int | None = None) -> list[int]:
    """Visit order of the nodes other than start (and end) with a short total cost:
    nearest neighbour then 2-opt, compared with 2-opt of the index order; the better of the
    two, so never longer than the index order."""
    nodes = [k for k in range(len(cost)) if k != start and k != end]
    candidates = [_two_opt(cost, nodes, start, end)]
    left = list(nodes)
    here = start
    nn = []
    while left:
        nxt = min(left, key=lambda k: (cost[here, k], k))
        nn.append(nxt)
        left.remove(nxt)
        here = nxt
    candidates.append(_two_opt(cost, nn, start, end))
    return min(candidates, key=lambda o: route_cost(cost, o, start=start, end=end))


# --------------------------------------------------------------------------- the cycle


@dataclass(frozen=True)
class HolePlan:
    """Where and when a hole is drilled in the planned cycle (times in s from the start)."""

    hole: Hole
    q_safe: np.ndarray  # (4,) above the hole at safe height
    q_bottom: np.ndarray  # (4,) at the bottom
    t_start: float  # start of the rapid move towards it
    t_plunge: float  # start of the plunge at the feed rate
    t_dwell_end: float  # end of the dwell at the bottom: where the accuracy is measured
    t_end: float  # end of the retract


@dataclass(frozen=True)
class CyclePlan:
    reference: trajectory.Reference
    holes: tuple[HolePlan, ...]
    order: tuple[int, ...]  # hole numbers in drilling order
    rapid_time_s: float  # total of the rapid moves between holes (the part the order changes)
    route_length_mm: float  # x-y length of the straight lines between the visited points


def plan_cycle(job: Job, *, order: str | None = None) -> CyclePlan:
    """The joint reference of the whole cycle and the time of each hole's phases."""
    order = job.order if order is None else order
    if order not in ORDERS:
        raise JobError(f"order must be one of {', '.join(ORDERS)}; got {order!r}")
    robot = job.robot
    q12 = np.array([hole_xy_configuration(job, h.x, h.y, what=f"hole {h.number}")
                    for h in job.holes])
    home_xy = (job.home if job.home is not None else (job.holes[0].x, job.holes[0].y))
    q_home = hole_xy_configuration(job, *home_xy, what="home")
    nodes = np.vstack([q_home[None, :], q12])  # node 0 is home
    cost = _rapid_time_matrix(job, nodes)
    end = 0 if job.return_home else None
    if order == "shortest":
        visit = shortest_order(cost, start=0, end=end)
    else:
        visit = list(range(1, len(nodes)))
    v = np.asarray(job.rapid_velocity)
    a = np.asarray(job.rapid_acceleration)
    d3_safe, d3_approach = job.d3_at(job.safe_z), job.d3_at(job.surface_z + job.approach)

    def q_at(node: int, d3: float) -> np.ndarray:
        return np.array([nodes[node][0], nodes[node][1], d3, job.theta4])

    def move(q0, q1, vel=v, acc=a):
        return trajectory.point_to_point(robot, q0, q1, profile=job.rapid_profile,
                                         velocity=vel, acceleration=acc)

    pieces = []
    t = 0.0
    here = q_at(0, d3_safe)
    hole_plans = []
    rapid_total = 0.0
    xy_prev = np.array(home_xy, dtype=float)
    route = 0.0

    def add(ref):
        nonlocal t
        pieces.append(ref)
        t += float(ref.breaks[-1] - ref.breaks[0])

    for node in visit:
        hole = job.holes[node - 1]
        t_start = t
        q_safe = q_at(node, d3_safe)
        if np.any(q_safe != here):
            ref = move(here, q_safe)
            rapid_total += float(ref.breaks[-1])
            add(ref)
        if job.settle > 0:
            add(trajectory.hold(robot, q_safe, job.settle))
        q_app = q_at(node, d3_approach)
        if d3_approach != d3_safe:
            add(move(q_safe, q_app))
        t_plunge = t
        q_bot = q_at(node, job.d3_at(job.surface_z - hole.depth))
        feed_v = v.copy()
        feed_v[2] = job.feed
        add(trajectory.point_to_point(robot, q_app, q_bot, profile="trapezoidal",
                                      velocity=feed_v, acceleration=a))
        if job.dwell > 0:
            add(trajectory.hold(robot, q_bot, job.dwell))
        t_dwell_end = t
        ret_v = v.copy()
        if job.retract_speed is not None:
            ret_v[2] = job.retract_speed
        add(move(q_bot, q_safe, vel=ret_v))
        here = q_safe
        hole_plans.append(HolePlan(hole=hole, q_safe=q_safe, q_bottom=q_bot, t_start=t_start,
                                   t_plunge=t_plunge, t_dwell_end=t_dwell_end, t_end=t))
        route += float(np.hypot(hole.x - xy_prev[0], hole.y - xy_prev[1]))
        xy_prev = np.array([hole.x, hole.y])
    if job.return_home:
        q_end = q_at(0, d3_safe)
        if np.any(q_end != here):
            ref = move(here, q_end)
            rapid_total += float(ref.breaks[-1])
            add(ref)
        route += float(np.hypot(home_xy[0] - xy_prev[0], home_xy[1] - xy_prev[1]))
    reference = trajectory.concatenate(pieces, kind="drilling-cycle")
    return CyclePlan(reference=reference, holes=tuple(hole_plans),
                     order=tuple(job.holes[k - 1].number for k in visit),
                     rapid_time_s=rapid_total, route_length_mm=route * 1e3)


# --------------------------------------------------------------------------- simulation


@dataclass(frozen=True)
class HoleResult:
    """Accuracy and effort of one hole (errors at the end of the dwell)."""

    number: int
    x: float
    y: float
    depth: float
    x_reached: float
    y_reached: float
    z_reached: float
    xy_error_mm: float  # distance of the tool point from the hole centre
    x_error_mm: float
    y_error_mm: float
    depth_error_mm: float  # z reached - z wanted: > 0 the hole is too shallow
    time_s: float  # from the start of the rapid move to it to the end of the retract
    t_start_s: float
    t_dwell_end_s: float
    peak_current_a: tuple[float, float, float]
    saturated_time_s: tuple[float, float, float]

    def as_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class JobResult:
    """A simulated drilling cycle: per-hole records, summary, and the closed-loop Result."""

    job: Job
    plan: CyclePlan
    holes: tuple[HoleResult, ...]
    summary: dict[str, Any]  # plain JSON-ready values (see simulate_job)
    result: Any  # scarasim.sim.simulation.Result

    @property
    def success(self) -> bool:
        return bool(self.summary["success"])

    @property
    def message(self) -> str:
        """"ok", or the causes of failure joined."""
        return str(self.summary["message"])


def _controller_text(robot) -> str:
    c = robot.controller
    parts = [c.type.upper()]
    if c.type == "pid":
        parts.append(f"ki = {list(c.ki)}, anti-windup {c.anti_windup}")
    if c.gravity_feedforward:
        parts.append("gravity feed-forward")
    if c.force_feedforward:
        parts.append("thrust feed-forward")
    return ", ".join(parts)


def simulate_job(job: Job, *, robot=None, order: str | None = None, controller=None,
                 rtol: float = CYCLE_RTOL, atol_scale: float = CYCLE_ATOL_SCALE) -> JobResult:
    """Plan and simulate the whole cycle in closed loop; measure every hole.

    Parameters
    ----------
    job : Job from :func:`load_job`
    robot : Robot, optional, instead of the job file's robot (e.g. a variant in a sweep); the
        job's [controller] keys are applied on top of it, as they are on the job's own robot
        (so a key the job sets, such as ki, is the job's: change it with ``controller=``)
    order : "given" or "shortest" (default: the job's)
    controller : "pd" or "pid", or a mapping of [controller] keys, replacing the robot's
        (``"pid"`` without ki anywhere uses :data:`DEFAULT_PID_KI`)
    rtol, atol_scale : integrator tolerances: rtol, and the factor on simulate's default atol

    Returns
    -------
    JobResult; ``summary["success"]`` is False, with the causes in ``summary["failures"]``,
    when a hole misses its tolerance, a drive sits at its supply voltage for more than the
    allowed fraction of the cycle, or the simulation fails.
    """
    from ..sim.simulation import simulate

    if robot is not None:
        job = replace(job, robot=_with_controller(robot, job.controller_overrides, job.source))
        check_job(job)
    if controller is not None:
        if isinstance(controller, str):
            if controller not in CONTROLLER_TYPES:
                raise JobError(f"controller must be one of {', '.join(CONTROLLER_TYPES)}; "
                               f"got {controller!r}")
            new = _with_controller(job.robot, {}, job.source, type_override=controller)
        else:
            new = _with_controller(job.robot, dict(controller), job.source)
        job = replace(job, robot=new)
    plan = plan_cycle(job, order=order)
    ref = plan.reference
    from ..sim.simulation import DEFAULT_ATOL

    res = simulate(job.robot, ref, dt_out=job.dt_out,
                   thrust=(job.d3_surface, job.thrust_force, job.thrust_per_feed),
                   rtol=rtol, atol=DEFAULT_ATOL * atol_scale)
    return _measure(job, plan, res)


def _measure(job: Job, plan: CyclePlan, res) -> JobResult:
    robot = job.robot
    t = res.t
    dt = np.diff(t)
    vs = np.array([d.Vs for d in robot.drives])
    sat_on = np.stack([np.abs(res[f"v{j}"]) >= vs[j - 1] * (1 - 1e-12) for j in (1, 2, 3)],
                      axis=1).astype(float)
    holes = []
    failures = []
    for hp in plan.holes:
        h = hp.hole
        k = int(np.clip(np.searchsorted(t, hp.t_dwell_end - 0.5 * job.dt_out), 0, len(t) - 1))
        if t[-1] < hp.t_dwell_end - job.dt_out:  # the run stopped early
            break
        x, y, z = float(res["x"][k]), float(res["y"][k]), float(res["z"][k])
        z_want = job.surface_z - h.depth
        win = (t >= hp.t_start - 1e-12) & (t <= hp.t_end + 1e-12)
        wi = np.flatnonzero(win)
        peak = tuple(float(np.max(np.abs(res[f"i{j}"][win]))) for j in (1, 2, 3))
        if wi.size > 1:
            seg = sat_on[wi[0]:wi[-1] + 1]
            sat = tuple(float(np.sum(0.5 * (seg[1:, j] + seg[:-1, j]) * dt[wi[0]:wi[-1]]))
                        for j in range(3))
        else:
            sat = (0.0, 0.0, 0.0)
        rec = HoleResult(number=h.number, x=h.x, y=h.y, depth=h.depth, x_reached=x,
                         y_reached=y, z_reached=z,
                         xy_error_mm=float(math.hypot(x - h.x, y - h.y) * 1e3),
                         x_error_mm=(x - h.x) * 1e3, y_error_mm=(y - h.y) * 1e3,
                         depth_error_mm=(z - z_want) * 1e3, time_s=hp.t_end - hp.t_start,
                         t_start_s=hp.t_start, t_dwell_end_s=hp.t_dwell_end,
                         peak_current_a=peak, saturated_time_s=sat)
        holes.append(rec)
        if rec.xy_error_mm > job.tol_xy_mm:
            failures.append(f"hole {h.number}: x-y error {rec.xy_error_mm:.4g} mm > "
                            f"{job.tol_xy_mm:g} mm")
        if abs(rec.depth_error_mm) > job.tol_depth_mm:
            why = "too shallow: the quill stops short against the thrust" \
                if rec.depth_error_mm > 0 else "too deep"
            failures.append(f"hole {h.number}: depth error {rec.depth_error_mm:+.4g} mm beyond "
                            f"+-{job.tol_depth_mm:g} mm ({why})")
    cycle = float(plan.reference.breaks[-1])
    s = res.summary
    sat_total = [float(v) for v in s["saturated_time_s"]]
    frac = [v / cycle for v in sat_total]
    for j, f in enumerate(frac, start=1):
        if f > job.max_saturation_fraction:
            failures.append(f"motor {j} at its supply voltage for {100 * f:.1f} % of the cycle "
                            f"(allowed {100 * job.max_saturation_fraction:g} %)")
    d = robot.drives[2]
    pd_droop = (d.R * (job.thrust_force - robot.links.quill.mass * robot.gravity)
                / (d.k * d.efficiency * d.KT) / robot.controller.kp[2])
    ctl = robot.controller
    if any("too shallow" in f for f in failures) and ctl.type == "pd" \
            and not ctl.force_feedforward:
        failures.append(f"a PD quill settles {pd_droop * 1e3:.4g} mm short under the "
                        f"{job.thrust_force:g} N thrust (R3 (F0 - m3 g) / (k3 eta3 KT3 Kp3)): "
                        "use type = 'pid' or force_feedforward in the job's [controller]")
    if not res.success:
        failures.insert(0, f"simulation failed: {res.message}")
    if len(holes) < len(plan.holes) and res.success:  # pragma: no cover - a guard
        failures.append("the simulation ended before every hole was drilled")
    xy_err = [h.xy_error_mm for h in holes]
    dep_err = [abs(h.depth_error_mm) for h in holes]
    ok_holes = sum(1 for h in holes if h.xy_error_mm <= job.tol_xy_mm
                   and abs(h.depth_error_mm) <= job.tol_depth_mm)
    summary = {
        "job": job.name,
        "robot": robot.name,
        "controller": _controller_text(robot),
        "order": list(plan.order),
        "n_holes": len(plan.holes),
        "holes_ok": ok_holes,
        "cycle_time_s": cycle,
        "rapid_time_s": plan.rapid_time_s,
        "route_length_mm": plan.route_length_mm,
        "max_position_error_mm": float(max(xy_err)) if xy_err else float("nan"),
        "max_depth_error_mm": float(max(dep_err)) if dep_err else float("nan"),
        "peak_current_a": [float(v) for v in s["peak_current_a"]],
        "peak_voltage_v": [float(v) for v in s["peak_voltage_v"]],
        "saturated_time_s": sat_total,
        "saturated_fraction": frac,
        "supply_energy_j": float(s["supply_energy_j"]),
        "max_tracking_error_d3_mm": float(s["max_tracking_error_d3_m"]) * 1e3,
        "pd_steady_depth_error_mm": pd_droop * 1e3,
        "thrust_n": [job.thrust_force, job.thrust_per_feed],
        "tolerance": {"xy_mm": job.tol_xy_mm, "depth_mm": job.tol_depth_mm,
                      "saturation_fraction": job.max_saturation_fraction},
        "wall_time_s": float(s["wall_time_s"]),
        "success": not failures,
        "failures": failures,
        "message": "ok" if not failures else "; ".join(failures),
    }
    return JobResult(job=job, plan=plan, holes=tuple(holes), summary=summary, result=res)


# --------------------------------------------------------------------------- outputs


HOLE_COLUMNS = ("number", "x", "y", "depth", "x_reached", "y_reached", "z_reached",
                "xy_error_mm", "x_error_mm", "y_error_mm", "depth_error_mm", "time_s",
                "t_start_s", "t_dwell_end_s",
                "peak_current1_a", "peak_current2_a", "peak_current3_a",
                "saturated_time1_s", "saturated_time2_s", "saturated_time3_s")


def holes_csv_text(result: JobResult) -> str:
    """One line per hole, in drilling order (columns :data:`HOLE_COLUMNS`, SI and mm)."""
    lines = [",".join(HOLE_COLUMNS)]
    for h in result.holes:
        values = [str(h.number)] + [f"{getattr(h, c):.9g}" for c in HOLE_COLUMNS[1:14]]
        values += [f"{v:.9g}" for v in (*h.peak_current_a, *h.saturated_time_s)]
        lines.append(",".join(values))
    return "\n".join(lines) + "\n"


def result_json(result: JobResult) -> dict[str, Any]:
    """Summary and per-hole records as plain JSON-ready values (the CLI's --json)."""
    out = {"holes": [h.as_dict() for h in result.holes]}
    out.update(dict(result.summary))
    return out


def write_outputs(result: JobResult, out_dir, *, figures: bool = True) -> list[str]:
    """Write DIR/holes.csv, DIR/summary.json, DIR/timeseries.csv, DIR/kinematic.csv and the
    figures (DIR/plate.png and the closed-loop set), each atomically.  Returns the names."""
    import json

    from ..common.fileio import write_text
    from ..sim.simulation import kinematic_run

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    write_text(out / "holes.csv", holes_csv_text(result))
    written.append("holes.csv")
    write_text(out / "timeseries.csv", result.result.to_csv_text())
    written.append("timeseries.csv")
    kin = kinematic_run(result.job.robot, result.plan.reference, t_end=result.result.t[-1],
                        dt_out=result.job.dt_out)
    write_text(out / "kinematic.csv", kin.to_csv_text())
    written.append("kinematic.csv")
    if figures:
        from ..views import drill_plotting, plotting

        written.append(drill_plotting.save_plate_figure(result, out / "plate.png"))
        written += plotting.save_case_figures(result.result, kin, result.job.robot, out,
                                              f"{result.job.name}: drilling cycle "
                                              f"({result.summary['controller']})")
    summary = result_json(result)
    summary["files"] = written + ["summary.json"]
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    written.append("summary.json")
    return written
