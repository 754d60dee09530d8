"""``simulate`` for a sampled controller: the robot file's (PD/PID with ``sample_rate``, the
cascade, computed torque) or a user's own control law (docs/control.md).

The compiled path (:func:`servo.sampled_loop` for the built-in law, without reference counting;
:func:`servo.sampled_loop_counted` for a user's numba law) stays machine code throughout; a
plain Python callable runs the same loop as Python (``servo.walk_samples`` run as Python: the
plant's integration between samples stays compiled), at the cost per sample that
benchmarks/bench_servo.py measures.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import kernel, servo
from ..common.errors import InputError
from ..model.controller_file import (DEFAULT_SAMPLE_RATE, ServoSettings, cascade_gains)


def settings_of(robot) -> ServoSettings:
    """The robot file's sampled settings, or 8 kHz PD sampling for a continuous controller
    run with a user's law."""
    s = robot.controller.servo
    return s if s is not None else ServoSettings(DEFAULT_SAMPLE_RATE, DEFAULT_SAMPLE_RATE)


def model_robot(robot, error):
    """The robot as the controller's model knows it: ``error`` (ModelError) factors applied."""
    lk = robot.links
    m, J = error.scale * error.mass, error.scale * error.inertia

    def link(x):
        return dataclasses.replace(x, mass=x.mass * m, inertia=x.inertia * J)

    links = dataclasses.replace(lk, main_arm=link(lk.main_arm), fore_arm=link(lk.fore_arm),
                                quill=link(lk.quill))
    Jr, B = error.scale * error.rotor_inertia, error.friction
    drives = tuple(dataclasses.replace(d, Jm=d.Jm * Jr, Jg=d.Jg * Jr, B=d.B * B,
                                       stator_mass=d.stator_mass * m) for d in robot.drives)
    return dataclasses.replace(robot, links=links, drives=drives)


def builtin_parameters(robot, P: np.ndarray, settings: ServoSettings, fast_rate: float,
                       rotor_coupling: bool) -> np.ndarray:
    """S of :func:`servo.builtin_law` for the robot file's controller."""
    S = np.zeros(servo.NS)
    cascade = settings.cascade is not None
    S[servo.S_MODE] = servo.MODE_CASCADE if cascade else servo.MODE_PD
    S[servo.S_TSLOW] = 1.0 / settings.sample_rate
    S[servo.S_TFAST] = 1.0 / fast_rate
    S[servo.S_DELAY] = 1.0 if settings.delay else 0.0
    S[servo.S_P:servo.S_PM] = P
    if settings.feedforward == "inverse-dynamics":
        S[servo.S_FF] = servo.FF_INVERSE_DYNAMICS
        for j in range(3):  # the model's forces hold gravity: keep only the external force's
            o = servo.S_P + kernel.P_DRIVE + j * kernel.P_STRIDE
            known = S[o + kernel.D_FEXT] if P[kernel.P_FFT] != 0.0 else 0.0
            S[o + kernel.D_VFF] = -S[o + kernel.D_R] * known / S[o + kernel.D_KETAKT]
        model = model_robot(robot, settings.model_error)
        S[servo.S_PM:servo.S_G] = kernel.pack(model, rotor_coupling=rotor_coupling)
    else:
        S[servo.S_FF] = servo.FF_ACCELERATION if cascade else servo.FF_NONE
        S[servo.S_PM:servo.S_G] = P
    if cascade:
        g = cascade_gains(robot)
        for j in range(3):
            o = servo.S_G + j * servo.G_STRIDE
            S[o + servo.G_POS], S[o + servo.G_VEL] = g.position[j], g.velocity[j]
            S[o + servo.G_VELI], S[o + servo.G_CUR] = g.velocity_integral[j], g.current[j]
            S[o + servo.G_CURI], S[o + servo.G_ILIM] = g.current_integral[j], g.current_limit[j]
    return S


