"""scarasim against engines no one here wrote: Pinocchio (from the exported URDF) and MuJoCo
(from the exported MJCF).

:func:`run_checks` returns one :class:`Check` per comparison.  Each compares scarasim with an
engine over random states (seeded) or over a simulated run, and states the tolerance that the
comparison can reach (justified at each tolerance below):

* forward kinematics at random configurations: the ``tool`` frame against ``robot.fk``;
* inverse dynamics at random states, rotor coupling off (Pinocchio RNEA, MuJoCo mj_inverse);
* forward dynamics at random states (Pinocchio ABA, MuJoCo mj_forward);
* a free passive motion over 1 s (drives off: zero current, the motors' friction stays),
  MuJoCo's RK4 against scarasim's dynamics integrated by DOP853;
* each paper case in closed loop: scarasim's PD, clamp and motor equations, written here in
  Python, stepped inside MuJoCo's RK4 around its rigid-body dynamics, against ``simulate``;
* the drives against MuJoCo's own ``dcmotor`` actuator (resistance, inductance, motor constant,
  gear, on-board controller, voltage clamp): its equations at random states, and each paper case
  driven by it, with eta = 1 and the coupling off in scarasim.

Rotor coupling is off in scarasim throughout (``rotor_coupling=False``): the engines model a
rotor as armature only.  Joint limits are disabled in MuJoCo (scarasim has no limit forces) and
its actuators are disabled except in the dcmotor rows.

``tamper(kind, text) -> text`` edits the exported URDF (kind "urdf") or MJCF ("mjcf") before the
engines load it: a hook for showing that the checks fail on a wrong model.
"""

from __future__ import annotations

import bisect
import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from typing import Callable, Iterable

import numpy as np

from . import export
from ..common.errors import ScarasimError
from ..model.drives import drive_constants

PASS, FAIL, SKIPPED = "pass", "fail", "skipped"
GROUPS = ("fk", "inverse", "forward", "passive", "closed-loop", "dcmotor")
INSTALL_HINT = "pip install 'scarasim[engines]'"

# ------------------------------------------------------------------------------ tolerances
# Algebraic rows: both sides evaluate the same closed-form physics in double precision, so they
# agree to rounding.  FK: entries of 4x4 transforms with translations below a few metres,
# a handful of operations each: ~1e-15 m measured; 1e-12 leaves room for robots 100x larger.
TOL_FK = 1e-12
# Inverse dynamics, relative to the largest |tau_j| over the samples, per joint: a sum of
# products of O(1) terms, rounding ~1e-16 (measured < 1e-15).
TOL_ID = 1e-12
# Forward dynamics, relative per joint: a 3x3 (4x4) solve amplifies rounding by cond(M) ~ 1e2;
# a free theta4 moves the result by TOOL_INERTIA / M22 ~ 1e-13 (measured ~1e-13).
TOL_FD = 1e-11
# dcmotor equations at random states (current rate, joint force), relative per joint: the gain
# mapping of export.dcmotor_gains is an identity, evaluated with rounding (measured ~1e-15).
TOL_DCMOTOR_EQ = 1e-11
# Passive motion, rad or m over 1 s: MuJoCo RK4 at h = 1e-4 s has a local error ~(h w)^5 with
# joint rates w of a few rad/s, and the DOP853 reference runs at rtol = 1e-13; measured
# agreement 5e-13 .. 2e-12, unchanged from h = 1e-3 to 1e-4 (both converged).  A relative error
# of 1e-6 in one body's mass moves this 1 s trajectory by 2e-8 .. 2e-7 (measured): the
# tolerance sits between the two.
TOL_PASSIVE = 1e-9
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

N_SAMPLES = 100
T_PASSIVE = 1.0
DT_SAMPLE = 0.01  # s, spacing at which the time-domain rows compare trajectories
H_PASSIVE = 1e-4


class EngineMissingError(ScarasimError):
    """Pinocchio or MuJoCo is not installed."""


