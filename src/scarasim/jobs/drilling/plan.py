"""The drilling cycle planned: the hole order and the joint reference of the whole cycle.

For each hole the cycle is: rapid move at safe height (a synchronized joint move, only theta1,
theta2 and theta4 turn), settle, approach (down to ``approach`` above the surface), plunge at
the feed rate against the thrust, dwell, retract to safe height.  The hole order is as given or
optimized for the shortest cycle (``order = "shortest"``: nearest neighbour plus 2-opt on the
rapid-move times).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...motion import trajectory
from ...motion.reference import Reference
from .job_file import ORDERS, Hole, Job, JobError, hole_xy_configuration

# --------------------------------------------------------------------------- hole order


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
class Segment:
    """A stretch of the cycle from the end of one hole's dwell (or from home) to the end of
    the next hole's dwell: a per-hole run simulates it alone, from rest."""

    pieces: tuple  # the references played one after another
    t0: float  # start in the cycle, s
    t1: float
    hole_index: int | None  # index into CyclePlan.holes of the hole it ends in (None: last)
    thrust: tuple[float, float]  # (F0, C) of its drill
    start_thrust: tuple[float, float] | None  # the drill it starts in (None: at home)


@dataclass(frozen=True)
class CyclePlan:
    reference: trajectory.Reference
    holes: tuple[HolePlan, ...]
    order: tuple[int, ...]  # hole numbers in drilling order
    rapid_time_s: float  # total of the rapid moves between holes (the part the order changes)
    route_length_mm: float  # x-y length of the straight lines between the visited points
    time_split_s: dict = field(default_factory=dict)  # rapid, settle, plunge, dwell, ...
    segments: tuple[Segment, ...] = ()
    given_rapid_time_s: float = 0.0  # the rapid moves in the given order
    n_tool_changes: int = 0


PHASES = ("rapid", "settle", "plunge", "dwell", "retract", "tool_change")


def _visit_order(job: Job, cost: np.ndarray, end: int | None) -> list[int]:
    """Nodes (1..n) in the "shortest" order: tool by tool in the order the tools first
    appear, each tool's holes routed from where the previous tool ended; the given order
    where that is not longer."""
    from . import ordering  # numba: loaded only when an order is planned

    given = list(range(1, len(cost)))
    groups: dict[int, list[int]] = {}
    for node in given:
        groups.setdefault(job.holes[node - 1].tool, []).append(node)
    visit: list[int] = []
    here = 0
    for n, nodes in enumerate(groups.values()):
        last = n == len(groups) - 1
        sub = [here] + nodes + ([end] if last and end is not None else [])
        local = ordering.order_route(cost[np.ix_(sub, sub)], 0,
                                     len(sub) - 1 if last and end is not None else None)
        visit += [sub[k] for k in local]
        here = visit[-1]
    route = [0] + visit + ([end] if end is not None else [])
    if ordering.path_cost(cost, route) > ordering.path_cost(
            cost, [0] + given + ([end] if end is not None else [])):
        return given  # never worse than the given order
    return visit


class _Builder:
    """The cycle's references, piece by piece, with the time of each phase."""

    def __init__(self, job: Job):
        self.job = job
        self.v = np.asarray(job.rapid_velocity)
        self.a = np.asarray(job.rapid_acceleration)
        self.pieces: list = []
        self.t = 0.0
        self.split = dict.fromkeys(PHASES, 0.0)
        self.cuts: list[tuple[int, float]] = [(0, 0.0)]  # (piece index, time) of segments

    def add(self, ref, phase: str) -> float:
        self.pieces.append(ref)
        dt = float(ref.breaks[-1] - ref.breaks[0])
        self.t += dt
        self.split[phase] += dt
        return float(ref.breaks[-1])

    def move(self, q0, q1, phase: str, vel=None) -> float:
        return self.add(trajectory.point_to_point(self.job.robot, q0, q1, profile=self.job.rapid_profile,
                                           velocity=self.v if vel is None else vel,
                                           acceleration=self.a), phase)

    def feed(self, q0, q1) -> None:
        feed_v = self.v.copy()
        feed_v[2] = self.job.feed
        self.add(trajectory.point_to_point(self.job.robot, q0, q1, profile="trapezoidal",
                                           velocity=feed_v, acceleration=self.a), "plunge")

    def hold(self, q, duration: float, phase: str) -> None:
        if duration > 0:
            self.add(trajectory.hold(self.job.robot, q, duration), phase)

    def cut(self) -> None:
        self.cuts.append((len(self.pieces), self.t))


def _plunge(b: _Builder, hole: Hole, q_app: np.ndarray, q_bot: np.ndarray) -> None:
    """Feed down to the bottom: at once, or peck by peck (G83: feed a peck of Q from the last
    depth, back up to the R plane, return at rapid speed to the last depth, feed the next)."""
    if hole.peck is None:
        b.feed(q_app, q_bot)
        return
    ret_v = b.v.copy()
    if b.job.retract_speed is not None:
        ret_v[2] = b.job.retract_speed

    def at(d3: float) -> np.ndarray:
        q = q_app.copy()
        q[2] = d3
        return q

    reached = q_app[2]
    while True:
        nxt = min(reached + hole.peck, q_bot[2])
        b.feed(at(reached), at(nxt))
        if nxt >= q_bot[2]:
            return
        b.move(at(nxt), q_app, "retract", vel=ret_v)
        b.move(q_app, at(nxt), "plunge")
        reached = nxt


