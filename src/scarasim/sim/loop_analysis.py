"""Margins, crossover and bandwidth of one joint's loop, the sampled controller's delay included.

The open loop of joint j is ``L(s) = C_j(s) P_j(s) e^{-s Td}``: its control law (Kp + Kd s +
Ki/s), the plant from its drive's voltage to its position with the other joints' loops closed
(:func:`.linearize.plant`), and a pure delay Td.  For a cascade it is its position loop,
``Kp G(s) e^{-s Td}``, G from the velocity command to the position with the inner loops closed
(sim/cascade_linear.py).  A sampled PD/PID at rate fs holds its
output (zero-order hold, on average T/2 late) and, with a computation delay, one more sample:
``Td = T/2 (+ T)``, T = 1/fs.  The delay enters the frequency response exactly (as the phase
-w Td), not as a rational approximation.

A cascade is taken as it is sampled (:func:`.cascade_linear.sampled_matrices`: every loop's
zero-order hold, rate and computation delay, exact at the position loop's instants): its open
loop is the discrete ``L(z) = Kp C (z I - Phi)^-1 G_u``, evaluated at ``z = e^{j w T_s}`` up to
the Nyquist frequency pi / T_s.  Giving ``delay_s`` instead takes the cascade's continuous model
with that pure delay.

Margins are found on the frequency response: the gain crossover where |L| = 1, the phase
crossovers where the unwrapped phase passes -180 deg (the lowest-gain one gives the gain
margin; a sampled loop's L is real at the Nyquist frequency, a crossing there counts), each
refined by bisection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..common.errors import InputError
from .linearize import _check_pose, check_joint, controller, is_cascade, loop_matrices, plant


@dataclass(frozen=True)
class LoopReport:
    """One joint's loop: margins (inf where no crossing), frequencies in Hz, and its Bode data."""

    joint: int
    pose: tuple[float, ...]
    delay_s: float
    gain_margin_db: float
    phase_margin_deg: float
    crossover_hz: float  # gain crossover, |L| = 1
    phase_crossover_hz: float  # where the gain margin is read
    bandwidth_hz: float  # closed loop |T| first below -3 dB of its low-frequency gain
    freq_hz: np.ndarray = field(repr=False)
    open_loop: np.ndarray = field(repr=False)  # L(j w), complex
    closed_loop: np.ndarray = field(repr=False)  # T(j w) = L / (1 + L), complex
    #: "continuous" (a delay on a continuous loop) or "sampled" (the cascade's discrete model)
    model: str = "continuous"
    sample_rate_hz: float = math.nan  # the sampled model's position-loop rate

    def to_dict(self) -> dict:
        keys = ("joint", "model", "sample_rate_hz", "delay_s", "gain_margin_db",
                "phase_margin_deg", "crossover_hz", "phase_crossover_hz", "bandwidth_hz")
        out = {k: getattr(self, k) for k in keys}
        out["pose"] = list(self.pose)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in out.items()}


def controller_delay(robot) -> float:
    """Td of the robot's controller: 0 in continuous time; T/2 (+ T with a computation delay)."""
    servo = robot.controller.servo
    if servo is None:
        return 0.0
    T = 1.0 / float(servo.sample_rate)
    return T / 2.0 + (T if servo.delay else 0.0)


