"""The workbench part of the browser tool's API: editable robot values, the workspace boundary
as vector polygons, per-sample tracking error and path deviation, and drilling jobs.

Kept apart from :mod:`.server` (dispatch and input checks) so each stays short; every number
comes from the library (model, sim, jobs.drilling).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...common.errors import ScarasimError

#: The robot values the page may edit, per section: controller gains, drive values and the
#: payload (mass, inertia, offset; a robot file without [payload] gets one when it is edited).
DRIVE_KEYS = (("Vs", "V", "Vs"), ("R", "Ω", "R"), ("L", "H", "L"), ("KT", "N m/A", "KT"),
              ("gear_ratio", "-", "gear"), ("worm_wheel_diameter", "m", "worm Ø"))
GAIN_UNITS = ("V/rad", "V/rad", "V/m")
MAX_VALUES = 64
MAX_JOB_TEXT = 60_000
#: What one page's job may ask of the server (a simulation slot is held while it runs).
MAX_JOB_HOLES = 100
MAX_CYCLE_S = 120.0
MAX_CYCLE_SAMPLES = 500_000
EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"


class FieldErrors(ScarasimError):
    """Edited values the robot file validation refuses: one message per dotted key."""

    def __init__(self, fields: dict[str, str]):
        super().__init__("; ".join(f"{k}: {m}" for k, m in fields.items()))
        self.fields = fields


# --------------------------------------------------------------------------- editable values


def editable_fields(robot) -> list[dict]:
    """The values the page offers for editing: key (dotted, as ``Robot.with_values``), group,
    label, unit and the robot's value."""
    data = robot.to_dict()
    out = []
    ctrl = data.get("controller") or {}
    for gain in ("kp", "kd", "ki"):
        for j, v in enumerate(ctrl.get(gain) or [], start=1):
            unit = GAIN_UNITS[j - 1] if gain == "kp" else GAIN_UNITS[j - 1] + (
                " s" if gain == "kd" else "/s")
            out.append({"key": f"controller.{gain}.{j}", "group": "gains",
                        "label": f"{gain} {j}", "unit": unit, "value": float(v)})
    for j, drive in sorted((data.get("drives") or {}).items()):
        for name, unit, label in DRIVE_KEYS:
            if name in drive:
                out.append({"key": f"drives.{j}.{name}", "group": f"drive {j}",
                            "label": label, "unit": unit, "value": float(drive[name])})
    payload = data.get("payload") or {}
    offset = payload.get("offset") or (0.0, 0.0)
    for key, label, unit, v in (("payload.mass", "mass", "kg", payload.get("mass", 0.0)),
                                ("payload.inertia", "inertia", "kg m²",
                                 payload.get("inertia", 0.0)),
                                ("payload.offset.1", "offset x", "m", offset[0]),
                                ("payload.offset.2", "offset y", "m", offset[1])):
        out.append({"key": key, "group": "payload", "label": label, "unit": unit,
                    "value": float(v)})
    return out


def _with_payload_section(robot):
    """``robot`` with an empty payload ([payload] mass = 0) where its file has none, so that
    the page's payload values have a section to go into (a real plant from then on)."""
    from ...model.robot import robot_from_dict

    data = robot.to_dict()
    if "payload" in data:
        return robot
    data["payload"] = {"mass": 0.0}
    return robot_from_dict(data, source=robot.source)


def _short(message: str) -> str:
    """The validation message without the file name in front (the page has no file)."""
    head, sep, rest = message.partition(": [")
    return "[" + rest if sep else message


def apply_values(robot, values) -> object:
    """``robot`` with the page's edited values (a dict of dotted key -> number), validated
    like a robot file.  FieldErrors names each refused key with its own message."""
    if values is None or values == {}:
        return robot
    if not isinstance(values, dict):
        raise FieldErrors({"values": "must be an object of dotted key -> number"})
    if len(values) > MAX_VALUES:
        raise FieldErrors({"values": f"{len(values)} values; at most {MAX_VALUES}"})
    allowed = {f["key"] for f in editable_fields(robot)}
    if any(str(k).startswith("payload.") for k in values):
        robot = _with_payload_section(robot)
    errors = {}
    for key, value in values.items():
        if key not in allowed:
            errors[str(key)[:60]] = "not an editable value (gains, drive values, payload)"
        elif isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            errors[key] = f"must be a finite number; got {str(value)[:40]!r}"
        else:
            try:  # one key at a time: each message beside its own field
                robot.with_values(_whole_offset(robot, {key: value}))
            except ScarasimError as exc:
                errors[key] = _short(str(exc))
    if errors:
        raise FieldErrors(errors)
    return robot.with_values(_whole_offset(robot, values))


def _whole_offset(robot, values: dict) -> dict:
    """payload.offset.1/.2 as one payload.offset = [dx, dy] (a robot file leaves a zero offset
    out, so its entries have nowhere to go one by one)."""
    parts = {k: v for k, v in values.items() if k.startswith("payload.offset.")}
    if not parts:
        return values
    offset = list((robot.to_dict().get("payload") or {}).get("offset") or (0.0, 0.0))
    for key, v in parts.items():
        offset[int(key.rsplit(".", 1)[1]) - 1] = v
    out = {k: v for k, v in values.items() if k not in parts}
    out["payload.offset"] = offset
    return out


