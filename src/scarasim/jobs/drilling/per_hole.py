"""The cycle simulated hole by hole, in parallel: for thousands of holes.

At the end of a hole's dwell the arm stands still at the bottom of the hole (that is where the
hole is measured, and a hole that passes stands within micrometres of its target): what comes
after no longer depends on what came before.  The cycle is cut there (:class:`plan.Segment`:
from the end of one hole's dwell to the end of the next one's) and every segment is simulated
on its own, starting AT REST at the bottom of the hole before (the first from rest at home).
A rest state (the quill's holding current and integral against gravity and the drill's
thrust F0, zero elsewhere) comes from a hold simulated to a standstill, one per drill.

The joins are checked, not assumed: at the end of each segment (the next hole's dwell end) the
simulated state is compared with the rest state the next segment starts from; the largest
x-y and z offsets of the tool point and current offset go into the summary
(``max_join_error_mm``, ``max_join_depth_error_mm``, ``max_join_current_a``), and a join
beyond ``JOIN_TOL_FRACTION`` of the x-y or depth tolerance fails the job (use ``simulation = "whole"``).  tests/test_cam_per_hole.py compares the per-hole
errors with a run of the whole cycle.  One approximation: a segment runs with the thrust of
the hole it ends in, also while it retracts from the hole before (which matters only after a
tool change, above the plate the thrust is off either way).

Memory stays bounded: each segment's samples are reduced to its hole's record, its metrics and
every ``stride``-th sample of the stored time series (at most ``MAX_SERIES_ROWS`` rows).  The
compiled integrator releases the GIL, so the segments run on all cores in threads.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ...motion import trajectory
from ...sim import checks, kernel, thrust_kernel
from ...sim.metrics import run_metrics
from .plan import join
from ...sim.simulation import (DEFAULT_ATOL, SETTLE_TOL_MM, STATE_BOUND, Result,
                               _closed_loop_columns, _frozen)

JOIN_TOL_FRACTION = 0.1  # of the x-y tolerance
MAX_SERIES_ROWS = 20_000
REST_HOLD_S = 3.0  # s of hold to reach the rest state (the PID's integral settles in ~0.25 s)


def rest_state(job, P, q, rtol, atol) -> np.ndarray:
    """The closed loop's state at rest at q (4,): a hold simulated until it stops.  Returned
    with q1, q2 of q and d3 as its offset from q's d3 (a PD sags)."""
    ref = trajectory.hold(job.robot, q, REST_HOLD_S)
    x0 = np.zeros(kernel.NX)
    x0[:3] = q[:3]
    t = np.array([0.0, REST_HOLD_S])
    Y, status, *_ = thrust_kernel.integrator(P)(x0, t, P, np.ascontiguousarray(ref.breaks, dtype=float),
                                     np.ascontiguousarray(ref.coefs, dtype=float), rtol, atol,
                                     REST_HOLD_S / 20, 5_000_000, STATE_BOUND)
    x = Y[-1].copy()
    x[:2] = q[:2]
    x[3:6] = 0.0
    x[2] -= q[2]  # offset of d3 from its reference at rest (a PD sags)
    return x


def _start(rest: np.ndarray, q0: np.ndarray) -> np.ndarray:
    x = rest.copy()
    x[:2] = q0[:2]
    x[2] = q0[2] + rest[2]
    return x


class _Run:
    """What every segment's run shares."""

    def __init__(self, job, plan, rtol, atol_scale):
        self.job, self.plan, self.rtol = job, plan, rtol
        self.atol = np.full(kernel.NX, DEFAULT_ATOL * atol_scale) \
            if np.ndim(DEFAULT_ATOL) == 0 else np.asarray(DEFAULT_ATOL) * atol_scale
        self.P = {th: kernel.pack(job.robot, thrust=(job.d3_surface, *th))
                  for th in {s.thrust for s in plan.segments}}
        first = plan.segments[0]
        self.rest = {None: rest_state(job, self.P[first.thrust], first.pieces[0].q_start, rtol,
                                      self.atol)}
        below = plan.holes[0].q_bottom  # any point below the surface: thrust on
        for th, P in self.P.items():
            self.rest[th] = rest_state(job, P, below, rtol, self.atol)
        total = sum(s.t1 - s.t0 for s in plan.segments) / job.dt_out
        self.stride = max(1, math.ceil(total / MAX_SERIES_ROWS))
        self.vs = np.array([[d.Vs for d in job.robot.drives]])
        self.geom = np.array([[job.robot.geometry.L1, job.robot.geometry.L2]])

    def segment(self, seg):
        """Simulate one segment: (its run's metrics, the hole's sample, the kept rows, the
        end state, success)."""
        ref = join(seg.pieces, kind="drilling-segment")
        P = self.P[seg.thrust]
        run = checks.settings(ref, t_end=None, dt_out=self.job.dt_out, rtol=self.rtol,
                              atol=self.atol, default_atol=DEFAULT_ATOL, h_max=None,
                              max_steps=5_000_000)
        x0 = _start(self.rest[seg.start_thrust], ref.q_start)
        breaks = np.ascontiguousarray(ref.breaks, dtype=float)
        coefs = np.ascontiguousarray(ref.coefs, dtype=float)
        Y, status, _, _, n_acc, n_rej = thrust_kernel.integrator(P)(x0, run.t, P, breaks, coefs, run.rtol,
                                                         run.atol, run.h_max, run.max_steps,
                                                         STATE_BOUND)
        V, _ = kernel.outputs(run.t, Y, P, breaks, coefs)
        qr = ref.evaluate(run.t)[0]
        m = run_metrics(run.t, Y[None], qr, V[None], self.geom, self.vs, SETTLE_TOL_MM * 1e-3)
        sample = None
        if seg.hole_index is not None:
            sample = np.append(Y[-1, :3], qr[-1, 3])  # the segment ends at the dwell's end
        keep = slice(0, None, self.stride)
        cols = _closed_loop_columns(self.job.robot, ref, run.t[keep].copy(), Y[keep].copy(), P)
        cols["t"] = cols["t"] + seg.t0
        return {"metrics": m, "sample": sample, "cols": cols, "end": Y[-1].copy(),
                "q_end": qr[-1], "ok": status == kernel.OK, "steps": (int(n_acc), int(n_rej))}


