"""Figures (matplotlib).  Imported only by the commands that draw; the library never imports it.

Every ``plot_*`` function takes ``ax=None`` and returns the axes it drew on.  The ``*_figure``
functions return whole Figures (in a notebook the cell shows them); the ``save_*`` ones write
the same figures to files.  No pyplot: the backend stays whatever the caller chose.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..model import kinematics
from ..common.fileio import save_figure
from .figures import new_figure


def plot_workspace(robot, ax=None, *, n: int = 400):
    """Top view of the reachable region of the tool point (joint limits included)."""
    if ax is None:
        _, ax = new_figure((6, 6))
    w = kinematics.workspace(robot)
    lim = 1.05 * w.r_max
    xs = np.linspace(-lim, lim, n)
    X, Y = np.meshgrid(xs, xs)
    ok = kinematics.reachable_xy(robot, X, Y)
    ax.contourf(X, Y, ok.astype(float), levels=[0.5, 1.5], colors=["#9ecae1"])
    ax.contour(X, Y, ok.astype(float), levels=[0.5], colors=["#3182bd"], linewidths=1.0)
    for r, style in ((w.r_min, ":"), (w.r_max, "--")):
        t = np.linspace(0, 2 * math.pi, 361)
        ax.plot(r * np.cos(t), r * np.sin(t), style, color="0.5", lw=0.8)
    # the arm at its zero pose, to scale
    g = robot.geometry
    ax.plot([0, g.L1, g.L1 + g.L2], [0, 0, 0], "-o", color="k", lw=2, ms=4, label="arm at q = 0")
    ax.set_aspect("equal")
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{robot.name}: reachable tool positions (shaded), "
                 f"r {w.r_min:.3f}..{w.r_max:.3f} m")
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return ax


def workspace_figure(robot):
    """The workspace top view as a Figure."""
    fig, ax = new_figure((6.5, 6.5))
    plot_workspace(robot, ax)
    fig.tight_layout()
    return fig


def save_workspace_plot(robot, path) -> None:
    save_figure(workspace_figure(robot), path, dpi=120)


# --------------------------------------------------------------------------- simulation figures

_CL = dict(color="#d62728", lw=1.6, label="closed loop (Simulink model)")
_KIN = dict(color="k", lw=1.2, ls="--", label="kinematic (solid model)")


def _finish(ax, xlabel: str, ylabel: str):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return ax


def _overlay(ax, closed, kinematic, series, scale: float = 1.0):
    """Each (column, colour, label) of the closed loop over its kinematic run (dashed)."""
    for name, color, label in series:
        ax.plot(kinematic.t, scale * kinematic[name], color="k", ls="--", lw=1.2)
        ax.plot(closed.t, scale * closed[name], color=color, lw=1.6, label=label)
    ax.plot([], [], color="k", ls="--", lw=1.2, label="kinematic (reference)")


def plot_joint_angles(closed, kinematic, ax=None):
    """Input angles theta1, theta2 against time (Figs. 6a/7a/8a), closed loop over kinematic."""
    if ax is None:
        _, ax = new_figure((7, 4))
    _overlay(ax, closed, kinematic, [("q1", "#1f77b4", "theta1 closed loop"),
                                     ("q2", "#2ca02c", "theta2 closed loop")])
    return _finish(ax, "time [s]", "joint angle [rad]")


def plot_quill(closed, kinematic, ax=None):
    """Quill stroke d3 against time, in mm (grows downward)."""
    if ax is None:
        _, ax = new_figure((7, 2.5))
    ax.plot(kinematic.t, 1e3 * kinematic["q3"], **_KIN)
    ax.plot(closed.t, 1e3 * closed["q3"], **{**_CL, "color": "#9467bd"})
    return _finish(ax, "time [s]", "d3 [mm]")


def plot_tool_path(closed, kinematic, ax=None):
    """End-effector path Y against X (Figs. 6b/7b/8b), in mm."""
    if ax is None:
        _, ax = new_figure((5.5, 5.5))
    ax.plot(1e3 * kinematic["x"], 1e3 * kinematic["y"], **_KIN)
    ax.plot(1e3 * closed["x"], 1e3 * closed["y"], **_CL)
    ax.plot(1e3 * kinematic["x"][0], 1e3 * kinematic["y"][0], "o", color="g", label="start")
    ax.plot(1e3 * kinematic["x"][-1], 1e3 * kinematic["y"][-1], "s", color="b", label="end")
    dev = closed.summary.get("max_path_deviation_mm") if closed.summary else None
    if dev is not None:  # in the title: a box inside the axes could hide the path's ends
        ax.set_title(f"largest distance from the kinematic path: {dev:.3g} mm", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    return _finish(ax, "X [mm]", "Y [mm]")


def plot_xy_time(closed, kinematic, ax=None):
    """X and Y of the tool against time (Figs. 6c/7c/8c), in mm."""
    if ax is None:
        _, ax = new_figure((7, 4))
    _overlay(ax, closed, kinematic, [("x", "#1f77b4", "X closed loop"),
                                     ("y", "#ff7f0e", "Y closed loop")], scale=1e3)
    return _finish(ax, "time [s]", "tool position [mm]")


def plot_drives(closed, robot, axes=None):
    """Motor currents and armature voltages, with the supply limits +-Vs drawn."""
    if axes is None:
        _, axes = new_figure((7, 5.5), 2, 1, sharex=True)
    colors = ("#1f77b4", "#2ca02c", "#9467bd")
    for j in range(3):
        axes[0].plot(closed.t, closed[f"i{j + 1}"], color=colors[j], lw=1.3, label=f"motor {j + 1}")
        axes[1].plot(closed.t, closed[f"v{j + 1}"], color=colors[j], lw=1.3, label=f"motor {j + 1}")
    vs = max(d.Vs for d in robot.drives)
    for s in (1, -1):
        axes[1].axhline(s * vs, color="r", ls=":", lw=1.2,
                        label=f"supply limit +-{vs:g} V" if s == 1 else None)
    axes[0].set_ylabel("armature current [A]")
    axes[1].set_ylabel("armature voltage [V]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=8, ncol=2)
    return axes


def case_figures(closed, kinematic, robot, title: str) -> dict:
    """The paper's figure set for one run: {file name: Figure}, each titled ``title``."""
    figs = {}
    fig, axes = new_figure((7, 6), 2, 1, gridspec_kw=dict(height_ratios=[2, 1]), sharex=True)
    plot_joint_angles(closed, kinematic, axes[0])
    axes[0].set_xlabel("")
    plot_quill(closed, kinematic, axes[1])
    figs["joint_angles.png"] = fig
    fig, ax = new_figure((6, 6))
    plot_tool_path(closed, kinematic, ax)
    figs["tool_path.png"] = fig
    fig, ax = new_figure((7, 4))
    plot_xy_time(closed, kinematic, ax)
    figs["tool_xy_time.png"] = fig
    fig, axes = new_figure((7, 5.5), 2, 1, sharex=True)
    plot_drives(closed, robot, axes)
    figs["drives.png"] = fig
    for fig in figs.values():
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
    return figs


def save_case_figures(closed, kinematic, robot, out_dir, title: str) -> list[str]:
    """Write the paper's figure set for one run into out_dir; returns the file names."""
    figs = case_figures(closed, kinematic, robot, title)
    for name, fig in figs.items():
        save_figure(fig, Path(out_dir) / name, dpi=110)
    return list(figs)
