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
from .figures import new_figure, write_figure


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


def save_workspace_plot(robot, path, *, dpi: int | None = None) -> None:
    """The workspace figure written atomically (the format follows the suffix)."""
    write_figure(workspace_figure(robot), path, dpi or 120)


# --------------------------------------------------------------------------- simulation figures

KIN_LABEL = "kinematic (reference)"  # the dashed line in every panel
CL_LABEL = "closed loop"
_KIN = dict(color="k", ls="--", lw=1.2)
_CL_COLOR = "#d62728"
_JOINT_COLORS = ("#1f77b4", "#2ca02c", "#9467bd")
#: default resolution of the case figures, dots per inch
CASE_DPI = 110
#: the figures of one run, in the order they are drawn (file names before the format's suffix)
CASE_FIGURES = ("joint_angles", "tool_path", "tool_xy_time", "drives", "tracking_error")
FIGURE_FORMATS = ("png", "svg", "pdf")


class Columns(dict):
    """A run's columns by name with ``.t`` and ``.summary`` as a Result has them; plain data,
    so a figure can be drawn in another process without the simulation modules."""

    def __init__(self, columns, summary=None):
        super().__init__(columns)
        self.summary = dict(summary or {})

    @property
    def t(self):
        return self["t"]


def _legend_above(ax, ncol: int = 4):
    """The legend in one row above the axes: it never hides a curve (and costs no search for
    the emptiest corner, as loc="best" does)."""
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=ncol, fontsize=8,
              frameon=False, borderaxespad=0.2, handlelength=2.2, columnspacing=1.2)


def _finish(ax, xlabel: str, ylabel: str, ncol: int = 4):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3)
    _legend_above(ax, ncol)
    return ax


def _overlay(ax, closed, kinematic, series, scale: float = 1.0):
    """Each (column, colour, label) of the closed loop over its kinematic run (dashed)."""
    for name, color, label in series:
        ax.plot(kinematic.t, scale * kinematic[name], **_KIN)
        ax.plot(closed.t, scale * closed[name], color=color, lw=1.6, label=label)
    ax.plot([], [], **_KIN, label=KIN_LABEL)


def plot_joint_angles(closed, kinematic, ax=None):
    """Input angles theta1, theta2 against time (Figs. 6a/7a/8a), closed loop over kinematic."""
    if ax is None:
        _, ax = new_figure((7, 4))
    _overlay(ax, closed, kinematic, [("q1", _JOINT_COLORS[0], "theta1 closed loop"),
                                     ("q2", _JOINT_COLORS[1], "theta2 closed loop")])
    return _finish(ax, "time [s]", "joint angle [rad]")


def plot_quill(closed, kinematic, ax=None):
    """Quill stroke d3 against time, in mm (grows downward)."""
    if ax is None:
        _, ax = new_figure((7, 2.5))
    _overlay(ax, closed, kinematic, [("q3", _JOINT_COLORS[2], "d3 closed loop")], scale=1e3)
    return _finish(ax, "time [s]", "d3 [mm]")


def reference_path(robot, reference) -> tuple[np.ndarray, str]:
    """((M, 2) x-y of the path the path deviation is measured from, m; its legend label)."""
    from ..model.kinematics import tool_pose

    xy = tool_pose(robot, reference.ideal_path())[:, :2]
    if reference.kind == "step":
        return xy, "reference path: straight joint-space line, start to set point"
    return xy, "reference path: the kinematic run's tool path"