# --------------------------------------------------------------------------- workspace


def workspace_boundary(robot, n: int = 240) -> list[list[list[float]]]:
    """The reachable x-y region as polygons (x, y in m), one per elbow sheet (theta2 >= 0 and
    <= 0): the boundary of the joint-limit rectangle mapped by the kinematics, each sheet
    one-to-one, all traversed counter-clockwise in joint space (fill with nonzero)."""
    lo1, hi1 = robot.limits.theta1
    lo2, hi2 = robot.limits.theta2
    sheets = [(max(lo2, 0.0), hi2), (lo2, min(hi2, 0.0))]
    out = []
    for a, b in sheets:
        if b - a <= 1e-12:
            continue
        s = np.linspace(0.0, 1.0, n)
        t1 = np.concatenate([lo1 + (hi1 - lo1) * s, np.full(n, hi1),
                             hi1 - (hi1 - lo1) * s, np.full(n, lo1)])
        t2 = np.concatenate([np.full(n, a), a + (b - a) * s, np.full(n, b), b - (b - a) * s])
        q = np.column_stack([t1, t2, np.full(t1.size, robot.limits.d3[0]), np.zeros(t1.size)])
        xy = robot.tool_pose(q)[:, :2]
        if a < 0 or b <= 0:  # the other sheet's orientation: reverse, so nonzero fills both
            xy = xy[::-1]
        out.append(np.round(xy, 7).tolist())
    return out


# --------------------------------------------------------------------------- run errors


def error_columns(robot, result, ref) -> dict[str, np.ndarray]:
    """Per sample: tracking errors q - q_ref of the three driven joints (rad, rad, m) and the
    tool point's distance from the ideal x-y path (m), as summarize() measures it."""
    from ...sim.metrics import path_deviation

    out = {f"e{j}": np.asarray(result[f"q{j}"]) - np.asarray(result[f"q{j}_ref"])
           for j in (1, 2, 3)}
    path = robot.tool_pose(ref.ideal_path())[:, :2]
    out["path_dev"] = path_deviation(path, np.column_stack([result["x"], result["y"]]))
    return out


# --------------------------------------------------------------------------- drilling


def example_jobs() -> list[dict]:
    """The shipped drilling jobs (examples/*.toml with [[holes]]): name and TOML text."""
    from ...common.schema import tomllib

    jobs = []
    for path in sorted(EXAMPLES_DIR.glob("*.toml")):
        text = path.read_text(encoding="utf-8")
        try:
            if "holes" in tomllib.loads(text):
                jobs.append({"name": path.name, "text": text})
        except tomllib.TOMLDecodeError:
            continue
    return jobs


def load_job_text(text: str, source: str):
    """A job given as TOML text, validated (:func:`job_from_dict`).  Its robot must be a
    preset name: the page reads no files (the job runs on the page's robot, see drill)."""
    from ...common.schema import tomllib
    from ...jobs.drilling.job_file import JobError, job_from_dict
    from ...model.robot import preset_names

    if len(text) > MAX_JOB_TEXT:
        raise JobError(f"{source}: {len(text)} characters; at most {MAX_JOB_TEXT}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise JobError(f"{source}: not valid TOML: {exc}") from None
    ref = data.get("robot", "paper")
    if ref not in preset_names():
        raise JobError(f"{source}: robot = {str(ref)[:60]!r}: the page runs a job on its own "
                       f"robot; give a preset name ({', '.join(preset_names())}) or omit it")
    job = job_from_dict(data, source=source)
    if len(job.holes) > MAX_JOB_HOLES:
        raise JobError(f"{source}: {len(job.holes)} holes; the page runs at most "
                       f"{MAX_JOB_HOLES} (use `scarasim drill` for more)")
    return job


def job_plan_json(job) -> dict:
    """A job before it runs: its holes and plate, for the page to draw."""
    return {"holes": [{"number": h.number, "x": h.x, "y": h.y, "depth": h.depth}
                      for h in job.holes],
            "plate": {"surface_z": job.surface_z, "safe_z": job.safe_z,
                      "tol_xy_mm": job.tol_xy_mm, "tol_depth_mm": job.tol_depth_mm}}


def drill(robot, job):
    """Simulate ``job`` on ``robot`` (the page's robot with its edits; the job's [controller]
    keys on top, as ``scarasim drill`` does).  Returns the JobResult."""
    from ...jobs.drilling.job_file import JobError
    from ...jobs.drilling.plan import plan_cycle
    from ...jobs.drilling.run import simulate_job

    cycle = max(h.t_end for h in plan_cycle(job).holes)
    if cycle > MAX_CYCLE_S or cycle / job.dt_out > MAX_CYCLE_SAMPLES:
        raise JobError(f"{job.source}: a cycle of {cycle:.1f} s at [output] dt = "
                       f"{job.dt_out:g} s; the page runs at most {MAX_CYCLE_S:g} s and "
                       f"{MAX_CYCLE_SAMPLES} samples (use `scarasim drill` for more)")
    return simulate_job(job, robot=robot)


def drill_json(result) -> dict:
    """The page's view of a drilling result: plate, holes with their errors, summary."""
    from ...jobs.drilling.run import result_json

    summary = result_json(result)
    return {**job_plan_json(result.job), "holes": summary.pop("holes"), "summary": summary}
