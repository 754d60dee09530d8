"""The drilling job: from a list of holes to a simulated cycle with its accuracy and time.

:func:`load_job` reads and checks a job file (``job_file``: the robot, the plate, the holes,
the plunge, the rapid moves, the thrust, the controller); :func:`plan_cycle` orders the holes
and plans the joint reference of the whole cycle (``plan``); :func:`simulate_job` runs the
cycle in closed loop and measures every hole against the tolerances (``run``).  The files of a
simulated job (tables and figures) are written by :mod:`scarasim.views.drill_report`.
"""

from __future__ import annotations

from .job_file import (DEFAULT_PID_KI, ORDERS, Hole, Job, JobError, check_job,
                       hole_xy_configuration, job_from_dict, load_job, quill_force_available)
from .plan import CyclePlan, HolePlan, plan_cycle, route_cost, shortest_order
from .run import (CONTROLLER_TYPES, CYCLE_ATOL_SCALE, CYCLE_RTOL, HOLE_COLUMNS, HoleResult,
                  JobResult, holes_csv_text, result_json, simulate_job)

__all__ = [
    "load_job", "job_from_dict", "check_job", "hole_xy_configuration", "quill_force_available",
    "Job", "Hole", "JobError", "ORDERS", "DEFAULT_PID_KI",
    "plan_cycle", "CyclePlan", "HolePlan", "shortest_order", "route_cost",
    "simulate_job", "JobResult", "HoleResult", "CONTROLLER_TYPES", "CYCLE_RTOL",
    "CYCLE_ATOL_SCALE", "holes_csv_text", "result_json", "HOLE_COLUMNS",
]
