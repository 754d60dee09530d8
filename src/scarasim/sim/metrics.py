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
                mx_e = max(mx_e, e)
                i = Y[b, k, 6 + j]
                pk_i = max(pk_i, abs(i))
                v = V[b, k, j]
                pk_v = max(pk_v, abs(v))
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
            mx_tool = max(mx_tool, tool)
            if math.hypot(x - xf, y - yf) > settle_tol:
                last_far = k
            p = V[b, k, 0] * Y[b, k, 6] + V[b, k, 1] * Y[b, k, 7] + V[b, k, 2] * Y[b, k, 8]
            if k > 0:
                energy += 0.5 * (p + prev_p) * (t[k] - t[k - 1])
            prev_p = p
        per_run[b, 0] = mx_tool * 1e3
        per_run[b, 1] = tool * 1e3
        per_run[b, 2] = energy
        per_run[b, 3] = t[min(last_far + 1, n - 1)]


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
    ``settle_tol_m`` of its final position.
    """
    nb = Y.shape[0]
    per_motor = np.empty((nb, len(PER_MOTOR), 3))
    per_run = np.empty((nb, len(PER_RUN)))
    kernel = _metrics_parallel if nb > 1 else _metrics_serial  # no thread start for one run
    kernel(np.ascontiguousarray(t, float), Y, np.ascontiguousarray(qr, float), V,
             np.ascontiguousarray(geom, float), np.ascontiguousarray(vs, float),
             float(settle_tol_m), per_motor, per_run)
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


@jit
def _path_deviation_kernel(path, pts, out):
    """Exact nearest-segment distances, with a uniform grid of cells over the segments so that
    a point looks only at the cells within its current best distance."""
    m = path.shape[0] - 1
    npts = pts.shape[0]
    xmin = min(path[:, 0].min(), pts[:, 0].min())
    ymin = min(path[:, 1].min(), pts[:, 1].min())
    xmax = max(path[:, 0].max(), pts[:, 0].max())
    ymax = max(path[:, 1].max(), pts[:, 1].max())
    span = max(xmax - xmin, ymax - ymin, 1e-12)
    ncell = max(1, min(256, int(math.sqrt(m)) + 1))  # cells per side
    cell = span / ncell * (1.0 + 1e-9)
    # segments per cell (CSR): each segment in every cell its bounding box touches
    count = np.zeros(ncell * ncell + 1, np.int64)
    for pass_ in range(2):
        if pass_ == 1:
            for c in range(ncell * ncell):
                count[c + 1] += count[c]
            fill = count[:-1].copy()
            members = np.empty(count[ncell * ncell], np.int64)
        for sgm in range(m):
            i0 = int((min(path[sgm, 0], path[sgm + 1, 0]) - xmin) / cell)
            i1 = int((max(path[sgm, 0], path[sgm + 1, 0]) - xmin) / cell)
            j0 = int((min(path[sgm, 1], path[sgm + 1, 1]) - ymin) / cell)
            j1 = int((max(path[sgm, 1], path[sgm + 1, 1]) - ymin) / cell)
            for i in range(i0, min(i1, ncell - 1) + 1):
                for j in range(j0, min(j1, ncell - 1) + 1):
                    c = i * ncell + j
                    if pass_ == 0:
                        count[c + 1] += 1
                    else:
                        members[fill[c]] = sgm
                        fill[c] += 1
    s_prev = 0
    for n in range(npts):
        px = pts[n, 0]
        py = pts[n, 1]
        # seed with the previous point's nearest segment (points move continuously) and the
        # segment at the same fraction of the run: the best of them bounds the cells to visit
        s0 = min(m - 1, (n * m) // max(npts - 1, 1))
        best = _segment_distance(px, py, path, s0)
        d_prev = _segment_distance(px, py, path, s_prev)
        if d_prev < best:
            best = d_prev
            s0 = s_prev
        i0 = max(0, int((px - best - xmin) / cell))
        i1 = min(ncell - 1, int((px + best - xmin) / cell))
        j0 = max(0, int((py - best - ymin) / cell))
        j1 = min(ncell - 1, int((py + best - ymin) / cell))
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                c = i * ncell + j
                for k in range(count[c], count[c + 1]):
                    d = _segment_distance(px, py, path, members[k])
                    if d < best:
                        best = d
                        s0 = members[k]
        out[n] = best
        s_prev = s0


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
    path_xy = np.asarray(path_xy, float)
    # drop path points within 1e-9 m of the last one kept (a quintic's ends crowd its samples);
    # the polyline moves by less than that
    keep = _thin(np.ascontiguousarray(path_xy), 1e-9)
    path_xy = path_xy[keep]
    out = np.empty(len(pts))
    _path_deviation_kernel(np.ascontiguousarray(path_xy, float),
                           np.ascontiguousarray(pts, float), out)
    return out
