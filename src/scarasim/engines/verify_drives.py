"""Verification rows of the drives: each paper case in closed loop (scarasim's drives in Python
around MuJoCo's dynamics) and MuJoCo's own dcmotor actuator (see verify.py)."""

from __future__ import annotations

import bisect
import math
import xml.etree.ElementTree as ET

import numpy as np

from . import export
from ..common.errors import ScarasimError
from ..model.drives import drive_constants
from .verify_base import (DT_SAMPLE, FAIL, H_PASSIVE, N_SAMPLES, PASS, SKIPPED, Check, _Models,
                          _random_states, _rel, _status)

# dcmotor equations at random states (current rate, joint force), relative per joint: the gain
# mapping of export.dcmotor_gains is an identity, evaluated with rounding (measured ~1e-15).
TOL_DCMOTOR_EQ = 1e-11
# Closed loop with the drives in Python: MuJoCo's RK4 integrates the whole loop (joints and
# currents: the currents are RK4-integrated activations) at h <= te / 1.5 (te = L / R, the fast
# electrical mode); it converges at 4th order (measured 2.8e-11 at h = 5e-4 s, 1.7e-12 at
# 2.5e-4 s for the paper robot) against simulate() at rtol = 1e-12.
TOL_CLOSED_LOOP = 1e-8
# The same with the step reference: the voltage sits at the clamp, and RK4's fixed steps across
# the clamp's corners lose order (measured 2.3e-7 at h = 2.4e-4 s, 2.1e-8 at half that).
TOL_CLOSED_LOOP_STEP = 1e-6
# dcmotor runs: MuJoCo advances the dcmotor current with an exponential update of the step's
# averaged current rate (mj_nextActivation: act += act_dot te (1 - exp(-h/te))), and its force
# uses that next current (actearly): first order in h / te even under RK4.  Two runs, h and h/2
# (h <= te / 1.5), are combined by Richardson extrapolation; for the paper robot this reaches
# 3.5e-7 m at h = 2.4e-4 s (2.4e-7 m at 2e-4 s; 2.5e-6 m at 1e-4 s without extrapolation), the
# largest difference sitting in the quill's first millisecond.  A 10 % error in a link mass
# moves these runs by 5e-6 .. 7e-5 rad and the quill's holding current by 10 %.
TOL_DCMOTOR_RUN = 2e-6
# A, the same runs' armature currents: measured 1.9e-3 A (1.2e-3 A at h = 2e-4 s) of a peak
# ~1.5 A, at the quill's initial current rise (te = 0.37 ms).
TOL_DCMOTOR_CURRENT = 1e-2


class _FastReference:
    """Reference (q_ref, qd_ref) of the three driven joints as plain floats, for callbacks
    that run at every RK4 stage (numpy's per-call overhead would dominate there)."""

    def __init__(self, ref):
        self.breaks = [float(b) for b in ref.breaks]
        self.coefs = [[[float(ref.coefs[k, n, j]) for n in range(6)] for j in range(3)]
                      for k in range(len(self.breaks) - 1)]

    def __call__(self, t: float):
        b = self.breaks
        m = len(b) - 1
        if t <= b[0]:
            k, tau, hold = 0, 0.0, t < b[0]
        elif t >= b[m]:
            k, tau, hold = m - 1, b[m] - b[m - 1], t > b[m]
        else:
            k, hold = bisect.bisect_right(b, t) - 1, False
            tau = t - b[k]
        out = []
        for c in self.coefs[k]:
            p = ((((c[5] * tau + c[4]) * tau + c[3]) * tau + c[2]) * tau + c[1]) * tau + c[0]
            dp = 0.0 if hold else ((((5 * c[5] * tau + 4 * c[4]) * tau + 3 * c[3]) * tau
                                    + 2 * c[2]) * tau + c[1])
            out.append((p, dp))
        return out


def _step_for(te: float, factor: float, h_max: float) -> float:
    """The largest step <= min(h_max, te / factor) that divides DT_SAMPLE."""
    return DT_SAMPLE / math.ceil(DT_SAMPLE / min(h_max, te / factor) - 1e-9)