def simulate_segments(job, plan, *, rtol: float, atol_scale: float, workers: int | None = None):
    """Every segment of the plan simulated (threads over the cores).  Returns (the
    per-hole samples [(x, y, z) at the dwell end, peak currents, saturated times], the
    summary numbers of the whole run, a Result holding the decimated series)."""
    from ...model.kinematics import tool_pose

    start = time.perf_counter()
    shared = _Run(job, plan, rtol, atol_scale)
    workers = workers or os.cpu_count() or 1
    per_hole: dict[int, tuple] = {}
    parts, joins = [], []
    totals = {"peak_current_a": np.zeros(3), "peak_voltage_v": np.zeros(3),
              "saturated_time_s": np.zeros(3), "supply_energy_j": 0.0,
              "max_tracking_error_d3_m": 0.0, "n_steps": 0, "n_rejected": 0}
    ok = True
    segs = plan.segments
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for n, out in enumerate(pool.map(shared.segment, segs)):
            m = out["metrics"]
            ok &= bool(out["ok"])
            _accumulate(totals, m, out["steps"])
            if out["sample"] is not None:
                xyz = tool_pose(job.robot, out["sample"][None])[0, :3]
                per_hole[segs[n].hole_index] = (xyz, m["peak_current_a"][0],
                                                m["saturated_time_s"][0])
            if n + 1 < len(segs):
                joins.append(_join_error(job, shared.rest[segs[n + 1].start_thrust],
                                         out["end"], out["q_end"]))
            parts.append(out["cols"])
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    join_mm, join_z, join_a = (max((j[k] for j in joins), default=0.0) for k in range(3))
    summary = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in totals.items()}
    summary.update(wall_time_s=time.perf_counter() - start, success=ok,
                   message="ok" if ok else "a segment's simulation failed",
                   max_join_error_mm=join_mm, max_join_depth_error_mm=join_z,
                   max_join_current_a=join_a,
                   n_segments=len(segs), series_stride=shared.stride, workers=workers)
    result = Result(columns=_frozen(cols), summary=summary, success=ok,
                    message=summary["message"], kind="closed-loop")
    return per_hole, summary, result


def _accumulate(totals: dict, m, steps) -> None:
    for key in ("peak_current_a", "peak_voltage_v"):
        totals[key] = np.maximum(totals[key], m[key][0])
    totals["saturated_time_s"] = totals["saturated_time_s"] + m["saturated_time_s"][0]
    totals["supply_energy_j"] += float(m["supply_energy_j"][0])
    totals["max_tracking_error_d3_m"] = max(totals["max_tracking_error_d3_m"],
                                            float(m["max_tracking_error"][0, 2]))
    totals["n_steps"] += steps[0]
    totals["n_rejected"] += steps[1]


def _join_error(job, rest: np.ndarray, end: np.ndarray, q_ref_end: np.ndarray):
    """(x-y and z tool-point offsets in mm, largest current offset in A) of a segment's end
    state from the rest state the next segment starts from."""
    from ...model.kinematics import tool_pose

    want = _start(rest, q_ref_end)
    q = np.array([end[:3].tolist() + [q_ref_end[3]], want[:3].tolist() + [q_ref_end[3]]])
    p = tool_pose(job.robot, q)
    return (float(np.hypot(*(p[0, :2] - p[1, :2]))) * 1e3, abs(float(p[0, 2] - p[1, 2])) * 1e3,
            float(np.max(np.abs(end[6:9] - want[6:9]))))
