"""The robot file's sampled and cascade controllers: their ``[controller]`` keys and settings.

``type = "pd"`` / ``"pid"`` stay the paper's continuous loop unless ``sample_rate`` is given;
``"cascade"`` (P position -> PI velocity -> PI current loop per drive) and
``"computed-torque"`` (the robot's own inverse dynamics as feed-forward on top of the PD or the
cascade, ``feedback``) always run sampled (docs/control.md).  The cascade's gains default to the
tuning rule of :func:`default_cascade_gains`, so ``type = "cascade"`` alone is a working drive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from .drives import drive_constants
from ..common.schema import Boolean, Integer, Number, Reader, String, Table, Vector

DEFAULT_SAMPLE_RATE = 8000.0  # Hz, position/velocity loops of cascade and computed-torque
CURRENT_BANDWIDTH_PER_RATE = 1.0 / 20.0  # current-loop bandwidth, fraction of its sample rate
VELOCITY_PER_CURRENT = 1.0 / 4.0  # velocity bandwidth / current bandwidth
VELOCITY_PER_SAMPLE = 1.0 / 25.0  # ... and at most this fraction of its own sample rate (x 2 pi)
POSITION_PER_VELOCITY = 1.0 / 4.0  # position gain / velocity bandwidth (1/s per rad/s)
INTEGRAL_ZERO = 1.0 / 4.0  # velocity PI zero at this fraction of the velocity bandwidth
FEEDBACKS = ("pd", "cascade")
_SAMPLED_TYPES = ("cascade", "computed-torque")


def _per_drive(unit: str, doc: str) -> Vector:
    return Vector(3, unit, doc, default=None, positive=True, per="one per drive", maximum=1e9)


@dataclass(frozen=True)
class Factors:
    """A leaf field: an inline table of named factors > 0 and <= ``maximum``
    (``{scale = 1.1, mass = 0.9}``), returned as a dict."""

    names: tuple[str, ...]
    doc: str = ""
    default: Any = None
    unit: str = ""
    maximum: float = 100.0

    def check(self, rd: Reader, where: str, key: str, value) -> dict[str, float]:
        ok = isinstance(value, dict) and all(
            k in self.names and not isinstance(x, bool) and isinstance(x, (int, float))
            and 0.0 < x <= self.maximum for k, x in value.items())
        if not ok:
            raise rd.fail(where, key, value, "must be " + self.needs())
        return {k: float(x) for k, x in value.items()}

    def needs(self) -> str:
        return (f"an inline table of factors > 0 and <= {self.maximum:g} out of "
                f"{', '.join(self.names)}")

    def json(self) -> dict:
        factor = {"type": "number", "exclusiveMinimum": 0, "maximum": self.maximum}
        return {"type": "object", "properties": {n: factor for n in self.names},
                "additionalProperties": False}


MODEL_ERROR_NAMES = ("scale", "mass", "inertia", "rotor_inertia", "friction")

#: The ``[controller]`` keys of the sampled controllers (model/robot_file.py adds them).
SERVO_FIELDS = {
    "feedback": String("computed-torque: the feedback under the feed-forward, pd or cascade",
                       default="pd", choices=FEEDBACKS),
    "sample_rate": Number("Hz", "position/velocity loop rate (pd/pid: absent = continuous; "
                                "else default 8000)", default=None, positive=True,
                          minimum=1.0, maximum=1e7, usual=(100.0, 1e5)),
    "current_sample_rate": Number("Hz", "current loop rate, a whole multiple of sample_rate "
                                        "(default sample_rate)", default=None, positive=True,
                                  minimum=1.0, maximum=1e7, usual=(1e3, 1e5)),
    "delay": Boolean("one-sample computation delay on each loop's output", default=False),
    "encoder_counts": Integer("encoder counts per motor revolution (absent: exact positions)",
                              default=None, minimum=1),
    "position_gain": _per_drive("1/s", "cascade: position loop gain"),
    "velocity_gain": _per_drive("A s/rad, A s/rad, A s/m", "cascade: velocity PI proportional"),
    "velocity_integral_gain": _per_drive("A/rad, A/rad, A/m", "cascade: velocity PI integral"),
    "current_gain": _per_drive("V/A", "cascade: current PI proportional gain"),
    "current_integral_gain": _per_drive("V/(A s)", "cascade: current PI integral gain"),
    "current_limit": _per_drive("A", "cascade: current command limit (default Vs/R)"),
    "model_error": Factors(MODEL_ERROR_NAMES, "computed-torque: the model's parameters "
                           "perturbed, {scale = 1.1} or per kind (scale: all inertial ones)"),
}


_GAIN_KEYS = {"position": "position_gain", "velocity": "velocity_gain",
              "velocity_integral": "velocity_integral_gain", "current": "current_gain",
              "current_integral": "current_integral_gain", "current_limit": "current_limit"}


@dataclass(frozen=True)
class CascadeGains:
    """Per drive: position gain (1/s), velocity PI (A s/rad, A/rad; A s/m, A/m for the quill),
    current PI (V/A, V/(A s)) and the current command limit (A); None: the tuning rule's
    (:func:`cascade_gains`)."""

    position: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None
    velocity_integral: tuple[float, float, float] | None
    current: tuple[float, float, float] | None
    current_integral: tuple[float, float, float] | None
    current_limit: tuple[float, float, float] | None


@dataclass(frozen=True)
class ModelError:
    """Factors on the parameters of the model computed-torque uses (1: the robot's own)."""

    scale: float = 1.0
    mass: float = 1.0
    inertia: float = 1.0
    rotor_inertia: float = 1.0
    friction: float = 1.0


@dataclass(frozen=True)
class ServoSettings:
    """A sampled controller: rates (Hz), delay, encoder, and the cascade's gains (None: PD
    feedback).  ``feedforward`` is "none" or "inverse-dynamics" (computed-torque)."""

    sample_rate: float
    current_sample_rate: float
    delay: bool = False
    encoder_counts: int | None = None
    cascade: CascadeGains | None = None
    feedforward: str = "none"
    model_error: ModelError = ModelError()

    @property
    def current_per_sample(self) -> int:
        """Current-loop samples per position/velocity sample."""
        return int(round(self.current_sample_rate / self.sample_rate))


def default_cascade_gains(drives, joint_inertia, sample_rate: float,
                          current_sample_rate: float) -> CascadeGains:
    """The documented tuning rule (docs/control.md "Default tuning").

    Current PI: zero on the armature's pole R/L, bandwidth wc = 2 pi f_current / 20:
    Kc = L wc, Kci = R wc.  Velocity PI on the largest joint inertia J (rotor included):
    wv = min(wc / 4, 2 pi f / 25), Kv = J wv / (k eta KT), Kvi = Kv wv / 4.
    Position: Kp = wv / 4.  Current limit Vs / R.
    """
    wc = 2.0 * math.pi * current_sample_rate * CURRENT_BANDWIDTH_PER_RATE
    wv = min(wc * VELOCITY_PER_CURRENT, 2.0 * math.pi * sample_rate * VELOCITY_PER_SAMPLE)
    kf = [drive_constants(d).force_per_amp for d in drives]
    kv = tuple(J * wv / f for J, f in zip(joint_inertia, kf))
    return CascadeGains(
        position=(wv * POSITION_PER_VELOCITY,) * 3, velocity=kv,
        velocity_integral=tuple(k * wv * INTEGRAL_ZERO for k in kv),
        current=tuple(d.L * wc for d in drives), current_integral=tuple(d.R * wc for d in drives),
        current_limit=tuple(d.Vs / d.R for d in drives))


def largest_joint_inertia(c) -> tuple[float, float, float]:
    """M11 at its largest (arm stretched), M22, M33 from dynamics.InertiaCoefficients."""
    return (c.m11_0 + abs(c.m11_c2), c.m22, c.m33)


def read_servo(rd: Reader, table: Mapping, values: Mapping, spec: Table) -> ServoSettings | None:
    """The ServoSettings of a checked ``[controller]`` (``values``; ``spec`` its field tree),
    None for the continuous PD/PID; rules across keys raise through ``rd.problem``."""
    ctype = values["type"]
    _check_keys_fit_type(rd, table, ctype, values["feedback"], spec)
    rate = values["sample_rate"]
    if rate is None and ctype not in _SAMPLED_TYPES:
        for key in ("current_sample_rate", "delay", "encoder_counts"):
            if key in table:
                raise rd.problem("", f"[controller] {key} needs sample_rate (Hz): the "
                                     "continuous PD/PID has no samples")
        return None
    rate = DEFAULT_SAMPLE_RATE if rate is None else rate
    cascade = None
    if ctype == "cascade" or (ctype == "computed-torque" and values["feedback"] == "cascade"):
        cascade = CascadeGains(**{name: values[key] for name, key in _GAIN_KEYS.items()})
    me = values["model_error"] or {}
    return ServoSettings(sample_rate=rate, current_sample_rate=_current_rate(rd, table, values, rate),
                         delay=values["delay"], encoder_counts=values["encoder_counts"],
                         cascade=cascade, model_error=ModelError(**me),
                         feedforward="inverse-dynamics" if ctype == "computed-torque" else "none")


def cascade_gains(robot) -> CascadeGains:
    """The cascade's gains of a robot: the file's, the tuning rule's where it gives none (the
    current limit: Vs / R)."""
    from .dynamics import inertia_coefficients

    servo = robot.controller.servo
    rule = default_cascade_gains(robot.drives, largest_joint_inertia(inertia_coefficients(robot)),
                                 servo.sample_rate, servo.current_sample_rate)
    own = servo.cascade
    return CascadeGains(**{name: getattr(own, name) or getattr(rule, name)
                           for name in _GAIN_KEYS})


def _check_keys_fit_type(rd: Reader, table: Mapping, ctype: str, feedback: str,
                         spec: Table) -> None:
    uses_cascade = ctype == "cascade" or (ctype == "computed-torque" and feedback == "cascade")
    uses_pd = ctype in ("pd", "pid") or (ctype == "computed-torque" and feedback == "pd")
    if "feedback" in table and ctype != "computed-torque":
        raise rd.problem("", f"[controller] feedback is for type = 'computed-torque' (got type "
                             f"= '{ctype}')")
    if "model_error" in table and ctype != "computed-torque":
        raise rd.problem("", f"[controller] model_error is for type = 'computed-torque' (got "
                             f"type = '{ctype}')")
    for key in ("position_gain", "velocity_gain", "velocity_integral_gain", "current_gain",
                "current_integral_gain", "current_limit", "current_sample_rate"):
        if key in table and not uses_cascade:
            raise rd.problem("", f"[controller] {key} is a cascade gain; set type = 'cascade' "
                                 "(or computed-torque with feedback = 'cascade')")
    if "ki" in table and ctype != "pid":
        raise rd.problem("", f"[controller] ki is given but type is '{ctype}'; ki is the PID's "
                             "integral gain (set type = 'pid' or remove ki)")
    for key in ("kp", "kd"):
        if uses_pd and key not in table:
            raise rd.missing("[controller]", key, "required: " + spec.fields[key].needs())
        if not uses_pd and key in table:
            raise rd.problem("", f"[controller] {key} is a PD gain; the cascade uses "
                                 "position_gain, velocity_gain, ...")


def _current_rate(rd: Reader, table: Mapping, values: Mapping, rate: float) -> float:
    fast = values["current_sample_rate"]
    if fast is None:
        return rate
    n = fast / rate
    if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
        raise rd.fail("[controller]", "current_sample_rate", table["current_sample_rate"],
                      f"must be a whole multiple of sample_rate = {rate:g} Hz")
    return rate * round(n)
