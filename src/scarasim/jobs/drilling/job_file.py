"""The job file: reading it into a :class:`Job` and checking it against the robot.

A job file (TOML) names the robot, the plate (surface height, safe height), the holes
(x, y, depth), the plunge (feed rate, dwell at the bottom, retract speed), the rapid moves
(profile and limits), the thrust of the drill while it is below the surface (constant, plus a
part proportional to the feed rate) and the controller (keys of the robot file's
``[controller]`` that replace the robot's).  See ``examples/drill_job.toml``.

Heights are tool-point z values of the robot's base frame (z = d1 - d3 - d4, docs/model.md eq. 5):
the quill stroke d3 in [d3_min, d3_max] reaches z in [d1 - d4 - d3_max, d1 - d4 - d3_min].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ...motion import trajectory
from ...common.errors import InputError, JointLimitError, ScarasimError, UnreachableError
from ...common.schema import (Boolean, Number, Reader, String, Table, TableList,
                              Vector, read_toml)
from ...model.drives import drive_constants
from ...model.robot_file import CONTROLLER

from .records import HEIGHT_M, Hole, Tool  # noqa: F401 - part of this module's API
from .from_program import BOARD, FIDUCIAL, TOOL

ORDERS = ("given", "shortest")
#: Integral gains used by ``controller="pid"`` when neither the job nor the robot gives ki:
#: only the quill, whose thrust and gravity are the constant loads a PD cannot hold.
#: ki3 / kp3 = 20 1/s: the integral settles in about 0.25 s, well inside a plunge.
DEFAULT_PID_KI = (0.0, 0.0, 60000.0)


class JobError(InputError):
    """A drilling job that cannot run: a bad key, an unreachable hole, too much thrust ..."""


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
    program: str | None = None  # the hole program's file, if the holes come from one
    tools: tuple[Tool, ...] = ()  # the program's tools (empty for [[holes]])
    placement: Any = None  # placement.Placement of the board (None: [[holes]] in the base frame)
    tool_change_time: float = 0.0  # s per tool change
    simulation: str = "whole"  # "whole": one run of the cycle; "per-hole": a run per hole

    def tool(self, number: int) -> Tool | None:
        for t in self.tools:
            if t.number == number:
                return t
        return None

    def thrust_of(self, hole: Hole) -> tuple[float, float]:
        """(F0, C) of the hole's tool: the tool's, else the job's [thrust]."""
        t = self.tool(hole.tool)
        return (t.force, t.per_feed) if t is not None else (self.thrust_force,
                                                             self.thrust_per_feed)

    def where(self, hole: Hole) -> str:
        """``FILE:LINE: hole N`` of a program's hole, ``FILE: hole N`` of a [[holes]] table."""
        if hole.line:
            return f"{self.program}:{hole.line}: hole {hole.number}"
        return f"{self.source}: hole {hole.number}"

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


def _optional(table: Table, doc: str) -> Table:
    """``table`` with every key optional and no defaults: a key the job leaves out keeps the
    robot's value (the job's [controller] overrides the robot's)."""
    return Table({k: replace(f, default=None) for k, f in table.fields.items()}, doc,
                 required=False)


# Plausible ranges: a value outside them is a typing error (feed = 1e-308), not a job; inside
# them every time, speed and height of the cycle stays far from overflow.
MIN_SPEED = 1e-5  # m/s, feed and retract: 1 m in a day
MAX_WAIT_S = 60.0  # dwell, settle
MAX_RAPID = {"velocity": 100.0, "acceleration": 1e4}  # rad/s, m/s; rad/s^2, m/s^2

