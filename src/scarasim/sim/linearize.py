"""The closed loop linearized at a rest pose, as python-control state-space systems.

At rest (q' = 0) the bias b(q, q') has no first-order terms (it is gravity plus products of
speeds) and M(q) q'' = Q - b = 0, so dM/dq drops out: only M(q0) enters.  From the compiled
loop's own parameter vector (kernel.pack, the single source of its numbers), per driven joint j
with c_j = k eta KT (force per amp), d_j = B k^2, e_j = Ke k::

    q''   = M(q0)^-1 (c i - d q')
    L i'  = Kp (r - q) + Kd (r' - q') + Ki z - R i - e q'          (V unclamped)
    z'    = r - q

State ``[q (3) | q' (3) | i (3) | z (3)]`` (z only where some Ki > 0), the deviation from the
equilibrium the loop settles at when the reference rests at q0 (the quill's droop under gravity
does not change the matrices).  The reference enters through r and r'; with r' = dr/dt (a
position reference) the state change x -> x - B' r removes r' (:func:`linearize`).
See docs/control.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import InputError, MissingDataError
from ..model.drives import drive_constants
from ..model.dynamics import mass_matrix
from . import kernel as K

OUTPUTS = ("position", "current")


def _control():
    try:
        import control
    except ImportError:
        raise MissingDataError("loop analysis needs python-control: pip install "
                               "'scarasim[control]' (or pip install control)") from None
    return control


@dataclass(frozen=True)
class LinearLoop:
    """The matrices of the linearized closed loop: x' = A x + B r + Bd r', y = C x."""

    A: np.ndarray
    B: np.ndarray  # (n, 3): the reference positions
    Bd: np.ndarray  # (n, 3): the reference velocities
    C: np.ndarray
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]


def _check_pose(robot, q) -> np.ndarray:
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape not in ((3,), (4,)) or not np.all(np.isfinite(q)):
        raise InputError(f"pose must be 3 or 4 finite joint values (theta1, theta2, d3"
                         f"[, theta4]); got {q.tolist()}")
    return q[:3]


def is_cascade(robot) -> bool:
    """Whether the robot's feedback is the sampled cascade (sim/cascade_linear.py)."""
    robot.require_controller()
    servo = robot.controller.servo
    return servo is not None and servo.cascade is not None


def _not_cascade(robot, what: str) -> None:
    if is_cascade(robot):
        raise InputError(f"{what} is the PD/PID loop's; {robot.name}'s feedback is a cascade "
                         f"(its open loop: loop_analysis.open_loop_function)")


def loop_matrices(robot, q0, *, outputs=("position",)) -> LinearLoop:
    """:class:`LinearLoop` of the robot's loop at the rest pose q0 (saturation inactive; a
    sampled PD as its continuous law, a cascade by sim/cascade_linear.py; the delay of a
    sampled controller is added by :mod:`.loop_analysis`)."""
    if is_cascade(robot):
        return _cascade_loop(robot, _check_pose(robot, q0), outputs)
    C, out_names = _outputs(12, outputs)  # checks outputs first
    q0 = _check_pose(robot, q0)
    P = K.pack(robot)
    drive = [P[K.P_DRIVE + j * K.P_STRIDE:K.P_DRIVE + (j + 1) * K.P_STRIDE] for j in range(3)]
    col = lambda idx: np.array([d[idx] for d in drive])  # noqa: E731
    c, damp, emf = col(K.D_KETAKT), col(K.D_BK2), col(K.D_KEK)
    R, L, kp, kd, ki = col(K.D_R), col(K.D_L), col(K.D_KP), col(K.D_KD), col(K.D_KI)
    Minv = np.linalg.inv(mass_matrix(robot, np.r_[q0, 0.0]))
    integral = bool(np.any(ki > 0.0))
    n = 12 if integral else 9
    A = np.zeros((n, n))
    B = np.zeros((n, 3))
    Bd = np.zeros((n, 3))
    q, w, i, z = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
    A[q, w] = np.eye(3)
    A[w, w] = -Minv * damp  # M^-1 diag(-d): column j scaled by d_j
    A[w, i] = Minv * c
    A[i, q] = np.diag(-kp / L)
    A[i, w] = np.diag(-(kd + emf) / L)
    A[i, i] = np.diag(-R / L)
    B[i, :] = np.diag(kp / L)
    Bd[i, :] = np.diag(kd / L)
    names = ["q1", "q2", "q3", "qd1", "qd2", "qd3", "i1", "i2", "i3"]
    if integral:
        A[i, z] = np.diag(ki / L)
        A[z, q] = -np.eye(3)
        B[z, :] = np.eye(3)
        names += ["z1", "z2", "z3"]
    return LinearLoop(A, B, Bd, C[:, :n], tuple(names), tuple(out_names))


