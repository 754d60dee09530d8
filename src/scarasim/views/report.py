"""Run folders: time series, summary and figures of a simulation, written whole.

A run is written into a staging folder beside its target and moved into place at the end, so
the target always holds one whole run: the older one (a run killed or failing on the way) or
the new one, never a mix.  A folder holding files that no run writes is never replaced.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import shutil
import tempfile
from pathlib import Path

from ..common.errors import InputError
from ..common.fileio import _umask, write_text

#: The figures of a run (plotting.CASE_FIGURES), by name, without the format's suffix.
FIGURE_NAMES = ("joint_angles", "tool_path", "tool_xy_time", "drives", "tracking_error")
#: The files of a run folder: the data, and the figures plotting.save_case_figures writes.
RUN_FILES = ("timeseries.csv", "kinematic.csv", "summary.json",
             *(f"{n}.png" for n in FIGURE_NAMES))
#: ... the MATLAB files of a run written with mat=True, the figures as SVG or PDF.
MAT_FILES = ("timeseries.mat", "kinematic.mat")
#: ... the Parquet files of a run written with data="parquet" (in place of the CSV files).
PARQUET_FILES = ("timeseries.parquet", "kinematic.parquet")
OTHER_FIGURE_FILES = tuple(f"{n}.{fmt}" for fmt in ("svg", "pdf") for n in FIGURE_NAMES)
#: How each kind of reference reads in a figure's title.
_KIND_TEXT = {"quintic": "quintic move", "step": "set-point step", "samples": "sampled reference"}


def run_title(robot_name: str, what: str, kind: str) -> str:
    """A run's figure title, e.g. "paper-1, quintic move (robot paper)"."""
    return f"{what}, {_KIND_TEXT.get(kind, kind)} (robot {robot_name})"


def write_run(out_dir, robot, reference, closed, kinematic, *, title: str,
              figures: bool = True, mat: bool = False, fmt: str = "png",
              dpi: int | None = None, data: str = "csv") -> dict:
    """Write DIR/timeseries.csv (closed loop), DIR/kinematic.csv, DIR/summary.json and the
    figures (as ``fmt``: png, svg or pdf, at ``dpi``), with ``mat`` also DIR/timeseries.mat
    and DIR/kinematic.mat (MATLAB), replacing an older run in DIR whole; ``data="parquet"``
    writes DIR/timeseries.parquet and DIR/kinematic.parquet in place of the CSV files (exact
    float64, for large runs).  Returns the summary written."""
    return start_run(out_dir, robot, reference, closed, kinematic, title=title,
                     figures=figures, mat=mat, fmt=fmt, dpi=dpi, data=data).finish()


def start_run(out_dir, robot, reference, closed, kinematic, *, title: str,
              figures: bool = True, mat: bool = False, fmt: str = "png",
              dpi: int | None = None, workers=None, data: str = "csv") -> "PendingRun":
    """:func:`write_run` with the figures handed to ``workers`` (a
    :class:`~scarasim.views.figure_workers.FigureWorkers`; None: drawn here): the data files
    are written at once, the folder is put in place by :meth:`PendingRun.finish`."""
    from .figure_workers import FigureWorkers

    pending = PendingRun(out_dir, {})
    try:
        if figures:
            from . import plotting

            pool = workers if workers is not None else FigureWorkers(0)
            pending.figures = plotting.submit_case(pool, closed, kinematic, robot, reference,
                                                   pending.stage, title, fmt, dpi)
        # (after the figures are handed over: the summary, computed on first use, loads kernels)
        pending.summary.update(_run_summary(title, robot, reference, closed))
        if data == "parquet":
            closed.to_parquet(pending.stage / "timeseries.parquet")
            kinematic.to_parquet(pending.stage / "kinematic.parquet")
        else:
            write_text(pending.stage / "timeseries.csv", closed.csv_pieces())
            write_text(pending.stage / "kinematic.csv", kinematic.csv_pieces())
        if mat:
            closed.to_mat(pending.stage / "timeseries.mat")
            kinematic.to_mat(pending.stage / "kinematic.mat")
    except BaseException:
        pending.abandon()
        raise
    return pending