PLATE = Table({
    "surface_z": Number("m", "tool-point z of the plate top", minimum=-HEIGHT_M,
                        maximum=HEIGHT_M),
    "safe_z": Number("m", "tool-point z of the rapid moves, above surface_z",
                     minimum=-HEIGHT_M, maximum=HEIGHT_M),
    "approach": Number("m", "height above the surface where the plunge starts", default=0.002,
                       minimum=0.0, maximum=1.0),
}, "the plate, as tool-point heights (z = d1 - d3 - d4)")
DRILLING = Table({
    "feed": Number("m/s", "plunge speed", positive=True, minimum=MIN_SPEED, maximum=1.0),
    "dwell": Number("s", "time at the bottom of each hole", default=0.2, minimum=0.0,
                    maximum=MAX_WAIT_S),
    "retract_speed": Number("m/s", "retract speed (default: the rapid limit of d3)",
                            default=None, positive=True, minimum=MIN_SPEED, maximum=10.0),
    "depth": Number("m", "depth of a program's holes that neither the program nor [[tools]] "
                    "gives", default=None, positive=True, minimum=1e-6, maximum=1.0),
}, "the plunge")
RAPID = Table({
    "profile": String("profile of the moves between holes", default="trapezoidal",
                      choices=trajectory.PROFILES),
    "velocity": Vector(4, "rad/s, rad/s, m/s, rad/s",
                       "joint speed limits (default: the robot file's)", default=None,
                       minimum=1e-4, maximum=MAX_RAPID["velocity"]),
    "acceleration": Vector(4, "rad/s^2, rad/s^2, m/s^2, rad/s^2",
                           "joint acceleration limits (default: the robot file's)",
                           default=None, minimum=1e-3, maximum=MAX_RAPID["acceleration"]),
    "velocity_scale": Number("", "fraction of the speed limits used", default=1.0,
                             positive=True, minimum=1e-3, maximum=1.0),
    "acceleration_scale": Number("", "fraction of the acceleration limits used", default=1.0,
                                 positive=True, minimum=1e-3, maximum=1.0),
    "settle": Number("s", "wait at safe height after each rapid move", default=0.0,
                     minimum=0.0, maximum=MAX_WAIT_S),
}, "the rapid moves between holes", required=False)
THRUST = Table({
    "force": Number("N", "constant part F0 of the thrust on the quill", default=0.0,
                    minimum=0.0, maximum=1e4),
    "per_feed": Number("N s/m", "part C proportional to the plunge speed", default=0.0,
                       minimum=0.0, maximum=1e6),
    "reference_diameter": Number("m", "drill diameter of force and per_feed: a program's "
                                 "tool without its own thrust gets them scaled by its "
                                 "diameter / reference_diameter (default: not scaled)",
                                 default=None, positive=True, minimum=1e-5, maximum=0.1),
}, "the drill's thrust while below the surface: -(F0 + C d3')", required=False)
TOLERANCE = Table({
    "xy_mm": Number("mm", "largest x-y error of a hole", default=0.05, positive=True,
                    maximum=1000.0),
    "depth_mm": Number("mm", "largest depth error of a hole", default=0.1, positive=True,
                       maximum=1000.0),
    "saturation_fraction": Number("", "largest fraction of the cycle at the supply voltage",
                                  default=0.10, minimum=0.0, maximum=1.0),
}, "what the job must reach", required=False)
OUTPUT = Table({
    "dt": Number("s", "output sample spacing", default=1e-3, positive=True, minimum=1e-5,
                 maximum=0.1),
}, "output of the run", required=False)
HOLE = Table({
    "x": Number("m", "hole centre x", minimum=-HEIGHT_M, maximum=HEIGHT_M),
    "y": Number("m", "hole centre y", minimum=-HEIGHT_M, maximum=HEIGHT_M),
    "depth": Number("m", "depth below the plate surface", positive=True, minimum=1e-6,
                    maximum=1.0),
}, "one hole")
SIMULATIONS = ("whole", "per-hole")
JOB_FILE = Table({
    "name": String("job name (default: the file name)", default=None),
    "robot": String("robot preset or robot file, relative to the job file", default="paper"),
    "elbow": String("elbow branch of every hole", default="pos", choices=("pos", "neg")),
    "order": String("hole order: as listed, or shortest (nearest neighbour + 2-opt)",
                    default="given", choices=ORDERS),
    "home": Vector(2, "x, y in m", "where the cycle starts (default: above the first hole)",
                   default=None),
    "return_home": Boolean("end the cycle back at home", default=False),
    "theta4": Number("rad", "tool angle joint, held", default=0.0, minimum=-100.0,
                     maximum=100.0),
    "plate": PLATE,
    "drilling": DRILLING,
    "rapid": RAPID,
    "thrust": THRUST,
    "controller": _optional(CONTROLLER, "robot-file [controller] keys that replace the "
                                        "robot's for this job"),
    "tolerance": TOLERANCE,
    "output": OUTPUT,
    "program": String("hole program, Excellon (.drl) or G-code (.nc), relative to the job "
                      "file (instead of [[holes]])", default=None),
    "tool_change_time": Number("s", "time of each tool change", default=0.0, minimum=0.0,
                               maximum=3600.0),
    "simulation": String("one closed-loop run of the whole cycle, or one per hole (in "
                         "parallel; default: per-hole for a program, else whole)",
                         default=None, choices=SIMULATIONS),
    "board": BOARD,
    "tools": TableList(TOOL, "per-tool depth and thrust of a program's drills",
                       required=False),
    "fiducials": TableList(FIDUCIAL, "2 or 3 marks to fit the board's placement",
                           required=False),
    "holes": TableList(HOLE, "the holes, drilled in this order unless order = shortest "
                       "(or give a program)", required=False),
}, "a scarasim drilling job")


