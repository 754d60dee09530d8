"""The drilling cycle planned: the hole order and the joint reference of the whole cycle.

For each hole the cycle is: rapid move at safe height (a synchronized joint move, only theta1,
theta2 and theta4 turn), settle, approach (down to ``approach`` above the surface), plunge at
the feed rate against the thrust, dwell, retract to safe height.  The hole order is as given or
optimized for the shortest cycle (``order = "shortest"``: nearest neighbour plus 2-opt on the
rapid-move times).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...motion import trajectory
from .job_file import ORDERS, Hole, Job, JobError, hole_xy_configuration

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
