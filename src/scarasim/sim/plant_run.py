"""Closed-loop simulation of a real plant (sim/plant_kernel.py) for ``simulate``: a robot
with plant options integrated, its extra columns and its summary section (ringing after the
move, time at the current limit, RMS current and peak speed against the motor's ratings).
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np

from . import checks, plant_cascade, plant_kernel as pk, plant_servo, plant_user_law, servo_run
from .run_columns import reference_samples
from ..common.errors import InputError

#: Default tolerances per state (x of plant_kernel): q | q' | p | p' | i | z (inf: unused).
#: Ten times tighter than the paper loop's: the step is mostly bounded by stability, and the
#: corners (clamps, limits, backlash) need it to keep a closed loop with every option within
#: 1e-6 rad / 1e-8 m of DOP853 at 1e-12 (tests/test_plant_kernel.py)
PLANT_RTOL = 1e-8
BASE_ATOL = np.array([1e-9, 1e-9, 1e-11, 1e-9, 1e-7, 1e-7, 1e-9, 1e-7,
                      1e-9, 1e-9, 1e-11, 1e-9, 1e-7, 1e-7, 1e-9, 1e-7,
                      1e-6, 1e-6, 1e-6, 1e-6, 1e-8, 1e-8, 1e-10, 1e-8])
RING_TOL_MM = 0.02  # settling band of the tool after the move (issue #13)


def default_atol(P) -> np.ndarray:
    """BASE_ATOL with inf for the states this plant does not use."""
    return np.where(pk.used_states(P), BASE_ATOL, np.inf)


class PlantRun(NamedTuple):
    """What :func:`run_plant` integrated; simulation.simulate makes the Result of it."""

    cols: dict  # the time series, trimmed to the finite samples after a failure
    P: np.ndarray
    status: int
    t_stop: float
    x_stop: np.ndarray  # the 12 states named as in the paper loop's failure message
    n_acc: int
    n_rej: int
    wall: float
    max_steps: int
    summary: dict  # a sampled controller's summary keys (plant_summary's: when it is read)


def run_plant(robot, reference, state_bound, *, t_end=None, dt_out=1e-3, rotor_coupling=True,
              external_force=None, thrust=None, kp=None, kd=None, ki=None,
              gravity_feedforward=None, force_feedforward=None, rtol=None, atol=None,
              h_max=None, max_steps=5_000_000, controller=None, controller_params=None,
              controller_memory=0) -> PlantRun:
    """Integrate a robot with plant options (the arguments of simulation.simulate; ``atol``
    a scalar or None, scaling :data:`BASE_ATOL`), its controller continuous or sampled
    (sim/plant_servo.py), or a user's law (sim/plant_user_law.py).  Columns: those of every
    Result plus i4, v4, tau4, p1..p4 (motor-side angles of flexible drives), w1..w4 (motor
    speeds), limited1..4."""
    if controller is None:  # (a law of one's own replaces the file's controller)
        plant_servo.refuse_unsupported(robot)
    checks.finite_inputs(kp=kp, kd=kd, ki=ki, external_force=external_force, thrust=thrust)
    P = pk.pack(robot, rotor_coupling=rotor_coupling, kp=kp, kd=kd, ki=ki,
                external_force=external_force, thrust=thrust,
                gravity_feedforward=gravity_feedforward, force_feedforward=force_feedforward)
    base = default_atol(P)
    if atol is not None:
        if np.ndim(atol) != 0 or not float(atol) > 0:
            raise InputError(f"atol = {atol!r}: a plant run takes one positive number "
                             "(it scales the per-state defaults)")
        base = base * (float(atol) / 1e-9)
    rtol = PLANT_RTOL if rtol is None else rtol
    run = checks.settings(reference, t_end=t_end, dt_out=dt_out, rtol=rtol, atol=None,
                          default_atol=base, h_max=h_max, max_steps=max_steps)
    breaks = np.ascontiguousarray(reference.breaks, dtype=float)
    coefs = np.ascontiguousarray(reference.coefs, dtype=float)
    x0 = initial_state(reference, P)
    sampled = controller is not None or robot.controller.servo is not None
    start = time.perf_counter()
    if controller is not None:
        law, S, mem = plant_user_law.plant_law(controller, controller_params,
                                               controller_memory)
        Y, outs, status, t_stop, x_stop, n_acc, n_rej = plant_user_law.integrate_user_law(
            robot, x0, P, run, breaks, coefs, state_bound, law, S, mem)
    elif sampled:
        integrate = (plant_cascade.integrate_cascade if robot.controller.servo.cascade
                     is not None else plant_servo.integrate_sampled)
        Y, outs, status, t_stop, x_stop, n_acc, n_rej = integrate(
            robot, x0, P, run, breaks, coefs, state_bound)
    else:
        Y, status, t_stop, x_stop, n_acc, n_rej = pk.integrate(
            x0, run.t, P, breaks, coefs, run.rtol, run.atol, run.h_max, run.max_steps,
            state_bound)
        outs = None
    wall = time.perf_counter() - start
    t = run.t
    if status != pk.OK:
        keep = np.all(np.isfinite(Y[:, :8]), axis=1)
        t, Y = t[keep], Y[keep]
        outs = None if outs is None else tuple(a[keep] for a in outs)
    cols = plant_columns(robot, reference, t, Y, P, breaks, coefs, outs)
    named = x_stop[[0, 1, 2, 4, 5, 6, 16, 17, 18, 20, 21, 22]]  # the paper loop's order
    summary = servo_run.summary_keys(robot, controller) if sampled else {}
    return PlantRun(cols, P, int(status), float(t_stop), named, int(n_acc), int(n_rej),
                    wall, run.max_steps, summary)


def initial_state(reference, P) -> np.ndarray:
    """Joints at the reference's start, at rest, gears untwisted, zero currents."""
    x0 = np.zeros(pk.NX)
    x0[pk.X_Q:pk.X_Q + 4] = reference.q_start[:4]
    x0[pk.X_P:pk.X_P + 4] = reference.q_start[:4]
    return x0


