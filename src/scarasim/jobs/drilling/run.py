"""The drilling cycle simulated: one closed-loop run of the whole cycle with the thrust as an
external force on d3 (``simulate(..., thrust=(d3_surface, F0, C))``), every hole measured at
the end of its dwell against the job's tolerances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...model.drives import drive_constants
from ...model.parameters import CONTROLLER_TYPES
from .job_file import Job, JobError, _with_controller, check_job
from .plan import CyclePlan, plan_cycle

#: Integrator tolerances of the cycle simulation.  Ten times simulate's default atol keeps
#: every per-hole error within 1e-6 mm of a run at rtol 1e-9 (tests) with half the steps (the
#: example: 4,220 against 8,204; the plate surface is a contact, sim/thrust_kernel.py).
CYCLE_RTOL = 1e-7
CYCLE_ATOL_SCALE = 10.0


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

    def to_pandas(self):
        """The holes table (columns :data:`HOLE_COLUMNS` but ``number``, as holes.csv) as a
        pandas DataFrame indexed by hole ``number``, rows in drilling order; units in
        ``df.attrs["units"]``, the summary in ``df.attrs["summary"]`` (needs pandas)."""
        from ...sim.frames import data_frame, optional_import

        pd = optional_import("pandas", "to_pandas()")
        rows = [hole_values(h) for h in self.holes]
        cols = {c: [r[k] for r in rows] for k, c in enumerate(HOLE_COLUMNS)}
        index = pd.Index(cols.pop("number"), name="number", dtype=int)
        return data_frame(cols, index=index, units=HOLE_UNITS, summary=self.summary)

    def _headline(self) -> str:
        s = self.summary
        return (f"JobResult({s['job']}, success={self.success}, {s['holes_ok']} of "
                f"{s['n_holes']} holes ok, cycle {s['cycle_time_s']:.4g} s, {s['controller']})")

    def __repr__(self) -> str:
        from ...sim.frames import metric_rows, repr_text

        return repr_text(self._headline(), metric_rows(self.summary, JOB_METRICS))

    def _repr_html_(self) -> str:
        from ...sim.frames import metric_rows, repr_html

        return repr_html(self._headline(), metric_rows(self.summary, JOB_METRICS))


#: Summary numbers a JobResult's repr shows.
JOB_METRICS = ("max_position_error_mm", "max_depth_error_mm", "rapid_time_s",
               "route_length_mm", "peak_current_a", "saturated_fraction", "supply_energy_j",
               "message")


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
    job : Job from :func:`scarasim.jobs.drilling.job_file.load_job`
    robot : Robot, optional, instead of the job file's robot (e.g. a variant in a sweep); the
        job's [controller] keys are applied on top of it, as they are on the job's own robot
        (so a key the job sets, such as ki, is the job's: change it with ``controller=``)
    order : "given" or "shortest" (default: the job's)
    controller : "pd" or "pid", or a mapping of [controller] keys, replacing the robot's
        (``"pid"`` without ki anywhere uses :data:`scarasim.jobs.drilling.job_file.DEFAULT_PID_KI`)
    rtol, atol_scale : integrator tolerances: rtol, and the factor on simulate's default atol

    Returns
    -------
    JobResult; ``summary["success"]`` is False, with the causes in ``summary["failures"]``,
    when a hole misses its tolerance, a drive sits at its supply voltage for more than the
    allowed fraction of the cycle, or the simulation fails.
    """
    try:
        return _simulate_job(job, robot, order, controller, rtol, atol_scale)
    except ArithmeticError as exc:  # overflow, a float error: values the ranges let through
        raise JobError(f"{job.source}: the drilling cycle cannot be computed with this job's "
                       f"values ({type(exc).__name__}: {exc}); check the feed, speeds, times "
                       "and heights against `scarasim schema job`") from None