def python_law(controller, n: int = 3, must: str = "it must return three finite voltages"):
    """A user's callable ``f(t, q, qd, i, (r, rd, rdd)) -> n voltages`` as a law of
    :data:`servo.LAW_DOC` (for the loop run as Python); ``must`` says what it must return."""
    def law(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
        out = np.asarray(controller(t, q.copy(), qd.copy(), i.copy(),
                                    (r.copy(), rd.copy(), rdd.copy())), dtype=float)
        if out.shape != (n,) or not np.all(np.isfinite(out)):
            raise InputError(f"controller returned {out!r} at t = {t:.6g} s; {must}")
        v[:] = out
    return law


def user_law(controller, params, memory, **python_law_options):
    """(law, S, mem) of a user's controller: a numba law as given, a Python callable through
    :func:`python_law`; its parameters as a float array and ``memory`` floats of memory."""
    if not callable(controller):
        raise InputError(f"controller must be a callable or a numba @njit law; got "
                         f"{type(controller).__name__}")
    law = (controller if servo.is_compiled(controller) else
           python_law(controller, **python_law_options))
    S = np.ascontiguousarray(np.zeros(1) if params is None else params, dtype=float)
    return law, S, np.zeros(max(1, int(memory)))


def run(robot, reference, run_settings, P, *, rotor_coupling=True, controller=None,
        controller_params=None, controller_memory=0, state_bound=1e6):
    """Integrate the sampled loop: (Y, V, status, t_stop, x_stop, n_accepted, n_rejected, mem:
    the law's memory at the end)."""
    settings = settings_of(robot)
    fast = settings.current_sample_rate if settings.cascade is not None else settings.sample_rate
    if controller is None:
        law = servo.builtin_law
        S = builtin_parameters(robot, P, settings, fast, rotor_coupling)
        mem = np.zeros(servo.NMEM)
    else:
        law, S, mem = user_law(controller, controller_params, controller_memory)
    loop = servo.loop_for(law)
    t = run_settings.t
    x0 = np.zeros(kernel.NX)
    x0[:3] = reference.q_start[:3]
    Y = np.empty((len(t), kernel.NX))
    V = np.empty((len(t), 3))
    cfg = servo.loop_config(settings, robot.drives, fast)
    work = servo.workspace(x0, t, cfg)
    status, t_stop, n_acc, n_rej = loop(
        t, servo.plant_parameters(P), np.ascontiguousarray(reference.breaks, dtype=float),
        np.ascontiguousarray(reference.coefs, dtype=float), cfg, law, S, mem, run_settings.rtol,
        run_settings.atol, run_settings.h_max, run_settings.max_steps, state_bound, Y, V, work)
    return Y, V, int(status), t_stop, work[0].copy(), n_acc, n_rej, mem


def summary_keys(robot, controller) -> dict:
    """What a sampled run's summary adds: the controller and its rate."""
    return {"controller": robot.controller.type if controller is None else "user",
            "sample_rate_hz": settings_of(robot).sample_rate}


def sampled_columns(reference, t, Y, V, P) -> dict[str, np.ndarray]:
    """Time series of a sampled run (the tool columns added by the caller): the held voltages
    as recorded, the drive forces k eta KT i - B k^2 qd (kernel.drive's, without f_ext)."""
    qr, qdr = np.empty((len(t), 4)), np.empty((len(t), 4))  # Reference.evaluate's numbers
    kernel.reference_into(np.ascontiguousarray(t, dtype=float),
                          np.ascontiguousarray(reference.breaks, dtype=float),
                          np.ascontiguousarray(reference.coefs, dtype=float), qr, qdr)
    cols: dict[str, np.ndarray] = {"t": t.copy()}
    for j in range(4):
        cols[f"q{j + 1}"] = (Y[:, j] if j < 3 else qr[:, 3]).copy()
        cols[f"qd{j + 1}"] = (Y[:, 3 + j] if j < 3 else qdr[:, 3]).copy()
        cols[f"q{j + 1}_ref"] = qr[:, j].copy()
    for j in range(3):
        o = kernel.P_DRIVE + j * kernel.P_STRIDE
        cols[f"i{j + 1}"] = Y[:, 6 + j].copy()
        cols[f"v{j + 1}"] = V[:, j].copy()
        cols[f"tau{j + 1}"] = P[o + kernel.D_KETAKT] * Y[:, 6 + j] - P[o + kernel.D_BK2] * Y[:, 3 + j]
    return cols