def plot_tool_path(closed, kinematic, ax=None, *, path=None, path_label: str | None = None):
    """End-effector path Y against X (Figs. 6b/7b/8b), in mm, over ``path`` ((M, 2) m, the
    path the deviation is measured from; default the kinematic run's tool path)."""
    if ax is None:
        _, ax = new_figure((5.5, 5.5))
    if path is None:
        path = np.column_stack([kinematic["x"], kinematic["y"]])
    label = path_label or "reference path: the kinematic run's tool path"
    # the reference dashed over the closed loop: both show where they lie on each other
    ax.plot(1e3 * path[:, 0], 1e3 * path[:, 1], **_KIN, label=label, zorder=3)
    ax.plot(1e3 * closed["x"], 1e3 * closed["y"], color=_CL_COLOR, lw=1.6, label=CL_LABEL)
    # the end first, the start on top as a ring: both show where they coincide
    ax.plot(1e3 * path[-1, 0], 1e3 * path[-1, 1], "s", color="b", ms=7, label="end")
    ax.plot(1e3 * path[0, 0], 1e3 * path[0, 1], "o", mfc="none", mec="g", mew=2, ms=11,
            label="start")
    dev = closed.summary.get("max_path_deviation_mm") if closed.summary else None
    if dev is not None:  # in the title: a box inside the axes could hide the path's ends
        ax.set_title(f"largest distance of the closed loop from the reference path: "
                     f"{dev:.3g} mm", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8,
              frameon=False)
    return ax


def plot_xy_time(closed, kinematic, ax=None):
    """X and Y of the tool against time (Figs. 6c/7c/8c), in mm."""
    if ax is None:
        _, ax = new_figure((7, 4))
    _overlay(ax, closed, kinematic, [("x", "#1f77b4", "X closed loop"),
                                     ("y", "#ff7f0e", "Y closed loop")], scale=1e3)
    return _finish(ax, "time [s]", "tool position [mm]")


def plot_drives(closed, robot, axes=None):
    """Motor currents and armature voltages, with the supply limits +-Vs drawn."""
    return _plot_drives(closed, max(d.Vs for d in robot.drives), axes)


