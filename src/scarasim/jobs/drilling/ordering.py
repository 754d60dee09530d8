"""Hole order for thousands of holes: nearest neighbour, then 2-opt and Or-opt moves, all on
rapid-move TIMES between the joint configurations (a SCARA's joints move at once, so the time
of a move is the slowest joint's time-optimal profile, not the Euclidean distance).

The moves look only at each hole's ``K_NEIGHBOURS`` quickest neighbours (a neighbour list), so
a pass costs O(n K) plus the reversals, and they never lengthen the route.  Compiled with numba
(:mod:`scarasim.common.jit`); without it the same code runs as Python, slowly.
"""

from __future__ import annotations

import numpy as np

from ...common.jit import jit, jit_inline
from ...motion import trajectory

K_NEIGHBOURS = 12
#: up to this many nodes every node is a neighbour: the moves search the whole route
FULL_NEIGHBOURS_UP_TO = 200
_EPS = 1e-12  # s: a move must gain more than this (rounding never loops)


def _limits(q12, velocity, acceleration):
    v = np.ascontiguousarray(velocity, dtype=float)[:2].copy()
    a = np.ascontiguousarray(acceleration, dtype=float)[:2].copy()
    return np.ascontiguousarray(q12, dtype=float), v, a


def rapid_time_matrix(q12: np.ndarray, velocity, acceleration, profile: str) -> np.ndarray:
    """Times (s) of the rapid moves between all pairs of (theta1, theta2) configurations,
    (n, n): the closed forms of trajectory.point_to_point for the profile and limits (the
    move is synchronized: each joint's time at its limits, the slowest one sets it)."""
    q, v, a = _limits(q12, velocity, acceleration)
    return _time_matrix(q, v, a, profile == "quintic", trajectory.QUINTIC_PEAK_VELOCITY,
                        trajectory.QUINTIC_PEAK_ACCELERATION)


def rapid_times_along(q12: np.ndarray, route, velocity, acceleration,
                      profile: str) -> np.ndarray:
    """Times (s) of the rapid moves route[k] -> route[k + 1] only, (len(route) - 1,): the
    given order's cost without the (n, n) matrix (10,000 holes: 800 MB)."""
    q, v, a = _limits(q12, velocity, acceleration)
    return _times_along(q, np.asarray(route, dtype=np.int64), v, a, profile == "quintic",
                        trajectory.QUINTIC_PEAK_VELOCITY, trajectory.QUINTIC_PEAK_ACCELERATION)


@jit_inline
def _move_time(q, r, c, v, a, quintic, kv, ka):
    """Synchronized move r -> c.  Trapezoid: the joint scale factors v_j / d_j and a_j / d_j,
    the smallest of each sets the move; a triangle when the peak speed is not reached.
    Quintic: the slowest joint's time at its peak speed and acceleration."""
    if quintic:
        t = 0.0
        for j in range(q.shape[1]):
            d = abs(q[r, j] - q[c, j])
            t = max(t, kv * d / v[j], np.sqrt(ka * d / a[j]))
        return t
    v_s, a_s = np.inf, np.inf
    for j in range(q.shape[1]):
        d = abs(q[r, j] - q[c, j])
        if d > 0:
            v_s = min(v_s, v[j] / d)
            a_s = min(a_s, a[j] / d)
    if v_s == np.inf:
        return 0.0
    return 2.0 / np.sqrt(a_s) if v_s * v_s / a_s >= 1.0 else 1.0 / v_s + v_s / a_s


@jit
def _time_matrix(q, v, a, quintic, kv, ka):
    n = q.shape[0]
    out = np.zeros((n, n))
    for r in range(n):
        for c in range(r + 1, n):
            out[r, c] = out[c, r] = _move_time(q, r, c, v, a, quintic, kv, ka)
    return out


@jit
def _times_along(q, route, v, a, quintic, kv, ka):
    out = np.zeros(max(route.shape[0] - 1, 0))
    for k in range(out.shape[0]):
        out[k] = _move_time(q, route[k], route[k + 1], v, a, quintic, kv, ka)
    return out


def path_cost(cost: np.ndarray, route) -> float:
    """Sum of cost along the route (node indices)."""
    route = np.asarray(route, dtype=np.int64)
    return float(np.sum(cost[route[:-1], route[1:]])) if route.size > 1 else 0.0


def order_route(cost: np.ndarray, start: int, end: int | None = None) -> list[int]:
    """A short open route from ``start`` through every other node (to ``end`` if given):
    nearest neighbour, then 2-opt and Or-opt to a local optimum.  Returns the visited nodes
    without start and end."""
    n = len(cost)
    if n <= 2 or (end is not None and n <= 3):
        return [k for k in range(n) if k not in (start, end)]
    c = _with_free_end(cost) if end is None else np.ascontiguousarray(cost, dtype=float)
    last = n if end is None else end
    route = _nearest_neighbour(c, start, last)
    nbrs = _neighbours(c, len(c) - 1 if len(c) <= FULL_NEIGHBOURS_UP_TO else K_NEIGHBOURS)
    _improve(c, route, nbrs)
    return [int(k) for k in route[1:-1]]