def plan_cycle(job: Job, *, order: str | None = None) -> CyclePlan:
    """The joint reference of the whole cycle, its per-hole segments, and the time of each
    hole's phases."""
    from . import ordering  # numba: loaded only when an order is planned

    order = job.order if order is None else order
    if order not in ORDERS:
        raise JobError(f"order must be one of {', '.join(ORDERS)}; got {order!r}")
    q12 = np.array([hole_xy_configuration(job, h.x, h.y, what=f"hole {h.number}")
                    for h in job.holes])
    home_xy = (job.home if job.home is not None else (job.holes[0].x, job.holes[0].y))
    q_home = hole_xy_configuration(job, *home_xy, what="home")
    nodes = np.vstack([q_home[None, :], q12])  # node 0 is home
    end = 0 if job.return_home else None
    limits = (job.rapid_velocity, job.rapid_acceleration, job.rapid_profile)
    given_route = [0, *range(1, len(nodes))] + ([0] if end == 0 else [])
    given = float(np.sum(ordering.rapid_times_along(nodes, given_route, *limits)))
    visit = list(range(1, len(nodes)))
    if order == "shortest":  # (the given order needs no (n, n) matrix of all the moves)
        visit = _visit_order(job, ordering.rapid_time_matrix(nodes, *limits), end)
    d3_safe = job.d3_at(job.safe_z)

    def q_at(node: int, d3: float) -> np.ndarray:
        return np.array([nodes[node][0], nodes[node][1], d3, job.theta4])

    b = _Builder(job)
    here = q_at(0, d3_safe)
    hole_plans = []
    rapid_total = 0.0
    xy_prev = np.array(home_xy, dtype=float)
    route = 0.0
    tool_changes = 0
    for node in visit:
        hole = job.holes[node - 1]
        if hole_plans and hole.tool != hole_plans[-1].hole.tool:
            b.hold(here, job.tool_change_time, "tool_change")
            tool_changes += 1
        t_start = b.t
        q_safe = q_at(node, d3_safe)
        if np.any(q_safe != here):
            rapid_total += b.move(here, q_safe, "rapid")
        b.hold(q_safe, job.settle, "settle")
        approach = job.approach if hole.approach is None else hole.approach
        d3_approach = job.d3_at(job.surface_z + approach)
        q_app = q_at(node, d3_approach)
        if d3_approach != d3_safe:
            b.move(q_safe, q_app, "plunge")
        t_plunge = b.t
        q_bot = q_at(node, job.d3_at(job.surface_z - hole.depth))
        _plunge(b, hole, q_app, q_bot)
        b.hold(q_bot, job.dwell if hole.dwell is None else hole.dwell, "dwell")
        t_dwell_end = b.t
        b.cut()
        ret_v = b.v.copy()
        if job.retract_speed is not None:
            ret_v[2] = job.retract_speed
        b.move(q_bot, q_safe, "retract", vel=ret_v)
        here = q_safe
        hole_plans.append(HolePlan(hole=hole, q_safe=q_safe, q_bottom=q_bot, t_start=t_start,
                                   t_plunge=t_plunge, t_dwell_end=t_dwell_end, t_end=b.t))
        route += float(np.hypot(hole.x - xy_prev[0], hole.y - xy_prev[1]))
        xy_prev = np.array([hole.x, hole.y])
    if job.return_home:
        q_end = q_at(0, d3_safe)
        if np.any(q_end != here):
            rapid_total += b.move(here, q_end, "rapid")
        route += float(np.hypot(home_xy[0] - xy_prev[0], home_xy[1] - xy_prev[1]))
    b.cuts.append((len(b.pieces), b.t))
    reference = join(b.pieces, kind="drilling-cycle")
    segments = _segments(job, b, hole_plans)
    return CyclePlan(reference=reference, holes=tuple(hole_plans),
                     order=tuple(job.holes[k - 1].number for k in visit),
                     rapid_time_s=rapid_total, route_length_mm=route * 1e3,
                     time_split_s=dict(b.split), segments=segments,
                     given_rapid_time_s=given, n_tool_changes=tool_changes)


def join(pieces, *, kind: str) -> Reference:
    """The pieces played one after another: trajectory.concatenate's result (the same
    arithmetic, so the same bits) without its continuity checks, which cost 1 ms a piece
    (the builder makes every piece start where the one before ends)."""
    starts = [np.asarray(p.breaks) - p.breaks[0] for p in pieces]
    parts = [starts[0]]
    t = float(starts[0][-1])
    for b in starts[1:]:
        parts.append(b[1:] + t)
        t += float(b[-1])
    return Reference(breaks=np.concatenate(parts),
                     coefs=np.concatenate([np.asarray(p.coefs) for p in pieces]),
                     q_start=pieces[0].q_start, kind=kind, t_final=t)


def _segments(job: Job, b: _Builder, hole_plans) -> tuple[Segment, ...]:
    out = []
    thrusts = [job.thrust_of(hp.hole) for hp in hole_plans]
    for k, ((p0, t0), (p1, t1)) in enumerate(zip(b.cuts[:-1], b.cuts[1:])):
        if p1 == p0:
            continue  # nothing left after the last dwell
        index = k if k < len(hole_plans) else None
        out.append(Segment(pieces=tuple(b.pieces[p0:p1]), t0=t0, t1=t1, hole_index=index,
                           thrust=thrusts[k] if index is not None else thrusts[-1],
                           start_thrust=thrusts[k - 1] if k > 0 else None))
    return tuple(out)
