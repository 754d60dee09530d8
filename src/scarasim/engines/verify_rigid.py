"""Verification rows of the rigid-body model: forward kinematics, inverse and forward dynamics
at random states, and a free passive motion (see verify.py)."""

from __future__ import annotations

import math

import numpy as np

from .verify_base import (DT_SAMPLE, H_PASSIVE, N_SAMPLES, Check, _friction, _Models,
                          _random_states, _rel, _status)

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
# Passive motion, rad or m over 1 s: MuJoCo RK4 at h = 1e-4 s has a local error ~(h w)^5 with
# joint rates w of a few rad/s, and the DOP853 reference runs at rtol = 1e-13; measured
# agreement 5e-13 .. 2e-12, unchanged from h = 1e-3 to 1e-4 (both converged).  A relative error
# of 1e-6 in one body's mass moves this 1 s trajectory by 2e-8 .. 2e-7 (measured): the
# tolerance sits between the two.
TOL_PASSIVE = 1e-9
T_PASSIVE = 1.0


# ------------------------------------------------------------------------------ algebraic rows


def _rows(name: str, tol: float, unit: str, note: str, *engines) -> list[Check]:
    """One Check per (engine, difference, note added to ``note``) of a comparison."""
    return [Check(name, engine, diff, tol, unit, _status(diff, tol), note + extra)
            for engine, diff, extra in engines]


def _engines_at_samples(models: _Models, q, qd, x, pin_algorithm, mj_input: str, mj_compute,
                        mj_output: str) -> tuple[np.ndarray, np.ndarray]:
    """(Pinocchio's, MuJoCo's) result at each sample (q, qd, x), each (N, 3) on the driven
    joints: ``pin_algorithm(q, qd, x)`` (rnea, aba); MuJoCo's rigid model with qpos, qvel and
    ``data.<mj_input>`` = x, ``mj_compute`` run (mj_inverse, mj_forward), ``data.<mj_output>``."""
    model, data = models.pin_model, models.pin_data
    pin = np.array([pin_algorithm(model, data, models.pin_vec(a), models.pin_vec(b),
                                  models.pin_vec(c))[models.pin_q[:3]]
                    for a, b, c in zip(q, qd, x)])
    mm = models.mj_rigid(models.mj_load(models.mjcf_text))
    md = models.mujoco.MjData(mm)
    mj = np.empty((len(q), 3))
    for k in range(len(q)):
        md.qpos[:], md.qvel[:] = q[k], qd[k]
        getattr(md, mj_input)[:] = x[k]
        mj_compute(mm, md)
        mj[k] = getattr(md, mj_output)[:3]
    return pin, mj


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
    return _rows("forward kinematics", TOL_FK, "m", note,
                 ("Pinocchio (URDF frame 'tool')", float(np.max(np.abs(T_pin - T_ref))), ""),
                 ("MuJoCo (MJCF site 'tool')", float(np.max(np.abs(T_mj - T_ref))), ""))


def _inverse_rows(models: _Models, rng) -> list[Check]:
    robot = models.robot
    q, qd, qdd = _random_states(robot, rng, N_SAMPLES)
    tau = robot.inverse_dynamics(q, qd, qdd, rotor_coupling=False)
    B = _friction(robot)
    tau_pin, tau_mj = _engines_at_samples(models, q, qd, qdd, models.pin.rnea, "qacc",
                                          models.mujoco.mj_inverse, "qfrc_inverse")
    return _rows("inverse dynamics", TOL_ID, "relative",
                 f"{N_SAMPLES} random states; relative to the largest |tau_j| per joint; "
                 "rotor coupling off",
                 ("Pinocchio RNEA", _rel(tau_pin, tau), ""),
                 ("MuJoCo mj_inverse", _rel(tau_mj, tau + B * qd[:, :3]),
                  "; MuJoCo's includes the file's joint damping B k^2 qd, added to scarasim's"))


def _forward_rows(models: _Models, rng) -> list[Check]:
    robot = models.robot
    q, qd, qdd = _random_states(robot, rng, N_SAMPLES)
    # joint forces that produce accelerations of the size of the samples
    tau = robot.inverse_dynamics(q, qd, qdd, rotor_coupling=False)
    B = _friction(robot)
    a_ref = robot.forward_dynamics(q, qd, tau, rotor_coupling=False)
    a_ref_damped = robot.forward_dynamics(q, qd, tau - B * qd[:, :3], rotor_coupling=False)
    tau4 = np.zeros((N_SAMPLES, 4))
    tau4[:, :3] = tau
    a_pin, a_mj = _engines_at_samples(models, q, qd, tau4, models.pin.aba, "qfrc_applied",
                                      models.mujoco.mj_forward, "qacc")
    return _rows("forward dynamics", TOL_FD, "relative",
                 f"{N_SAMPLES} random states and joint forces; relative to the largest |qdd_j| "
                 "per joint; theta4 free with the tool's 1e-14 kg m^2",
                 ("Pinocchio ABA", _rel(a_pin, a_ref), ""),
                 ("MuJoCo mj_forward", _rel(a_mj, a_ref_damped),
                  "; with the file's joint damping B k^2 in both"))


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