def load_job(path) -> Job:
    """Read and validate a job file (TOML).

    Every key is checked (an unknown key, a wrong type or a value out of range names the file,
    the key, the value and what is allowed); then the holes are checked against the robot:
    reachable on the job's elbow branch within the joint limits, and inside the quill stroke
    from the safe height down to the bottom of the hole; and the thrust against what the quill
    drive can push at the feed rate.  All of it before anything is simulated.
    """
    path = Path(path)
    data = read_toml(path, JobError, no_such_file=f"job file '{path}': no such file")
    return job_from_dict(data, source=str(path), base_dir=path.parent)


def job_from_dict(data: Mapping[str, Any], *, source: str = "<job>",
                  base_dir: Path | None = None) -> Job:
    """Validate a parsed job description (see :func:`load_job`)."""
    from ...model.robot import load_robot, preset_names

    rd = Reader(source, JobError)
    rd.only_keys(data, "", tuple(JOB_FILE.fields))
    robot_ref = data.get("robot", "paper")
    if not isinstance(robot_ref, str):
        raise rd.fail("", "robot", robot_ref, f"must be a preset name "
                      f"({', '.join(preset_names())}) or a robot TOML file")
    top = rd.read(data, "", JOB_FILE)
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

    plate = rd.read(rd.table(data, "", "plate"), "[plate]", PLATE)
    surface_z, safe_z, approach = plate["surface_z"], plate["safe_z"], plate["approach"]
    if not safe_z > surface_z:
        raise rd.fail("[plate]", "safe_z", safe_z, f"must be above the plate surface "
                                                   f"surface_z = {surface_z:g} m")
    if approach > safe_z - surface_z:
        raise rd.fail("[plate]", "approach", approach, f"must be <= safe_z - surface_z = "
                                                       f"{safe_z - surface_z:g} m")
    dr = rd.read(rd.table(data, "", "drilling"), "[drilling]", DRILLING)
    rp = rd.read(rd.table(data, "", "rapid", required=False), "[rapid]", RAPID)
    v_abs, a_abs = rp["velocity"], rp["acceleration"]
    if v_abs is None or a_abs is None:
        try:
            v_rob, a_rob = trajectory.rate_limits(robot)
        except ScarasimError as exc:
            raise JobError(f"{source}: [rapid] velocity and acceleration not given and {exc}") \
                from None
        v_abs = tuple(v_rob) if v_abs is None else v_abs
        a_abs = tuple(a_rob) if a_abs is None else a_abs
    th = rd.read(rd.table(data, "", "thrust", required=False), "[thrust]", THRUST)
    ctl = rd.table(data, "", "controller", required=False)
    robot = _with_controller(robot, ctl, source)
    tol = rd.read(rd.table(data, "", "tolerance", required=False), "[tolerance]", TOLERANCE)
    out = rd.read(rd.table(data, "", "output", required=False), "[output]", OUTPUT)

    program = _program_or_holes(rd, data, base_dir, safe_z - surface_z, th, dr["depth"])
    simulation = top["simulation"] or ("per-hole" if program["program"] else "whole")
    job = Job(name=Path(source).stem if top["name"] is None else top["name"], source=source,
              robot=robot, elbow=top["elbow"], order=top["order"], **program,
              tool_change_time=top["tool_change_time"], simulation=simulation,
              surface_z=surface_z, safe_z=safe_z, approach=approach, feed=dr["feed"],
              dwell=dr["dwell"], retract_speed=dr["retract_speed"],
              rapid_profile=rp["profile"],
              rapid_velocity=tuple(float(x) * rp["velocity_scale"] for x in v_abs),
              rapid_acceleration=tuple(float(x) * rp["acceleration_scale"] for x in a_abs),
              settle=rp["settle"], thrust_force=th["force"], thrust_per_feed=th["per_feed"],
              home=top["home"], return_home=top["return_home"], theta4=top["theta4"],
              tol_xy_mm=tol["xy_mm"], tol_depth_mm=tol["depth_mm"],
              max_saturation_fraction=tol["saturation_fraction"], dt_out=out["dt"],
              controller=tuple((k, tuple(v) if isinstance(v, list) else v)
                               for k, v in ctl.items()))
    check_job(job)
    return job


