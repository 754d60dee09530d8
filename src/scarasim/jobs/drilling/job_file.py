"""The job file: reading it into a :class:`Job` and checking it against the robot.

A job file (TOML) names the robot, the plate (surface height, safe height), the holes
(x, y, depth), the plunge (feed rate, dwell at the bottom, retract speed), the rapid moves
(profile and limits), the thrust of the drill while it is below the surface (constant, plus a
part proportional to the feed rate) and the controller (keys of the robot file's
``[controller]`` that replace the robot's).  See ``examples/drill_job.toml``.

Heights are tool-point z values of the robot's base frame (z = d1 - d3 - d4, MODEL.md eq. 5):
the quill stroke d3 in [d3_min, d3_max] reaches z in [d1 - d4 - d3_max, d1 - d4 - d3_min].
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ...motion import trajectory
from ...common.errors import InputError, JointLimitError, ScarasimError, UnreachableError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ORDERS = ("given", "shortest")
#: Integral gains used by ``controller="pid"`` when neither the job nor the robot gives ki:
#: only the quill, whose thrust and gravity are the constant loads a PD cannot hold.
#: ki3 / kp3 = 20 1/s: the integral settles in about 0.25 s, well inside a plunge.
DEFAULT_PID_KI = (0.0, 0.0, 60000.0)


class JobError(InputError):
    """A drilling job that cannot run: a bad key, an unreachable hole, too much thrust ..."""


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
    from ...model.robot import load_robot, preset_names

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
    from ...model.robot import robot_from_dict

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
    from ...model.kinematics import SINGULAR_SIN_TOL

    if abs(math.sin(sol.q[1])) < 1e3 * SINGULAR_SIN_TOL:
        raise JobError(f"{job.source}: {what} (x = {x:g}, y = {y:g} m) sits at a singular "
                       f"configuration (theta2 = {sol.q[1]:.4g} rad: arm stretched or folded)")
    return np.array(sol.q[:2])