def plant_columns(robot, reference, t, Y, P, breaks, coefs, outs=None) -> dict[str, np.ndarray]:
    """The columns of a plant run; outs: (V, TAU, LIM, W) as recorded by a sampled run (else
    evaluated here from the states)."""
    from ..model.kinematics import tool_pose

    t = np.ascontiguousarray(t)
    if outs is None:
        V, TAU, LIM, W, qr, qdr = pk.outputs_and_reference(t, np.ascontiguousarray(Y), P,
                                                          breaks, coefs)
    else:
        (V, TAU, LIM, W), (qr, qdr) = outs, reference_samples(reference, t)
    driven4 = P[pk.P_DRIVEN4] != 0.0
    q = Y[:, 0:4].copy()
    qd = Y[:, 4:8].copy()
    if not driven4:
        q[:, 3], qd[:, 3] = qr[:, 3], qdr[:, 3]
    cols: dict[str, np.ndarray] = {"t": t.copy()}
    for j in range(4):
        cols[f"q{j + 1}"] = q[:, j].copy()
        cols[f"qd{j + 1}"] = qd[:, j].copy()
        cols[f"q{j + 1}_ref"] = qr[:, j].copy()
    for j in range(4):
        cols[f"i{j + 1}"] = Y[:, pk.X_I + j].copy()
        cols[f"v{j + 1}"] = V[:, j].copy()
        cols[f"tau{j + 1}"] = TAU[:, j].copy()
    p = tool_pose(robot, q)
    cols.update(x=p[:, 0], y=p[:, 1], z=p[:, 2], phi=p[:, 3])
    for j in range(4):
        flex = P[pk.P_DRIVE + j * pk.P_STRIDE + pk.D_FLEX] != 0.0
        cols[f"p{j + 1}"] = Y[:, pk.X_P + j].copy() if flex else q[:, j].copy()
        cols[f"w{j + 1}"] = W[:, j].copy()
        cols[f"limited{j + 1}"] = LIM[:, j].copy()
    return cols


def _trapz(y, t) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if len(t) > 1 else 0.0


def plant_summary(robot, reference, cols) -> dict[str, Any]:
    """Ringing after the move, time at the current limit, RMS current and peak motor speed
    against the ratings (None where the file gives no rating)."""
    t = cols["t"]
    s: dict[str, Any] = ringing(t, np.column_stack([cols["x"], cols["y"], cols["z"]]),
                                float(reference.breaks[-1]))
    opts = robot.plant
    span = max(float(t[-1] - t[0]), 1e-300)
    limit_time, rms, peak_w, i_ok, w_ok = [], [], [], [], []
    for j in range(4 if opts.drive4 is not None else 3):
        e = opts.extras[j]
        limit_time.append(_trapz(cols[f"limited{j + 1}"], t))
        rms.append(float(np.sqrt(_trapz(cols[f"i{j + 1}"] ** 2, t) / span)))
        peak_w.append(float(np.max(np.abs(cols[f"w{j + 1}"]))))
        i_ok.append(None if e.rated_current is None else bool(rms[-1] <= e.rated_current))
        w_ok.append(None if e.rated_speed is None else bool(peak_w[-1] <= e.rated_speed))
    s.update(current_limited_time_s=limit_time, rms_current_per_drive_a=rms,
             peak_motor_speed_rad_s=peak_w, rms_current_within_rating=i_ok,
             peak_speed_within_rating=w_ok)
    return s


def ringing(t, tool, t_move, tol_mm: float = RING_TOL_MM) -> dict[str, float]:
    """Residual vibration of the tool point after the move ends (t > t_move): its largest
    distance from the final position (mm), and the settling time after t_move to within
    ``tol_mm`` (s; NaN when the run ends before the move does, inf if it never settles)."""
    after = t >= t_move
    if after.sum() < 2:
        return {"residual_vibration_mm": float("nan"), "ring_settling_time_s": float("nan")}
    dist = np.linalg.norm(tool[after] - tool[-1], axis=1) * 1e3
    far = np.flatnonzero(dist > tol_mm)
    settle = 0.0 if far.size == 0 else float(t[after][far[-1]] - t_move)
    if far.size and far[-1] == dist.size - 1:
        settle = float("inf")
    return {"residual_vibration_mm": float(np.max(dist)), "ring_settling_time_s": settle}