def _outputs(n: int, outputs) -> tuple[np.ndarray, list[str]]:
    for name in outputs:
        if name not in OUTPUTS:
            raise InputError(f"outputs: {name!r} is not one of {', '.join(OUTPUTS)}")
    rows, out_names = [], []
    for name in outputs:
        first = 0 if name == "position" else 6
        rows.append(np.eye(n)[first:first + 3])
        out_names += [f"q{j + 1}" if name == "position" else f"i{j + 1}" for j in range(3)]
    return np.vstack(rows), out_names


def _cascade_loop(robot, q0, outputs) -> LinearLoop:
    from .cascade_linear import STATE_NAMES, cascade_matrices

    A, B, Bd = cascade_matrices(robot, q0)
    C, names = _outputs(15, outputs)
    return LinearLoop(A, B, Bd, C, STATE_NAMES, tuple(names))


def linearize(robot, q0, *, outputs=("position",), reference: str = "position"):
    """The closed loop at the rest pose q0 as a ``control.StateSpace``.

    Inputs: the three joint references.  ``reference="position"`` (default): r' = dr/dt is
    implied, so the inputs are r alone (the loop as a set-point filter); ``"position+velocity"``:
    six inputs, r then r'.  Outputs: the joint positions, and the currents when ``outputs``
    includes "current".  Poles: the eigenvalues of the loop's Jacobian at rest.
    """
    ct = _control()
    m = loop_matrices(robot, q0, outputs=outputs)
    inputs = [f"r{j + 1}" for j in range(3)]
    if reference == "position":
        # x = xi + Bd r removes r': xi' = A xi + (A Bd + B) r,  y = C xi + C Bd r
        return ct.ss(m.A, m.A @ m.Bd + m.B, m.C, m.C @ m.Bd, states=list(m.state_names),
                     inputs=inputs, outputs=list(m.output_names), name="closed loop")
    if reference == "position+velocity":
        inputs += [f"rd{j + 1}" for j in range(3)]
        return ct.ss(m.A, np.hstack([m.B, m.Bd]), m.C, np.zeros((m.C.shape[0], 6)),
                     states=list(m.state_names), inputs=inputs, outputs=list(m.output_names),
                     name="closed loop")
    raise InputError(f"reference: {reference!r} is not 'position' or 'position+velocity'")


def check_joint(joint) -> int:
    """A driven joint number 1..3 as an index 0..2."""
    if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) \
            or not 1 <= joint <= 3:
        raise InputError(f"joint must be 1, 2 or 3 (the driven joints); got {joint!r}")
    return int(joint) - 1


def plant(robot, q0, joint: int):
    """Voltage of one drive -> its joint position, the other joints' loops closed (SISO)."""
    ct = _control()
    j = check_joint(joint)
    _not_cascade(robot, "plant()")
    m = loop_matrices(robot, q0)
    d = robot.drives[j]
    A = m.A.copy()
    A[6 + j, :] = 0.0  # drive j's amplifier no longer closes the loop: V_j is the input
    A[6 + j, 3 + j] = -drive_constants(d).emf_per_speed / d.L
    A[6 + j, 6 + j] = -d.R / d.L
    if A.shape[0] == 12:
        A[9 + j, :] = 0.0  # its integral is the controller's, not the plant's
    B = np.zeros((A.shape[0], 1))
    B[6 + j, 0] = 1.0 / d.L
    keep = [s for s in range(A.shape[0]) if s != 9 + j]
    return ct.ss(A[np.ix_(keep, keep)], B[keep], np.eye(A.shape[0])[[j]][:, keep], 0.0,
                 inputs=["V"], outputs=[f"q{j + 1}"], name=f"plant {j + 1}")


def controller(robot, joint: int):
    """The joint's control law as a transfer function from error to voltage: Kp + Kd s + Ki/s."""
    ct = _control()
    j = check_joint(joint)
    _not_cascade(robot, "controller()")
    ctl = robot.controller
    s = ct.tf("s")
    law = ctl.kp[j] + ctl.kd[j] * s
    if ctl.ki[j] > 0.0:
        law = law + ctl.ki[j] / s
    return law
