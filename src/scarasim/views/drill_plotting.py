"""Figures of a drilling cycle (matplotlib; imported only by the commands that draw).

``plot_plate`` draws the plate from above at true scale: the holes coloured by their worst
error (x-y or depth) against its tolerance, the worst holes labelled, each hole's error as a vector at the fixed
scale :data:`ERROR_SCALE` (the same for every run, stated in the legend), and for up to
:data:`PATH_UP_TO` holes the planned and simulated tool paths.  ``plot_hole_errors`` shows
each hole's x-y and depth error in µm against the tolerances, failing bars in red.
``plate_figure`` returns both side by side, ``save_plate_figure`` writes it;
``workspace_figure`` draws the job's holes over the robot's reachable region.  No pyplot: the
backend stays whatever the caller chose.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from ..model import kinematics
from ..common.fileio import save_figure
from .figures import blank_figure, new_figure

#: Error vectors are drawn this many times their length: 1 µm of error as 1 mm on the plate.
ERROR_SCALE = 1000.0
PATH_UP_TO = 200  # holes: beyond, the tool paths hide the holes
LABEL_ALL_UP_TO = 30  # holes: beyond, only the worst are labelled
N_WORST = 5
FAIL_COLOR = "#d62728"
#: colour classes of a hole's worst error (x-y or depth) as a fraction of its tolerance
ERROR_CLASSES = ((0.01, "#1a9850", "< 1 % of tolerance"), (0.1, "#91cf60", "1-10 %"),
                 (0.5, "#fee08b", "10-50 %"), (1.0, "#fc8d59", "50-100 %"),
                 (math.inf, FAIL_COLOR, "beyond the tolerance"))



def _badness(job, h) -> float:
    """A hole's worst error as a fraction of its tolerance."""
    return max(h.xy_error_mm / job.tol_xy_mm, abs(h.depth_error_mm) / job.tol_depth_mm)


def order_text(result) -> str:
    """How the holes were ordered, in words (never the list)."""
    order = list(result.plan.order)
    given = sorted(order) == order
    return "given order" if given else "order optimized (rapid-move times)"


def controller_title(robot) -> str:
    """The controller in a title: 'PID (ki 0 / 0 / 60000, clamping anti-windup)'."""
    c = robot.controller
    text = c.type.upper()
    if c.type == "pid":
        text += f" (ki {' / '.join(f'{k:g}' for k in c.ki)}, {c.anti_windup} anti-windup)"
    flags = [n for n, on in (("gravity", c.gravity_feedforward),
                             ("thrust", c.force_feedforward)) if on]
    return text + (f", {' and '.join(flags)} feed-forward" if flags else "")


def plot_plate(result, ax=None):
    """Top view of the plate (mm, true scale): holes coloured by their worst error (x-y or
    depth, as a fraction of its tolerance), worst labelled,
    error vectors at ERROR_SCALE, tool paths for up to PATH_UP_TO holes."""
    if ax is None:
        _, ax = new_figure((7, 6))
    job = result.job
    done = {h.number: h for h in result.holes}
    xs = 1e3 * np.array([h.x for h in job.holes])
    ys = 1e3 * np.array([h.y for h in job.holes])
    size = max(np.ptp(xs), np.ptp(ys), 10.0)
    pad = 0.06 * size
    x0, x1, y0, y1 = xs.min() - pad, xs.max() + pad, ys.min() - pad, ys.max() + pad
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="#f2efe6", edgecolor="0.5",
                           lw=0.8, zorder=0))
    handles = [Patch(facecolor="#f2efe6", edgecolor="0.5",
                     label=f"plate (surface z = {1e3 * job.surface_z:g} mm)")]
    if len(job.holes) <= PATH_UP_TO:
        handles += _tool_paths(result, ax)
    handles += _holes_by_error(result, ax, xs, ys, done, ms=max(3.0, 11.0 - 2.0 * math.log10(
        len(job.holes))))
    handles.append(_error_vectors(result, ax))
    handles += _label_holes(result, ax)
    ax.set_title(f"{job.name}: {len(job.holes)} holes, {order_text(result)}, cycle "
                 f"{result.summary['cycle_time_s']:.2f} s\n{controller_title(job.robot)}",
                 fontsize=9)
    ax.autoscale_view()
    ax.margins(0.02)
    ax.set_aspect("equal", adjustable="datalim")  # true scale, the limits fill the box
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.grid(True, lw=0.3)
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1),
              ncol=2, framealpha=0.9)
    return ax


