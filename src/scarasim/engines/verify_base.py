"""What every verification row shares: the :class:`Check` it returns, the engines and their
models built from the exported text, and the random states the rows compare at."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from . import export
from ..common.errors import ScarasimError
from ..model.drives import drive_constants

PASS, FAIL, SKIPPED = "pass", "fail", "skipped"
INSTALL_HINT = "pip install 'scarasim[engines]'"

N_SAMPLES = 100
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