def _run_mujoco(models: _Models, model, ref, h: float, control) -> tuple[np.ndarray, np.ndarray]:
    """Step a MuJoCo model through a reference with ``control(model, data)`` installed as
    mjcb_control (called at every RK4 stage, with data.time at the stage).

    Returns q (N, 3) and act (N, na) every DT_SAMPLE from 0 to the reference's t_final."""
    mujoco = models.mujoco
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    model.opt.timestep = h
    data = mujoco.MjData(model)
    data.qpos[:] = ref.q_start
    n_out = int(round(ref.t_final / DT_SAMPLE))
    n = int(round(DT_SAMPLE / h))
    qs, acts = [data.qpos[:3].copy()], [data.act.copy()]
    mujoco.set_mjcb_control(control)
    try:
        for _ in range(n_out):
            mujoco.mj_step(model, data, nstep=n)
            qs.append(data.qpos[:3].copy())
            acts.append(data.act.copy())
    finally:
        mujoco.set_mjcb_control(None)
    return np.array(qs), np.array(acts)


def _scarasim_run(robot, ref):
    from ..sim.simulation import simulate

    res = simulate(robot, ref, rotor_coupling=False, dt_out=DT_SAMPLE, rtol=1e-12, atol=1e-14,
                   ki=(0.0, 0.0, 0.0), gravity_feedforward=False, force_feedforward=False)
    if not res.success:
        raise ScarasimError(f"scarasim's reference run failed: {res.message}")
    return (np.column_stack([res["q1"], res["q2"], res["q3"]]),
            np.column_stack([res["i1"], res["i2"], res["i3"]]), res)


def _paper_reference(robot, case: str, mode: str):
    """The paper case's reference, or a note (str) if it leaves this robot's joint limits."""
    from ..motion import scenarios
    from ..common.errors import JointLimitError

    if robot.plant is not None and robot.plant.changes_dynamics:
        return ("not run: a real plant (docs/model.md 12): this row's loop is the paper's, "
                "without the file's plant options; the plant rows check its 4-DOF body")
    try:
        return scenarios.paper_reference(robot, case, mode=mode)
    except JointLimitError as exc:
        return f"not run: {case} does not fit this robot ({exc})"


def _pd_note(robot) -> str:
    c = robot.controller
    if c.type != "pd" or c.gravity_feedforward or c.force_feedforward:
        return "; the paper's PD (the file's ki and feed-forward are not used in this row)"
    return ""


def _closed_loop_rows(models: _Models) -> list[Check]:
    from ..motion import scenarios

    robot = models.robot
    drv, ctl = robot.drives, robot.controller
    # the drives of Fig. 9 as MuJoCo actuators: act = armature current (A), act_dot = ctrl
    # (set by the callback to di/dt of eq. 45-46), force = k eta KT act at the joint
    root = ET.fromstring(models.mjcf_text)
    for old in root.findall("actuator"):
        root.remove(old)
    acts = ET.SubElement(root, "actuator")
    for j, d in enumerate(drv):
        ET.SubElement(acts, "general", name=f"drive{j + 1}_python", joint=export.JOINTS[j],
                      dyntype="integrator", gaintype="fixed",
                      gainprm=repr(drive_constants(d).force_per_amp), biastype="none",
                      gear="1")
    text = ET.tostring(root, encoding="unicode")
    te = min(d.L / d.R for d in drv)
    h = _step_for(te, 1.5, 2.5e-4)
    par = [(d.R, d.L, drive_constants(d).emf_per_speed, d.Vs, ctl.kp[j], ctl.kd[j])
           for j, d in enumerate(drv)]
    rows = []
    for case, mode in [(c, m) for m in ("quintic", "step") for c in scenarios.PAPER_CASES]:
        name = f"closed loop {case}" + ("" if mode == "quintic" else " step")
        engine = "MuJoCo RK4 + drives in Python"
        tol = TOL_CLOSED_LOOP if mode == "quintic" else TOL_CLOSED_LOOP_STEP
        ref = _paper_reference(robot, case, mode)
        if isinstance(ref, str):
            rows.append(Check(name, engine, math.nan, tol, "rad, m", SKIPPED, ref))
            continue
        q_ref, _, res = _scarasim_run(robot, ref)
        fast = _FastReference(ref)

        def control(model, data, fast=fast):
            r = fast(data.time)
            qpos, qvel, cur, ctrl = data.qpos, data.qvel, data.act, data.ctrl  # views
            for j in range(3):
                R, L, kek, vs, kp, kd = par[j]
                w = qvel[j]
                v = kp * (r[j][0] - qpos[j]) + kd * (r[j][1] - w)  # PD (Fig. 9)
                v = vs if v > vs else (-vs if v < -vs else v)  # clamp at the supply
                ctrl[j] = (v - R * cur[j] - kek * w) / L  # L di/dt = V - R i - Ke k q'

        model = models.mj_load(text)
        model.opt.disableflags |= int(models.mujoco.mjtDisableBit.mjDSBL_LIMIT)
        q_mj, _ = _run_mujoco(models, model, ref, h, control)
        diff = float(np.max(np.abs(q_mj - q_ref)))
        sat = max(res.summary["saturated_time_s"])
        clamp = (f"a voltage at the clamp for {sat:.3g} s" if sat > 0
                 else "the voltages never reach the clamp")
        rows.append(Check(
            name, engine, diff, tol, "rad, m", _status(diff, tol),
            f"{mode} reference, {ref.t_final:g} s, {clamp}; "
            "PD, clamp, motor and transmission (eta included) in a MuJoCo control callback, "
            f"currents integrated with the joints by MuJoCo's RK4 at h = {h:.3g} s; scarasim "
            "simulate(rotor_coupling=False) at rtol 1e-12" + _pd_note(robot)))
    return rows


