"""Closed-loop simulation (Fig. 9) and the kinematic run, returning frozen Results.

``simulate(robot, reference)`` integrates the loop of kernel.py (PD -> clamp -> motor ->
transmission -> dynamics) and reads the time series off the dense output;
``kinematic_run(robot, reference)`` is the paper's solid-model animation: the joints follow the
reference exactly, and the drives' demand comes from the inverse drive model.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field
from functools import partial
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from . import checks, kernel, thrust_kernel
from .run_columns import (KinematicColumns, LazySummary, RunColumns, column_extremes,
                          reference_samples, whole_columns)
from ..common.errors import SimulationError
from ..model.drives import evenly_spaced
from ..motion.trajectory import Reference

#: Columns of every Result's time series, in this order (timeseries.csv header).
COLUMNS = (
    ["t"] + [f"q{j}" for j in range(1, 5)] + [f"qd{j}" for j in range(1, 5)]
    + [f"q{j}_ref" for j in range(1, 5)] + [f"i{j}" for j in range(1, 4)]
    + [f"v{j}" for j in range(1, 4)] + [f"tau{j}" for j in range(1, 4)]
    + ["x", "y", "z", "phi"]
)

#: Unit of each column of :data:`COLUMNS` (q3 is the quill stroke, tau3 its drive force).
UNITS = {
    "t": "s", **{f"q{j}": u for j, u in zip(range(1, 5), ("rad", "rad", "m", "rad"))},
    **{f"qd{j}": u for j, u in zip(range(1, 5), ("rad/s", "rad/s", "m/s", "rad/s"))},
    **{f"q{j}_ref": u for j, u in zip(range(1, 5), ("rad", "rad", "m", "rad"))},
    **{f"i{j}": "A" for j in range(1, 4)}, **{f"v{j}": "V" for j in range(1, 4)},
    "tau1": "N m", "tau2": "N m", "tau3": "N", "x": "m", "y": "m", "z": "m", "phi": "rad",
}

#: Columns a plant run adds (sim/plant_run.py): drive 4, motor-side angles and speeds, the
#: current-limit flags, and their units
PLANT_UNITS = {"i4": "A", "v4": "V", "tau4": "N m",
               **{f"p{j}": u for j, u in zip(range(1, 5), ("rad", "rad", "m", "rad"))},
               **{f"w{j}": "rad/s" for j in range(1, 5)},
               **{f"limited{j}": "" for j in range(1, 5)}}

#: Summary numbers a Result's repr shows (those its summary holds).
MAIN_METRICS = ("max_path_deviation_mm", "max_tool_error_mm", "final_tool_error_mm",
                "max_tracking_error_theta1_rad", "max_tracking_error_theta2_rad",
                "max_tracking_error_d3_m", "settling_time_s", "peak_current_a",
                "saturated_time_s", "supply_energy_j")

#: Default tolerances of the compiled integrator.  At these every paper case, quintic and step,
#: stays within 1e-7 rad / 3e-10 m of a DOP853 rtol = atol = 1e-12 reference (the targets are
#: 1e-6 rad / 1e-8 m: tests/test_simulation.py), and so do random robots around the paper's
#: (tests/test_accuracy_random_robots.py, with the clamps' corners located by the kernel).  At
#: rtol 1e-7 a quill step of a random robot missed 1e-8 m by 10 % and the asymmetric robot's
#: quill steps reached 2e-9 m; 1e-8 halves those errors for 2-4 % more steps.
DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = np.array([1e-8, 1e-8, 1e-10, 1e-6, 1e-6, 1e-8, 1e-5, 1e-5, 1e-5,
                         1e-7, 1e-7, 1e-9])
SETTLE_TOL_MM = 0.1  # settling: the tool stays within this distance of its final position
STATE_BOUND = 1e6  # |state| beyond this is divergence (rad, m, rad/s, A: nothing physical)


@dataclass(frozen=True)
class Result:
    """A simulation's time series and summary.  Read-only.

    ``columns[name]`` is a read-only (N,) array for each name in :data:`COLUMNS`.
    """

    columns: Mapping[str, np.ndarray]
    summary: Mapping[str, Any]
    success: bool = True
    message: str = ""
    kind: str = "closed-loop"  # or "kinematic"
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def t(self) -> np.ndarray:
        return self.columns["t"]

    def array(self, names) -> np.ndarray:
        """Columns stacked as (N, len(names))."""
        return np.stack([self.columns[n] for n in names], axis=-1)

    def to_csv_text(self) -> str:
        """The columns as CSV, 12 significant digits (as ``np.savetxt(fmt="%.12g")``)."""
        from .frames import csv_text

        return csv_text(list(self.columns), self.columns)  # a plant run adds columns

    def csv_pieces(self):
        """:meth:`to_csv_text` as ASCII bytes, a block of rows at a time (the derived columns
        computed per block): ``fileio.write_text(path, result.csv_pieces())`` streams it."""
        from .frames import csv_pieces

        return csv_pieces(list(self.columns), self.columns)

    def write_csv(self, path) -> None:
        """Write :meth:`to_csv_text` to a file atomically, a block of rows at a time."""
        from ..common.fileio import write_text

        write_text(path, self.csv_pieces())

    def to_parquet(self, path) -> None:
        """Write a Parquet file atomically: one float64 column per signal (exact), the units
        and the summary as JSON in its metadata (needs pyarrow: ``pip install pyarrow``)."""
        from .frames import write_parquet

        write_parquet(path, whole_columns(self.columns), self._units(), self.summary)

    def to_pandas(self):
        """A pandas DataFrame indexed by time ``t``, one column per signal; the units in
        ``df.attrs["units"]``, the summary in ``df.attrs["summary"]`` (needs pandas)."""
        from .frames import data_frame, time_index

        signals = {n: self.columns[n] for n in list(self.columns)[1:]}
        return data_frame(signals, index=time_index(self.t), units=self._units(),
                          summary=self.summary)

    def _units(self) -> dict[str, str]:
        return {n: UNITS[n] if n in UNITS else PLANT_UNITS[n] for n in self.columns}

    def to_xarray(self):
        """An xarray Dataset on coordinate ``t``: one variable per signal with its ``units``
        attribute, the summary as dataset attributes (needs xarray)."""
        from .frames import time_dataset

        signals = {n: self.columns[n] for n in list(self.columns)[1:]}
        return time_dataset(self.t, signals, self._units(), self.summary)

    def to_mat(self, path) -> None:
        """Write a MATLAB file atomically: one variable per column, ``columns`` and ``units``
        cell arrays, the summary as a struct."""
        from .frames import write_mat

        write_mat(path, whole_columns(self.columns), self._units(), self.summary)

    def _headline(self) -> str:
        t = self.t
        span = float(t[-1] - t[0]) if len(t) else 0.0
        return (f"Result({self.kind}, success={self.success}, {span:.4g} s, {len(t)} samples"
                + ("" if self.success else f": {self.message}") + ")")

    def __repr__(self) -> str:
        from .frames import metric_rows, repr_text

        return repr_text(self._headline(), metric_rows(self.summary, MAIN_METRICS))

    def _repr_html_(self) -> str:
        from .frames import metric_rows, repr_html

        return repr_html(self._headline(), metric_rows(self.summary, MAIN_METRICS))


def _frozen(cols) -> Mapping[str, np.ndarray]:
    if isinstance(cols, RunColumns):  # read-only already, in the documented order
        return cols
    # the documented order; a plant run's extra columns after them
    cols = {name: cols[name] for name in COLUMNS + [n for n in cols if n not in COLUMNS]}
    for a in cols.values():
        a.setflags(write=False)
    return MappingProxyType(cols)


_time_grid = checks.time_grid  # the name the jobs and views import


def _tool_columns(robot, q: np.ndarray) -> dict[str, np.ndarray]:
    from ..model.kinematics import tool_pose

    p = tool_pose(robot, q)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "phi": p[:, 3]}


def simulate(robot, reference: Reference, *, t_end: float | None = None, dt_out: float = 1e-3,
             rotor_coupling: bool = True, external_force=None, thrust=None, kp=None, kd=None,
             ki=None, gravity_feedforward=None, force_feedforward=None,
             rtol: float | None = None, atol=None, h_max: float | None = None,
             max_steps: int = 5_000_000, raise_on_failure: bool = False, controller=None,
             controller_params=None, controller_memory: int = 0) -> Result:
    """Simulate the closed loop of Fig. 9 for a joint reference.

    Parameters
    ----------
    robot : Robot with [links], [drives] and [controller]
    reference : trajectory.Reference (quintic, step, samples, ...)
    t_end : float, s (default: the reference's t_final)
    dt_out : float, s, spacing of the output samples (the integrator picks its own steps)
    rotor_coupling : keep the off-diagonal rotor terms of M (docs/model.md)
    external_force : (3,) constant generalized force on (theta1, theta2, d3), N m / N
    thrust : (d3_surface, F0, C), drilling thrust -(F0 + C max(d3', 0)) N on the quill while
        d3 > d3_surface
    kp, kd, ki : (3,) gains overriding the robot file's
    gravity_feedforward, force_feedforward : override the robot file's controller flags
    rtol, atol : integrator tolerances (atol per state, (12,), or a scalar), each > 0;
        rtol None is DEFAULT_RTOL (a plant run's: plant_run.PLANT_RTOL)
    h_max : largest integrator step, s (default t_end / 20, at most 20 dt_out)
    max_steps : integrator steps (accepted and rejected) before the run gives up.  A run whose
        step count, at least t_end / h_max, exceeds it is refused at once.
    controller : a user's control law, run sampled (docs/control.md): a Python callable
        ``f(t, q, qd, i, (r, rd, rdd)) -> 3 voltages`` or a numba ``@njit`` law of the
        signature of ``sim.servo.LAW_DOC`` (which keeps the loop compiled), with its
        parameters ``controller_params`` (float array) and ``controller_memory`` floats of
        memory; on a robot with plant options the arrays hold four drive slots and a
        Python law returns 4 voltages (sim/plant_user_law.py).  A robot file's sampled
        controller (``sample_rate``, cascade, computed-torque) runs sampled without it.

    Returns
    -------
    Result with the columns of :data:`COLUMNS` and the summary of :func:`summarize`.  A run that
    diverges returns ``success=False`` with the time and state in ``message`` (or raises
    SimulationError with ``raise_on_failure=True``).  Bad arguments (NaN gains or forces,
    tolerances <= 0, a reference with NaN) raise InputError naming the argument.
    """
    robot.require_controller()
    if robot.plant is not None:  # a real plant (model/plant.py): its own loop
        from .plant_run import run_plant

        pr = run_plant(robot, reference, STATE_BOUND, t_end=t_end, dt_out=dt_out,
                       rotor_coupling=rotor_coupling, external_force=external_force,
                       thrust=thrust, kp=kp, kd=kd, ki=ki, gravity_feedforward=gravity_feedforward,
                       force_feedforward=force_feedforward, rtol=rtol, atol=atol, h_max=h_max,
                       max_steps=max_steps, controller=controller,
                       controller_params=controller_params, controller_memory=controller_memory)
        return _plant_result(robot, reference, pr, rotor_coupling, raise_on_failure)
    run, P = prepared_run(robot, reference, t_end=t_end, dt_out=dt_out, rtol=rtol, atol=atol,
                          h_max=h_max, max_steps=max_steps, rotor_coupling=rotor_coupling,
                          external_force=external_force, thrust=thrust, kp=kp, kd=kd, ki=ki,
                          gravity_feedforward=gravity_feedforward,
                          force_feedforward=force_feedforward)
    t = run.t
    x0, breaks, coefs = start_arrays(reference)
    sampled = controller is not None or robot.controller.servo is not None
    start = time.perf_counter()
    if sampled:  # docs/control.md: the controller at sample instants, the plant between them
        from . import servo_run

        Y, V, status, t_stop, x_stop, n_acc, n_rej, _ = servo_run.run(
            robot, reference, run, P, rotor_coupling=rotor_coupling, controller=controller,
            controller_params=controller_params, controller_memory=controller_memory,
            state_bound=STATE_BOUND)
    else:
        Y, status, t_stop, x_stop, n_acc, n_rej = thrust_kernel.integrator(P)(
            x0, t, P, breaks, coefs, run.rtol, run.atol, run.h_max, run.max_steps, STATE_BOUND)
    wall = time.perf_counter() - start
    success = status == kernel.OK
    message = "ok"
    if not success:
        message = failure_message(int(status), t_stop, x_stop, run.max_steps)
        if raise_on_failure:
            raise SimulationError(message)
        keep = np.all(np.isfinite(Y), axis=1)
        t, Y = t[keep], Y[keep]
        V = V[keep] if sampled else None
    if sampled:
        cols = servo_run.sampled_columns(reference, t, Y, V, P)
        cols.update(_tool_columns(robot, np.column_stack([cols[f"q{j}"] for j in range(1, 5)])))
    else:
        cols = RunColumns(COLUMNS, robot, reference, t, Y, P)  # derived columns when asked
    extra = run_keys(wall, n_acc, n_rej, message, rotor_coupling, reference, t)
    if sampled:
        extra.update(servo_run.summary_keys(robot, controller))
    # the metrics when the summary is first read: a caller of the time series alone skips them
    summary = LazySummary(lambda: _plain({**summarize(robot, reference, cols, P), **extra}))
    return Result(columns=_frozen(cols), summary=summary, success=success, message=message,
                  kind="closed-loop")


def prepared_run(robot, reference, *, t_end, dt_out, rtol, atol, h_max, max_steps,
                 rotor_coupling, external_force, thrust, kp, kd, ki, gravity_feedforward,
                 force_feedforward):
    """The checked settings (checks.Settings) and the parameter vector P of a run of the
    paper's loop (:func:`simulate`'s arguments)."""
    rtol = DEFAULT_RTOL if rtol is None else rtol
    run = checks.settings(reference, t_end=t_end, dt_out=dt_out, rtol=rtol, atol=atol,
                          default_atol=DEFAULT_ATOL, h_max=h_max, max_steps=max_steps)
    checks.finite_inputs(kp=kp, kd=kd, ki=ki, external_force=external_force, thrust=thrust)
    P = kernel.pack(robot, rotor_coupling=rotor_coupling, kp=kp, kd=kd, ki=ki,
                    external_force=external_force, thrust=thrust,
                    gravity_feedforward=gravity_feedforward, force_feedforward=force_feedforward)
    checks.check_step_budget(run)
    return run, P


def start_arrays(reference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x0, breaks, coefs) of a run: the state at rest on the reference's start, and the
    reference's pieces as the kernel reads them."""
    x0 = np.zeros(kernel.NX)
    x0[:3] = reference.q_start[:3]
    return (x0, np.ascontiguousarray(reference.breaks, dtype=float),
            np.ascontiguousarray(reference.coefs, dtype=float))


def run_keys(wall, n_acc, n_rej, message, rotor_coupling, reference, t) -> dict[str, Any]:
    """The summary's keys about the run itself (t: the output times kept)."""
    return dict(wall_time_s=wall, n_steps=int(n_acc), n_rejected=int(n_rej),
                success=message == "ok", message=message, rotor_coupling=rotor_coupling,
                reference=reference.kind, t_end_s=float(t[-1]))


def _plant_result(robot, reference, pr, rotor_coupling, raise_on_failure) -> Result:
    """The Result of a plant run (sim/plant_run.py): the paper loop's summary plus the plant's."""
    success = pr.status == kernel.OK
    message = "ok" if success else failure_message(pr.status, pr.t_stop, pr.x_stop,
                                                   pr.max_steps)
    if not success and raise_on_failure:
        raise SimulationError(message)
    extra = {**run_keys(pr.wall, pr.n_acc, pr.n_rej, message, rotor_coupling, reference,
                        pr.cols["t"]), "plant": True}

    def whole() -> dict:  # when the summary is first read, as the paper loop's
        from .plant_run import plant_summary

        s = summarize(robot, reference, pr.cols, pr.P, vs=[d.Vs for d in robot.drives])
        s.update(plant_summary(robot, reference, pr.cols))
        s.update(pr.summary)
        s.update(extra)
        return _plain(s)

    return Result(columns=_frozen(pr.cols), summary=LazySummary(whole), success=success,
                  message=message, kind="closed-loop")


def failure_message(status: int, t_stop: float, x_stop, max_steps: int) -> str:
    """What stopped the integrator, when, and the state it stopped in."""
    why = {kernel.DIVERGED: "diverged", kernel.STEP_TOO_SMALL: "step size underflow",
           kernel.TOO_MANY_STEPS: f"more than {max_steps} steps"}[status]
    state = ", ".join(f"{v:.6g}" for v in x_stop)
    return (f"simulation {why} at t = {t_stop:.6g} s; state [q1 q2 q3 qd1 qd2 qd3 i1 i2 i3 "
            f"z1 z2 z3] = [{state}]")


def _closed_loop_columns(robot, reference, t, Y, P) -> dict[str, np.ndarray]:
    """Time series from the state samples, each column its own array: voltages and drive
    forces recomputed exactly as the right-hand side does (:class:`RunColumns`, all at once)."""
    lazy = RunColumns(COLUMNS, robot, reference, t, Y, P)
    return {name: np.array(lazy[name]) for name in COLUMNS}


_reference_samples = reference_samples  # the name the tests import


def _ideal_path(reference) -> np.ndarray:
    """Reference.ideal_path(), its samples of a moving reference from the compiled pass."""
    if reference.kind == "step":
        return reference.ideal_path()
    return reference_samples(reference, np.linspace(reference.breaks[0],
                                                     reference.breaks[-1], 2001))[0]


def _plain(value):
    """numpy scalars and arrays as plain Python numbers and lists (JSON-ready)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def summarize(robot, reference, cols: Mapping[str, np.ndarray], P, vs=None) -> dict[str, Any]:
    """Summary numbers of a closed-loop run; keys carry their unit (``vs``: the three supply
    voltages, read from P of kernel.pack when None)."""
    from .metrics import run_metrics

    t = cols["t"]
    Y, a = _summary_arrays(cols, _ideal_polyline(robot, reference))
    qr, V = a["qr"], a["V"][None]
    vs = np.array([supply_voltages(P) if vs is None else vs], dtype=float)
    geom = np.array([[robot.geometry.L1, robot.geometry.L2]])
    m = run_metrics(t, Y, qr, V, geom, vs, SETTLE_TOL_MM * 1e-3)
    return summary_numbers(robot, m, a)


def supply_voltages(P) -> list[float]:
    """The three drives' supply voltages Vs in P of kernel.pack."""
    return [P[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_VS] for j in range(3)]


def summary_numbers(robot, m, a) -> dict[str, Any]:
    """The summary's metrics from metrics.run_metrics' m (a batch of one) and the whole run's
    arrays a (:meth:`RunColumns.summary_arrays`: the path deviation, the joints' extremes,
    the last height and reference)."""
    from ..model.kinematics import tool_pose

    s: dict[str, Any] = {}
    for j, (n, u) in enumerate(zip(("theta1", "theta2", "d3"), ("rad", "rad", "m"))):
        s[f"final_error_{n}_{u}"] = float(m["final_error"][0, j])
        s[f"max_tracking_error_{n}_{u}"] = float(m["max_tracking_error"][0, j])
    s["max_path_deviation_mm"] = a["path_deviation"] * 1e3
    for key in ("max_tool_error_mm", "final_tool_error_mm", "supply_energy_j", "settling_time_s"):
        s[key] = float(m[key][0])
    s["final_depth_error_mm"] = float(a["z_last"] - tool_pose(robot, a["qr_last"])[2]) * 1e3
    for key in ("peak_current_a", "rms_current_a", "peak_voltage_v", "saturated_time_s"):
        s[key] = [float(x) for x in m[key][0]]
    s["left_joint_limits"] = _left_limits(robot, a["q_min"], a["q_max"])
    return s


def _left_limits(robot, q_min, q_max) -> bool:
    """not all(within_limits(robot, q)), from each joint's extremes over the run (a NaN
    counts as out; an empty run, +-inf, stays in)."""
    from ..model.ik_types import LIMIT_TOL

    lo, hi = np.asarray(robot.limits.lower), np.asarray(robot.limits.upper)
    return not bool(np.all(q_min >= lo - LIMIT_TOL) and np.all(q_max <= hi + LIMIT_TOL))


#: (id(reference), L1, L2) -> (weak reference to the Reference, its ideal x-y path prepared
#: by metrics.polyline): the same for every run of a reference and robot geometry
_POLYLINES: dict = {}


def _ideal_polyline(robot, reference):
    """The reference's ideal tool path, x-y, prepared for the path deviation; kept for the
    next run of the same reference and geometry (a sweep's, a loop's)."""
    from ..model.kinematics import tool_pose
    from .metrics import polyline

    key = (id(reference), robot.geometry.L1, robot.geometry.L2)
    hit = _POLYLINES.get(key)
    if hit is not None and hit[0]() is reference:
        return hit[1]
    prepared = polyline(tool_pose(robot, _ideal_path(reference))[:, :2])
    if len(_POLYLINES) >= 16:  # a few references at a time: forget the oldest
        del _POLYLINES[next(iter(_POLYLINES))]
    _POLYLINES[key] = (weakref.ref(reference), prepared)
    return prepared


def _summary_arrays(cols, path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """States (1, N, >= 9) and what the summary reads of the whole run (:meth:`RunColumns.
    summary_arrays`, ``path`` the prepared ideal path), without copies of a RunColumns'
    states."""
    from .metrics import max_path_deviation

    if isinstance(cols, RunColumns):
        return cols.states[None], cols.summary_arrays(path)
    stack = lambda names: np.column_stack([cols[n] for n in names])  # noqa: E731
    Y = stack(("q1", "q2", "q3", "qd1", "qd2", "qd3", "i1", "i2", "i3"))[None]
    q_min, q_max = column_extremes(stack([f"q{j}" for j in range(1, 5)]))
    qr = stack([f"q{j}_ref" for j in range(1, 5)])
    return Y, {"qr": qr, "qr_last": qr[-1] if len(qr) else np.full(4, np.nan),
               "V": stack(("v1", "v2", "v3")), "q_min": q_min, "q_max": q_max,
               "path_deviation": max_path_deviation(None, stack(("x", "y")), prepared=path),
               "z_last": cols["z"][-1] if len(cols["z"]) else np.nan}


def kinematic_run(robot, reference: Reference, *, t_end: float | None = None,
                  dt_out: float = 1e-3) -> Result:
    """The joints follow the reference exactly (the paper's solid-model animation).

    Currents, voltages and torques are what the drives would need (inverse drive model,
    unclamped: a voltage above Vs shows the reference is infeasible for the drives).  A real
    plant (plant options that change the dynamics) gets its 4-axis demand (sim/kinematic4.py):
    i, v, tau of drive 4 too when it has one, the motor speeds w1.. and, in the summary,
    ``motor_turns_rad``: each motor's angle change (with a spline, the screw motor turns with
    theta4; ``kinematic4.motor_angles(robot, q)`` gives the angles along the run).
    """
    t_end = reference.t_final if t_end is None else float(t_end)
    t = _time_grid(t_end, dt_out)
    summary = {"reference": reference.kind}
    if robot.plant is not None and robot.plant.changes_dynamics and len(t) >= 3:
        from . import kinematic4

        q, qd, qdd = reference.evaluate(t)
        cols = _joint_columns(t, q, qd)
        cols.update(kinematic4.plant_demand(robot, t, q, qd, qdd))
        cols.update(_tool_columns(robot, q))
        summary["motor_turns_rad"] = kinematic4.motor_turns(robot, q[0], q[-1])
        columns = _frozen(cols)
    else:  # computed when first read, or a block of rows at a time for writing
        even = evenly_spaced(t)  # di/dt's formula for the whole run, which its blocks share
        columns = KinematicColumns(COLUMNS, partial(_kinematic_columns, robot, reference,
                                                    uniform_spacing=even), t)
    return Result(columns=columns, summary=MappingProxyType(summary), kind="kinematic")


def _joint_columns(t, q, qd) -> dict[str, np.ndarray]:
    """t and the joints of a kinematic run: q, qd and the reference (= q), each its own array."""
    cols: dict[str, np.ndarray] = {"t": t.copy()}
    for j in range(4):
        cols[f"q{j + 1}"] = q[:, j].copy()
        cols[f"qd{j + 1}"] = qd[:, j].copy()
        cols[f"q{j + 1}_ref"] = q[:, j].copy()
    return cols


def _kinematic_columns(robot, reference, t, *, uniform_spacing=None) -> dict[str, np.ndarray]:
    """The columns of a kinematic run without a plant at the times t: the joints on the
    reference, the drives' demand (NaN for a robot without dynamics or under 3 samples)."""
    q, qd, qdd = reference.evaluate(t)
    cols = _joint_columns(t, q, qd)
    if robot.links is not None and robot.drives is not None and len(t) >= 3:
        from ..model.drives import drive_demand

        dem = drive_demand(robot, t, q, qd, qdd, uniform_spacing=uniform_spacing)
        for j in range(3):
            cols[f"i{j + 1}"] = dem.current[:, j].copy()
            cols[f"v{j + 1}"] = dem.voltage[:, j].copy()
            cols[f"tau{j + 1}"] = dem.tau[:, j].copy()
    else:
        for j in range(3):
            for n in ("i", "v", "tau"):
                cols[f"{n}{j + 1}"] = np.full(len(t), np.nan)
    cols.update(_tool_columns(robot, q))
    return cols