def _simulate_job(job: Job, robot, order, controller, rtol, atol_scale) -> JobResult:
    from ...sim.checks import paper_loop_only
    from ...sim.simulation import simulate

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
    if job.simulation == "per-hole":
        from .per_hole import JOIN_TOL_FRACTION, simulate_segments

        paper_loop_only(job.robot, "simulation = 'per-hole'")

        samples, sim_summary, res = simulate_segments(job, plan, rtol=rtol,
                                                      atol_scale=atol_scale)
        out = _measure(job, plan, res, samples, sim_summary)
        if sim_summary["max_join_error_mm"] > JOIN_TOL_FRACTION * job.tol_xy_mm or \
                sim_summary["max_join_depth_error_mm"] > JOIN_TOL_FRACTION * job.tol_depth_mm:
            out.summary["failures"].append(
                f"per-hole joins not at rest: {sim_summary['max_join_error_mm']:.3g} mm x-y, "
                f"{sim_summary['max_join_depth_error_mm']:.3g} mm z at a segment's end (more "
                f"than {JOIN_TOL_FRACTION:g} of the tolerance; use simulation = 'whole')")
            out.summary.update(success=False, message="; ".join(out.summary["failures"]))
        return out
    ref = plan.reference
    from ...sim.simulation import DEFAULT_ATOL

    res = simulate(job.robot, ref, dt_out=job.dt_out,
                   thrust=(job.d3_surface, job.thrust_force, job.thrust_per_feed),
                   rtol=rtol, atol=DEFAULT_ATOL * atol_scale)
    return _measure(job, plan, res, _samples(job, plan, res), res.summary)


def _samples(job: Job, plan: CyclePlan, res) -> dict[int, tuple]:
    """Per hole (index in plan.holes): tool point at the end of its dwell, peak currents and
    time at the supply voltage from the start of its rapid move to the end of its retract."""
    t = res.t
    dt = np.diff(t)
    vs = np.array([d.Vs for d in job.robot.drives])
    sat_on = np.stack([np.abs(res[f"v{j}"]) >= vs[j - 1] * (1 - 1e-12) for j in (1, 2, 3)],
                      axis=1).astype(float)
    out = {}
    for n, hp in enumerate(plan.holes):
        k = int(np.clip(np.searchsorted(t, hp.t_dwell_end - 0.5 * job.dt_out), 0, len(t) - 1))
        if t[-1] < hp.t_dwell_end - job.dt_out:  # the run stopped early
            break
        xyz = (res["x"][k], res["y"][k], res["z"][k])
        win = (t >= hp.t_start - 1e-12) & (t <= hp.t_end + 1e-12)
        wi = np.flatnonzero(win)
        peak = tuple(float(np.max(np.abs(res[f"i{j}"][win]))) for j in (1, 2, 3))
        if wi.size > 1:
            seg = sat_on[wi[0]:wi[-1] + 1]
            sat = tuple(float(np.sum(0.5 * (seg[1:, j] + seg[:-1, j]) * dt[wi[0]:wi[-1]]))
                        for j in range(3))
        else:
            sat = (0.0, 0.0, 0.0)
        out[n] = (xyz, peak, sat)
    return out


def _measure(job: Job, plan: CyclePlan, res, samples: dict[int, tuple], s) -> JobResult:
    robot = job.robot
    holes = []
    failures = []
    for n, hp in enumerate(plan.holes):
        h = hp.hole
        if n not in samples:  # the run stopped early
            break
        xyz, peak, sat = samples[n]
        x, y, z = (float(v) for v in xyz)
        peak = tuple(float(v) for v in peak)
        sat = tuple(float(v) for v in sat)
        z_want = job.surface_z - h.depth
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
    sat_total = [float(v) for v in s["saturated_time_s"]]
    frac = [v / cycle for v in sat_total]
    for j, f in enumerate(frac, start=1):
        if f > job.max_saturation_fraction:
            failures.append(f"motor {j} at its supply voltage for {100 * f:.1f} % of the cycle "
                            f"(allowed {100 * job.max_saturation_fraction:g} %)")
    d = robot.drives[2]
    pd_droop = (d.R * (job.thrust_force - robot.links.quill.mass * robot.gravity)
                / drive_constants(d).force_per_amp / robot.controller.kp[2])
    ctl = robot.controller
    if any("too shallow" in f for f in failures) and ctl.type == "pd" \
            and not ctl.force_feedforward:
        failures.append(f"a PD quill settles {pd_droop * 1e3:.4g} mm short under the "
                        f"{job.thrust_force:g} N thrust (R3 (F0 - m3 g) / (k3 eta3 KT3 Kp3)): "
                        "use type = 'pid' or force_feedforward in the job's [controller]")
    if not s["success"]:
        failures.insert(0, f"simulation failed: {s['message']}")
    if len(holes) < len(plan.holes) and s["success"]:  # pragma: no cover - a guard
        failures.append("the simulation ended before every hole was drilled")
    failures = _shortened(failures)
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
        **_cam_summary(job, plan, s),
        "success": not failures,
        "failures": failures,
        "message": "ok" if not failures else "; ".join(failures),
    }
    return JobResult(job=job, plan=plan, holes=tuple(holes), summary=summary, result=res)