def dcmotor_robot(robot):
    """The robot as MuJoCo's dcmotor can represent it: eta = 1 and KT = Ke = sqrt(KT Ke)."""
    values = {}
    for j, d in enumerate(robot.drives, 1):
        values[f"drives.{j}.efficiency"] = 1.0
        if d.KT != d.Ke:
            K = math.sqrt(d.KT * d.Ke)
            values[f"drives.{j}.KT"] = K
            values[f"drives.{j}.Ke"] = K
    return robot.with_values(values)


def _dcmotor_note(robot) -> str:
    parts = ["eta = 1 in scarasim (MuJoCo's dcmotor has no efficiency)"]
    if any(d.KT != d.Ke for d in robot.drives):
        parts.append("KT = Ke = sqrt(KT Ke) (MuJoCo's single motor constant)")
    return "; ".join(parts)


def _dcmotor_rows(models: _Models, rng) -> list[Check]:
    from ..sim import kernel
    from ..motion import scenarios
    from ..motion.trajectory import Reference

    mujoco = models.mujoco
    names = ["dcmotor equations"] + [f"dcmotor {c}" for c in scenarios.PAPER_CASES]
    if not models.dcmotor:
        note = (f"MuJoCo {mujoco.__version__} has no dcmotor with input signatures "
                f"(needs >= {'.'.join(map(str, export.DCMOTOR_MIN_MUJOCO))}): not compared")
        return [Check(n, "MuJoCo dcmotor", math.nan, math.nan, "", SKIPPED, note)
                for n in names]
    robot = dcmotor_robot(models.robot)
    text = models.tamper("mjcf", export.mjcf(robot, actuators="dcmotor", timestep=H_PASSIVE))
    drv, ctl = robot.drives, robot.controller
    how = _dcmotor_note(models.robot)
    rows = []

    # -- the equations at random states: current rate and joint force, clamp on and off
    model = models.mj_load(text)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    # MuJoCo's dcmotor applies the force of the current it will have after the step (actearly);
    # off here, so that force and current rate refer to the same instant as scarasim's
    model.actuator_actearly[:] = 0
    data = mujoco.MjData(model)
    P = kernel.pack(robot, rotor_coupling=False, ki=(0.0, 0.0, 0.0), gravity_feedforward=False,
                    force_feedforward=False)
    q, qd, _ = _random_states(robot, rng, N_SAMPLES)
    vs = np.array([d.Vs for d in drv])
    kp = np.array(ctl.kp)
    span = np.where(kp > 0, 2.0 * vs / np.where(kp > 0, kp, 1.0), 0.1)  # half the samples clamp
    q_ref = q[:, :3] + rng.uniform(-span, span, size=(N_SAMPLES, 3))
    qd_ref = rng.uniform(-1, 1, size=(N_SAMPLES, 3)) * np.abs(qd[:, :3]).max(axis=0)
    cur = rng.uniform(-1, 1, size=(N_SAMPLES, 3)) * vs / np.array([d.R for d in drv])
    didt_s, didt_m = np.empty((N_SAMPLES, 3)), np.empty((N_SAMPLES, 3))
    Q_s, Q_m = np.empty((N_SAMPLES, 3)), np.empty((N_SAMPLES, 3))
    n_clamped = 0
    for k in range(N_SAMPLES):
        coefs = np.zeros((1, 6, 4))
        coefs[0, 0, :3], coefs[0, 1, :3] = q_ref[k], qd_ref[k]
        ref = Reference(breaks=np.array([0.0, 1.0]), coefs=coefs, q_start=q[k], kind="custom")
        x = np.zeros(kernel.NX)
        x[:3], x[3:6], x[6:9] = q[k, :3], qd[k, :3], cur[k]
        dx = np.empty(kernel.NX)
        kernel.rhs(0.0, x, P, ref.breaks, ref.coefs, dx)
        V, Q = kernel.outputs(np.zeros(1), x[None, :], P, ref.breaks, ref.coefs)
        n_clamped += int(np.sum(np.abs(V[0]) >= vs))
        didt_s[k], Q_s[k] = dx[6:9], Q[0]
        data.qpos[:], data.qvel[:] = q[k], qd[k]
        data.act[:] = cur[k]
        data.ctrl[:] = export.dcmotor_controls(robot, q_ref[k], qd_ref[k])
        mujoco.mj_forward(model, data)
        didt_m[k] = data.act_dot[:3]
        # scarasim's drive force includes the motor friction; MuJoCo has it as joint damping
        Q_m[k] = data.qfrc_actuator[:3] + data.qfrc_passive[:3]
    diff = max(_rel(didt_m, didt_s), _rel(Q_m, Q_s))
    rows.append(Check(
        "dcmotor equations", "MuJoCo dcmotor", diff, TOL_DCMOTOR_EQ, "relative",
        _status(diff, TOL_DCMOTOR_EQ),
        f"{N_SAMPLES} random states (q, qd, current, reference), {n_clamped} of "
        f"{3 * N_SAMPLES} voltages at the clamp; di/dt and the joint force (with friction "
        "B k^2) against scarasim's kernel; the on-board controller's torque-space gains and "
        "back-EMF compensation map exactly onto V = Kp e + Kd e' (export.dcmotor_gains); "
        "MuJoCo's actearly (force from the next step's current) off for this row; "
        + how))

    # -- each paper case, driven by the dcmotor actuators
    te = min(d.L / d.R for d in drv)
    h = _step_for(te, 1.5, 2.5e-4)
    params = [(d.k, d.KT * d.Ke / d.R) for d in drv]
    for case in scenarios.PAPER_CASES:
        ref = _paper_reference(robot, case, "quintic")
        if isinstance(ref, str):
            rows.append(Check(f"dcmotor {case}", "MuJoCo dcmotor, RK4", math.nan,
                              TOL_DCMOTOR_RUN, "rad, m", SKIPPED, ref))
            continue
        q_ref_run, i_ref, _ = _scarasim_run(robot, ref)
        fast = _FastReference(ref)

        def control(model, data, fast=fast):
            r = fast(data.time)
            ctrl = data.ctrl
            for j in range(3):
                k, kk = params[j]
                ctrl[3 * j] = k * r[j][0]  # pos: k q_ref (actuator length = k q)
                ctrl[3 * j + 1] = k * r[j][1]  # vel: k q_ref'
                ctrl[3 * j + 2] = -kk * k * r[j][1]  # ff: cancels the back-EMF compensation

        runs = []
        for step in (h, h / 2):
            model = models.mj_load(text)
            model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
            runs.append(_run_mujoco(models, model, ref, step, control))
        (q1, a1), (q2, a2) = runs
        q_x, i_x = 2.0 * q2 - q1, 2.0 * a2[:, :3] - a1[:, :3]  # Richardson: first order in h
        diff = float(np.max(np.abs(q_x - q_ref_run)))
        di = float(np.max(np.abs(i_x - i_ref)))
        ok = _status(diff, TOL_DCMOTOR_RUN) == PASS and _status(di, TOL_DCMOTOR_CURRENT) == PASS
        rows.append(Check(
            f"dcmotor {case}", "MuJoCo dcmotor, RK4", diff, TOL_DCMOTOR_RUN, "rad, m",
            PASS if ok else FAIL,
            f"quintic reference; currents differ by {di:.2g} A (tolerance "
            f"{TOL_DCMOTOR_CURRENT:g} A); MuJoCo's exponential current update is first order: "
            f"runs at h = {h:.3g} s and {h / 2:.3g} s, Richardson-extrapolated; "
            "setpoints (k q_ref, k q_ref', -K^2 k q_ref'/R) set at every RK4 stage; " + how))
    return rows
