"""The FMU's variables, their value references, and its modelDescription.xml.

Every Real variable has one slot in one array (its value reference): first the parameter
vector P of ``sim.kernel.pack`` at the kernel's own offsets, then the tool geometry, the
built-in reference's parameters, the co-simulation step, the inputs, the continuous states,
their derivatives and the other outputs.  :func:`layout` gives the slots; :mod:`.fmu` writes
them as #defines for the C, so the C and this file cannot disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from ..sim import kernel
from ..sim.simulation import UNITS

REF_INPUTS, REF_QUINTIC, REF_STEP = 0, 1, 2
N_EVENTS = 8  # 2 clamp corners per drive, the plate surface, the quill's feed direction
#: Internal step of the co-simulation's Runge-Kutta solver, s (default of parameter cs_step).
CS_STEP = 1e-5

# P's global entries: (offset, name, unit, description)
_GLOBAL = (
    (kernel.P_M11_0, "M11_0", "kg.m2", "M11 = M11_0 + M11_c cos(theta2): constant part"),
    (kernel.P_M11_C, "M11_c", "kg.m2", "M11's cos(theta2) coefficient (2 h)"),
    (kernel.P_M12_0, "M12_0", "kg.m2", "M12 = M12_0 + h cos(theta2): constant part"),
    (kernel.P_H, "h", "kg.m2", "Coriolis and centrifugal coefficient L1 (m2 r2 + me L2)"),
    (kernel.P_M22, "M22", "kg.m2", "fore arm inertia about the elbow with its rotor"),
    (kernel.P_M13, "M13", "kg.m", "rotor coupling of theta1 and d3 (Jr3 k3)"),
    (kernel.P_M33, "M33", "kg", "quill mass plus its rotor's armature"),
    (kernel.P_G3, "G3", "N", "weight of the quill m3 g"),
    (kernel.P_SURF, "d3_surface", "m", "drilling thrust while d3 > d3_surface (INF: none)"),
    (kernel.P_F0, "F0", "N", "drilling thrust -(F0 + C max(d3', 0)): constant part"),
    (kernel.P_FC, "C_thrust", "N.s/m", "drilling thrust's feed-rate coefficient C"),
    (kernel.P_FFT, "thrust_feedforward", "", "1: the quill drive feeds the thrust forward"),
)
# per drive j at P_DRIVE + j P_STRIDE: (offset, name, rotary unit, quill unit, description)
_DRIVE = (
    (kernel.D_KETAKT, "force_per_amp", "N.m/A", "N/A", "k eta KT: joint force per ampere"),
    (kernel.D_BK2, "damping", "N.m.s/rad", "N.s/m", "motor friction at the joint B k^2"),
    (kernel.D_R, "R", "Ohm", "Ohm", "armature resistance"),
    (kernel.D_L, "L", "H", "H", "armature inductance"),
    (kernel.D_KEK, "emf_per_speed", "V.s/rad", "V.s/m", "back-EMF per joint speed Ke k"),
    (kernel.D_VS, "Vs", "V", "V", "supply voltage: the drive voltage is clamped at +-Vs"),
    (kernel.D_KP, "Kp", "V/rad", "V/m", "proportional gain"),
    (kernel.D_KD, "Kd", "V.s/rad", "V.s/m", "derivative gain"),
    (kernel.D_FEXT, "F_ext", "N.m", "N", "constant external generalized force"),
    (kernel.D_K, "k", "", "rad/m", "transmission ratio (motor speed / joint speed)"),
    (kernel.D_KI, "Ki", "V/(rad.s)", "V/(m.s)", "integral gain (0: PD)"),
    (kernel.D_AW, "anti_windup", "", "", "0 none, 1 clamping, 2 back-calculation"),
    (kernel.D_KB, "Kb", "1/s", "1/s", "back-calculation gain"),
    (kernel.D_VFF, "V_ff", "V", "V", "feed-forward voltage R hold / (k eta KT)"),
    (kernel.D_RFF, "R_ff", "V/N", "V/N", "feed-forward volts per newton of thrust"),
)
_STATES = ("q1", "q2", "q3", "qd1", "qd2", "qd3", "i1", "i2", "i3", "z1", "z2", "z3")
_STATE_TEXT = ("theta1", "theta2", "d3 (quill stroke, down)", "theta1'", "theta2'", "d3'",
               "motor 1 current", "motor 2 current", "motor 3 current",
               "integral of joint 1's error", "integral of joint 2's error",
               "integral of the quill's error")
_Z_UNITS = ("rad.s", "rad.s", "m.s")


@dataclass(frozen=True)
class Var:
    name: str
    vr: int
    causality: str  # parameter, calculatedParameter, input, output, local
    variability: str  # fixed, continuous
    description: str
    unit: str = ""
    start: float | None = None
    initial: str | None = None  # exact, calculated (None: the default)
    derivative: int | None = None  # value reference of the state this is the derivative of
    integer: bool = False


@dataclass(frozen=True)
class Layout:
    """First value reference of each block of the Real array (see the module doc)."""

    P: int = 0
    GEOM: int = kernel.NP
    REFPAR: int = kernel.NP + 4
    CS_STEP: int = kernel.NP + 13
    IN: int = kernel.NP + 14
    X: int = kernel.NP + 22
    DX: int = kernel.NP + 22 + kernel.NX
    Q4: int = kernel.NP + 22 + 2 * kernel.NX
    QD4: int = kernel.NP + 23 + 2 * kernel.NX
    V: int = kernel.NP + 24 + 2 * kernel.NX
    TOOL: int = kernel.NP + 27 + 2 * kernel.NX
    NR: int = kernel.NP + 30 + 2 * kernel.NX


def layout() -> Layout:
    return Layout()


def _param_vars(P) -> list[Var]:
    out = [Var(name, off, "parameter", "fixed", text, unit, float(P[off]))
           for off, name, unit, text in _GLOBAL]
    for j in range(3):
        o = kernel.P_DRIVE + j * kernel.P_STRIDE
        for off, name, u_rot, u_lin, text in _DRIVE:
            out.append(Var(f"{name}_{j + 1}", o + off, "parameter", "fixed",
                           f"drive {j + 1}: {text}", u_lin if j == 2 else u_rot,
                           float(P[o + off])))
        out.append(Var(f"invL_{j + 1}", o + kernel.D_INVL, "calculatedParameter", "fixed",
                       f"drive {j + 1}: 1 / L", "1/H", initial="calculated"))
    return out


def _reference_vars(robot, q0, q1, t_move) -> list[Var]:
    lay = layout()
    g = robot.geometry
    geom = [Var(n, lay.GEOM + k, "parameter", "fixed", text, "m", float(v))
            for k, (n, v, text) in enumerate((
                ("L1", g.L1, "main arm length"), ("L2", g.L2, "fore arm length"),
                ("d1", g.d1, "height of the shoulder"), ("d4", g.d4, "tool length")))]
    unit = ("rad", "rad", "m", "rad")
    ref = [Var(f"q0_{j + 1}", lay.REFPAR + j, "parameter", "fixed",
               f"start of joint {j + 1} (the robot starts there at rest; quintic's start)",
               unit[j], float(q0[j])) for j in range(4)]
    ref += [Var(f"q1_{j + 1}", lay.REFPAR + 4 + j, "parameter", "fixed",
                f"end of joint {j + 1}'s quintic (reference = 1) or step (2)", unit[j],
                float(q1[j])) for j in range(4)]
    ref.append(Var("t_move", lay.REFPAR + 8, "parameter", "fixed",
                   "duration of the quintic (reference = 1)", "s", float(t_move)))
    ref.append(Var("cs_step", lay.CS_STEP, "parameter", "fixed",
                   "co-simulation: internal Runge-Kutta 4 step (at most)", "s", CS_STEP))
    ref += [Var(f"q{j + 1}_ref", lay.IN + j, "input", "continuous",
                f"joint {j + 1} reference (used when reference = 0)", unit[j], float(q0[j]))
            for j in range(4)]
    ref += [Var(f"qd{j + 1}_ref", lay.IN + 4 + j, "input", "continuous",
                f"joint {j + 1} reference velocity (used when reference = 0)",
                unit[j] + "/s", 0.0) for j in range(4)]
    return geom + ref


def _state_vars() -> list[Var]:
    lay = layout()
    out = []
    for k, name in enumerate(_STATES):
        unit = UNITS[name] if k < 9 else _Z_UNITS[k - 9]
        out.append(Var(name, lay.X + k, "output" if k < 9 else "local", "continuous",
                       _STATE_TEXT[k], unit, initial="calculated"))
    for k, name in enumerate(_STATES):
        unit = UNITS[name] if k < 9 else _Z_UNITS[k - 9]
        out.append(Var(f"der({name})", lay.DX + k, "local", "continuous",
                       f"d/dt of {_STATE_TEXT[k]}", _per_second(unit), initial="calculated",
                       derivative=lay.X + k))
    return out


def _per_second(unit: str) -> str:
    return {"rad": "rad/s", "m": "m/s", "rad/s": "rad/s2", "m/s": "m/s2", "A": "A/s",
            "rad.s": "rad", "m.s": "m"}[unit]


def _output_vars() -> list[Var]:
    lay = layout()
    out = [Var("q4", lay.Q4, "output", "continuous", "theta4 (kinematic: its reference)",
               "rad", initial="calculated"),
           Var("qd4", lay.QD4, "output", "continuous", "theta4'", "rad/s",
               initial="calculated")]
    out += [Var(f"v{j + 1}", lay.V + j, "output", "continuous",
                f"drive {j + 1} voltage (clamped)", "V", initial="calculated") for j in range(3)]
    out += [Var(n, lay.TOOL + k, "output", "continuous", f"tool position {n} (eq. 5)", "m",
                initial="calculated") for k, n in enumerate("xyz")]
    return out


def variables(robot, P, q0, q1, t_move) -> list[Var]:
    """Every variable of the FMU, Reals by value reference, then the Integer ``reference``."""
    reals = _param_vars(P) + _reference_vars(robot, q0, q1, t_move) + _state_vars() \
        + _output_vars()
    reals.sort(key=lambda v: v.vr)
    assert [v.vr for v in reals] == list(range(layout().NR)), "value references have gaps"
    mode = Var("reference", 0, "parameter", "fixed",
               "joint reference: 0 the inputs q*_ref, qd*_ref; 1 the quintic q0 -> q1 over "
               "t_move; 2 a step to q1 at t = 0", start=REF_QUINTIC, integer=True)
    return reals + [mode]


def _num(x: float) -> str:
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(float(x) + 0.0)


def _scalar(v: Var, index_of: dict[int, int]) -> str:
    attrs = f"name={quoteattr(v.name)} valueReference=\"{v.vr}\" " \
            f"description={quoteattr(v.description)} causality=\"{v.causality}\" " \
            f"variability=\"{v.variability}\""
    if v.initial:
        attrs += f' initial="{v.initial}"'
    if v.integer:
        return f'    <ScalarVariable {attrs}>\n      <Integer start="{int(v.start)}"/>\n' \
               "    </ScalarVariable>"
    real = "<Real"
    if v.unit:
        real += f" unit={quoteattr(v.unit)}"
    if v.start is not None:
        real += f' start="{_num(v.start)}"'
    if v.derivative is not None:
        real += f' derivative="{index_of[v.derivative]}"'
    return f"    <ScalarVariable {attrs}>\n      {real}/>\n    </ScalarVariable>"


def _kind_element(kind: str, model_id: str, sources) -> str:
    files = "\n".join(f'      <File name="{s}"/>' for s in sources)
    tag = "ModelExchange" if kind == "model-exchange" else "CoSimulation"
    extra = ' canHandleVariableCommunicationStepSize="true"' if tag == "CoSimulation" else ""
    return (f'  <{tag} modelIdentifier="{model_id}" canNotUseMemoryManagementFunctions="false"'
            f'{extra}>\n    <SourceFiles>\n{files}\n    </SourceFiles>\n  </{tag}>')


def model_description(robot, variables_, *, model_id: str, guid: str, kinds, sources,
                      version: str) -> str:
    """modelDescription.xml text for the variables (FMI 2.0)."""
    index_of = {v.vr: k + 1 for k, v in enumerate(variables_) if not v.integer}
    units = sorted({v.unit for v in variables_ if v.unit})
    outputs = [k + 1 for k, v in enumerate(variables_) if v.causality == "output"]
    derivs = [k + 1 for k, v in enumerate(variables_) if v.derivative is not None]
    initial = [k + 1 for k, v in enumerate(variables_)
               if v.initial == "calculated" or v.causality == "calculatedParameter"]
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr("scarasim_" + robot.name)}'
        f' guid="{guid}" description={quoteattr(_description(robot))}'
        f' generationTool="scarasim {version}" variableNamingConvention="structured"'
        f' numberOfEventIndicators="{N_EVENTS}">',
    ]
    lines += [_kind_element(k, model_id, sources) for k in kinds]
    lines.append("  <UnitDefinitions>")
    lines += [f"    <Unit name={quoteattr(u)}/>" for u in units]
    lines.append("  </UnitDefinitions>")
    lines.append('  <DefaultExperiment startTime="0.0" stopTime="2.5" tolerance="1e-08"/>')
    lines.append("  <ModelVariables>")
    lines += [_scalar(v, index_of) for v in variables_]
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    for tag, idx in (("Outputs", outputs), ("Derivatives", derivs),
                     ("InitialUnknowns", initial)):
        lines.append(f"    <{tag}>")
        lines += [f'      <Unknown index="{i}"/>' for i in idx]
        lines.append(f"    </{tag}>")
    lines += ["  </ModelStructure>", "</fmiModelDescription>"]
    return "\n".join(lines) + "\n"


def _description(robot) -> str:
    return (f"closed loop of robot '{robot.name}' (scarasim): rigid body, DC drives with "
            "armature inductance, PD/PID with feed-forward and anti-windup, +-Vs clamp")
