"""Many variants of one closed-loop run at once: ``simulate_batch``.

The variants differ in robot-file values (gains, gear ratios, masses, ... by dotted key).  Each
is packed into its own parameter vector and integrated by the same compiled code as
:func:`scarasim.sim.simulation.simulate`, in parallel over the cores, so a variant's result equals
its one-by-one run.  The summary metrics are computed for the whole batch at once.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from . import checks, kernel
from .metrics import PER_MOTOR, PER_RUN
from ..common.errors import InputError
from .simulation import (DEFAULT_ATOL, DEFAULT_RTOL, STATE_BOUND, Result, _closed_loop_columns,
                         _frozen, summarize)
from ..motion.trajectory import Reference


@dataclass(frozen=True)
class BatchResult:
    """States and metrics of B variants.  ``metrics[name]`` is (B,) or (B, 3) (per motor)."""

    t: np.ndarray  # (N,)
    overrides: tuple[Mapping[str, float], ...]  # (B,) the dotted-key values of each variant
    states: np.ndarray | None  # (B, N, 12) [q | qd | i | z], read-only; None: keep="metrics"
    voltages: np.ndarray | None  # (B, N, 3) clamped armature voltages
    forces: np.ndarray | None  # (B, N, 3) drive forces on the joints
    success: np.ndarray  # (B,) bool
    metrics: Mapping[str, np.ndarray]
    wall_time_s: float  # packing, integration and metrics
    integration_time_s: float
    robots: tuple[Any, ...]
    reference: Reference
    rotor_coupling: bool

    def __len__(self) -> int:
        return len(self.overrides)

    def result(self, b: int) -> Result:
        """Variant b as a full :class:`Result` (columns and summary, as ``simulate`` gives)."""
        if self.states is None:
            raise InputError("this batch kept only its metrics (keep='metrics'): run "
                             "simulate_batch with keep='all', or simulate() the variant")
        robot = self.robots[b]
        P = kernel.pack(robot, rotor_coupling=self.rotor_coupling)
        cols = _closed_loop_columns(robot, self.reference, self.t, self.states[b], P)
        summary = summarize(robot, self.reference, cols, P)
        summary.update(success=bool(self.success[b]), reference=self.reference.kind,
                       rotor_coupling=self.rotor_coupling, t_end_s=float(self.t[-1]))
        return Result(columns=_frozen(cols), summary=summary, success=bool(self.success[b]),
                      message="ok" if self.success[b] else "failed")

    def table(self) -> dict[str, np.ndarray]:
        """{column: (B,)}: the varied values by dotted key, ``success``, and each metric (a
        per-motor metric as ``name.1`` .. ``name.3``, as studies name them)."""
        keys = list(dict.fromkeys(k for o in self.overrides for k in o))
        cols = {k: np.array([o.get(k, np.nan) for o in self.overrides], dtype=float)
                for k in keys}
        cols["success"] = np.asarray(self.success, dtype=bool)
        for name, values in self.metrics.items():
            if np.ndim(values) == 1:
                cols[name] = np.asarray(values)
            else:
                cols.update({f"{name}.{j + 1}": values[:, j] for j in range(values.shape[1])})
        return cols

    def to_pandas(self):
        """A pandas DataFrame with one row per variant (index ``variant``) and the columns of
        :meth:`table` (needs pandas)."""
        from .frames import data_frame, optional_import

        pd = optional_import("pandas", "to_pandas()")
        return data_frame(self.table(), index=pd.RangeIndex(len(self), name="variant"))

    def _headline(self) -> str:
        keys = ", ".join(dict.fromkeys(k for o in self.overrides for k in o)) or "nothing"
        return (f"BatchResult({len(self)} variants, {int(np.sum(self.success))} ok, "
                f"{float(self.t[-1] - self.t[0]):.4g} s, {len(self.t)} samples; varied: {keys})")

    def _metric_rows(self) -> list[tuple[str, str]]:
        """Each metric over the variants that have it: min .. max (per motor: the largest
        magnitude of each motor)."""
        rows = []
        for name, v in self.metrics.items():
            if np.ndim(v) == 1:
                ok = v[np.isfinite(v)]
                rows.append((name, f"{ok.min():.4g} .. {ok.max():.4g}" if ok.size else "nan"))
            else:
                peaks = [_largest(v[:, j]) for j in range(v.shape[1])]
                rows.append((f"{name} (largest)", "[" + ", ".join(peaks) + "]"))
        return rows

    def __repr__(self) -> str:
        from .frames import repr_text

        return repr_text(self._headline(), self._metric_rows())

    def _repr_html_(self) -> str:
        from .frames import repr_html

        return repr_html(self._headline(), self._metric_rows())


def _largest(values: np.ndarray) -> str:
    ok = np.abs(values[np.isfinite(values)])
    return f"{ok.max():.4g}" if ok.size else "nan"


def _normalize(overrides) -> list[dict[str, float]]:
    """A list of {dotted key: value} dicts, from a list of dicts or a table {key: values}."""
    if isinstance(overrides, Mapping):
        cols = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in overrides.items()}
        sizes = {len(v) for v in cols.values()}
        if len(sizes) != 1:
            raise InputError(f"override columns must have equal lengths; got "
                             f"{ {k: len(v) for k, v in cols.items()} }")
        n = sizes.pop() if sizes else 0
        if n == 0:
            raise InputError(f"simulate_batch needs at least one variant; the override table "
                             f"{list(cols) or '{}'} holds no values")
        return [{k: float(v[b]) for k, v in cols.items()} for b in range(n)]
    rows = [dict(o) for o in overrides]
    if not rows:
        raise InputError("simulate_batch needs at least one variant")
    return rows


#: What simulate_batch keeps: "all" (states, voltages, forces and metrics) or "metrics".
KEEP = ("all", "metrics")

#: Variants integrated at once with keep="metrics": 256 x paper-3's 0.36 MB is 92 MB of output
#: in flight, whatever the number of variants.
METRICS_CHUNK = 256


def simulate_batch(robot, reference: Reference, overrides: Sequence[Mapping[str, float]] |
                   Mapping[str, Sequence[float]], *, t_end: float | None = None,
                   dt_out: float = 1e-3, rotor_coupling: bool = True, rtol: float = DEFAULT_RTOL,
                   atol=None, h_max: float | None = None,
                   max_steps: int = 5_000_000, keep: str = "all") -> BatchResult:
    """Simulate B variants of ``robot`` on one reference, in parallel.

    Parameters
    ----------
    overrides : list of {dotted key: value} (one per variant), or a table {dotted key: (B,)}
        e.g. ``{"controller.kp.1": [500, 600, 700], "drives.1.gear_ratio": [80, 90, 100]}``.
    keep : {"all", "metrics"}, keyword-only
        "metrics": integrate the variants :data:`METRICS_CHUNK` at a time and keep only their
        metrics and success, so memory does not grow with the number of variants: at most one
        chunk's output samples are held at a time (``states``,
        ``voltages`` and ``forces`` are None, ``robots`` is empty and :meth:`BatchResult.result`
        is not available); the metrics equal those of "all" bit for bit.

    Other Parameters
    ----------------
    t_end, dt_out, rtol, atol, ... : as :func:`scarasim.sim.simulation.simulate`.

    >>> from scarasim import load_robot

    >>> from scarasim.motion import scenarios
    >>> robot = load_robot("paper")
    >>> ref = scenarios.paper_reference(robot, "paper-3")
    >>> b = simulate_batch(robot, ref, {"controller.kp.1": [400.0, 800.0]})
    >>> b.metrics["max_tracking_error"].shape, bool(b.success.all())
    ((2, 3), True)
    """
    start = time.perf_counter()
    if keep not in KEEP:
        raise InputError(f"keep must be 'all' or 'metrics'; got {keep!r}")
    checks.paper_loop_only(robot, "simulate_batch")
    rows = _normalize(overrides)
    run = checks.settings(reference, t_end=t_end, dt_out=dt_out, rtol=rtol, atol=atol,
                          default_atol=DEFAULT_ATOL, h_max=h_max, max_steps=max_steps)
    qr = reference.evaluate(run.t)[0]
    if keep == "all":
        robots, Y, V, Q, status, metrics, integration = _run_part(robot, rows, reference, run,
                                                                  qr, rotor_coupling)
        for a in (Y, V, Q):
            a.setflags(write=False)
    else:
        robots, Y, V, Q = (), None, None, None
        status, metrics, integration = _metrics_in_chunks(robot, rows, reference, run, qr,
                                                          rotor_coupling)
    return BatchResult(t=run.t, overrides=tuple(rows), states=Y, voltages=V, forces=Q,
                       success=status == kernel.OK, metrics=metrics,
                       wall_time_s=time.perf_counter() - start, integration_time_s=integration,
                       robots=robots, reference=reference, rotor_coupling=rotor_coupling)


def _metrics_in_chunks(robot, rows, reference: Reference, run, qr, rotor_coupling: bool):
    """keep="metrics": :data:`METRICS_CHUNK` variants at a time, each chunk's outputs dropped
    before the next: (status, metrics, seconds of integration)."""
    statuses, parts, integration = [], [], 0.0
    for k in range(0, len(rows), METRICS_CHUNK):
        part = _run_part(robot, rows[k:k + METRICS_CHUNK], reference, run, qr, rotor_coupling)
        statuses.append(part[4])
        parts.append(part[5])
        integration += part[6]
        del part  # the chunk's states, voltages and forces go here
    metrics = {name: np.concatenate([m[name] for m in parts]) for name in parts[0]}
    return np.concatenate(statuses), metrics, integration


def _run_part(robot, rows, reference: Reference, run, qr, rotor_coupling: bool):
    """Integrate the variants ``rows`` together: (robots, Y, V, Q, status, metrics, seconds)."""
    robots = tuple(robot.with_values(o) if o else robot for o in rows)
    Y, V, Q, status, _, _, _, integration = _integrate(robots, reference, run, rotor_coupling)
    metrics = _batch_metrics(robots, run.t, Y, qr, V)
    return robots, Y, V, Q, status, metrics, integration


def _integrate(robots, reference: Reference, run, rotor_coupling: bool):
    """The compiled loop of every robot on one reference: (Y, V, Q, status, accepted steps,
    rejected steps, Ps, seconds)."""
    for r in robots:
        r.require_controller()
    Ps = np.stack([kernel.pack(r, rotor_coupling=rotor_coupling) for r in robots])
    checks.check_step_budget(run)
    X0 = np.zeros((len(robots), kernel.NX))
    X0[:, :3] = reference.q_start[:3]
    t_int = time.perf_counter()
    Y, status, _, n_acc, n_rej, V, Q = kernel.integrate_batch(
        X0, run.t, Ps, np.ascontiguousarray(reference.breaks, dtype=float),
        np.ascontiguousarray(reference.coefs, dtype=float), run.rtol, run.atol, run.h_max,
        run.max_steps, STATE_BOUND)
    return Y, V, Q, status, n_acc, n_rej, Ps, time.perf_counter() - t_int


def _batch_metrics(robots, t, Y, qr, V, vs=None) -> dict[str, np.ndarray]:
    from .metrics import run_metrics
    from .simulation import SETTLE_TOL_MM

    geom = np.array([[r.geometry.L1, r.geometry.L2] for r in robots])
    if vs is None:
        vs = np.array([[d.Vs for d in r.drives] for r in robots])
    return run_metrics(t, Y, qr, V, geom, vs, SETTLE_TOL_MM * 1e-3)


# --------------------------------------------------------------------------- for the sweep

#: simulate()'s summary keys read off the tool's path, computed only when asked for
TOOL_KEYS = ("max_path_deviation_mm", "final_depth_error_mm", "left_joint_limits")
_JOINTS = (("theta1", "rad"), ("theta2", "rad"), ("d3", "m"))
_PER_RUN = PER_RUN
_PER_MOTOR = PER_MOTOR[2:]  # (the two per-joint errors are keyed by joint name)


def simulate_summaries(robots: Sequence[Any], reference: Reference, *, tool_keys=TOOL_KEYS,
                       dt_out: float = 1e-3, rotor_coupling: bool = True
                       ) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """simulate()'s summary numbers for each of ``robots`` on one reference, integrated together
    by simulate_batch's compiled loop (the sweep's batched runs: jobs/sweep/batched.py).

    Each number equals that of ``simulate(robot, reference, dt_out=dt_out,
    rotor_coupling=rotor_coupling)`` bit for bit: the same integration, and the same functions
    on the same arrays as :func:`scarasim.sim.simulation.summarize`; ``tool_keys`` names the
    :data:`TOOL_KEYS` wanted (they cost a pass over each run's tool path).  ``wall_time_s`` is
    the integration's time shared out.  Returns (success (B,), summaries): a failed variant's
    summary is empty (``simulate`` words the failure).  The robots must pass
    :func:`scarasim.sim.checks.paper_loop_only`.
    """
    from .run_columns import reference_samples

    for r in robots:
        checks.paper_loop_only(r, "simulate_summaries")
    run = checks.settings(reference, t_end=None, dt_out=dt_out, rtol=DEFAULT_RTOL, atol=None,
                          default_atol=DEFAULT_ATOL, h_max=None,
                          max_steps=5_000_000)  # simulate()'s defaults
    qr = reference_samples(reference, run.t)[0]  # as summarize reads the reference
    tool = _ToolKeys(reference, qr, tool_keys)
    Y, V, _, status, n_acc, n_rej, Ps, seconds = _integrate(robots, reference, run,
                                                            rotor_coupling)
    vs = Ps[:, [kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_VS for j in range(3)]]
    m = _batch_metrics(robots, run.t, Y, qr, V, vs)
    common = dict(wall_time_s=seconds / len(robots), success=True,
                  rotor_coupling=rotor_coupling, t_end_s=float(run.t[-1]))
    ok = status == kernel.OK

    def summary(b: int) -> dict[str, Any]:
        if not ok[b]:
            return {}
        s = _metric_keys(m, b)
        s.update(tool.values(robots[b], Y[b]))
        s.update(common, n_steps=int(n_acc[b]), n_rejected=int(n_rej[b]))
        return s

    return ok, _map_threads(summary, range(len(robots)), tool.wanted)


def _map_threads(fn, items, parallel: bool) -> list:
    """[fn(x) for x in items], over numba's threads if ``parallel``: the path deviation's
    kernel releases the GIL, and it costs a quarter of a run's integration."""
    threads = _numba_threads() if parallel else 1
    if threads <= 1 or len(items) < 2:
        return [fn(x) for x in items]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=threads) as pool:
        return list(pool.map(fn, items))