def _tool_paths(result, ax) -> list:
    res = result.result
    qref = np.column_stack([res[f"q{j}_ref"] for j in (1, 2, 3, 4)])
    planned = kinematics.tool_pose(result.job.robot, qref)
    ax.plot(1e3 * res["x"], 1e3 * res["y"], color="#d62728", lw=1.2, alpha=0.7)
    ax.plot(1e3 * planned[:, 0], 1e3 * planned[:, 1], color="k", ls="--", lw=0.7)
    return [Line2D([], [], color="#d62728", lw=1.2, label="simulated tool path"),
            Line2D([], [], color="k", ls="--", lw=0.7, label="planned tool path")]


def _holes_by_error(result, ax, xs, ys, done, ms: float) -> list:
    job = result.job
    frac = np.array([_badness(job, done[h.number]) if h.number in done else np.nan
                     for h in job.holes])
    handles = []
    lower = 0.0
    for upper, color, label in ERROR_CLASSES:
        sel = (frac >= lower) & (frac < upper)
        lower = upper
        if np.any(sel):
            ax.plot(xs[sel], ys[sel], "o", color=color, mec="0.25", mew=0.4, ms=ms)
            handles.append(Line2D([], [], marker="o", ls="", color=color, mec="0.25",
                                  label=f"error {label}"))
    if np.any(np.isnan(frac)):
        ax.plot(xs[np.isnan(frac)], ys[np.isnan(frac)], "o", mfc="none", mec="0.4", ms=ms)
        handles.append(Line2D([], [], marker="o", ls="", mfc="none", mec="0.4",
                              label="not drilled (run stopped)"))
    return handles


def _error_vectors(result, ax):
    h = result.holes
    if h:
        p = 1e3 * np.array([[r.x, r.y] for r in h])
        e = np.array([[r.x_error_mm, r.y_error_mm] for r in h]) * ERROR_SCALE
        ax.quiver(p[:, 0], p[:, 1], e[:, 0], e[:, 1], angles="xy", scale_units="xy", scale=1.0,
                  color="#08519c", width=0.003, zorder=4)
    largest = max((r.xy_error_mm for r in h), default=0.0)
    return Line2D([], [], color="#08519c", lw=1.5,
                  label=f"error vector x {ERROR_SCALE:g} (1 µm drawn as 1 mm; largest "
                        f"{1e3 * largest:.3g} µm)")


