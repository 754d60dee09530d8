"""One run of a study: what it simulates (:class:`Scenario`), on which robot variant, and the
row of results it gives (:func:`run_one`, never raising for a failing run)."""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ...common.errors import InputError, ScarasimError


@dataclass(frozen=True)
class Scenario:
    """What one run simulates.

    ``kind`` "paper": a paper case (``case``, ``mode``, ``t_move``, ``t_end``, s);
    "motion": a quintic (or step) between two joint configurations ``q_from``, ``q_to``
    (rad, rad, m, rad) or two tool poses ``pose_from``, ``pose_to`` (x, y, z in m, phi in rad)
    solved by IK on the run's robot with ``elbow``; "drilling": the job file ``job_path``
    (scarasim.jobs.drilling).  ``dt_out`` (s) spaces the output samples the metrics are read off.
    """

    kind: str = "paper"
    case: str = "paper-3"
    mode: str = "quintic"
    t_move: float = 1.5
    t_end: float = 2.5
    dt_out: float = 1e-3
    rotor_coupling: bool = True
    q_from: tuple[float, ...] | None = None
    q_to: tuple[float, ...] | None = None
    pose_from: tuple[float, ...] | None = None
    pose_to: tuple[float, ...] | None = None
    elbow: str = "pos"
    job_path: str | None = None

    def describe(self) -> str:
        if self.kind == "paper":
            return f"{self.case} ({self.mode})"
        if self.kind == "drilling":
            return f"drilling job {self.job_path}"
        ends = ("poses" if self.pose_from is not None else "configurations")
        return f"motion between two {ends} ({self.mode}, {self.t_move:g} s)"


@dataclass(frozen=True)
class Run:
    """One planned run: its place in the plan, its id (a hash of the values) and the values."""

    index: int
    run_id: str
    values: tuple[tuple[str, float], ...]

    def as_dict(self) -> dict[str, float]:
        return dict(self.values)


@dataclass(frozen=True)
class RunSetup:
    """Everything a worker needs besides the runs (picklable: it travels to the workers)."""

    robot: Any  # the base Robot
    scenario: Scenario
    metrics: tuple[str, ...]
    job: Any = None  # a loaded drilling job, for kind "drilling"


def scenario_reference(robot, scenario: Scenario):
    """The joint reference of a paper or motion scenario for this robot (IK on this robot for
    pose targets: a changed arm length can make a target unreachable)."""
    from ...motion import scenarios, trajectory

    if scenario.kind == "paper":
        return scenarios.paper_reference(robot, scenario.case, mode=scenario.mode,
                                         t_move=scenario.t_move, t_end=scenario.t_end)
    if scenario.kind != "motion":
        raise InputError(f"scenario kind '{scenario.kind}' has no joint reference")
    ends = []
    for q, pose in ((scenario.q_from, scenario.pose_from), (scenario.q_to, scenario.pose_to)):
        if q is None:
            q = robot.ik(list(pose), elbow=scenario.elbow)[0].q
        ends.append(q)
    if scenario.mode == "step":
        return trajectory.step(robot, ends[0], ends[1], t_final=scenario.t_end)
    return trajectory.quintic(robot, ends[0], ends[1], scenario.t_move, t_final=scenario.t_end)


@dataclass(frozen=True)
class Outcome:
    """What one scenario run gave: its summary, whether the scenario succeeded (and why not),
    and whether the simulation itself completed (its metrics mean something)."""

    summary: Mapping[str, Any]
    success: bool
    message: str
    simulated: bool


def simulate_scenario(robot, scenario: Scenario, *, job=None) -> Outcome:
    """Simulate one scenario on one robot.

    A drilling job can fail its tolerances with a complete simulation (``simulated`` True:
    the metrics say by how much); a diverged closed loop has ``simulated`` False.
    """
    if scenario.kind == "drilling":
        from .. import drilling

        # the robot's [controller] goes in again as controller=: simulate_job applies the job's
        # [controller] keys over robot=, which would undo a swept gain the job also sets
        result = drilling.simulate_job(job, robot=robot,
                                       controller=robot.to_dict().get("controller", {}))
        summary = dict(result.summary)
        inner = getattr(result, "result", None)
        return Outcome(summary=summary, success=bool(summary.get("success", True)),
                       message=str(summary.get("message", "")),
                       simulated=bool(getattr(inner, "success", True)))
    from ...sim import simulation

    reference = scenario_reference(robot, scenario)
    result = simulation.simulate(robot, reference, dt_out=scenario.dt_out,
                                 rotor_coupling=scenario.rotor_coupling)
    return Outcome(summary=result.summary, success=result.success, message=result.message,
                   simulated=result.success)


def metric_value(summary: Mapping[str, Any], name: str) -> float:
    """A metric off a summary: ``name`` or ``name.i`` (1-based) for a per-motor list.

    >>> metric_value({"peak_current_a": [0.4, 0.1, 1.5], "supply_energy_j": 14.2},
    ...              "peak_current_a.3")
    1.5
    """
    if name in summary:
        return float(summary[name])
    base, _, index = name.rpartition(".")
    return float(summary[base][int(index) - 1])


def run_one(setup: RunSetup, run: Run) -> dict[str, Any]:
    """Compute one run; never raises for a failing run: the row says ``status`` "failed" and
    ``error`` why (the robot's validation, IK, a diverged simulation, a drilling job out of
    tolerance ...).  Metrics are NaN unless the simulation completed (a drilling job out of
    tolerance keeps them: they say by how much)."""
    started = time.time()
    clock = time.perf_counter()
    metrics = dict.fromkeys(setup.metrics, math.nan)
    status, error = "ok", ""
    try:
        robot = setup.robot.with_values(run.as_dict())
        outcome = simulate_scenario(robot, setup.scenario, job=setup.job)
        if outcome.simulated:
            metrics = {m: metric_value(outcome.summary, m) for m in setup.metrics}
        if not outcome.success:
            status, error = "failed", outcome.message or "simulation failed"
    except ScarasimError as exc:
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # noqa: BLE001 - an engine failure must not stop the study
        status, error = "failed", f"unexpected {type(exc).__name__}: {exc}"
    return result_row(run, metrics, status, error, time.perf_counter() - clock, started)


def result_row(run: Run, metrics: Mapping[str, float], status: str, error: str,
               wall_time_s: float, computed_at: float) -> dict[str, Any]:
    """One row of the results table (the columns of store.results_schema)."""
    return {"run_id": run.run_id, "index": run.index, **run.as_dict(), **metrics,
            "status": status, "error": error, "wall_time_s": wall_time_s,
            "computed_at": computed_at, "worker": f"{socket.gethostname()}:{os.getpid()}"}

