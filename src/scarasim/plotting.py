"""Figures (matplotlib).  Imported only by the commands that draw; the library never imports it.

Every ``plot_*`` function takes ``ax=None`` and returns the axes it drew on.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")  # files only; no screen on a server
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import kinematics  # noqa: E402
from .fileio import save_figure  # noqa: E402


def plot_workspace(robot, ax=None, *, n: int = 400):
    """Top view of the reachable region of the tool point (joint limits included)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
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


def save_workspace_plot(robot, path) -> None:
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    plot_workspace(robot, ax)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