def _label_holes(result, ax) -> list:
    """Every hole's number (up to LABEL_ALL_UP_TO holes), else the N_WORST holes ringed and
    numbered, their errors listed in the legend (returned handles)."""
    job = result.job
    if len(job.holes) <= LABEL_ALL_UP_TO:
        for h in job.holes:
            ax.annotate(str(h.number), (1e3 * h.x, 1e3 * h.y), xytext=(6, 6),
                        textcoords="offset points", fontsize=8, color="0.2")
        return []
    worst = sorted(result.holes, key=lambda h: _badness(job, h), reverse=True)[:N_WORST]
    handles = []
    for h in worst:
        ax.plot(1e3 * h.x, 1e3 * h.y, "o", mfc="none", mec="k", ms=12, mew=1.2, zorder=5)
        ax.annotate(str(h.number), (1e3 * h.x, 1e3 * h.y), xytext=(7, 7),
                    textcoords="offset points", fontsize=8, fontweight="bold", zorder=6,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
        handles.append(Line2D([], [], marker="o", ls="", mfc="none", mec="k",
                              label=f"hole {h.number}: {1e3 * h.xy_error_mm:.3g} µm x-y, "
                                    f"{1e3 * h.depth_error_mm:+.3g} µm depth"))
    return handles


def plot_hole_errors(result, axes=None):
    """Per hole (drilling order): |x-y error| and |depth error| at the end of the dwell, in µm
    on a log scale (errors are often orders of magnitude inside the tolerances), with the
    job's tolerances; depth bars coloured by sign, failing bars red."""
    if axes is None:
        _, axes = new_figure((5, 6), 2, 1, sharex=True)
    job = result.job
    labels = [str(h.number) for h in result.holes]
    pos = np.arange(len(labels))
    xy = np.array([h.xy_error_mm for h in result.holes]) * 1e3
    dep = np.array([h.depth_error_mm for h in result.holes]) * 1e3
    floor = 1e-6  # µm: what a log axis shows of an exact zero
    width = 0.8 if len(pos) <= 100 else 1.0
    axes[0].bar(pos, np.maximum(xy, floor), width=width, bottom=0,
                color=np.where(xy > job.tol_xy_mm * 1e3, FAIL_COLOR, "#2ca02c"))
    axes[0].axhline(job.tol_xy_mm * 1e3, color="r", ls=":", lw=1.2,
                    label=f"tolerance {job.tol_xy_mm * 1e3:g} µm")
    axes[0].set_ylabel("x-y error [µm]")
    colors = np.where(np.abs(dep) > job.tol_depth_mm * 1e3, FAIL_COLOR,
                      np.where(dep >= 0, "#9467bd", "#ff7f0e"))
    axes[1].bar(pos, np.maximum(np.abs(dep), floor), width=width, color=colors)
    axes[1].axhline(job.tol_depth_mm * 1e3, color="r", ls=":", lw=1.2,
                    label=f"tolerance {job.tol_depth_mm * 1e3:g} µm")
    sign_handles = [Patch(color="#9467bd", label="too shallow"),
                    Patch(color="#ff7f0e", label="too deep"),
                    Patch(color=FAIL_COLOR, label="beyond tolerance")]
    axes[1].set_ylabel("|depth error| [µm]")
    axes[1].set_xlabel("hole (drilling order)")
    if len(pos) <= LABEL_ALL_UP_TO:
        axes[1].set_xticks(pos, labels)
    else:  # positions in the drilling order, not hole numbers
        axes[1].set_xlabel("position in the drilling order")
    for ax, values, tol in ((axes[0], xy, job.tol_xy_mm), (axes[1], np.abs(dep),
                                                           job.tol_depth_mm)):
        ax.set_yscale("log")
        smallest = float(np.min(values[values > 0])) if np.any(values > 0) else floor
        ax.set_ylim(max(min(smallest, tol * 1e3) / 5, floor),
                    max(3.0 * tol * 1e3, float(np.max(values, initial=0.0)) * 3))
        ax.set_xlim(-0.6, len(pos) - 0.4)
        ax.grid(True, lw=0.3, axis="y")
    axes[0].legend(fontsize=7, loc="upper right")
    handles, _ = axes[1].get_legend_handles_labels()
    axes[1].legend(handles=handles + sign_handles, fontsize=7, loc="upper right", ncol=2)
    return axes


def plate_figure(result):
    """The plate view and the per-hole errors side by side, as a Figure."""
    fig = blank_figure((12, 7.0))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.5, 1.0])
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


def workspace_figure(job):
    """The job's holes (and home) over the robot's reachable region, in m."""
    from .plotting import plot_workspace

    fig, ax = new_figure((6.5, 6.5))
    plot_workspace(job.robot, ax)
    xy = np.array([[h.x, h.y] for h in job.holes])
    ax.plot(xy[:, 0], xy[:, 1], ".", color=FAIL_COLOR, ms=3, label=f"{len(xy)} holes")
    if job.home is not None:
        ax.plot(*job.home, "s", color="k", ms=6, label="home")
    ax.set_title(f"{job.name}: the holes over {job.robot.name}'s workspace", fontsize=9)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    return fig


def save_workspace_figure(job, path) -> str:
    save_figure(workspace_figure(job), path, dpi=110)
    return Path(path).name
