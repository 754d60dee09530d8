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


#: The running sums and extremes of :func:`accumulate` (a run's rows fed in one call, or a
#: chunk at a time in order: the same operations in the same order, so the same bits).  Per
#: motor j at ACC_MOTOR * j: its largest tracking error, peak current, peak voltage, the
#: integral of i^2, the time at the clamp, and the last row's i^2 and clamp flag; then the
#: run's: the largest and the last tool error, the supply energy, the last row's power and
#: time, the first time, the rows seen, the last row far from the final tool point, and the
#: tool point's extremes (x min, x max, y min, y max) over the rows since :func:`reset_box`.
ACC_MOTOR = 7
MX_E, PK_I, PK_V, I2, SAT, PREV_I2, PREV_ON = range(ACC_MOTOR)
ACC_RUN = 3 * ACC_MOTOR
(MX_TOOL, TOOL, ENERGY, PREV_P, T_PREV, T_FIRST, COUNT, LAST_FAR, X_MIN, X_MAX, Y_MIN,
 Y_MAX) = range(ACC_RUN, ACC_RUN + 12)
ACC_SIZE = ACC_RUN + 12


def new_accumulator() -> np.ndarray:
    """The state of :func:`accumulate` before the first row (:func:`_start`'s, in numpy: no
    compiled call from Python for it)."""
    acc = np.zeros(ACC_SIZE)
    acc[LAST_FAR] = -1.0
    acc[[X_MIN, Y_MIN]], acc[[X_MAX, Y_MAX]] = np.inf, -np.inf
    return acc


@jit_inline
def _start(acc):
    acc[:] = 0.0
    acc[LAST_FAR] = -1.0
    reset_box(acc)


@jit_inline
def reset_box(acc):
    """Start the tool point's extremes afresh (a chunk's own)."""
    acc[X_MIN] = acc[Y_MIN] = np.inf
    acc[X_MAX] = acc[Y_MAX] = -np.inf


@jit_inline
def tool_xy(q1, q2, L1, L2):
    """The tool point of eq. 5 in the plane, (x, y)."""
    s1, c1 = sincos(q1)
    s12, c12 = sincos(q1 + q2)
    return L1 * c1 + L2 * c12, L1 * s1 + L2 * s12


@jit_inline
def accumulate(t, Y, qr, V, L1, L2, vs, xf, yf, settle_tol, acc):
    """Feed rows t (n,), states Y (n, >= 9), reference qr (n, >= 3), voltages V (n, 3) of a
    run into acc (:data:`ACC_SIZE`); (xf, yf): the final tool point (NaN: not known yet, no
    row counted far).  Trapezoidal integrals from the previous row on."""
    n = t.shape[0]
    seen = int(acc[COUNT])
    for j in range(3):
        a = ACC_MOTOR * j
        mx_e, pk_i, pk_v = acc[a + MX_E], acc[a + PK_I], acc[a + PK_V]
        i2, sat, prev_i2, prev_on = acc[a + I2], acc[a + SAT], acc[a + PREV_I2], acc[a + PREV_ON]
        for k in range(n):
            e = abs(qr[k, j] - Y[k, j])
            mx_e = _max_nan(mx_e, e)
            i = Y[k, 6 + j]
            pk_i = _max_nan(pk_i, abs(i))
            v = V[k, j]
            pk_v = _max_nan(pk_v, abs(v))
            on = 1.0 if abs(v) >= vs[j] * (1.0 - 1e-12) else 0.0
            if seen + k > 0:
                dt = t[k] - (t[k - 1] if k > 0 else acc[T_PREV])
                i2 += 0.5 * (i * i + prev_i2) * dt
                sat += 0.5 * (on + prev_on) * dt
            prev_i2 = i * i
            prev_on = on
        acc[a + MX_E], acc[a + PK_I], acc[a + PK_V] = mx_e, pk_i, pk_v
        acc[a + I2], acc[a + SAT], acc[a + PREV_I2], acc[a + PREV_ON] = i2, sat, prev_i2, \
            prev_on
    # tool point (eq. 5) against the reference's, energy into the armatures, settling
    mx_tool, tool, energy, prev_p = acc[MX_TOOL], acc[TOOL], acc[ENERGY], acc[PREV_P]
    last_far = acc[LAST_FAR]
    x_min, x_max, y_min, y_max = acc[X_MIN], acc[X_MAX], acc[Y_MIN], acc[Y_MAX]
    for k in range(n):
        x, y = tool_xy(Y[k, 0], Y[k, 1], L1, L2)
        xr, yr = tool_xy(qr[k, 0], qr[k, 1], L1, L2)
        tool = math.hypot(x - xr, y - yr)
        mx_tool = _max_nan(mx_tool, tool)
        if math.hypot(x - xf, y - yf) > settle_tol:
            last_far = seen + k
        x_min, x_max = min(x_min, x), max(x_max, x)
        y_min, y_max = min(y_min, y), max(y_max, y)
        p = V[k, 0] * Y[k, 6] + V[k, 1] * Y[k, 7] + V[k, 2] * Y[k, 8]
        if seen + k > 0:
            energy += 0.5 * (p + prev_p) * (t[k] - (t[k - 1] if k > 0 else acc[T_PREV]))
        prev_p = p
    acc[MX_TOOL], acc[TOOL], acc[ENERGY], acc[PREV_P] = mx_tool, tool, energy, prev_p
    acc[LAST_FAR] = last_far
    acc[X_MIN], acc[X_MAX], acc[Y_MIN], acc[Y_MAX] = x_min, x_max, y_min, y_max
    if n > 0:
        if seen == 0:
            acc[T_FIRST] = t[0]
        acc[T_PREV] = t[n - 1]
        acc[COUNT] = seen + n


@jit_inline
def finish(acc, qr_last, y_last, per_motor, per_run):
    """The metrics of the rows fed (:func:`accumulate`; the run's last reference qr_last and
    state y_last) into per_motor (6, 3) and per_run (4,), settling left to the caller."""
    span = max(acc[T_PREV] - acc[T_FIRST], 1e-300)
    for j in range(3):
        a = ACC_MOTOR * j
        per_motor[0, j] = qr_last[j] - y_last[j]
        per_motor[1, j] = acc[a + MX_E]
        per_motor[2, j] = acc[a + PK_I]
        per_motor[3, j] = math.sqrt(acc[a + I2] / span)
        per_motor[4, j] = acc[a + PK_V]
        per_motor[5, j] = acc[a + SAT]
    per_run[0] = acc[MX_TOOL] * 1e3
    per_run[1] = acc[TOOL] * 1e3
    per_run[2] = acc[ENERGY]


@jit_inline
def _metrics_one(b, t, Y, qr, V, geom, vs, settle_tol, per_motor, per_run):
    n = t.shape[0]
    L1 = geom[b, 0]
    L2 = geom[b, 1]
    xf, yf = tool_xy(Y[b, n - 1, 0], Y[b, n - 1, 1], L1, L2)
    acc = np.empty(ACC_SIZE)
    _start(acc)
    accumulate(t, Y[b], qr, V[b], L1, L2, vs[b], xf, yf, settle_tol, acc)
    finish(acc, qr[n - 1], Y[b, n - 1], per_motor[b], per_run[b])
    per_run[b, 3] = t[min(int(acc[LAST_FAR]) + 1, n - 1)] if math.isfinite(xf + yf) else np.nan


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
