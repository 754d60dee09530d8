"""Summary metrics of closed-loop runs, one or a whole batch, in one compiled pass.

Trapezoidal time integrals over the output samples; the tool point from eq. 5.  Used by
``simulate`` (a batch of one) and ``simulate_batch``, so both report the same numbers.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.fastkin import sincos
from ..common.jit import jit, jit_inline, jit_parallel, prange

#: per-motor metrics (B, 3) and per-run metrics (B,), in the order of the kernel's outputs
PER_MOTOR = ("final_error", "max_tracking_error", "peak_current_a", "rms_current_a",
             "peak_voltage_v", "saturated_time_s")
PER_RUN = ("max_tool_error_mm", "final_tool_error_mm", "supply_energy_j", "settling_time_s")


@jit_inline
def _max_nan(a, b):
    """max(a, b) that keeps a NaN: a NaN sample makes the metric NaN, not the largest of the
    finite ones."""
    if a != a:
        return a
    if b != b or b > a:
        return b
    return a


@jit_inline
def _metrics_one(b, t, Y, qr, V, geom, vs, settle_tol, per_motor, per_run):
    n = t.shape[0]
    span = max(t[n - 1] - t[0], 1e-300)
    if True:  # one run: variant b
        L1 = geom[b, 0]
        L2 = geom[b, 1]
        for j in range(3):
            mx_e = 0.0
            pk_i = 0.0
            pk_v = 0.0
            i2 = 0.0
            sat = 0.0
            prev_i2 = 0.0
            prev_on = 0.0
            for k in range(n):
                e = abs(qr[k, j] - Y[b, k, j])
                mx_e = _max_nan(mx_e, e)
                i = Y[b, k, 6 + j]
                pk_i = _max_nan(pk_i, abs(i))
                v = V[b, k, j]
                pk_v = _max_nan(pk_v, abs(v))
                on = 1.0 if abs(v) >= vs[b, j] * (1.0 - 1e-12) else 0.0
                if k > 0:
                    dt = t[k] - t[k - 1]
                    i2 += 0.5 * (i * i + prev_i2) * dt
                    sat += 0.5 * (on + prev_on) * dt
                prev_i2 = i * i
                prev_on = on
            per_motor[b, 0, j] = qr[n - 1, j] - Y[b, n - 1, j]
            per_motor[b, 1, j] = mx_e
            per_motor[b, 2, j] = pk_i
            per_motor[b, 3, j] = math.sqrt(i2 / span)
            per_motor[b, 4, j] = pk_v
            per_motor[b, 5, j] = sat
        # tool point (eq. 5) against the reference's, energy into the armatures, settling
        s1, c1 = sincos(Y[b, n - 1, 0])
        s12, c12 = sincos(Y[b, n - 1, 0] + Y[b, n - 1, 1])
        xf = L1 * c1 + L2 * c12
        yf = L1 * s1 + L2 * s12
        mx_tool = 0.0
        tool = 0.0
        energy = 0.0
        prev_p = 0.0
        last_far = -1
        for k in range(n):
            s1, c1 = sincos(Y[b, k, 0])
            s12, c12 = sincos(Y[b, k, 0] + Y[b, k, 1])
            x = L1 * c1 + L2 * c12
            y = L1 * s1 + L2 * s12
            s1, c1 = sincos(qr[k, 0])
            s12, c12 = sincos(qr[k, 0] + qr[k, 1])
            xr = L1 * c1 + L2 * c12
            yr = L1 * s1 + L2 * s12
            tool = math.hypot(x - xr, y - yr)
            mx_tool = _max_nan(mx_tool, tool)
            if math.hypot(x - xf, y - yf) > settle_tol:
                last_far = k
            p = V[b, k, 0] * Y[b, k, 6] + V[b, k, 1] * Y[b, k, 7] + V[b, k, 2] * Y[b, k, 8]
            if k > 0:
                energy += 0.5 * (p + prev_p) * (t[k] - t[k - 1])
            prev_p = p
        per_run[b, 0] = mx_tool * 1e3
        per_run[b, 1] = tool * 1e3
        per_run[b, 2] = energy
        per_run[b, 3] = t[min(last_far + 1, n - 1)] if math.isfinite(xf + yf) else np.nan


@jit
def _metrics_serial(t, Y, qr, V, geom, vs, settle_tol, per_motor, per_run):
    for b in range(Y.shape[0]):
        _metrics_one(b, t, Y, qr, V, geom, vs, settle_tol, per_motor, per_run)


@jit_parallel
def _metrics_parallel(t, Y, qr, V, geom, vs, settle_tol, per_motor, per_run):
    for b in prange(Y.shape[0]):
        _metrics_one(b, t, Y, qr, V, geom, vs, settle_tol, per_motor, per_run)


def run_metrics(t, Y, qr, V, geom, vs, settle_tol_m) -> dict[str, np.ndarray]:
    """Metrics of B runs: t (N,), states Y (B, N, >= 9), reference qr (N, >= 3), clamped
    voltages V (B, N, 3), geometry (B, 2) = (L1, L2), supply voltages vs (B, 3).

    Returns {name: (B, 3)} for :data:`PER_MOTOR` and {name: (B,)} for :data:`PER_RUN`;
    errors are q_ref - q; settling is the first time after which the tool point stays within
    ``settle_tol_m`` of its final position.  A NaN sample makes its metrics NaN; an empty run
    has NaN metrics.
    """
    nb, n = Y.shape[0], len(t)
    per_motor = np.full((nb, len(PER_MOTOR), 3), np.nan)
    per_run = np.full((nb, len(PER_RUN)), np.nan)
    _check_shapes(n, nb, Y, qr, V, geom, vs)
    if n == 0:  # an empty run has no metrics
        return _named(per_motor, per_run)
    kernel = _metrics_parallel if nb > 1 else _metrics_serial  # no thread start for one run
    kernel(np.ascontiguousarray(t, float), Y, np.ascontiguousarray(qr, float), V,
             np.ascontiguousarray(geom, float), np.ascontiguousarray(vs, float),
             float(settle_tol_m), per_motor, per_run)
    return _named(per_motor, per_run)


def _check_shapes(n, nb, Y, qr, V, geom, vs) -> None:
    """The compiled pass reads these without bounds checks: refuse arrays that are too small."""
    ok = (Y.ndim == 3 and Y.shape[1] == n and Y.shape[2] >= 9 and np.ndim(qr) == 2
          and np.shape(qr)[0] == n and np.shape(qr)[1] >= 3 and V.shape == (nb, n, 3)
          and np.shape(geom) == (nb, 2) and np.shape(vs) == (nb, 3))
    if not ok:
        raise ValueError(f"run_metrics: inconsistent shapes t ({n},), Y {Y.shape}, qr "
                         f"{np.shape(qr)}, V {V.shape}, geom {np.shape(geom)}, vs {np.shape(vs)}")


def _named(per_motor, per_run) -> dict[str, np.ndarray]:
    out = {name: per_motor[:, m, :] for m, name in enumerate(PER_MOTOR)}
    out.update({name: per_run[:, m] for m, name in enumerate(PER_RUN)})
    return out


@jit_inline
def _segment_distance(px, py, path, s):
    ax = path[s, 0]
    ay = path[s, 1]
    dx = path[s + 1, 0] - ax
    dy = path[s + 1, 1] - ay
    L2 = dx * dx + dy * dy
    u = 0.0
    if L2 > 0.0:
        u = min(max(((px - ax) * dx + (py - ay) * dy) / L2, 0.0), 1.0)
    ex = px - (ax + u * dx)
    ey = py - (ay + u * dy)
    return math.sqrt(ex * ex + ey * ey)


@jit_inline
def _cell(v, lo, cell, ncell):
    """Grid index of coordinate v, clamped to 0 .. ncell - 1 before the conversion to int (a
    NaN or an overflowed coordinate must never become an index out of the grid)."""
    f = (v - lo) / cell
    if not f >= 0.0:  # also NaN
        return 0
    if f >= ncell - 1:
        return ncell - 1
    return int(f)


@jit
def _grid(path):
    """A uniform grid of cells over the segments of path, each segment listed (CSR: count,
    members) in every cell its bounding box touches.  A point outside the grid searches its
    clamped cells (_cell), which hold every segment within its radius: still exact."""
    m = path.shape[0] - 1
    xmin = path[:, 0].min()
    ymin = path[:, 1].min()
    xmax = path[:, 0].max()
    ymax = path[:, 1].max()
    span = max(xmax - xmin, ymax - ymin, 1e-12)
    ncell = max(1, min(256, 4 * int(math.sqrt(m)) + 1))  # cells per side: a few segments each
    cell = span / ncell * (1.0 + 1e-9)
    count = np.zeros(ncell * ncell + 1, np.int64)
    members = np.empty(0, np.int64)
    fill = count[:-1].copy()
    for pass_ in range(2):
        if pass_ == 1:
            for c in range(ncell * ncell):
                count[c + 1] += count[c]
            fill = count[:-1].copy()
            members = np.empty(count[ncell * ncell], np.int64)
        for sgm in range(m):
            i0 = _cell(min(path[sgm, 0], path[sgm + 1, 0]), xmin, cell, ncell)
            i1 = _cell(max(path[sgm, 0], path[sgm + 1, 0]), xmin, cell, ncell)
            j0 = _cell(min(path[sgm, 1], path[sgm + 1, 1]), ymin, cell, ncell)
            j1 = _cell(max(path[sgm, 1], path[sgm + 1, 1]), ymin, cell, ncell)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    c = i * ncell + j
                    if pass_ == 0:
                        count[c + 1] += 1
                    else:
                        members[fill[c]] = sgm
                        fill[c] += 1
    return count, members, xmin, ymin, cell, ncell


@jit_inline
def _nearest(px, py, path, s0, s_prev, count, members, xmin, ymin, cell, ncell):
    """(distance, segment) of the point's nearest segment: seeded with segments s0 and s_prev,
    the best of which bounds the cells to visit."""
    best = _segment_distance(px, py, path, s0)
    d_prev = _segment_distance(px, py, path, s_prev)
    if d_prev < best:
        best = d_prev
        s0 = s_prev
    i0 = _cell(px - best, xmin, cell, ncell)
    i1 = _cell(px + best, xmin, cell, ncell)
    j0 = _cell(py - best, ymin, cell, ncell)
    j1 = _cell(py + best, ymin, cell, ncell)
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            c = i * ncell + j
            for k in range(count[c], count[c + 1]):
                d = _segment_distance(px, py, path, members[k])
                if d < best:
                    best = d
                    s0 = members[k]
    return best, s0


@jit_inline
def _descend(px, py, path, s):
    """(distance, segment) after stepping from segment s to a neighbour while it is nearer
    (at most 64 steps): an upper bound of the point's distance, and the next point's seed."""
    m = path.shape[0] - 1
    best = _segment_distance(px, py, path, s)
    for _ in range(64):
        moved = False
        for cand in (s - 1, s + 1):
            if 0 <= cand < m:
                d = _segment_distance(px, py, path, cand)
                if d < best:
                    best, s, moved = d, cand, True
        if not moved:
            break
    return best, s


@jit
def _path_deviation_kernel(path, count, members, xmin, ymin, cell, ncell, pts, out):
    """Exact nearest-segment distances into out, with a uniform grid of cells over the segments
    so that a point looks only at the cells within its current best distance; returns their
    largest.  NaN for a point that is not finite.  ``path`` and its grid: :func:`polyline`."""
    m = path.shape[0] - 1
    npts = pts.shape[0]
    s_prev = 0
    largest = 0.0
    for n in range(npts):
        px = pts[n, 0]
        py = pts[n, 1]
        if not (math.isfinite(px) and math.isfinite(py)):
            out[n] = np.nan
            largest = np.nan
            continue
        # seed with the previous point's nearest segment (points move continuously) and the
        # segment at the same fraction of the run
        s0 = min(m - 1, (n * m) // max(npts - 1, 1))
        best, s_prev = _nearest(px, py, path, s0, s_prev, count, members, xmin, ymin, cell,
                                ncell)
        out[n] = best
        largest = _max_nan(largest, best)
    return largest


@jit
def _max_deviation_kernel(path, count, members, xmin, ymin, cell, ncell, pts):
    """The largest of :func:`_path_deviation_kernel`'s distances, searched exactly only for
    the points that can hold it.  Pass 1 bounds every point's distance from above by a nearby
    segment's (:func:`_descend` from the previous point's segment: cheap, and nearly always
    the exact distance); pass 2 searches the point of the largest bound, then only the points
    whose bound exceeds the largest distance found.  NaN if a point or a bound is."""
    npts = pts.shape[0]
    upper = np.empty(npts)
    seg = np.empty(npts, np.int64)
    s = 0
    top = 0
    for n in range(npts):
        if not (math.isfinite(pts[n, 0]) and math.isfinite(pts[n, 1])):
            return np.nan
        upper[n], s = _descend(pts[n, 0], pts[n, 1], path, s)
        seg[n] = s
        if not upper[n] <= upper[top]:  # also NaN
            top = n
    largest = -1.0
    for k in range(npts + 1):
        n = top if k == 0 else k - 1  # the largest bound first
        if upper[n] != upper[n]:
            return np.nan
        if upper[n] > largest:
            best, _ = _nearest(pts[n, 0], pts[n, 1], path, seg[n], seg[n], count, members,
                               xmin, ymin, cell, ncell)
            largest = _max_nan(largest, best)
    return largest


@jit
def _thin(path, tol):
    """Mask of the points kept: each at least tol from the last kept point; the last always."""
    keep = np.zeros(path.shape[0], np.bool_)
    keep[0] = True
    last = 0
    for i in range(1, path.shape[0]):
        if math.hypot(path[i, 0] - path[last, 0], path[i, 1] - path[last, 1]) >= tol:
            keep[i] = True
            last = i
    keep[path.shape[0] - 1] = True
    return keep


def path_deviation(path_xy, pts) -> np.ndarray:
    """Distance of each point (N, 2) to the polyline path (M, 2), (N,): exact for the path
    with points closer than 1e-9 m to their predecessor merged, so within 1e-9 m."""
    return _deviation(polyline(path_xy), pts, False)[0]


def max_path_deviation(path_xy, pts, prepared=None) -> float:
    """The largest of :func:`path_deviation` (the same number, NaN if any is), computed only for
    the points that can hold it.  ``prepared``: :func:`polyline` of path_xy, made before (a
    run's ideal path is the same for every run of its reference and robot)."""
    return _deviation(polyline(path_xy) if prepared is None else prepared, pts, True)[1]


def polyline(path_xy):
    """The path (M, 2) ready for distance queries: points within 1e-9 m of the last one kept
    dropped (a quintic's ends crowd its samples; the polyline moves by less than that), and
    its grid of cells; None for an empty path or one that is not finite (NaN distances)."""
    path_xy = _xy("path", np.asarray(path_xy, float))
    if len(path_xy) == 0 or not np.all(np.isfinite(path_xy)):
        return None
    path_xy = path_xy[_thin(np.ascontiguousarray(path_xy), 1e-9)]
    if len(path_xy) == 1:  # a path of one point: the segment from it to itself
        path_xy = np.vstack([path_xy, path_xy])
    path_xy = np.ascontiguousarray(path_xy, float)
    return (path_xy,) + tuple(_grid(path_xy))


def _xy(name: str, a: np.ndarray) -> np.ndarray:
    if a.ndim != 2 or a.shape[1] != 2:  # the kernel reads columns 0 and 1
        raise ValueError(f"{name} must be (n, 2) coordinates; got shape {a.shape}")
    return a


def _deviation(prepared, pts, only_max):
    pts = _xy("points", np.ascontiguousarray(pts, float))
    out = np.empty(0 if only_max else len(pts))
    if prepared is None or len(pts) == 0:
        out[:] = np.nan  # no path, no distance
        return out, np.nan
    if only_max:
        return out, float(_max_deviation_kernel(*prepared, pts))
    return out, float(_path_deviation_kernel(*prepared, pts, out))