MAX_HOLE_FAILURES = 10  # listed one by one; more are counted


def _shortened(failures: list[str]) -> list[str]:
    """The first MAX_HOLE_FAILURES hole failures, then a count of the others."""
    holes = [f for f in failures if f.startswith("hole ")]
    if len(holes) <= MAX_HOLE_FAILURES:
        return failures
    drop = set(holes[MAX_HOLE_FAILURES:])
    kept = [f for f in failures if f not in drop]
    kept.insert(MAX_HOLE_FAILURES, f"... and {len(drop)} more hole failures (holes.csv)")
    return kept


def _cam_summary(job: Job, plan: CyclePlan, s) -> dict[str, Any]:
    """The summary's parts for program jobs and per-hole runs (none for a [[holes]] job
    simulated whole: its summary stays as it was)."""
    if job.program is None and job.simulation == "whole":
        return {}
    out = {"simulation": job.simulation, "program": job.program,
           "time_split_s": dict(plan.time_split_s), "n_tool_changes": plan.n_tool_changes,
           "given_order_rapid_time_s": plan.given_rapid_time_s,
           "order_gain_s": plan.given_rapid_time_s - plan.rapid_time_s,
           "tools": [{"tool": t.number, "diameter_mm": None if t.diameter is None
                      else 1e3 * t.diameter, "thrust_n": [t.force, t.per_feed]}
                     for t in job.tools]}
    if job.placement is not None:
        out["placement"] = job.placement.as_dict()
    for key in ("max_join_error_mm", "max_join_depth_error_mm", "max_join_current_a", "n_segments", "series_stride",
                "workers", "n_steps", "n_rejected"):
        if key in s:
            out[key] = s[key]
    return out


# --------------------------------------------------------------------------- outputs


HOLE_COLUMNS = ("number", "x", "y", "depth", "x_reached", "y_reached", "z_reached",
                "xy_error_mm", "x_error_mm", "y_error_mm", "depth_error_mm", "time_s",
                "t_start_s", "t_dwell_end_s",
                "peak_current1_a", "peak_current2_a", "peak_current3_a",
                "saturated_time1_s", "saturated_time2_s", "saturated_time3_s")

#: Unit of each column of :data:`HOLE_COLUMNS` after ``number``.
HOLE_UNITS = {c: ("A" if c.startswith("peak_current") else "mm" if c.endswith("_mm") else
                  "s" if c.endswith("_s") else "m") for c in HOLE_COLUMNS[1:]}


def hole_values(h: HoleResult) -> list:
    """One hole's values in the order of :data:`HOLE_COLUMNS`."""
    return [h.number] + [float(getattr(h, c)) for c in HOLE_COLUMNS[1:14]] \
        + [float(v) for v in (*h.peak_current_a, *h.saturated_time_s)]


def holes_csv_text(result: JobResult) -> str:
    """One line per hole, in drilling order (columns :data:`HOLE_COLUMNS`, SI and mm)."""
    lines = [",".join(HOLE_COLUMNS)]
    for h in result.holes:
        number, *values = hole_values(h)
        lines.append(",".join([str(number)] + [f"{v:.9g}" for v in values]))
    return "\n".join(lines) + "\n"


def result_json(result: JobResult) -> dict[str, Any]:
    """Summary and per-hole records as plain JSON-ready values (the CLI's --json)."""
    out = {"holes": [h.as_dict() for h in result.holes]}
    out.update(dict(result.summary))
    return out