def _plot_drives(closed, vs: float, axes=None):
    if axes is None:
        _, axes = new_figure((7, 5.5), 2, 1, sharex=True)
    for j in range(3):
        for ax, name in zip(axes, "iv"):
            ax.plot(closed.t, closed[f"{name}{j + 1}"], color=_JOINT_COLORS[j], lw=1.3,
                    label=f"motor {j + 1}")
    for s in (1, -1):
        axes[1].axhline(s * vs, color="r", ls=":", lw=1.2,
                        label=f"supply limit +-{vs:g} V" if s == 1 else None)
    axes[0].set_ylabel("armature current [A]")
    axes[1].set_ylabel("armature voltage [V]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, lw=0.3)
        _legend_above(ax)
    return axes


def _length_scale(largest_m: float) -> tuple[float, str]:
    """(factor from m, unit) that shows lengths up to ``largest_m`` with readable numbers."""
    return (1e6, "µm") if largest_m < 1e-4 else (1e3, "mm")


def plot_tracking_error(closed, deviation, axes=None):
    """Against time: the joint tracking errors q_ref - q (theta1, theta2 in mrad; the sign of
    the summary's errors), the tool point's distance from the reference path (``deviation``,
    (N,) m) and the quill's error d3_ref - d3, each on its own scale: errors the joint-angle
    figure cannot show."""
    if axes is None:
        _, axes = new_figure((7, 7.5), 3, 1, sharex=True)
    t = closed.t
    for j, name in enumerate(("theta1", "theta2")):
        err = 1e3 * (closed[f"q{j + 1}_ref"] - closed[f"q{j + 1}"])
        axes[0].plot(t, err, color=_JOINT_COLORS[j], lw=1.3, label=f"{name}_ref - {name}")
    axes[0].set_ylabel("joint error [mrad]")
    for ax, values, color, label, what in (
            (axes[1], deviation, _CL_COLOR, "tool point's distance from the reference path "
             "(x-y)", "path deviation"),
            (axes[2], closed["q3_ref"] - closed["q3"], _JOINT_COLORS[2], "d3_ref - d3 (quill)",
             "quill error")):
        scale, unit = _length_scale(float(np.nanmax(np.abs(values), initial=0.0)))
        ax.plot(t, scale * values, color=color, lw=1.4, label=label)
        ax.set_ylabel(f"{what} [{unit}]")
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.axhline(0.0, color="0.5", lw=0.6)
        _legend_above(ax, ncol=2)
    return axes


def case_data(closed, kinematic, robot, reference=None) -> dict:
    """What the figures of one run draw, as plain arrays (picklable: another process can draw
    them without importing the simulation): the columns, the supply voltage, the reference
    path and the closed loop's distance from it at every sample."""
    columns = case_columns(closed, kinematic, robot)
    return {**columns, **case_path(closed, kinematic, robot, reference, columns["closed"])}


def case_columns(closed, kinematic, robot) -> dict:
    """The part of :func:`case_data` the figures but tool_path and tracking_error draw: the
    columns without the run's summary (computed on first use, it loads kernels)."""
    return {"closed": Columns({k: np.asarray(closed[k]) for k in _CLOSED_COLUMNS}),
            "kinematic": Columns({k: np.asarray(kinematic[k]) for k in _KIN_COLUMNS}),
            "vs": float(max(d.Vs for d in robot.drives))}


def case_path(closed, kinematic, robot, reference, columns) -> dict:
    """The rest of :func:`case_data`: ``columns`` (case_columns' "closed") with the summary
    (tool_path's title shows the path deviation), the reference path, its label, the
    closed loop's distance from it."""
    from ..sim.metrics import path_deviation

    if reference is not None:
        path, label = reference_path(robot, reference)
    else:
        path = np.column_stack([kinematic["x"], kinematic["y"]])
        label = "reference path: the kinematic run's tool path"
    return {"closed": Columns(columns, closed.summary), "path": path, "path_label": label,
            "deviation": path_deviation(path, np.column_stack([closed["x"], closed["y"]]))}


_CLOSED_COLUMNS = ("t", "q1", "q2", "q3", "q1_ref", "q2_ref", "q3_ref", "x", "y",
                   "i1", "i2", "i3", "v1", "v2", "v3")
_KIN_COLUMNS = ("t", "q1", "q2", "q3", "x", "y")


def _layout(fig, top_in: float, bottom_in: float = 0.55, hspace: float | None = None):
    """Fixed margins in inches (no tight_layout: it lays the figure out twice)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.8 / w, right=1 - 0.25 / w, top=1 - top_in / h,
                        bottom=bottom_in / h, hspace=hspace)


def draw_case(data: dict, title: str, names=CASE_FIGURES, reuse: dict | None = None) -> dict:
    """The figures ``names`` of one run's :func:`case_data`: {name: Figure}, each titled.

    ``reuse``: {name: Figure} of figures this function drew before (for any run), to draw
    into again instead of making new ones: they keep their axes and ticks, a third of the
    work, for the same pixels (:func:`render_case` reuses the figures it has written)."""
    closed, kin = data["closed"], data["kinematic"]
    figs = {}
    for name in names:
        spare = (reuse or {}).pop(name, None)
        if name == "joint_angles":
            fig, axes = _case_figure(spare, (7, 6.4), 2, 1,
                                     gridspec_kw=dict(height_ratios=[2, 1]), sharex=True)
            plot_joint_angles(closed, kin, axes[0])
            axes[0].set_xlabel("")
            plot_quill(closed, kin, axes[1])
            _layout(fig, 0.75, hspace=0.3)
        elif name == "tool_path":
            fig, ax = _case_figure(spare, (6, 6.6))
            plot_tool_path(closed, kin, ax, path=data["path"], path_label=data["path_label"])
            _layout(fig, 0.75, bottom_in=1.25)
        elif name == "tool_xy_time":
            fig, ax = _case_figure(spare, (7, 4.2))
            plot_xy_time(closed, kin, ax)
            _layout(fig, 0.75)
        elif name == "drives":
            fig, axes = _case_figure(spare, (7, 6), 2, 1, sharex=True)
            _plot_drives(closed, data["vs"], axes)
            _layout(fig, 0.75, hspace=0.3)
        else:
            fig, axes = _case_figure(spare, (7, 7.8), 3, 1, sharex=True)
            plot_tracking_error(closed, data["deviation"], axes)
            _layout(fig, 0.75, hspace=0.35)
        fig.suptitle(title, fontsize=10, y=1 - 0.12 / fig.get_size_inches()[1], va="top")
        figs[f"{name}.png"] = fig
    return figs


def _case_figure(spare, figsize, nrows: int = 1, ncols: int = 1, **subplots_kw):
    """(figure, axes) as :func:`new_figure` makes them, or ``spare`` (a figure of the same
    name drawn before) emptied of what a run draws into it: its lines, texts and titles; the
    data limits follow the new lines alone."""
    if spare is None:
        return new_figure(figsize, nrows, ncols, **subplots_kw)
    for ax in spare.axes:
        for artist in (*ax.lines, *ax.collections, *ax.patches, *ax.texts):
            artist.remove()
        for loc in ("left", "center", "right"):
            ax.set_title("", loc=loc)
        ax.ignore_existing_data_limits = True
        ax.set_autoscale_on(True)
    axes = spare.axes  # (the case figures have one column)
    return spare, (axes[0] if len(axes) == 1 else np.array(axes, dtype=object))


def case_figures(closed, kinematic, robot, title: str, *, reference=None) -> dict:
    """The paper's figure set for one run: {file name: Figure}, each titled ``title``
    (:func:`tracking_error_figure` draws the errors beside them)."""
    return draw_case(case_data(closed, kinematic, robot, reference), title, CASE_FIGURES[:4])


def tracking_error_figure(closed, kinematic, robot, title: str = "", *, reference=None):
    """Joint tracking errors and the path deviation against time, as a Figure."""
    data = case_data(closed, kinematic, robot, reference)
    return draw_case(data, title, ("tracking_error",))["tracking_error.png"]


def figure_file(name: str, fmt: str) -> str:
    """``name`` (e.g. "drives.png") with the suffix of ``fmt``."""
    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FIGURE_FORMATS)}; got {fmt!r}")
    return str(Path(name).with_suffix("." + fmt))


def render_case(data: dict, out_dir, title: str, fmt: str = "png", dpi: int | None = None,
                names=CASE_FIGURES) -> list[str]:
    """Draw and write the figures ``names`` of :func:`case_data` into out_dir; their file
    names.  Runs in a figure worker too (plain arguments, no simulation modules)."""
    written = []
    for name, fig in draw_case(data, title, names, _SPARE).items():
        written.append(figure_file(name, fmt))
        write_figure(fig, Path(out_dir) / written[-1], dpi or CASE_DPI)
        _SPARE[name[:-len(".png")]] = fig  # written: the next run's figure of this name
    return written


#: Figures render_case has written, by name, to draw the next run's figure of the same name
#: into (each taken out while in use): `demo`'s figure workers draw six runs.
_SPARE: dict = {}


#: The order in which :func:`submit_case` hands the figures over: the two drawn from the
#: columns alone first (the workers start on them while the path deviation is computed), then
#: the others, the costliest first, so that two workers end about together.
SUBMIT_ORDER = ("joint_angles", "drives", "tracking_error", "tool_path", "tool_xy_time")
_COLUMNS_ONLY = ("joint_angles", "drives")


def submit_case(pool, closed, kinematic, robot, reference, out_dir, title: str,
                fmt: str = "png", dpi: int | None = None) -> list:
    """Hand the figures of one run to ``pool`` (a
    :class:`~scarasim.views.figure_workers.FigureWorkers`) to be written into out_dir: the
    Futures of their file names, in the order of CASE_FIGURES."""
    def submit(names, data):
        return {name: pool.submit(render_case, data, out_dir, title, fmt, dpi, (name,))
                for name in names}

    data = case_columns(closed, kinematic, robot)
    futures = submit(_COLUMNS_ONLY, data)
    data = {**data, **case_path(closed, kinematic, robot, reference, data["closed"])}
    futures.update(submit([n for n in SUBMIT_ORDER if n not in _COLUMNS_ONLY], data))
    return [futures[name] for name in CASE_FIGURES]


def save_case_figures(closed, kinematic, robot, out_dir, title: str, *, reference=None,
                      fmt: str = "png", dpi: int | None = None) -> list[str]:
    """Write the figure set of one run (the paper's four and the tracking errors) into
    out_dir as ``fmt`` (png, svg or pdf); returns the file names."""
    return render_case(case_data(closed, kinematic, robot, reference), out_dir, title, fmt,
                       dpi)