def _program_or_holes(rd: Reader, data: Mapping, base_dir, initial_z, thrust,
                      default_depth) -> dict[str, Any]:
    """The Job fields of the holes: from the program, or from the [[holes]] tables."""
    if data.get("program") is None:
        for key in ("tools", "fiducials", "board"):
            if key in data:
                raise rd.problem(key, "needs a hole program (program = \"board.drl\")")
        return {"holes": _holes(rd, data), "program": None}
    if "holes" in data:
        raise rd.problem("[[holes]]", "give either program or [[holes]], not both")
    from .from_program import read_job_program

    holes, tools, placement, path = read_job_program(
        rd, data, base_dir=base_dir, initial_z=initial_z, thrust=thrust,
        default_depth=default_depth, error=JobError)
    return {"holes": holes, "program": path, "tools": tools, "placement": placement}


def _holes(rd: Reader, data: Mapping) -> tuple[Hole, ...]:
    raw = data.get("holes")
    if not isinstance(raw, list) or not raw:
        allowed = "at least one hole: [[holes]] tables with x, y (m) and depth (m)"
        raise rd.missing("[[holes]]", "", allowed) if raw is None else \
            rd.fail("[[holes]]", "", raw, allowed)
    holes = []
    for n, h in enumerate(raw, start=1):
        where = f"hole {n}"
        if not isinstance(h, dict):
            raise rd.fail(where, "", h, "must be a table with x, y, depth")
        rd.only_keys(h, f"[[holes]] {where}", tuple(HOLE.fields))
        holes.append(Hole(number=n, **rd.read(h, where, HOLE)))
    return tuple(holes)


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
    c = drive_constants(d)
    i = (d.Vs - c.emf_per_speed * speed) / d.R
    return c.force_per_amp * i - c.damping * speed