def _metric_keys(m: Mapping[str, np.ndarray], b: int) -> dict[str, Any]:
    """Variant b's run_metrics as summarize names them."""
    s: dict[str, Any] = {}
    for j, (n, u) in enumerate(_JOINTS):
        s[f"final_error_{n}_{u}"] = float(m["final_error"][b, j])
        s[f"max_tracking_error_{n}_{u}"] = float(m["max_tracking_error"][b, j])
    s.update({key: float(m[key][b]) for key in _PER_RUN})
    s.update({key: [float(x) for x in m[key][b]] for key in _PER_MOTOR})
    return s


class _ToolKeys:
    """The :data:`TOOL_KEYS` asked for, as summarize computes them from a run's states; the
    ideal tool path once per arm geometry."""

    def __init__(self, reference: Reference, qr: np.ndarray, wanted):
        from .simulation import _ideal_path

        unknown = set(wanted) - set(TOOL_KEYS)
        if unknown:
            raise InputError(f"tool_keys {sorted(unknown)}: allowed {', '.join(TOOL_KEYS)}")
        self.wanted = set(wanted)
        self.qr = qr
        self.joint_path = _ideal_path(reference) if "max_path_deviation_mm" in wanted else None
        # filled from several threads: a path computed twice is the same path
        self.paths: dict[tuple[float, float], np.ndarray] = {}

    def values(self, robot, Yb: np.ndarray) -> dict[str, Any]:
        from ..model.kinematics import tool_pose, within_limits
        from .metrics import max_path_deviation, polyline

        if not self.wanted:
            return {}
        qr = self.qr
        q = np.column_stack([Yb[:, 0], Yb[:, 1], Yb[:, 2], qr[:, 3]])
        p = tool_pose(robot, q)
        s: dict[str, Any] = {}
        if self.joint_path is not None:
            g = robot.geometry
            if (g.L1, g.L2) not in self.paths:  # the path and its prepared polyline, per arm
                path = tool_pose(robot, self.joint_path)[:, :2]
                self.paths[g.L1, g.L2] = path, polyline(path)
            path, prepared = self.paths[g.L1, g.L2]
            xy = np.column_stack([p[:, 0], p[:, 1]])
            s["max_path_deviation_mm"] = max_path_deviation(path, xy, prepared=prepared) * 1e3
        if "final_depth_error_mm" in self.wanted:
            s["final_depth_error_mm"] = float(p[-1, 2] - tool_pose(robot, qr[-1])[2]) * 1e3
        if "left_joint_limits" in self.wanted:
            s["left_joint_limits"] = bool(not np.all(within_limits(robot, q)))
        return s


def _numba_threads() -> int:
    """The threads numba's parallel loops use here (1 in a sweep's worker process)."""
    try:
        import numba
    except ImportError:  # pragma: no cover - NUMBA_DISABLE_JIT runs
        return 1
    return numba.get_num_threads()
