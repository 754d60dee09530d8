"""The `verify` rows of the FMU: the exported FMU checked and simulated by FMPy (an FMI 2.0
host with its own CVODE) against scarasim.

Rows: FMPy's ``validate_fmu`` (no problem allowed); the binary's right-hand side against
``kernel.rhs`` at random states (1e-12 relative: the C does the kernel's operations in the
kernel's order, so only rounding of sin/cos and of the quintic's powers differs); each paper
case, quintic and step, by FMPy's CVODE on the model-exchange FMU and (quintic) by the
co-simulation FMU's Runge-Kutta 4, against ``simulate``, within 1e-6 rad and 1e-8 m (the
targets of the issue; both solvers reach ~1e-9 rad, ~1e-10 m on the paper robot).  Without
FMPy or a C compiler the rows are skipped with a note saying what to install.
"""

from __future__ import annotations

import math
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from ..common.errors import ScarasimError
from .verify_base import FAIL, PASS, SKIPPED, Check

TOL_RHS = 1e-12  # relative
TOL_RAD, TOL_M = 1e-6, 1e-8
N_STATES = 200
ENGINE_ME = "FMPy CVode (model exchange)"
ENGINE_CS = "FMPy, FMU's RK4 (co-simulation)"


def fmu_rows(robot, rng) -> list[Check]:
    """The FMU's rows (skipped, with the reason, without FMPy or a C compiler)."""
    from . import fmu

    try:
        import fmpy
        from fmpy.validation import validate_fmu
    except ImportError:
        return [_skipped("FMPy is not installed: pip install 'scarasim[fmu]'")]
    with tempfile.TemporaryDirectory(prefix="scarasim-verify-fmu-") as tmp:
        path = Path(tmp) / "loop.fmu"
        try:
            names = fmu.build_fmu(robot, path, kind="both")
        except (fmu.CompilerMissingError, fmu.CompileError) as exc:
            return [_skipped(str(exc))]
        problems = validate_fmu(str(path))
        rows = [Check("FMU modelDescription", "FMPy validate_fmu", float(len(problems)), 0.0,
                      "problems", PASS if not problems else FAIL,
                      "; ".join(problems[:3]) or "FMI 2.0 schema, variables, model structure")]
        binary = next(n for n in names if n.startswith("binaries/"))
        with zipfile.ZipFile(path) as z:
            z.extract(binary, tmp)
        rows.append(_rhs_row(robot, fmu.CLoop(Path(tmp) / binary), rng))
        rows += _case_rows(robot, fmpy, path)
    return rows


def _skipped(note: str) -> Check:
    return Check("FMU", "FMPy", math.nan, 0.0, "", SKIPPED, note)


def _rhs_row(robot, cloop, rng) -> Check:
    from ..motion.reference import quintic
    from ..motion.scenarios import PAPER_CASES
    from ..sim import kernel

    P = kernel.pack(robot)
    c = PAPER_CASES["paper-3"]
    try:
        ref = quintic(robot, c.q_start, c.q_end, 1.5)
    except ScarasimError as exc:
        return Check("FMU right-hand side", "C (FMU binary)", math.nan, TOL_RHS, "relative",
                     SKIPPED, f"not run: paper-3 does not fit this robot ({exc})")
    par = np.concatenate([ref.q_start, ref.q_end, [1.5]])
    worst = 0.0
    dx_k = np.empty(kernel.NX)
    for _ in range(N_STATES):
        t = rng.uniform(-0.2, 1.8)
        x = np.concatenate([ref.q_start[:3] + rng.normal(0, 0.2, 3) * [1, 1, 0.01],
                            rng.normal(0, 1, 3) * [1, 1, 0.05], rng.normal(0, 3, 3),
                            rng.normal(0, 0.1, 3)])
        dx_c = cloop.rhs(t, x, P, par, 1)[0]
        kernel.rhs(t, x, P, ref.breaks, ref.coefs, dx_k)
        worst = max(worst, float(np.max(np.abs(dx_c - dx_k) / np.maximum(np.abs(dx_k), 1e-300))))
    return Check("FMU right-hand side", "C (FMU binary)", worst, TOL_RHS, "relative",
                 PASS if worst <= TOL_RHS else FAIL,
                 f"{N_STATES} random states and times against kernel.rhs (paper-3 quintic)")


def _case_rows(robot, fmpy, path) -> list[Check]:
    from ..motion.scenarios import PAPER_CASES

    rows = []
    runs = [(c, m, "ModelExchange") for m in ("quintic", "step") for c in PAPER_CASES]
    runs += [(c, "quintic", "CoSimulation") for c in PAPER_CASES]
    for case, mode, fmi_type in runs:
        me = fmi_type == "ModelExchange"
        name = f"FMU {case}" + ("" if mode == "quintic" else " step")
        rows.append(_case_row(robot, fmpy, path, case, mode, fmi_type, name,
                              ENGINE_ME if me else ENGINE_CS))
    return rows


def _case_row(robot, fmpy, path, case, mode, fmi_type, name, engine) -> Check:
    from ..common.errors import JointLimitError
    from ..motion.scenarios import PAPER_CASES, paper_reference
    from ..sim.simulation import simulate

    try:
        ref = paper_reference(robot, case, mode=mode)
    except JointLimitError as exc:
        return Check(name, engine, math.nan, TOL_RAD, "rad", SKIPPED,
                     f"not run: {case} does not fit this robot ({exc})")
    res = simulate(robot, ref, dt_out=1e-3)
    c = PAPER_CASES[case]
    start = {f"q0_{j + 1}": c.q_start[j] for j in range(4)}
    start.update({f"q1_{j + 1}": c.q_end[j] for j in range(4)})
    start["reference"] = 1 if mode == "quintic" else 2
    out = fmpy.simulate_fmu(str(path), fmi_type=fmi_type, solver="CVode",
                            relative_tolerance=1e-10, stop_time=float(res.t[-1]),
                            output_interval=1e-3, start_values=start,
                            output=["q1", "q2", "q3", "x", "y", "z"])
    rad, m = sample_errors(out, res)
    ok = rad <= TOL_RAD and m <= TOL_M
    how = "CVODE rtol 1e-10" if fmi_type == "ModelExchange" else "cs_step 1e-5 s"
    return Check(name, engine, rad, TOL_RAD, "rad", PASS if ok else FAIL,
                 f"{how}; q1, q2 in rad; q3 and the tool x, y, z differ by at most {m:.2g} m "
                 f"(tolerance {TOL_M:g} m); scarasim.simulate with the robot file's controller")


def sample_errors(out, res) -> tuple[float, float]:
    """Largest differences (rad over q1, q2; m over q3, x, y, z) between an FMPy result and a
    scarasim Result at the Result's times (at an event time FMPy's last row counts)."""
    t_all = out["time"]
    t, first_rev = np.unique(t_all[::-1], return_index=True)
    keep = len(t_all) - 1 - first_rev

    def worst(names):
        return max(float(np.max(np.abs(np.interp(res.t, t, out[n][keep]) - res[n])))
                   for n in names)

    return worst(("q1", "q2")), worst(("q3", "x", "y", "z"))