def check_job(job: Job) -> None:
    """Every hole reachable and inside the quill stroke; the thrust within the quill drive.

    Raises JobError naming the hole (its number and position) or the field."""
    robot = job.robot
    lo4, hi4 = robot.limits.theta4
    if not lo4 <= job.theta4 <= hi4:
        raise JobError(f"{job.source}: theta4 = {job.theta4:g} rad: outside the robot's limits "
                       f"[{lo4:g}, {hi4:g}] rad")
    lo, hi = robot.limits.d3
    d3_safe = job.d3_at(job.safe_z)
    if d3_safe < lo - 1e-12:
        raise JobError(f"{job.source}: [plate] safe_z = {job.safe_z:g} m needs d3 = "
                       f"{d3_safe:.6g} m, above the quill stroke [{lo:g}, {hi:g}] m "
                       f"(highest tool-point z: {job.robot.geometry.d1 - lo - job.robot.geometry.d4:g} m)")
    for hole in job.holes:
        d3_bottom = job.d3_at(job.surface_z - hole.depth)
        if d3_bottom > hi + 1e-12:
            raise JobError(f"{job.where(hole)} (x = {hole.x:g}, y = {hole.y:g} m): "
                           f"depth = {hole.depth:g} m puts the tool at z = "
                           f"{job.surface_z - hole.depth:.6g} m, d3 = {d3_bottom:.6g} m, beyond "
                           f"the quill stroke [{lo:g}, {hi:g}] m (deepest: "
                           f"{hi - job.d3_surface:.6g} m below this plate)")
        if hole.approach is not None and hole.approach > job.safe_z - job.surface_z:
            raise JobError(f"{job.where(hole)}: the R plane {hole.approach:g} m above the "
                           f"surface is above the safe height ({job.safe_z - job.surface_z:g} m "
                           "above it)")
        hole_xy_configuration(job, hole.x, hole.y, what=f"hole {hole.number}",
                              prefix=job.where(hole).rsplit(": hole", 1)[0])
    if job.home is not None:
        hole_xy_configuration(job, job.home[0], job.home[1], what="home")
    thrusts = [("[thrust]", job.thrust_force, job.thrust_per_feed)] + \
        [(f"tool T{t.number:02d}", t.force, t.per_feed) for t in job.tools]
    for what, force, per_feed in thrusts:
        _check_thrust(job, what, force, per_feed)


def _check_thrust(job: Job, what: str, force: float, per_feed: float) -> None:
    robot = job.robot
    g = robot.gravity * robot.links.quill.mass
    thrust = force + per_feed * job.feed
    available = quill_force_available(robot, job.feed)
    if thrust - g > available:
        raise JobError(
            f"{job.source}: {what} force = {force:g} N + per_feed = "
            f"{per_feed:g} N s/m x feed {job.feed:g} m/s = {thrust:.4g} N is more than "
            f"the quill drive can push: at most {available:.4g} N at that feed (stall force "
            f"{quill_force_available(robot, 0.0):.4g} N at {robot.drives[2].Vs:g} V) plus the "
            f"quill's weight {g:.4g} N")


def hole_xy_configuration(job: Job, x: float, y: float, *, what: str,
                          prefix: str | None = None) -> np.ndarray:
    """(theta1, theta2) of the tool over (x, y) on the job's elbow branch, within the limits.
    ``prefix`` names the place in errors (default: the job file)."""
    robot = job.robot
    source = job.source if prefix is None else prefix
    z = job.safe_z
    try:
        sols = robot.ik([x, y, z, 0.0], elbow=job.elbow)
    except (UnreachableError, JointLimitError) as exc:
        raise JobError(f"{source}: {what} (x = {x:g}, y = {y:g} m) is outside the workspace "
                       f"on elbow '{job.elbow}': {exc}") from None
    sol = sols[0]
    if not sol.within_limits:
        raise JobError(f"{source}: {what} (x = {x:g}, y = {y:g} m) is outside the workspace "
                       f"on elbow '{job.elbow}': {', '.join(sol.violations)}")
    from ...model.kinematics import SINGULAR_SIN_TOL

    if abs(math.sin(sol.q[1])) < 1e3 * SINGULAR_SIN_TOL:
        raise JobError(f"{source}: {what} (x = {x:g}, y = {y:g} m) sits at a singular "
                       f"configuration (theta2 = {sol.q[1]:.4g} rad: arm stretched or folded)")
    return np.array(sol.q[:2])