def write_streamed_run(out_dir, robot, reference, simulate_into, kinematic_of, *,
                       title: str):
    """:func:`write_run` without figures, as CSV, the closed loop written to
    DIR/timeseries.csv while it is integrated: ``simulate_into(path)`` runs it (returns a
    sim.streamed.StreamedRun), ``kinematic_of(t_end)`` gives the kinematic run up to its last
    time.  Returns the closed loop's StreamedRun."""
    pending = PendingRun(out_dir, {})
    try:
        closed = simulate_into(pending.stage / "timeseries.csv")
        write_text(pending.stage / "kinematic.csv", kinematic_of(closed.t_end_s).csv_pieces())
    except BaseException:
        pending.abandon()
        raise
    pending.summary.update(_run_summary(title, robot, reference, closed))
    pending.finish()
    return closed


def _run_summary(title, robot, reference, closed) -> dict:
    return {"title": title, "robot": robot.name, "reference": reference.kind,
            "closed_loop": dict(closed.summary)}


class PendingRun:
    """A run folder being written in its staging folder (see :func:`start_run`)."""

    def __init__(self, out_dir, summary: dict):
        self._stack = contextlib.ExitStack()
        self.stage = self._stack.enter_context(staged_folder(out_dir))
        self.summary = summary
        self.figures: list = []  # Futures of the figures' file names

    def finish(self) -> dict:
        """Wait for the figures, write summary.json and put the folder in place; the
        summary."""
        try:
            if self.figures:
                self.summary["figures"] = [n for f in self.figures for n in f.result()]
            write_text(self.stage / "summary.json", json.dumps(self.summary, indent=2) + "\n")
        except BaseException:
            self.abandon()
            raise
        self._stack.close()
        return self.summary

    def abandon(self) -> None:
        """Remove the staging folder (the target keeps what it held)."""
        from concurrent.futures import wait

        for f in self.figures:
            f.cancel()
        wait(self.figures)  # a worker still writing into the folder finishes first
        self._stack.__exit__(RuntimeError, RuntimeError("abandoned"), None)


def check_writable(path, *, option: str = "--out") -> None:
    """Fail before any work when ``path`` (a folder or a file to write) cannot be created:
    its nearest existing ancestor must be a folder we can create entries in."""
    path = Path(path)
    above = path.parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise InputError(f"{option} {path}: cannot be written: {above} is a file, not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".probe-", dir=above))
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot be written: cannot create files in "
                         f"{above} ({exc.strerror or exc})") from None


def check_run_target(out_dir, *, option: str = "--out") -> None:
    """Fail before any work when a run cannot be written to ``out_dir``: not creatable, or an
    existing folder holding files that no run writes (they would be lost)."""
    out = Path(out_dir)
    check_writable(out, option=option)
    if out.exists() and not out.is_dir():
        raise InputError(f"{option} {out}: exists and is not a folder")
    if out.is_dir():
        known = RUN_FILES + MAT_FILES + PARQUET_FILES + OTHER_FIGURE_FILES
        other = sorted(p.name for p in out.iterdir() if p.name not in known)
        if other:
            raise InputError(f"{option} {out}: holds {other[0]}, which no run writes; a run "
                             "replaces its folder whole: give a new or empty folder, or one "
                             "that holds a run")