@dataclass(frozen=True)
class Check:
    """One comparison: the largest difference found and the tolerance it must stay within."""

    name: str
    engine: str
    difference: float
    tolerance: float
    unit: str
    status: str  # "pass", "fail" or "skipped"
    note: str = ""

    @property
    def passed(self) -> bool:
        return self.status == PASS

    def to_dict(self) -> dict:
        return asdict(self)


def _status(diff: float, tol: float) -> str:
    return PASS if (math.isfinite(diff) and diff <= tol) else FAIL


def engines():
    """(pinocchio, mujoco), or EngineMissingError naming what to install."""
    missing = []
    try:
        import pinocchio
    except ImportError:
        pinocchio = None
        missing.append("Pinocchio (pip package 'pin')")
    try:
        import mujoco
    except ImportError:
        mujoco = None
        missing.append("MuJoCo (pip package 'mujoco')")
    if missing:
        raise EngineMissingError(
            f"verification needs {' and '.join(missing)}, which are not installed: "
            f"{INSTALL_HINT}")
    return pinocchio, mujoco


def mujoco_has_dcmotor(mujoco) -> bool:
    """True if this MuJoCo's dcmotor has the input signatures the export uses (>= 3.12)."""
    try:
        version = tuple(int(p) for p in mujoco.__version__.split(".")[:2])
    except ValueError:
        return False
    return version >= export.DCMOTOR_MIN_MUJOCO


# ------------------------------------------------------------------------------ models


class _Models:
    """The engines' models, built from the exported (and possibly tampered) text."""

    def __init__(self, robot, tamper, pin, mujoco):
        self.robot = robot
        self.pin, self.mujoco = pin, mujoco
        self.tamper = tamper or (lambda kind, text: text)
        self.dcmotor = mujoco_has_dcmotor(mujoco)
        self.urdf_text = self.tamper("urdf", export.urdf(robot))
        self.mjcf_text = self.tamper(
            "mjcf", export.mjcf(robot, actuators="dcmotor" if self.dcmotor else "motor",
                                timestep=H_PASSIVE))
        self.pin_model = pin.buildModelFromXML(self.urdf_text)
        # URDF has no armature: it comes from the file's <transmission> elements
        arm = export.urdf_armature(self.urdf_text)
        self.pin_q = self._pin_index()
        armature = np.zeros(self.pin_model.nv)
        armature[self.pin_q] = arm
        self.pin_model.armature = armature
        # URDF has no gravity either: Pinocchio's default (9.81) is replaced by the robot's
        self.pin_model.gravity.linear = np.array([0.0, 0.0, -robot.gravity])
        self.pin_data = self.pin_model.createData()
        self.pin_tool = self.pin_model.getFrameId("tool")
        self.mj_model = self.mj_load(self.mjcf_text)

    def _pin_index(self) -> np.ndarray:
        m = self.pin_model
        idx = []
        for name in export.JOINTS:
            jid = m.getJointId(name)
            if jid >= m.njoints or m.joints[jid].nq != 1:
                raise ScarasimError(f"the URDF's joint '{name}' is missing or not 1-dof")
            idx.append(m.joints[jid].idx_q)
        return np.array(idx)

    def mj_load(self, text):
        mujoco = self.mujoco
        model = mujoco.MjModel.from_xml_string(text)
        q = [model.joint(n).qposadr[0] for n in export.JOINTS]
        v = [model.joint(n).dofadr[0] for n in export.JOINTS]
        if q != list(range(4)) or v != list(range(4)) or model.nq != 4:
            raise ScarasimError("the MJCF's joints are not theta1, theta2, d3, theta4 in order")
        return model

    def mj_rigid(self, model):
        """Disable actuators and joint limits (the rigid-body rows)."""
        bits = self.mujoco.mjtDisableBit
        model.opt.disableflags |= int(bits.mjDSBL_ACTUATION) | int(bits.mjDSBL_LIMIT)
        return model

    def pin_vec(self, q4) -> np.ndarray:
        out = np.zeros(self.pin_model.nq)
        out[self.pin_q] = q4
        return out