def _neighbours(cost: np.ndarray, k: int) -> np.ndarray:
    """Each node's k quickest other nodes, quickest first, (n, k)."""
    c = cost.copy()
    np.fill_diagonal(c, np.inf)
    part = np.argpartition(c, k - 1, axis=1)[:, :k] if k < len(c) - 1 else \
        np.tile(np.arange(len(c)), (len(c), 1))
    rows = np.arange(len(c))[:, None]
    part = np.take_along_axis(part, np.argsort(c[rows, part], axis=1, kind="stable"), axis=1)
    return np.ascontiguousarray(part[:, :k], dtype=np.int64)


def _with_free_end(cost: np.ndarray) -> np.ndarray:
    """A dummy last node at zero cost from every node: an open route ends anywhere."""
    n = len(cost)
    c = np.zeros((n + 1, n + 1))
    c[:n, :n] = cost
    c[n, :n] = c[:n, n] = 1e30  # the dummy is only ever the fixed end
    c[:n, n] = 0.0
    return c


@jit
def _nearest_neighbour(cost, start, last):
    n = cost.shape[0]
    route = np.empty(n, dtype=np.int64)
    free = np.ones(n, dtype=np.bool_)
    free[start] = False
    free[last] = False
    route[0] = start
    here = start
    for k in range(1, n - 1):
        best, best_c = -1, np.inf
        for m in range(n):
            if free[m] and cost[here, m] < best_c:
                best, best_c = m, cost[here, m]
        route[k] = best
        free[best] = False
        here = best
    route[n - 1] = last
    return route


@jit
def _reverse(route, pos, i, j):
    while i < j:
        a, b = route[i], route[j]
        route[i], route[j] = b, a
        pos[b], pos[a] = i, j
        i += 1
        j -= 1


@jit
def _two_opt_pass(cost, route, pos, nbrs):
    """One pass of neighbour-list 2-opt: for each edge (a, b), try the edge (a, c) to a quick
    neighbour c of a, reversing b .. c.  Returns whether anything improved."""
    n = route.shape[0]
    improved = False
    for i in range(1, n - 1):
        a, b = route[i - 1], route[i]
        for c in nbrs[a]:
            j = pos[c]
            if j <= i or j >= n - 1:
                continue
            d = route[j + 1]
            delta = cost[a, c] + cost[b, d] - cost[a, b] - cost[c, d]
            if delta < -1e-12:
                _reverse(route, pos, i, j)
                improved = True
                a, b = route[i - 1], route[i]
    return improved


@jit
def _or_opt_pass(cost, route, pos, nbrs, length):
    """One pass of Or-opt: move a stretch of ``length`` holes (either way round) between a
    neighbour c of its first hole and c's successor."""
    n = route.shape[0]
    improved = False
    i = 1
    while i + length < n:
        s0, s1 = route[i], route[i + length - 1]
        p, q = route[i - 1], route[i + length]
        removed = cost[p, s0] + cost[s1, q] - cost[p, q]
        moved = False
        for c in nbrs[s0]:
            k = pos[c]
            if (i - 1 <= k < i + length) or k >= n - 1:
                continue
            e = route[k + 1]
            fwd = cost[c, s0] + cost[s1, e] - cost[c, e]  # c s0 .. s1 e
            rev = cost[c, s1] + cost[s0, e] - cost[c, e]  # c s1 .. s0 e
            best = min(fwd, rev)
            if best < removed - 1e-12:
                _move_stretch(route, pos, i, length, k, rev < fwd)
                improved = moved = True
                break
        if not moved:
            i += 1
    return improved


@jit
def _move_stretch(route, pos, i, length, k, flip):
    """Take route[i:i+length] out and put it after the node now at position k."""
    seg = route[i:i + length].copy()
    if flip:
        seg = seg[::-1].copy()
    if k > i:  # shift the nodes between left
        for m in range(i + length, k + 1):
            route[m - length] = route[m]
        start = k - length + 1
    else:  # shift right
        for m in range(i - 1, k, -1):
            route[m + length] = route[m]
        start = k + 1
    for m in range(length):
        route[start + m] = seg[m]
    lo, hi = min(i, start), max(i + length, k + 1)
    for m in range(lo, hi):
        pos[route[m]] = m


@jit
def _improve(cost, route, nbrs):
    n = route.shape[0]
    pos = np.empty(n, dtype=np.int64)
    for m in range(n):
        pos[route[m]] = m
    for _ in range(1000):  # a local optimum comes far sooner
        improved = _two_opt_pass(cost, route, pos, nbrs)
        for length in (1, 2, 3):
            improved = _or_opt_pass(cost, route, pos, nbrs, length) or improved
        if not improved:
            break