@contextlib.contextmanager
def staged_folder(target):
    """Yield a new folder beside ``target``; on success it takes target's place (an older
    run's folder is renamed aside, the new one renamed in, the old one removed).  A failure
    removes the staging folder; a killed process leaves it hidden beside the target, and the
    next run there removes it."""
    target = Path(target)
    check_run_target(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(target)
    stage = Path(tempfile.mkdtemp(prefix=_hidden(target, "partial"), dir=target.parent))
    os.chmod(stage, 0o777 & ~_umask())  # mkdtemp makes it private; folders follow the umask
    try:
        yield stage
        _swap_in(stage, target)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _hidden(target: Path, what: str) -> str:
    return f".{target.name}.{what}-{os.getpid()}-"


def _swap_in(stage: Path, target: Path) -> None:
    if not target.exists():
        os.rename(stage, target)
        return
    old = Path(tempfile.mkdtemp(prefix=_hidden(target, "old"), dir=target.parent))
    os.rename(target, old)  # onto the empty placeholder: replaces it
    os.rename(stage, target)
    shutil.rmtree(old, ignore_errors=True)


def _remove_stale(target: Path) -> None:
    """Remove the staging folders of runs killed on their way to ``target`` (their process is
    gone); an older run renamed aside by a run killed before it renamed its own in goes back."""
    for kind in ("old", "partial"):
        for p in sorted(target.parent.glob(f".{glob.escape(target.name)}.{kind}-*-*")):
            if _alive(p.name.split(f".{kind}-", 1)[1].split("-", 1)[0]):
                continue
            if kind == "old" and not target.exists():
                os.rename(p, target)
            else:
                shutil.rmtree(p, ignore_errors=True)


def _alive(pid_text: str) -> bool:
    if not pid_text.isdigit() or os.name != "posix":
        return True  # not ours to judge: leave it
    try:
        os.kill(int(pid_text), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


TABLE_HEADER = (f"{'case':<16}{'final err th1':>14}{'th2':>11}{'d3':>10}"
                f"{'max track th1':>14}{'th2':>10}{'path dev':>10}{'peak I':>22}{'sat. time':>20}")
TABLE_UNITS = (f"{'':<16}{'[mrad]':>14}{'[mrad]':>11}{'[mm]':>10}{'[mrad]':>14}{'[mrad]':>10}"
               f"{'[mm]':>10}{'[A] m1/m2/m3':>22}{'[s] m1/m2/m3':>20}")


def table_row(name: str, s: dict) -> str:
    peak = "/".join(f"{v:.2f}" for v in s["peak_current_a"])
    sat = "/".join(f"{v:.3f}" for v in s["saturated_time_s"])
    return (f"{name:<16}{1e3 * s['final_error_theta1_rad']:>14.2e}"
            f"{1e3 * s['final_error_theta2_rad']:>11.2e}{1e3 * s['final_error_d3_m']:>10.3f}"
            f"{1e3 * s['max_tracking_error_theta1_rad']:>14.3f}"
            f"{1e3 * s['max_tracking_error_theta2_rad']:>10.3f}"
            f"{s['max_path_deviation_mm']:>10.3f}{peak:>22}{sat:>20}")


def read_parquet_columns(run_dir: Path) -> dict:
    """The columns of DIR/timeseries.parquet (``simulate --format parquet``)."""
    import numpy as np

    from ..sim.frames import optional_import

    optional_import("pyarrow", "reading timeseries.parquet")
    import pyarrow.parquet as pq

    path = run_dir / "timeseries.parquet"
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow's errors for a damaged file have no common base
        raise InputError(f"{path}: not a readable Parquet file: {exc}") from None
    columns = {name: np.asarray(table.column(name), dtype=float) for name in table.column_names}
    missing = [n for n in ("t", "q1", "q2", "q3", "q4") if n not in columns]
    if missing or len(columns["t"]) < 1:
        raise InputError(f"{path}: lacks the column(s) {', '.join(missing) or 't (no rows)'}")
    return columns


def read_summary(run_dir: Path) -> dict:
    """DIR/summary.json as a dict ({} when absent)."""
    summary: dict = {}
    js = run_dir / "summary.json"
    if js.is_file():
        try:
            summary = json.loads(js.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"{js}: not valid JSON: {exc}") from None
        if not isinstance(summary, dict):
            raise InputError(f"{js}: expected a JSON object")
    return dict(summary)