def _random_states(robot, rng, n):
    """(q (n, 4), qd (n, 4), qdd (n, 4)) within the joint limits; theta4 at rest."""
    lo, hi = np.array(robot.limits.lower), np.array(robot.limits.upper)
    vmax = np.array(robot.limits.velocity or (3.0, 3.0, 0.5, 6.0))
    amax = np.array(robot.limits.acceleration or (20.0, 20.0, 5.0, 50.0))
    q = rng.uniform(lo, hi, size=(n, 4))
    qd = rng.uniform(-vmax, vmax, size=(n, 4))
    qdd = rng.uniform(-amax, amax, size=(n, 4))
    qd[:, 3] = qdd[:, 3] = 0.0
    return q, qd, qdd


def _rel(a, b) -> float:
    """Largest |a - b| per column relative to that column's largest |b|, max over columns."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.max(np.abs(b), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    return float(np.max(np.max(np.abs(a - b), axis=0) / scale))


def _friction(robot) -> np.ndarray:
    """Joint damping B k^2 of each drive (N m s/rad, N s/m): the motor friction."""
    return np.array([drive_constants(d).damping for d in robot.drives])


# ------------------------------------------------------------------------------ algebraic rows


def _fk_rows(models: _Models, rng) -> list[Check]:
    robot, pin, mujoco = models.robot, models.pin, models.mujoco
    lo, hi = np.array(robot.limits.lower), np.array(robot.limits.upper)
    qs = rng.uniform(lo, hi, size=(N_SAMPLES, 4))
    T_ref = robot.fk(qs)
    model, data = models.pin_model, models.pin_data
    T_pin = np.empty_like(T_ref)
    for k, q in enumerate(qs):
        pin.framesForwardKinematics(model, data, models.pin_vec(q))
        T_pin[k] = data.oMf[models.pin_tool].homogeneous
    mm = models.mj_model
    md = mujoco.MjData(mm)
    site = mm.site("tool").id
    T_mj = np.zeros_like(T_ref)
    T_mj[:, 3, 3] = 1.0
    for k, q in enumerate(qs):
        md.qpos[:] = q
        mujoco.mj_kinematics(mm, md)
        T_mj[k, :3, :3] = md.site_xmat[site].reshape(3, 3)
        T_mj[k, :3, 3] = md.site_xpos[site]
    note = (f"{N_SAMPLES} random configurations within the joint limits; largest entry of "
            "T_engine - robot.fk(q) (rotation entries and m)")
    return [
        Check("forward kinematics", "Pinocchio (URDF frame 'tool')",
              float(np.max(np.abs(T_pin - T_ref))), TOL_FK, "m",
              _status(float(np.max(np.abs(T_pin - T_ref))), TOL_FK), note),
        Check("forward kinematics", "MuJoCo (MJCF site 'tool')",
              float(np.max(np.abs(T_mj - T_ref))), TOL_FK, "m",
              _status(float(np.max(np.abs(T_mj - T_ref))), TOL_FK), note),
    ]


def _inverse_rows(models: _Models, rng) -> list[Check]:
    robot, pin, mujoco = models.robot, models.pin, models.mujoco
    q, qd, qdd = _random_states(robot, rng, N_SAMPLES)
    tau = robot.inverse_dynamics(q, qd, qdd, rotor_coupling=False)
    B = _friction(robot)
    model, data = models.pin_model, models.pin_data
    tau_pin = np.array([pin.rnea(model, data, models.pin_vec(a), models.pin_vec(b),
                                 models.pin_vec(c))[models.pin_q[:3]]
                        for a, b, c in zip(q, qd, qdd)])
    mm = models.mj_rigid(models.mj_load(models.mjcf_text))
    md = mujoco.MjData(mm)
    tau_mj = np.empty_like(tau)
    for k in range(N_SAMPLES):
        md.qpos[:], md.qvel[:], md.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(mm, md)
        tau_mj[k] = md.qfrc_inverse[:3]
    d_pin, d_mj = _rel(tau_pin, tau), _rel(tau_mj, tau + B * qd[:, :3])
    note = (f"{N_SAMPLES} random states; relative to the largest |tau_j| per joint; "
            "rotor coupling off")
    return [
        Check("inverse dynamics", "Pinocchio RNEA", d_pin, TOL_ID, "relative",
              _status(d_pin, TOL_ID), note),
        Check("inverse dynamics", "MuJoCo mj_inverse", d_mj, TOL_ID, "relative",
              _status(d_mj, TOL_ID),
              note + "; MuJoCo's includes the file's joint damping B k^2 qd, added to scarasim's"),
    ]


def _forward_rows(models: _Models, rng) -> list[Check]:
    robot, pin, mujoco = models.robot, models.pin, models.mujoco
    q, qd, qdd = _random_states(robot, rng, N_SAMPLES)
    # joint forces that produce accelerations of the size of the samples
    tau = robot.inverse_dynamics(q, qd, qdd, rotor_coupling=False)
    B = _friction(robot)
    a_ref = robot.forward_dynamics(q, qd, tau, rotor_coupling=False)
    a_ref_damped = robot.forward_dynamics(q, qd, tau - B * qd[:, :3], rotor_coupling=False)
    tau4 = np.zeros((N_SAMPLES, 4))
    tau4[:, :3] = tau
    model, data = models.pin_model, models.pin_data
    a_pin = np.array([pin.aba(model, data, models.pin_vec(a), models.pin_vec(b),
                              models.pin_vec(c))[models.pin_q[:3]]
                      for a, b, c in zip(q, qd, tau4)])
    mm = models.mj_rigid(models.mj_load(models.mjcf_text))
    md = mujoco.MjData(mm)
    a_mj = np.empty_like(a_ref)
    for k in range(N_SAMPLES):
        md.qpos[:], md.qvel[:], md.qfrc_applied[:] = q[k], qd[k], tau4[k]
        mujoco.mj_forward(mm, md)
        a_mj[k] = md.qacc[:3]
    d_pin, d_mj = _rel(a_pin, a_ref), _rel(a_mj, a_ref_damped)
    note = (f"{N_SAMPLES} random states and joint forces; relative to the largest |qdd_j| per "
            "joint; theta4 free with the tool's 1e-14 kg m^2")
    return [
        Check("forward dynamics", "Pinocchio ABA", d_pin, TOL_FD, "relative",
              _status(d_pin, TOL_FD), note),
        Check("forward dynamics", "MuJoCo mj_forward", d_mj, TOL_FD, "relative",
              _status(d_mj, TOL_FD), note + "; with the file's joint damping B k^2 in both"),
    ]


# ------------------------------------------------------------------------------ time domain


def _passive_row(models: _Models, rng) -> Check:
    from scipy.integrate import solve_ivp

    robot, mujoco = models.robot, models.mujoco
    q, qd, _ = _random_states(robot, rng, 1)
    q0, qd0 = q[0], qd[0]
    B = _friction(robot)

    def rhs(t, x):
        return np.concatenate([x[3:], robot.forward_dynamics(x[:3], x[3:], -B * x[3:],
                                                             rotor_coupling=False)])

    t = np.linspace(0.0, T_PASSIVE, int(round(T_PASSIVE / DT_SAMPLE)) + 1)
    sol = solve_ivp(rhs, (0.0, T_PASSIVE), np.concatenate([q0[:3], qd0[:3]]), method="DOP853",
                    rtol=1e-13, atol=1e-13, t_eval=t)
    mm = models.mj_rigid(models.mj_load(models.mjcf_text))
    mm.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    mm.opt.timestep = H_PASSIVE
    md = mujoco.MjData(mm)
    md.qpos[:], md.qvel[:] = q0, qd0
    n = int(round(DT_SAMPLE / H_PASSIVE))
    out = [md.qpos[:3].copy()]
    for _ in range(len(t) - 1):
        mujoco.mj_step(mm, md, nstep=n)
        out.append(md.qpos[:3].copy())
    diff = float(np.max(np.abs(np.array(out) - sol.y[:3].T))) if sol.success else math.inf
    fall = float(sol.y[2, -1] - q0[2])
    return Check("passive motion 1 s", "MuJoCo RK4, h = 1e-4 s", diff, TOL_PASSIVE, "rad, m",
                 _status(diff, TOL_PASSIVE),
                 "random start within the limits; zero current (the motors' friction B k^2 "
                 "stays), gravity on; joint limits off in MuJoCo (the quill falls "
                 f"{fall:.3g} m); scarasim: forward_dynamics by DOP853 rtol 1e-13; "
                 "MuJoCo's RK4 is explicit, damping included")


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


# ------------------------------------------------------------------------------ entry point


def run_checks(robot, *, seed: int = 0, tamper: Callable[[str, str], str] | None = None,
               groups: Iterable[str] | None = None) -> list[Check]:
    """Compare scarasim with Pinocchio and MuJoCo; one :class:`Check` per comparison.

    Parameters
    ----------
    robot : Robot with [links], [drives] and [controller]
    seed : seed of the random states (the checks draw no other random numbers)
    tamper : optional ``f(kind, text) -> text`` applied to the exported URDF ("urdf") and MJCF
        ("mjcf") before the engines load them
    groups : subset of :data:`GROUPS` to run (default all)

    Raises
    ------
    EngineMissingError if Pinocchio or MuJoCo is missing; MissingDataError if the robot lacks
    dynamics or controller data.
    """
    robot.require_controller()
    groups = tuple(GROUPS if groups is None else groups)
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        raise ScarasimError(f"unknown check group(s) {', '.join(unknown)}; "
                            f"allowed: {', '.join(GROUPS)}")
    pin, mujoco = engines()
    models = _Models(robot, tamper, pin, mujoco)
    rng = np.random.default_rng(seed)
    rows: list[Check] = []
    steps = {"fk": lambda: _fk_rows(models, rng), "inverse": lambda: _inverse_rows(models, rng),
             "forward": lambda: _forward_rows(models, rng),
             "passive": lambda: [_passive_row(models, rng)],
             "closed-loop": lambda: _closed_loop_rows(models),
             "dcmotor": lambda: _dcmotor_rows(models, rng)}
    for g in GROUPS:
        if g in groups:
            rows.extend(steps[g]())
    return rows


def all_passed(rows: Iterable[Check]) -> bool:
    """True if no row failed (skipped rows do not count as passes; see :func:`summary`)."""
    return not any(r.status == FAIL for r in rows)


def _num(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.2g}"


def format_table(rows: list[Check], *, notes: bool = True) -> str:
    """The rows as a Markdown table, then the notes numbered."""
    head = ["check", "engine", "largest difference", "tolerance", "unit", "result"]
    body = [[r.name, r.engine, _num(r.difference), _num(r.tolerance), r.unit, r.status]
            for r in rows]
    if notes:
        head.append("note")
        for k, line in enumerate(body, 1):
            line.append(f"[{k}]")
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]

    def fmt(cells):
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"

    out = [fmt(head), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [fmt(b) for b in body]
    if notes:
        out.append("")
        out += [f"[{k}] {r.note}" for k, r in enumerate(rows, 1)]
    return "\n".join(out)


def summary(rows: list[Check]) -> str:
    n = {s: sum(r.status == s for r in rows) for s in (PASS, FAIL, SKIPPED)}
    return (f"{n[PASS]} passed, {n[FAIL]} failed, {n[SKIPPED]} skipped "
            f"of {len(rows)} checks")
