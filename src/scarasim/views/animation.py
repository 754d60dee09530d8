"""Animations of a run: the robot drawn to scale, frame by frame, into a GIF or an MP4.

``animate(result, robot, "run.gif")`` draws the base, the main arm, the fore arm, the quill and
the tool from the run's joint columns, traces the tool path, and prints the time and the joint
values on every frame.  GIF frames go through Pillow; MP4 frames are piped to ``ffmpeg`` where
it is installed.  A text progress bar goes to stderr while the frames render.

The points drawn come from skeleton.py (:func:`robot_skeleton`, re-exported here), which the
browser page shares.  matplotlib is imported only when a drawing is made.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path
from typing import TextIO

import numpy as np

from ..common.errors import InputError, ScarasimError
from ..common.fileio import atomic_path
from .readout import Readout
from .skeleton import DrawingScale, drawing_scale, robot_skeleton  # noqa: F401 (re-exported)

VIEWS = ("top", "side", "3d", "both")

#: Frame size in pixels (width, height) per view when none is given.
DEFAULT_SIZES = {"top": (560, 560), "side": (720, 330), "3d": (640, 560), "both": (1000, 500)}
DEFAULT_FPS = 20.0
MAX_FRAMES = 5000  # a 250 s run at 20 frames/s; beyond that ask for a lower --fps
#: GIF frame delays are 16-bit counts of 1/100 s (at most 655 s): fps from 0.01 to 120
MIN_FPS, MAX_FPS = 0.01, 120.0
DPI = 100

#: Colour of the tool-point marker, used by nothing else on a frame (tests find its pixels).
TOOL_COLOR = "#ff00ff"
_TOOL_LEGEND_COLOR = "#e000e0"
_ARM_COLORS = ("#1f4e9a", "#2b8a3e")
_QUILL_COLOR = "#555555"
_PATH_COLOR = "#d62728"
_REF_COLOR = "#777777"
_BASE_COLOR = "#9a9a9a"
#: The artists that move from frame to frame (the rest is the still background).
_MOVING = ("path", "main_arm", "fore_arm", "joints", "quill", "tool_axis", "tool_body", "tool")
#: Where each view's axes sit in the figure (left, bottom, width, height, in figure fractions):
#: "both" puts the top view left, the side view right under the readout, and the joint
#: angles against time below it (to scale, the side view is four times wider than high)
_VIEW_RECTS = {"top": {"top": (0.11, 0.085, 0.86, 0.745)},
               "side": {"side": (0.11, 0.13, 0.87, 0.62)},
               "3d": {"3d": (0.0, 0.02, 0.9, 0.86)},
               "both": {"top": (0.055, 0.09, 0.42, 0.78), "side": (0.56, 0.42, 0.42, 0.28)}}
_CHART_RECT = (0.56, 0.09, 0.36, 0.21)
_TEXT_AT = {"top": (0.01, 0.99), "side": (0.01, 0.99), "3d": (0.01, 0.99),
            "both": (0.56, 0.93)}


class FFmpegMissingError(ScarasimError):
    """MP4 output was asked for and the ffmpeg program is not installed."""


FFMPEG_HINT = ("writing MP4 needs the ffmpeg program, which is not installed (not on PATH): "
               "install it (Debian/Ubuntu: `apt-get install ffmpeg`; Fedora: `dnf install "
               "ffmpeg`; macOS: `brew install ffmpeg`), or write a GIF instead (--out FILE.gif)")


# --------------------------------------------------------------------------- frames


def frame_times(t_start: float, t_end: float, fps: float) -> np.ndarray:
    """Times of the frames of a real-time animation: t_start, t_start + 1/fps, ... <= t_end.

    >>> frame_times(0.0, 2.5, 10).size, float(frame_times(0.0, 2.5, 10)[-1])
    (26, 2.5)
    """
    if not (math.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise InputError(f"frames per second must be a positive number from {MIN_FPS:g} to "
                         f"{MAX_FPS:g}; got {fps}")
    span = float(t_end) - float(t_start)
    if not (math.isfinite(span) and span >= 0):
        raise InputError(f"the run's time span [{t_start}, {t_end}] s is not valid")
    n = int(math.floor(span * fps + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise InputError(f"{n} frames ({span:g} s at {fps:g} frames/s) is more than "
                         f"{MAX_FRAMES}; lower --fps")
    return float(t_start) + np.arange(n) / float(fps)


def _column(result, name: str):
    try:
        return np.asarray(result[name], dtype=float)
    except (KeyError, IndexError, TypeError):
        return None


def _joint_samples(result, names) -> tuple[np.ndarray, np.ndarray] | None:
    cols = [_column(result, n) for n in names]
    if any(c is None for c in cols):
        return None
    return _column(result, "t"), np.stack(cols, axis=-1)


def _check_view(view: str) -> str:
    if view not in VIEWS:
        raise InputError(f"view must be one of {', '.join(VIEWS)}; got {view!r}")
    return view


def _check_size(size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise InputError(f"frame size must be (width, height) in pixels; got {size!r}") from None
    if not (64 <= w <= 4096 and 64 <= h <= 4096):
        raise InputError(f"frame size {w}x{h} px: each side must be within 64 .. 4096 px")
    # H.264 in yuv420p needs even sides; keep GIF and MP4 frames the same size
    return w - w % 2, h - h % 2


# --------------------------------------------------------------------------- drawing


class RobotAnimation:
    """A figure showing the robot at one frame of a run; ``draw(k)`` moves it to frame k.

    Parameters
    ----------
    robot : Robot
    result : simulation.Result (or a mapping of columns) with ``t`` and ``q1`` .. ``q4``;
        ``q1_ref`` .. ``q4_ref``, when present, add the reference tool path (dashed).
    view : "top", "side", "3d" or "both" (top and side)
    fps : frames per second of real (simulated) time
    size : (width, height) of a frame in pixels (default :data:`DEFAULT_SIZES`)

    Attributes
    ----------
    times : (F,) frame times, s;  q : (F, 4) joint values at the frames (interpolated)
    axes : dict view name -> matplotlib axes;  artists : dict view name -> dict of artists
    """

    def __init__(self, robot, result, *, view: str = "both", fps: float = DEFAULT_FPS,
                 size=None):
        samples = _joint_samples(result, ("q1", "q2", "q3", "q4"))
        if samples is None or _column(result, "t") is None:
            raise InputError("the run has no columns t, q1, q2, q3, q4 to animate")
        t, q = samples
        if t.ndim != 1 or t.size < 1 or q.shape != (t.size, 4):
            raise InputError(f"the run's columns have inconsistent lengths ({t.shape}, {q.shape})")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise InputError("the run's time series contains NaN or infinite values")
        if t.size > 1 and not np.all(np.diff(t) > 0):
            raise InputError("the run's times must increase strictly")
        self.robot = robot
        self.view = _check_view(view)
        self.fps = float(fps)
        self.size = _check_size(DEFAULT_SIZES[self.view] if size is None else size)
        self.times = frame_times(t[0], t[-1], self.fps)
        self.q = np.stack([np.interp(self.times, t, q[:, j]) for j in range(4)], axis=-1)
        self.frames = robot_skeleton(robot, self.q)
        # the whole tool path at the run's own samples, traced up to the frame time
        self._t = t
        self._path = robot_skeleton(robot, q)["tool"]
        ref = _joint_samples(result, ("q1_ref", "q2_ref", "q3_ref", "q4_ref"))
        self._ref_path = None if ref is None else robot_skeleton(robot, ref[1])["tool"]
        self._build_figure()

    @property
    def n_frames(self) -> int:
        return int(self.times.size)

    # -- figure --------------------------------------------------------------------------------

    def _build_figure(self) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        w, h = self.size
        self.fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI)
        FigureCanvasAgg(self.fig)
        self.axes, self.artists = {}, {}
        for name, rect in _VIEW_RECTS[self.view].items():
            ax = self.fig.add_axes(rect, projection="3d" if name == "3d" else None)
            self.axes[name] = ax
            self.artists[name] = getattr(self, f"_setup_{name.replace('3d', 'three_d')}")(ax)
        self._chart = None
        if self.view == "both":  # the joints against time fill the side view's column
            self._chart = self._setup_chart(self.fig.add_axes(_CHART_RECT))
        self._text = Readout(_TEXT_AT[self.view], self.size, dpi=DPI)
        title = f"{self.robot.name}: L1 = {self.robot.geometry.L1:g} m, " \
                f"L2 = {self.robot.geometry.L2:g} m (to scale)"
        self.fig.text(0.99, 0.99, title, va="top", ha="right", fontsize=8.5, color="0.3")
        self._moving = [a for arts in self.artists.values()
                        for key, a in arts.items() if key in _MOVING]
        if self._chart is not None:
            self._moving.append(self._chart)
        for artist in self._moving:
            artist.set_animated(True)  # left out of the background; drawn over it per frame
        self._background = None

    def _setup_chart(self, ax):
        """theta1, theta2 and d3 against time over the whole run; returns the time cursor."""
        t = self.times
        for j, (name, scale, unit) in enumerate((("θ1", 180 / math.pi, "°"),
                                                 ("θ2", 180 / math.pi, "°"))):
            ax.plot(t, scale * self.q[:, j], color=_ARM_COLORS[j], lw=1.4, label=name)
        ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
        ax.set_xlabel("t [s]", labelpad=1)
        ax.set_ylabel("joint angle [°]")
        ax.grid(True, lw=0.3)
        ax.tick_params(labelsize=8)
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7.5, frameon=False,
                  handlelength=1.5)
        return ax.axvline(t[0], color="k", lw=1.0)

    def _setup_top(self, ax) -> dict:
        from ..model.kinematics import reachable_xy

        s = drawing_scale(self.robot)
        lim = 1.08 * s.reach
        grid = np.linspace(-lim, lim, 241)
        X, Y = np.meshgrid(grid, grid)
        ok = reachable_xy(self.robot, X, Y)
        shade = np.zeros(ok.shape + (4,))
        shade[ok] = (0.62, 0.79, 0.88, 0.45)
        ax.imshow(shade, extent=(-lim, lim, -lim, lim), origin="lower", interpolation="nearest",
                  zorder=0)
        ax.plot([], [], "s", color=(0.62, 0.79, 0.88), label="reachable")
        ax.add_patch(_circle(s.base_radius, _BASE_COLOR))
        a = {}
        if self._ref_path is not None:
            a["reference"], = ax.plot(self._ref_path[:, 0], self._ref_path[:, 1], ls="--",
                                      color=_REF_COLOR, lw=1.0, zorder=2, label="reference path")
        a["path"], = ax.plot([], [], color=_PATH_COLOR, lw=1.6, zorder=3, label="tool path")
        a["main_arm"], = ax.plot([], [], "-", color=_ARM_COLORS[0], lw=7, alpha=0.85,
                                 solid_capstyle="round", zorder=4)
        a["fore_arm"], = ax.plot([], [], "-", color=_ARM_COLORS[1], lw=5, alpha=0.85,
                                 solid_capstyle="round", zorder=5)
        a["joints"], = ax.plot([], [], "o", color="white", mec="k", ms=5, zorder=6)
        a["quill"], = ax.plot([], [], "o", color=_QUILL_COLOR, ms=9, zorder=6)
        a["tool_axis"], = ax.plot([], [], "-", color="k", lw=1.5, zorder=7)
        a["tool"], = ax.plot([], [], "o", color=TOOL_COLOR, mec=TOOL_COLOR, ms=5, zorder=8)
        # the legend's sample is a near colour, so TOOL_COLOR marks the tool point alone
        ax.plot([], [], "o", color=_TOOL_LEGEND_COLOR, ms=5, label="tool point")
        _finish_plane(ax, (-lim, lim), (-lim, lim), "y [m]", "top view")
        return a

    def _side_limits(self) -> tuple[tuple[float, float], tuple[float, float]]:
        s = drawing_scale(self.robot)
        g = self.robot.geometry
        top = g.d1 - self.robot.limits.d3[0] + s.quill_length
        pad = 0.06 * s.reach
        return (-1.08 * s.reach, 1.08 * s.reach), (s.floor_z - pad, max(top, g.d1) + pad)

    def _setup_side(self, ax) -> dict:
        from matplotlib.patches import Rectangle

        s = drawing_scale(self.robot)
        g = self.robot.geometry
        (x0, x1), (z0, z1) = self._side_limits()
        ax.add_patch(Rectangle((-s.base_radius, s.floor_z), 2 * s.base_radius,
                               g.d1 - s.floor_z, color=_BASE_COLOR, zorder=1))
        ax.axhline(s.floor_z, color="0.4", lw=1.0)
        lim = self.robot.limits
        ax.axhspan(g.d1 - lim.d3[1] - g.d4, g.d1 - lim.d3[0] - g.d4, color=(0.62, 0.79, 0.88),
                   alpha=0.3, zorder=0, label="tool z range")
        a = {}
        a["path"], = ax.plot([], [], color=_PATH_COLOR, lw=1.2, zorder=3)
        a["main_arm"], = ax.plot([], [], "-", color=_ARM_COLORS[0], lw=7, alpha=0.85,
                                 solid_capstyle="butt", zorder=4)
        a["fore_arm"], = ax.plot([], [], "-", color=_ARM_COLORS[1], lw=5, alpha=0.85,
                                 solid_capstyle="butt", zorder=5)
        a["quill"], = ax.plot([], [], "-", color=_QUILL_COLOR, lw=4, zorder=6)
        a["tool_body"], = ax.plot([], [], "-", color="k", lw=2, zorder=7)
        a["tool"], = ax.plot([], [], "o", color=TOOL_COLOR, mec=TOOL_COLOR, ms=5, zorder=8)
        _finish_plane(ax, (x0, x1), (z0, z1), "z [m]", "side view (looking along +y)")
        return a

    def _setup_three_d(self, ax) -> dict:
        s = drawing_scale(self.robot)
        (x0, x1), (z0, z1) = self._side_limits()
        f, top = s.floor_z, self.robot.geometry.d1
        r = s.base_radius
        for dx, dy in ((-r, -r), (r, -r), (r, r), (-r, r)):
            ax.plot([dx, dx], [dy, dy], [f, top], color=_BASE_COLOR, lw=1.5)
        sq = np.array([(-r, -r), (r, -r), (r, r), (-r, r), (-r, -r)])
        for z in (f, top):
            ax.plot(sq[:, 0], sq[:, 1], [z] * 5, color=_BASE_COLOR, lw=1.5)
        a = {}
        if self._ref_path is not None:
            a["reference"], = ax.plot(*self._ref_path.T, ls="--", color=_REF_COLOR, lw=1.0)
        a["path"], = ax.plot([], [], [], color=_PATH_COLOR, lw=1.6)
        a["main_arm"], = ax.plot([], [], [], "-", color=_ARM_COLORS[0], lw=6)
        a["fore_arm"], = ax.plot([], [], [], "-", color=_ARM_COLORS[1], lw=4.5)
        a["quill"], = ax.plot([], [], [], "-", color=_QUILL_COLOR, lw=3.5)
        a["tool_body"], = ax.plot([], [], [], "-", color="k", lw=2)
        a["tool"], = ax.plot([], [], [], "o", color=TOOL_COLOR, mec=TOOL_COLOR, ms=5)
        ax.set_xlim(x0, x1)
        ax.set_ylim(x0, x1)
        ax.set_zlim(z0, z1)
        # to scale: equal units on every axis
        ax.set_box_aspect((x1 - x0, x1 - x0, z1 - z0), zoom=1.05)
        from matplotlib.ticker import MaxNLocator

        # to scale the height is a fifth of the width: three z ticks keep their labels apart
        ax.zaxis.set_major_locator(MaxNLocator(3))
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(5))
        ax.set_xlabel("x [m]", fontsize=8, labelpad=0)
        ax.set_ylabel("y [m]", fontsize=8, labelpad=0)
        ax.set_zlabel("z [m]", fontsize=8, labelpad=2)
        ax.tick_params(labelsize=7, pad=0)
        ax.view_init(elev=28, azim=-60)
        return a

    # -- frames --------------------------------------------------------------------------------

    def draw(self, k: int) -> None:
        """Move every artist to frame k (0 <= k < n_frames)."""
        if not 0 <= k < self.n_frames:
            raise InputError(f"frame {k} outside 0 .. {self.n_frames - 1}")
        p = {name: v[k] for name, v in self.frames.items()}
        upto = int(np.searchsorted(self._t, self.times[k], side="right"))
        path = np.vstack([self._path[:upto], p["tool"][None]])
        axis_len = 0.12 * self.robot.geometry.L2
        for name, a in self.artists.items():
            sh, el, wr, fl, tp, tl = (p["shoulder"], p["elbow"], p["wrist"], p["flange"],
                                      p["quill_top"], p["tool"])
            if name == "top":
                a["main_arm"].set_data([sh[0], el[0]], [sh[1], el[1]])
                a["fore_arm"].set_data([el[0], wr[0]], [el[1], wr[1]])
                a["joints"].set_data([sh[0], el[0]], [sh[1], el[1]])
                a["quill"].set_data([wr[0]], [wr[1]])
                end = tl[:2] + axis_len * p["tool_axis"]
                a["tool_axis"].set_data([tl[0], end[0]], [tl[1], end[1]])
                a["tool"].set_data([tl[0]], [tl[1]])
                a["path"].set_data(path[:, 0], path[:, 1])
            elif name == "side":
                a["main_arm"].set_data([sh[0], el[0]], [sh[2], el[2]])
                a["fore_arm"].set_data([el[0], wr[0]], [el[2], wr[2]])
                a["quill"].set_data([tp[0], fl[0]], [tp[2], fl[2]])
                a["tool_body"].set_data([fl[0], tl[0]], [fl[2], tl[2]])
                a["tool"].set_data([tl[0]], [tl[2]])
                a["path"].set_data(path[:, 0], path[:, 2])
            else:  # 3d
                for key, (u, v) in (("main_arm", (sh, el)), ("fore_arm", (el, wr)),
                                    ("quill", (tp, fl)), ("tool_body", (fl, tl))):
                    a[key].set_data_3d([u[0], v[0]], [u[1], v[1]], [u[2], v[2]])
                a["tool"].set_data_3d([tl[0]], [tl[1]], [tl[2]])
                a["path"].set_data_3d(path[:, 0], path[:, 1], path[:, 2])
        if self._chart is not None:
            self._chart.set_xdata([self.times[k]] * 2)
        q = self.q[k]
        self._text.set_text(
            f"t = {self.times[k]:6.3f} s\n"
            f"θ1 = {math.degrees(q[0]):8.2f}°   θ2 = {math.degrees(q[1]):8.2f}°\n"
            f"d3 = {1e3 * q[2]:8.2f} mm  θ4 = {math.degrees(q[3]):8.2f}°\n"
            f"x = {1e3 * p['tool'][0]:7.1f}  y = {1e3 * p['tool'][1]:7.1f}  "
            f"z = {1e3 * p['tool'][2]:6.1f} mm")

    def rgb(self, k: int | None = None) -> np.ndarray:
        """The rendered frame as (height, width, 3) uint8 (after ``draw(k)`` when k is given).

        The still parts (axes, ticks, workspace, legends) are drawn once; each frame restores
        that background and draws the few moving artists over it (no layout, no text of the
        ticks again)."""
        if k is not None:
            self.draw(k)
        canvas = self.fig.canvas
        if self._background is None:
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        else:
            canvas.restore_region(self._background)
        for artist in self._moving:
            artist.axes.draw_artist(artist)
        img = self._text.draw(np.asarray(canvas.buffer_rgba())[..., :3])
        w, h = self.size
        if img.shape[:2] != (h, w):  # rounding of figsize * dpi: crop or pad to the exact size
            out = np.full((h, w, 3), 255, np.uint8)
            hh, ww = min(h, img.shape[0]), min(w, img.shape[1])
            out[:hh, :ww] = img[:hh, :ww]
            img = out
        return np.array(img, dtype=np.uint8)

    def close(self) -> None:
        self.fig.clf()


def _finish_plane(ax, xlim, ylim, ylabel: str, title: str) -> None:
    """Equal scales, limits, labels, title, grid and legend of the top or side view."""
    ax.set_aspect("equal")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("x [m]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower left", fontsize=7, framealpha=0.8)


def _circle(radius: float, color: str):
    from matplotlib.patches import Circle

    return Circle((0.0, 0.0), radius, color=color, zorder=1)


# --------------------------------------------------------------------------- writing


class _Progress:
    """The frames rendered: a bar on a terminal (common.progress), one line when done
    elsewhere (a log or a pipe)."""

    def __init__(self, total: int, stream: TextIO | None, label: str):
        from ..common.progress import Bar

        self.total, self.stream, self.label = total, stream, label
        self.bar = Bar(total, label, "frame", stream=stream, enabled=stream is not None)
        self._done = 0

    def update(self, done: int) -> None:
        self.bar.advance(done - self._done)
        self._done = done
        if done == self.total and self.stream is not None and not self.bar.shown:
            self.stream.write(f"{self.label}: {done}/{self.total} frames done\n")
            self.stream.flush()

    def close(self) -> None:
        self.bar.close()


def _format_of(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return "gif"
    if suffix == ".mp4":
        return "mp4"
    raise InputError(f"{path}: the animation file must end in .gif or .mp4")


def ffmpeg_path() -> str:
    """Path of the ffmpeg program; raises :class:`FFmpegMissingError` with install advice."""
    exe = shutil.which("ffmpeg")
    if exe is None:
        raise FFmpegMissingError(FFMPEG_HINT)
    return exe


def animate(result, robot, out, *, fps: float = DEFAULT_FPS, view: str = "both", size=None,
            progress: bool | TextIO = True) -> Path:
    """Write an animation of a run to ``out`` (.gif through Pillow, .mp4 through ffmpeg).

    Parameters
    ----------
    result : simulation.Result (closed loop or kinematic) or a mapping of columns with ``t`` and
        ``q1`` .. ``q4`` (and optionally ``q1_ref`` .. ``q4_ref``)
    robot : Robot the run belongs to (its geometry sizes the drawing)
    out : path ending in .gif or .mp4; written atomically
    fps : frames per second; one frame every 1/fps s of simulated time (real-time playback)
    view : "top", "side", "3d" or "both"
    size : (width, height) in pixels (default :data:`DEFAULT_SIZES` for the view)
    progress : True for a progress bar on stderr, False for none, or a text stream

    Returns
    -------
    Path of the written file.  Raises :class:`FFmpegMissingError` for .mp4 without ffmpeg.
    """
    out = Path(out)
    fmt = _format_of(out)
    exe = ffmpeg_path() if fmt == "mp4" else None  # fail before rendering anything
    stream = sys.stderr if progress is True else (progress or None)
    anim = RobotAnimation(robot, result, view=view, fps=fps, size=size)
    bar = _Progress(anim.n_frames, stream, f"rendering {out.name}")
    bar.update(0)
    try:
        if fmt == "gif":
            _write_gif(anim, out, bar)
        else:
            _write_mp4(anim, out, bar, exe)
    finally:
        bar.close()
        anim.close()
    return out


def _write_gif(anim: RobotAnimation, out: Path, bar: _Progress) -> None:
    from PIL import Image

    frames, palette = [], None
    for k in range(anim.n_frames):
        image = Image.fromarray(anim.rgb(k))
        if palette is None:  # one palette for every frame: the colours stay, the work halves
            palette = image.quantize(colors=255, method=Image.MEDIANCUT)
        frames.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
        bar.update(k + 1)
    duration_ms = 1000.0 / anim.fps
    with atomic_path(out) as tmp:
        # optimize=False and disposal=1 keep one full frame per time step (Pillow would
        # otherwise merge identical frames, and the frame count would not match the time)
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                       duration=duration_ms, loop=0, optimize=False, disposal=1)


def _write_mp4(anim: RobotAnimation, out: Path, bar: _Progress, exe: str) -> None:
    w, h = anim.size
    with atomic_path(out) as tmp:
        cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w}x{h}", "-r", f"{anim.fps:g}", "-i", "-", "-an", "-c:v", "libx264",
               "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4", str(tmp)]
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            for k in range(anim.n_frames):
                proc.stdin.write(anim.rgb(k).tobytes())
                bar.update(k + 1)
            proc.stdin.close()
        except BrokenPipeError:
            pass
        err = proc.stderr.read().decode(errors="replace").strip()
        if proc.wait() != 0:
            raise ScarasimError(f"ffmpeg failed writing {out}: {err.splitlines()[-1] if err else ''}"
                                f" (exit status {proc.returncode})")


# --------------------------------------------------------------------------- run folders


def read_run(run_dir) -> tuple[dict[str, np.ndarray], dict]:
    """The time series and summary of a folder written by ``scarasim simulate --out DIR``.

    Returns
    -------
    (columns, summary): columns maps each header name of DIR/timeseries.csv (or each column of
    DIR/timeseries.parquet) to an (N,) array; summary is DIR/summary.json ({} when absent).
    """
    from . import report

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: no such folder (give a folder written by "
                         "`scarasim simulate ... --out DIR`)")
    csv_path = run_dir / "timeseries.csv"
    if not csv_path.is_file() and (run_dir / "timeseries.parquet").is_file():
        return report.read_parquet_columns(run_dir), report.read_summary(run_dir)
    if not csv_path.is_file():
        raise InputError(f"{run_dir}: no timeseries.csv or timeseries.parquet in it (give a "
                         "folder written by `scarasim simulate ... --out DIR`)")
    try:
        text = csv_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{csv_path}: cannot read: {exc}") from None
    lines = text.splitlines()
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    missing = [n for n in ("t", "q1", "q2", "q3", "q4") if n not in header]
    if missing:
        raise InputError(f"{csv_path}: header lacks the column(s) {', '.join(missing)}")
    try:
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    except ValueError as exc:
        raise InputError(f"{csv_path}: not a numeric table: {exc}") from None
    if data.shape[0] < 1 or data.shape[1] != len(header):
        raise InputError(f"{csv_path}: expected rows of {len(header)} numbers; "
                         f"got shape {data.shape}")
    columns = {name: data[:, j].copy() for j, name in enumerate(header)}
    return columns, report.read_summary(run_dir)
