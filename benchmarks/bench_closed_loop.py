"""Closed loop of a paper case: scarasim's compiled kernel against the peers, in one run.

Each contender is timed at the loosest tolerance at which it reaches the closed-loop accuracy
target (1e-6 rad on theta1, theta2 and 1e-8 m on d3, against DOP853 at rtol = atol = 1e-12 for
the whole run); the table gives its time, its error, and the ratio to scarasim.

Peers: scipy solve_ivp (Radau, BDF, LSODA, RK45, DOP853) on a plain numpy right-hand side wired
from scarasim's own dynamics and drive functions; python-control's nlsys; MuJoCo's mj_step with
the motor and PD equations in a Python loop (rigid-body dynamics MuJoCo's, rotor coupling off on
both sides, since MuJoCo models rotors as armature).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import scarasim
from scarasim.model import drives, dynamics
from scarasim.sim import kernel
from scarasim.motion import scenarios
from scarasim.sim.simulation import simulate

TARGET_RAD, TARGET_M = 1e-6, 1e-8
RTOLS = [10.0 ** -k for k in range(3, 13)]


def numpy_rhs(robot, ref, rotor_coupling=True):
    """The closed loop as a user would wire it from the library: numpy, block by block."""
    kp, kd = np.array(robot.controller.kp), np.array(robot.controller.kd)
    vs = np.array([d.Vs for d in robot.drives])

    def f(t, x):
        q, qd, i = x[:3], x[3:6], x[6:9]
        qr, qdr, _ = ref.evaluate(t)
        v = np.clip(kp * (qr[:3] - q) + kd * (qdr[:3] - qd), -vs, vs)
        di = [drives.current_rate(d, v[j], i[j], drives.motor_speed(d, qd[j]))
              for j, d in enumerate(robot.drives)]
        Q = np.array([drives.joint_force(d, i[j], qd[j]) for j, d in enumerate(robot.drives)])
        qdd = dynamics.forward_dynamics(robot, q, qd, Q, rotor_coupling=rotor_coupling)
        return np.concatenate([qd, qdd, di])

    return f


def reference_solution(robot, ref, t, rotor_coupling=True):
    from scipy.integrate import solve_ivp

    P = kernel.pack(robot, rotor_coupling=rotor_coupling)

    def f(tt, x):
        dx = np.empty(kernel.NX)
        kernel.rhs(tt, x, P, ref.breaks, ref.coefs, dx)
        return dx

    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    sol = solve_ivp(f, (t[0], t[-1]), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    return sol.y.T[:, :3]


def error_of(Y, Yref):
    e = np.max(np.abs(Y[:, :3] - Yref), axis=0)
    return float(max(e[0], e[1])), float(e[2])


def ok(err):
    return err[0] <= TARGET_RAD and err[1] <= TARGET_M


def best_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def scipy_peer(robot, ref, t, Yref, method, budget_s):
    """Loosest rtol in RTOLS that meets the target; (time, rtol, err) or None."""
    from scipy.integrate import solve_ivp

    f = numpy_rhs(robot, ref)
    x0 = np.zeros(9)
    x0[:3] = ref.q_start[:3]
    for rtol in RTOLS:
        kw = dict(method=method, rtol=rtol, atol=rtol * 1e-2, t_eval=t)
        t0 = time.perf_counter()
        sol = solve_ivp(f, (t[0], t[-1]), x0, **kw)
        wall = time.perf_counter() - t0
        if not sol.success:
            continue
        err = error_of(sol.y.T, Yref)
        if ok(err):
            wall = min(wall, best_time(lambda: solve_ivp(f, (t[0], t[-1]), x0, **kw), 2))
            return wall, rtol, err
        if wall > budget_s:
            return None
    return None


def control_peer(robot, ref, t, Yref):
    """python-control nlsys around the same numpy right-hand side (its solve_ivp underneath)."""
    import control

    f = numpy_rhs(robot, ref)
    sys_ = control.nlsys(lambda tt, x, u, params: f(tt, x), None, states=9, inputs=0,
                         outputs=9, name="scara")
    x0 = np.zeros(9)
    x0[:3] = ref.q_start[:3]
    for rtol in RTOLS:
        kw = dict(solve_ivp_method="Radau", solve_ivp_kwargs=dict(rtol=rtol, atol=rtol * 1e-2))
        t0 = time.perf_counter()
        resp = control.input_output_response(sys_, t, 0, x0, **kw)
        wall = time.perf_counter() - t0
        err = error_of(np.asarray(resp.states).T, Yref)
        if ok(err):
            return wall, rtol, err
    return None


def mujoco_peer(robot, ref, t, dt_values=(1e-4, 5e-5, 2e-5)):
    """mj_step with the motor current ODE and the PD clamp stepped in Python (coupling off)."""
    import mujoco

    from scarasim.engines import export

    # armature Jr k^2 and joint damping B k^2 come with the exported model; the drive
    # currents enter as applied joint forces
    model = mujoco.MjModel.from_xml_string(export.mjcf(robot, actuators="none"))
    Yref = reference_solution(robot, ref, t, rotor_coupling=False)
    kp, kd = np.array(robot.controller.kp), np.array(robot.controller.kd)
    d_ = robot.drives
    k = np.array([d.k for d in d_])
    R, L, Ke = (np.array([getattr(d, a) for d in d_]) for a in ("R", "L", "Ke"))
    gain = np.array([d.k * d.efficiency * d.KT for d in d_])
    vs = np.array([d.Vs for d in d_])
    results = []
    for dt in dt_values:
        model.opt.timestep = dt
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        data = mujoco.MjData(model)
        nsteps = int(round(t[-1] / dt))
        stride = int(round((t[1] - t[0]) / dt))

        def run():
            mujoco.mj_resetData(model, data)
            data.qpos[:3] = ref.q_start[:3]
            cur = np.zeros(3)
            out = np.empty((len(t), 3))
            out[0] = data.qpos[:3]
            qr_all, qdr_all, _ = ref.evaluate(np.arange(nsteps + 1) * dt)
            for s in range(nsteps):
                q, qd = data.qpos[:3], data.qvel[:3]
                v = np.clip(kp * (qr_all[s, :3] - q) + kd * (qdr_all[s, :3] - qd), -vs, vs)
                # motor current: exact update of L di/dt = v - R i - Ke k qd over the step
                a = np.exp(-R / L * dt)
                cur = cur * a + (v - Ke * k * qd) / R * (1 - a)
                data.qfrc_applied[:3] = gain * cur
                mujoco.mj_step(model, data)
                if (s + 1) % stride == 0:
                    out[(s + 1) // stride] = data.qpos[:3]
            return out

        t0 = time.perf_counter()
        Y = run()
        wall = time.perf_counter() - t0
        results.append((wall, dt, error_of(Y, Yref)))
    return results


def first_call_times() -> tuple[float, float]:
    """Compile time in a fresh process with an empty cache, then load time with the cache."""
    code = ("import time; t0 = time.perf_counter(); import scarasim; "
            "from scarasim.motion import scenarios; from scarasim.sim import simulation; "
            "r = scarasim.load_robot('paper'); simulation.simulate(r, scenarios.paper_reference(r, 'paper-3')); "
            "print(time.perf_counter() - t0)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        first = float(subprocess.check_output([sys.executable, "-c", code], env=env))
        second = float(subprocess.check_output([sys.executable, "-c", code], env=env))
    return first, second


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="paper-3")
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--quick", action="store_true", help="skip the slow peers")
    args = ap.parse_args(argv)
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, args.case)
    res = simulate(robot, ref)  # warm-up (loads or compiles the kernel)
    t = res.t
    Yref = reference_solution(robot, ref, t)
    err = error_of(res.array(["q1", "q2", "q3"]), Yref)
    x0 = np.zeros(kernel.NX)
    x0[:3] = ref.q_start[:3]
    from scarasim.sim.simulation import DEFAULT_ATOL, DEFAULT_RTOL

    P = kernel.pack(robot)
    wall = best_time(lambda: kernel.integrate(x0, t, P, ref.breaks, ref.coefs, DEFAULT_RTOL,
                                              DEFAULT_ATOL, 0.125, 10 ** 7, 1e6), args.repeats)
    full = best_time(lambda: simulate(robot, ref), max(3, args.repeats // 10))
    rows = [("scarasim (compiled RODAS4)", wall, f"rtol {DEFAULT_RTOL:g}", err)]
    print(f"case {args.case}, {t[-1]:g} s simulated, accuracy target {TARGET_RAD:g} rad / "
          f"{TARGET_M:g} m against DOP853 rtol = atol = 1e-12", flush=True)
    print(f"scarasim integration {wall * 1e3:.3f} ms = {t[-1] / wall:.0f}x real time; whole "
          f"simulate() call with outputs and summary {full * 1e3:.2f} ms", flush=True)
    methods = ["Radau", "BDF", "LSODA"] if args.quick else ["Radau", "BDF", "LSODA", "RK45",
                                                            "DOP853"]
    for m in methods:
        r = scipy_peer(robot, ref, t, Yref, m, budget_s=60)
        rows.append((f"scipy {m} (numpy rhs)", *(r if r else (np.nan, "target not met",
                                                              (np.nan, np.nan)))))
        print("  done", m, flush=True)
    if not args.quick:
        try:
            r = control_peer(robot, ref, t, Yref)
            rows.append(("python-control nlsys (Radau)", *(r if r else (np.nan, "not met",
                                                                        (np.nan, np.nan)))))
        except ImportError:
            rows.append(("python-control nlsys", np.nan, "not installed", (np.nan, np.nan)))
    try:
        for w, dt, e in mujoco_peer(robot, ref, t):
            rows.append((f"MuJoCo mj_step loop (RK4, dt {dt:g})", w, "coupling off", e))
    except ImportError:
        rows.append(("MuJoCo", np.nan, "not installed", (np.nan, np.nan)))
    first, second = first_call_times()
    print()
    print(f"{'contender':<38}{'wall [ms]':>11}{'ratio':>9}  {'setting':<16}"
          f"{'err th [rad]':>13}{'err d3 [m]':>12}")
    for name, w, setting, e in rows:
        ratio = w / wall if np.isfinite(w) else np.nan
        print(f"{name:<38}{w * 1e3:>11.3f}{ratio:>8.0f}x  {str(setting):<16}"
              f"{e[0]:>13.2e}{e[1]:>12.2e}")
    scipy_best = min((w for n, w, _, e in rows if n.startswith("scipy") and np.isfinite(w)),
                     default=np.nan)
    mj_any = min((w for n, w, _, e in rows if n.startswith("MuJoCo") and np.isfinite(w)),
                 default=np.nan)
    mj_ok = min((w for n, w, _, e in rows if n.startswith("MuJoCo") and np.isfinite(w)
                 and ok(e)), default=np.nan)
    print(f"\nscarasim: {t[-1] / wall:.0f}x real time (goal >= 1000x, <= 2.5 ms)")
    print(f"fastest scipy solver at the target / scarasim: {scipy_best / wall:.0f}x "
          "(goal >= 50x)")
    print(f"MuJoCo loop / scarasim: {mj_any / wall:.0f}x at its fastest setting, "
          f"{mj_ok / wall:.0f}x at the first setting that meets the target (goal >= 100x)")
    print(f"first call in a fresh process: {first:.2f} s with an empty numba cache "
          f"(compiles), {second:.2f} s with the cache on disk")
    return 0


if __name__ == "__main__":
    sys.exit(main())
