"""A closed-loop run written to CSV while it is integrated, a chunk of output rows at a time.

``simulate_to_csv(robot, reference, path)`` writes the bytes ``simulate(...).write_csv(path)``
writes and returns the same summary, without ever holding the run: the integrator
(kernel.rodas_steps) resumes each chunk from its whole state (t, x, the step size, the last
step, the counters), so it takes exactly the steps of the whole run; each chunk's columns,
CSV rows and summary sums (metrics.accumulate, fed in the run's order) are those of the
whole run's rows.  Memory: the output times (8 bytes a sample), one chunk, and at most
MAX_RECORDS chunk records for the settling time.

The settling time needs the final tool point, known only at the end: each chunk keeps its
start state and the box of its tool points, and the last chunk whose box is not surely
within the tolerance of that point is integrated again (bit for bit the same) to find the
last sample outside it (a run drifting slowly within the tolerance can make that most of
the chunks: correct, but up to twice the integration).

A run the chunked loop does not cover (a real plant, a sampled controller, a drilling
thrust: their own integrators) is simulated whole and written by ``Result.write_csv``.
"""

from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from . import kernel, metrics
from .metrics import X_MIN, Y_MAX  # the slots of the tool points' box: X_MIN .. Y_MAX
from .run_columns import RunColumns, _max_keeping_nan
from ..common.errors import InputError, SimulationError
from ..common.jit import jit

STREAM_ROWS = 16384  # output rows a chunk (its columns and CSV text: about 11 MB at once)
#: chunk records kept for the settling time search; beyond it neighbours are merged (so a
#: small chunk_rows keeps memory bounded: each record holds the loop's whole state, 3.6 KB)
MAX_RECORDS = 64


@dataclass(frozen=True)
class StreamedRun:
    """What :func:`simulate_to_csv` returns: the run's summary (that of :func:`simulate`),
    whether it succeeded, the rows written and the last time, and whether it was
    ``streamed`` (False: simulated whole, see the module's note)."""

    summary: Mapping[str, Any]
    success: bool
    message: str
    n_samples: int
    t_end_s: float
    streamed: bool


def simulate_to_csv(robot, reference, path, *, chunk_rows: int = STREAM_ROWS,
                    **options) -> StreamedRun:
    """Simulate as :func:`~scarasim.sim.simulation.simulate` (its keyword ``options``) and
    write the time series to the CSV file ``path`` atomically, ``chunk_rows`` output rows at
    a time (a positive whole number): the same file and summary as
    ``simulate(...).write_csv(path)``, in memory the output times and one chunk."""
    from .simulation import simulate

    rows = _chunk_rows(chunk_rows)
    bound = inspect.signature(simulate).bind(robot, reference, **options)  # TypeError: unknown
    bound.apply_defaults()
    robot.require_controller()
    if not streamable(robot, options):
        res = simulate(robot, reference, **options)
        res.write_csv(path)
        return StreamedRun(res.summary, res.success, res.message, len(res.t),
                           float(res.t[-1]), streamed=False)
    stream = _Stream(robot, reference, rows, bound.arguments)
    from ..common.fileio import write_text

    write_text(path, stream.pieces())
    return stream.result()


def streamable(robot, options) -> bool:
    """Whether the run goes through the chunked RODAS4 loop (the paper's loop, no plant, no
    sampled controller, no thrust)."""
    return (robot.plant is None and robot.controller.servo is None
            and options.get("controller") is None and options.get("thrust") is None)


