"""Figures of a drilling cycle (matplotlib; imported only by the commands that draw).

``plot_plate`` draws the plate from above: the holes, the planned and the simulated tool paths,
and the point reached at the end of each dwell with its error magnified (the factor is in the
legend).  ``plot_hole_errors`` shows each hole's x-y and depth error against the tolerances.
``plate_figure`` returns both side by side as a Figure, ``save_plate_figure`` writes it.  No
pyplot: the backend stays whatever the caller chose.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.patches import Patch, Rectangle

from ..model import kinematics
from ..common.fileio import save_figure
from .figures import blank_figure, new_figure


def magnification(max_error_m: float, plate_size_m: float, *, fraction: float = 0.04) -> float:
    """A round factor (1, 2 or 5 times a power of ten) that draws the largest error as about
    ``fraction`` of the plate size."""
    if not (max_error_m > 0 and math.isfinite(max_error_m)):
        return 1.0
    raw = fraction * plate_size_m / max_error_m
    if raw <= 1.0:
        return 1.0
    power = 10.0 ** math.floor(math.log10(raw))
    for step in (5.0, 2.0, 1.0):
        if step * power <= raw:
            return step * power
    return power  # pragma: no cover


def plot_plate(result, ax=None):
    """Top view of the plate: targets, planned and simulated tool paths (mm), reached points
    with magnified errors."""
    if ax is None:
        _, ax = new_figure((7, 6))
    job, res = result.job, result.result
    xs = np.array([h.x for h in job.holes])
    ys = np.array([h.y for h in job.holes])
    pad = 0.02
    x0, x1, y0, y1 = xs.min() - pad, xs.max() + pad, ys.min() - pad, ys.max() + pad
    if job.home is not None:
        x0, x1 = min(x0, job.home[0] - pad), max(x1, job.home[0] + pad)
        y0, y1 = min(y0, job.home[1] - pad), max(y1, job.home[1] + pad)
    ax.add_patch(Rectangle((1e3 * x0, 1e3 * y0), 1e3 * (x1 - x0), 1e3 * (y1 - y0),
                           facecolor="#f2efe6", edgecolor="0.5", lw=0.8, zorder=0,
                           label=f"plate (surface z = {1e3 * job.surface_z:g} mm)"))
    w = kinematics.workspace(job.robot)
    ang = np.linspace(0, 2 * math.pi, 721)
    for r, style in ((w.r_min, ":"), (w.r_max, "--")):
        ax.plot(1e3 * r * np.cos(ang), 1e3 * r * np.sin(ang), style, color="0.6", lw=0.7)
    qref = np.column_stack([res[f"q{j}_ref"] for j in (1, 2, 3, 4)])
    planned = kinematics.tool_pose(job.robot, qref)
    ax.plot(1e3 * res["x"], 1e3 * res["y"], color="#d62728", lw=1.6,
            label="simulated tool path (closed loop)")
    ax.plot(1e3 * planned[:, 0], 1e3 * planned[:, 1], color="k", ls="--", lw=0.9,
            label="planned tool path")
    ax.plot(1e3 * xs, 1e3 * ys, "o", mfc="none", mec="#1f77b4", ms=11, mew=1.4,
            label="hole targets")
    for h in job.holes:
        ax.annotate(str(h.number), (1e3 * h.x, 1e3 * h.y), xytext=(7, 7),
                    textcoords="offset points", fontsize=8, color="#1f77b4")
    errs = np.array([[h.x_reached - h.x, h.y_reached - h.y] for h in result.holes]) \
        if result.holes else np.zeros((0, 2))
    size = max(x1 - x0, y1 - y0)
    max_err = float(np.max(np.hypot(*errs.T))) if len(errs) else 0.0
    factor = magnification(max_err, size)
    for h, e in zip(result.holes, errs):
        tip = np.array([h.x, h.y]) + factor * e
        ax.plot([1e3 * h.x, 1e3 * tip[0]], [1e3 * h.y, 1e3 * tip[1]], color="#2ca02c", lw=1.0)
    if len(errs):
        tips = np.array([[h.x, h.y] for h in result.holes]) + factor * errs
        ax.plot(1e3 * tips[:, 0], 1e3 * tips[:, 1], "x", color="#2ca02c", ms=7, mew=1.6,
                label=f"reached at end of dwell, error x {factor:.3g} "
                      f"(largest {1e3 * max_err:.3g} mm)")
    order = result.plan.order
    ax.set_title(f"{job.name}: {len(job.holes)} holes, order {'-'.join(map(str, order))}\n"
                 f"cycle {result.summary['cycle_time_s']:.2f} s, "
                 f"{result.summary['controller']}", fontsize=9)
    ax.set_xlim(1e3 * (x0 - pad), 1e3 * (x1 + pad))
    ax.set_ylim(1e3 * (y0 - pad), 1e3 * (y1 + pad))
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2,
              framealpha=0.9)
    return ax


def plot_hole_errors(result, axes=None):
    """Per hole (drilling order): |x-y error| and |depth error| at the end of the dwell, in um
    on a log scale (errors are often orders of magnitude inside the tolerances), with the
    job's tolerances; depth bars coloured by sign."""
    if axes is None:
        _, axes = new_figure((5, 6), 2, 1, sharex=True)
    job = result.job
    labels = [str(h.number) for h in result.holes]
    pos = np.arange(len(labels))
    xy = np.array([h.xy_error_mm for h in result.holes]) * 1e3
    dep = np.array([h.depth_error_mm for h in result.holes]) * 1e3
    floor = 1e-6  # um: what a log axis shows of an exact zero
    axes[0].bar(pos, np.maximum(xy, floor), color="#2ca02c", bottom=0)
    axes[0].axhline(job.tol_xy_mm * 1e3, color="r", ls=":", lw=1.2,
                    label=f"tolerance {job.tol_xy_mm * 1e3:g} um")
    axes[0].set_ylabel("x-y error [um]")
    colors = np.where(dep >= 0, "#9467bd", "#ff7f0e")
    axes[1].bar(pos, np.maximum(np.abs(dep), floor), color=colors)
    axes[1].axhline(job.tol_depth_mm * 1e3, color="r", ls=":", lw=1.2,
                    label=f"tolerance {job.tol_depth_mm * 1e3:g} um")
    sign_handles = [Patch(color="#9467bd", label="too shallow"),
                    Patch(color="#ff7f0e", label="too deep")]
    axes[1].set_ylabel("|depth error| [um]")
    axes[1].set_xlabel("hole (drilling order)")
    axes[1].set_xticks(pos, labels)
    for ax, values, tol in ((axes[0], xy, job.tol_xy_mm), (axes[1], np.abs(dep),
                                                           job.tol_depth_mm)):
        ax.set_yscale("log")
        smallest = float(np.min(values[values > 0])) if np.any(values > 0) else floor
        ax.set_ylim(max(min(smallest, tol * 1e3) / 5, floor),
                    max(3.0 * tol * 1e3, float(np.max(values, initial=0.0)) * 3))
        ax.grid(True, lw=0.3, axis="y")
    axes[0].legend(fontsize=7, loc="upper right")
    handles, _ = axes[1].get_legend_handles_labels()
    axes[1].legend(handles=handles + sign_handles, fontsize=7, loc="upper right", ncol=3)
    return axes


def plate_figure(result):
    """The plate view and the per-hole errors side by side, as a Figure."""
    fig = blank_figure((12, 7.0))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.7, 1.0])
    plot_plate(result, fig.add_subplot(grid[:, 0]))
    ax_xy = fig.add_subplot(grid[0, 1])
    ax_dep = fig.add_subplot(grid[1, 1], sharex=ax_xy)
    plot_hole_errors(result, [ax_xy, ax_dep])
    fig.tight_layout()
    return fig


def save_plate_figure(result, path) -> str:
    """The plate figure saved atomically; returns the file name."""
    save_figure(plate_figure(result), path, dpi=110)
    return Path(path).name