def _state_space(sys) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of a SISO python-control system, as float arrays."""
    import control as ct
    ss = ct.ss(sys)
    return tuple(np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))


def _frequency_response(A, B, C, D, points: np.ndarray) -> np.ndarray:
    """H = C (p I - A)^-1 B + D of a SISO state-space model at the complex points p (j w in
    continuous time, e^{j w T} in discrete time)."""
    eye = np.eye(A.shape[0])
    return np.array([(C @ np.linalg.solve(p * eye - A, B) + D)[0, 0] for p in points])


def _bisect(f, a: float, b: float) -> float:
    """A root of f in [a, b] (f(a), f(b) of opposite signs), on a log-frequency scale."""
    la, lb = math.log(a), math.log(b)
    fa = f(a)
    for _ in range(80):
        m = 0.5 * (la + lb)
        fm = f(math.exp(m))
        if (fm > 0) == (fa > 0):
            la, fa = m, fm
        else:
            lb = m
    return math.exp(0.5 * (la + lb))


def _rational_open_loop(robot, q0, joint: int):
    """L(s) without its delay: PD/PID: C(s) P(s); a cascade: Kp G(s), its position loop opened
    (sim/cascade_linear.py, the inner loops closed)."""
    import control as ct

    if not is_cascade(robot):
        return controller(robot, joint) * plant(robot, q0, joint)
    from .cascade_linear import position_gain, velocity_plant

    j = check_joint(joint)
    A, b, c = velocity_plant(robot, _check_pose(robot, q0), j)
    return position_gain(robot, j) * ct.ss(A, b, c, 0.0)


def open_loop_function(robot, q0, joint: int, delay_s: float = 0.0):
    """w (rad/s) -> L(j w) for joint ``joint`` at pose q0, a callable on arrays."""
    if not (math.isfinite(delay_s) and delay_s >= 0.0):
        raise InputError(f"delay must be a finite number >= 0 s; got {delay_s!r}")
    L0 = _rational_open_loop(robot, q0, joint)
    matrices = _state_space(L0)  # once: the bisections call L a few hundred times

    def L(w):
        w = np.atleast_1d(np.asarray(w, dtype=float))
        return _frequency_response(*matrices, 1j * w) * np.exp(-1j * w * delay_s)
    L.rational = L0  # the loop without its delay (a python-control system)
    return L


def sampled_open_loop_function(robot, q0, joint: int):
    """w (rad/s) -> L(e^{j w T_s}) of a sampled cascade's joint ``joint``, its position loop
    opened at the velocity command (the other loops closed); ``.rational``: L as a discrete
    python-control system, ``.nyquist``: pi / T_s (rad/s)."""
    import control as ct
    from .cascade_linear import position_gain, sampled_matrices

    j = check_joint(joint)
    if not is_cascade(robot):
        raise InputError(f"{robot.name}'s feedback is not a sampled cascade")
    m = sampled_matrices(robot, _check_pose(robot, q0), open_joint=j)
    A, B, C = m.Phi, m.Gu[:, [j]], position_gain(robot, j) * m.C[[j]]
    D = np.zeros((1, 1))

    def L(w):
        w = np.atleast_1d(np.asarray(w, dtype=float))
        return _frequency_response(A, B, C, D, np.exp(1j * w * m.T))
    L.rational = ct.ss(A, B, C, D, dt=m.T)
    L.nyquist = math.pi / m.T
    return L


@dataclass(frozen=True)
class Margins:
    """Gain and phase margins of an open loop (inf where no crossing), frequencies in rad/s."""

    gain_margin_db: float
    phase_margin_deg: float
    crossover: float  # |L| = 1 (the highest), nan when none
    phase_crossover: float  # where the gain margin is read, nan when none
    bandwidth: float  # |L/(1+L)| first below -3 dB of its value at the lowest frequency


def margins(L, w: np.ndarray, *, dc_gain: float | None = None,
            nyquist: float | None = None) -> Margins:
    """:class:`Margins` of the open loop ``L`` (w -> L(j w) on arrays) searched over the grid w
    (rad/s, ascending), each crossing refined by bisection.  The bandwidth is read against the
    closed loop's ``dc_gain`` (default: its gain at the grid's lowest frequency).  ``nyquist``
    (a discrete loop's pi / T): L is real there, and on the negative axis a phase crossing."""
    Lw = L(w)
    phase = np.unwrap(np.angle(Lw))
    mag = np.abs(Lw)

    def phase_at(wk):  # the unwrapped branch nearest the grid's
        k = min(np.searchsorted(w, wk), len(w) - 1)
        p = np.angle(L(wk)[0])
        return p + 2 * np.pi * np.round((phase[k] - p) / (2 * np.pi))

    pm, wc = math.inf, math.nan
    cross = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    if cross.size:
        k = cross[-1]
        wc = _bisect(lambda x: abs(L(x)[0]) - 1.0, w[k], w[k + 1])
        pm = (math.degrees(phase_at(wc) + np.pi) + 180.0) % 360.0 - 180.0
    gm, wp = math.inf, math.nan
    branch = np.floor((phase + np.pi) / (2 * np.pi))  # phase crosses -180 deg (mod 360)
    for k in np.nonzero(np.diff(branch))[0]:
        level = np.pi * (2 * max(branch[k], branch[k + 1]) - 1)
        wk = _bisect(lambda x: phase_at(x) - level, w[k], w[k + 1])
        g = -20 * math.log10(abs(L(wk)[0]))
        if not math.isfinite(gm) or abs(g) < abs(gm):
            gm, wp = g, wk
    if nyquist is not None:
        g = _nyquist_gain_margin(L(nyquist)[0])
        if g is not None and (not math.isfinite(gm) or abs(g) < abs(gm)):
            gm, wp = g, nyquist
    T = np.abs(Lw / (1.0 + Lw))
    level = (T[0] if dc_gain is None else abs(dc_gain)) * 10.0 ** (-3.0 / 20.0)  # -3 dB, as python-control's bandwidth()
    below = np.nonzero(T < level)[0]
    bw = math.nan
    if below.size and below[0] > 0:
        k = below[0]
        bw = _bisect(lambda x: abs(L(x)[0] / (1 + L(x)[0])) - level, w[k - 1], w[k])
    return Margins(gm, pm, wc, wp, bw)


def _nyquist_gain_margin(value: complex) -> float | None:
    """The gain margin (dB) read at the Nyquist frequency, where a discrete L is real: None
    unless it lies on the negative real axis."""
    if value.real < 0.0 and abs(value.imag) <= 1e-9 * abs(value):
        return -20 * math.log10(abs(value))
    return None


def analyze_loop(robot, joint: int, q0, *, delay_s: float | None = None,
                 f_min: float = 0.01, f_max: float = 1e4, n: int = 1000) -> LoopReport:
    """:class:`LoopReport` of joint ``joint`` (1..3) at rest pose q0: the controller's delay,
    or a cascade's sampled model, unless ``delay_s`` is given (then a continuous loop with that
    delay).  A sampled model's frequencies end at its Nyquist frequency."""
    import control as ct

    j = check_joint(joint)
    q0 = _check_pose(robot, q0)
    robot.require_controller()
    sampled = delay_s is None and is_cascade(robot)
    if sampled:
        td, Lf = 0.0, sampled_open_loop_function(robot, q0, joint)
        f_max = min(f_max, Lf.nyquist / (2 * np.pi))
    else:
        td = controller_delay(robot) if delay_s is None else float(delay_s)
        Lf = open_loop_function(robot, q0, joint, td)
    w = 2 * np.pi * np.logspace(math.log10(f_min), math.log10(f_max), n)
    Lw = Lf(w)
    m = margins(Lf, w, dc_gain=float(ct.feedback(Lf.rational, 1).dcgain()),
                nyquist=Lf.nyquist if sampled else None)
    hz = 1.0 / (2 * np.pi)
    return LoopReport(j + 1, tuple(float(v) for v in q0), td, m.gain_margin_db,
                      m.phase_margin_deg, m.crossover * hz, m.phase_crossover * hz,
                      m.bandwidth * hz, w * hz, Lw, Lw / (1.0 + Lw),
                      model="sampled" if sampled else "continuous",
                      sample_rate_hz=1.0 / Lf.rational.dt if sampled else math.nan)


__all__ = ["LoopReport", "Margins", "margins", "analyze_loop", "controller_delay",
           "open_loop_function", "sampled_open_loop_function", "loop_matrices"]