def _chunk_rows(value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError(f"chunk_rows = {value!r}: allowed a whole number of output rows >= 1 "
                         f"(default {STREAM_ROWS})")
    return int(value)


class _Stream:
    """One run integrated chunk by chunk (:meth:`pieces`), its summary gathered on the way."""

    def __init__(self, robot, reference, rows: int, options: Mapping[str, Any]):
        """options: every keyword of simulate(), its defaults filled in."""
        from .simulation import COLUMNS, STATE_BOUND, prepared_run, start_arrays, supply_voltages

        self.robot, self.reference, self.rows = robot, reference, rows
        self.rotor_coupling = options["rotor_coupling"]
        self.raise_on_failure = options["raise_on_failure"]
        settings = {k: options[k] for k in (
            "t_end", "dt_out", "max_steps", "rtol", "atol", "h_max", "external_force", "kp",
            "kd", "ki", "gravity_feedforward", "force_feedforward")}
        self.run, self.P = prepared_run(robot, reference, thrust=None,
                                        rotor_coupling=self.rotor_coupling, **settings)
        x0, self.breaks, self.coefs = start_arrays(reference)
        self.columns, self.state_bound = COLUMNS, STATE_BOUND
        self.work = np.empty((kernel.WORK_ROWS, kernel.NX))
        t = self.run.t
        kernel.rodas_start(x0, t[0], t[-1] - t[0], self.P, self.breaks, self.coefs,
                           self.run.h_max, self.work)
        self.x0 = self.work[kernel.ROW_X].copy()
        self.acc = metrics.new_accumulator()
        self.vs = np.array(supply_voltages(self.P), dtype=float)
        self.arrays = {"q_min": np.full(4, np.inf), "q_max": np.full(4, -np.inf),
                       "path_deviation": 0.0}
        self.chunks: list[tuple[int, int, np.ndarray, np.ndarray]] = []  # rows, state, box
        self.kept = 0  # rows written
        self.status, self.stop, self.wall = kernel.OK, (0.0, None, 0, 0), 0.0
        self.y_last = self.qr_last = self.z_last = None

    def _integrate(self, start: int, work: np.ndarray) -> tuple[np.ndarray, tuple]:
        """The states of the chunk from row ``start``, integrated on from ``work``; and
        (status, t_stop, x_stop, n_accepted, n_rejected) as kernel.rodas_steps returns."""
        run = self.run
        t = run.t[start:start + self.rows]
        Y = np.empty((len(t), kernel.NX))
        if start == 0:
            Y[0] = self.x0
        stop = kernel.rodas_steps(work, t, 1 if start == 0 else 0, run.t[-1], self.P,
                                  self.breaks, self.coefs, run.rtol, run.atol, run.h_max,
                                  run.max_steps, self.state_bound, Y)
        return Y, stop

    def pieces(self):
        """The CSV file's bytes: the header, then each chunk's rows (frames.csv_pieces)."""
        from .frames import csv_pieces
        from .simulation import _ideal_polyline

        yield (",".join(self.columns) + "\n").encode("ascii")
        path = _ideal_polyline(self.robot, self.reference)
        for start in range(0, len(self.run.t), self.rows):
            state = self.work.copy()
            began = time.perf_counter()
            Y, (status, *self.stop) = self._integrate(start, self.work)
            self.wall += time.perf_counter() - began
            self.status = int(status)
            if self.status != kernel.OK:
                Y = Y[np.all(np.isfinite(Y), axis=1)]  # the rows before the failure
                self._fail()
            cols = RunColumns(self.columns, self.robot, self.reference,
                              self.run.t[start:start + len(Y)], Y, self.P)
            self._gather(cols, path)
            self._record(start, start + len(Y), state)
            body = csv_pieces(self.columns, cols)
            next(body)  # its header: written once, above
            yield from body
            if self.status != kernel.OK:
                return

    def _record(self, start: int, stop: int, state: np.ndarray) -> None:
        """Keep rows start..stop's start state and tool box for :meth:`_settling_time`, at
        most MAX_RECORDS of them: past that, neighbours merge (the earlier state, the union
        of the boxes)."""
        self.chunks.append((start, stop, state, self.acc[X_MIN:Y_MAX + 1].copy()))
        if len(self.chunks) > MAX_RECORDS:
            pairs = zip(self.chunks[0::2], self.chunks[1::2])
            merged = [(a[0], b[1], a[2], _box_union(a[3], b[3])) for a, b in pairs]
            self.chunks = merged + self.chunks[len(merged) * 2:]

    def _fail(self) -> None:
        if self.raise_on_failure:
            raise SimulationError(self._message())

    def _message(self) -> str:
        from .simulation import failure_message

        if self.status == kernel.OK:
            return "ok"
        t_stop, x_stop = self.stop[:2]
        return failure_message(self.status, t_stop, x_stop, self.run.max_steps)

    def _gather(self, cols: RunColumns, path) -> None:
        """Feed a chunk's rows to the summary: the sums and extremes of metrics.accumulate,
        the path deviation, the joints' extremes, the last row's values."""
        n = len(cols.t)
        if n == 0:
            return
        a = cols.summary_arrays(path)
        _accumulate(cols.t, cols.states, a["qr"], a["V"], self.robot.geometry.L1,
                    self.robot.geometry.L2, self.vs, self.acc)
        got = self.arrays
        got["path_deviation"] = _max_keeping_nan(got["path_deviation"], a["path_deviation"])
        np.minimum(got["q_min"], a["q_min"], out=got["q_min"])
        np.maximum(got["q_max"], a["q_max"], out=got["q_max"])
        self.y_last, self.qr_last, self.z_last = cols.states[-1].copy(), a["qr_last"], a["z_last"]
        self.kept += n

    def result(self) -> StreamedRun:
        """The summary of the rows written (:func:`simulate`'s keys and numbers)."""
        from .simulation import _plain, run_keys, summary_numbers

        per_motor = np.full((1, len(metrics.PER_MOTOR), 3), np.nan)
        per_run = np.full((1, len(metrics.PER_RUN)), np.nan)
        _finish(self.acc, self.qr_last, self.y_last, per_motor[0], per_run[0])
        per_run[0, metrics.PER_RUN.index("settling_time_s")] = self._settling_time()
        a = dict(self.arrays, qr_last=self.qr_last, z_last=self.z_last)
        message = self._message()
        t = self.run.t[:self.kept]
        summary = {**summary_numbers(self.robot, metrics._named(per_motor, per_run), a),
                   **run_keys(self.wall, *self.stop[2:], message, self.rotor_coupling,
                              self.reference, t)}
        return StreamedRun(_plain(summary), message == "ok", message, self.kept,
                           float(t[-1]), streamed=True)

    def _settling_time(self) -> float:
        """metrics' settling time: the time after the last row farther than the tolerance from
        the final tool point (searched from the last chunk back, skipping a chunk whose tool
        points' box lies surely within it)."""
        from .simulation import SETTLE_TOL_MM

        L1, L2 = self.robot.geometry.L1, self.robot.geometry.L2
        xf, yf = _tool_xy(self.y_last[0], self.y_last[1], L1, L2)
        if not math.isfinite(xf + yf):
            return math.nan
        tol, t, n = SETTLE_TOL_MM * 1e-3, self.run.t, self.kept
        for start, stop, state, box in reversed(self.chunks):
            if _surely_near(box, xf, yf, tol):
                continue
            work, last = state.copy(), -1
            for first in range(start, stop, self.rows):  # again: the same bits
                Y, _ = self._integrate(first, work)
                k = _last_far(Y[:n - first], L1, L2, xf, yf, tol)
                last = first + k if k >= 0 else last
            if last >= 0:
                return float(t[min(last + 1, n - 1)])
        return float(t[0])


def _box_union(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The box (x min, x max, y min, y max) holding both boxes."""
    return np.array([min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])])


def _surely_near(box, xf, yf, tol) -> bool:
    """Whether every point in the box (x min, x max, y min, y max) lies within tol of (xf,
    yf), with a margin for rounding (a chunk near the limit is searched point by point)."""
    dx = max(abs(box[0] - xf), abs(box[1] - xf))
    dy = max(abs(box[2] - yf), abs(box[3] - yf))
    return bool(math.hypot(dx, dy) <= tol * (1.0 - 1e-6))


@jit
def _accumulate(t, Y, qr, V, L1, L2, vs, acc):
    """metrics.accumulate of a chunk (its own tool box), the final point not known yet."""
    metrics.reset_box(acc)
    metrics.accumulate(t, Y, qr, V, L1, L2, vs, np.nan, np.nan, 0.0, acc)


@jit
def _finish(acc, qr_last, y_last, per_motor, per_run):
    metrics.finish(acc, qr_last, y_last, per_motor, per_run)


@jit
def _tool_xy(q1, q2, L1, L2):
    return metrics.tool_xy(q1, q2, L1, L2)


@jit
def _last_far(Y, L1, L2, xf, yf, tol):
    """The last row of Y whose tool point lies farther than tol from (xf, yf), or -1."""
    for k in range(Y.shape[0] - 1, -1, -1):
        x, y = metrics.tool_xy(Y[k, 0], Y[k, 1], L1, L2)
        if math.hypot(x - xf, y - yf) > tol:
            return k
    return -1
