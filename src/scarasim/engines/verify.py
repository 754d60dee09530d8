"""scarasim against engines no one here wrote: Pinocchio (from the exported URDF) and MuJoCo
(from the exported MJCF).

:func:`run_checks` returns one :class:`Check` per comparison.  Each compares scarasim with an
engine over random states (seeded) or over a simulated run, and states the tolerance that the
comparison can reach (each justified where it is set: verify_rigid.py, verify_drives.py):

* forward kinematics at random configurations: the ``tool`` frame against ``robot.fk``;
* inverse dynamics at random states, rotor coupling off (Pinocchio RNEA, MuJoCo mj_inverse);
* forward dynamics at random states (Pinocchio ABA, MuJoCo mj_forward);
* a free passive motion over 1 s (drives off: zero current, the motors' friction stays),
  MuJoCo's RK4 against scarasim's dynamics integrated by DOP853;
* each paper case in closed loop: scarasim's PD, clamp and motor equations, written here in
  Python, stepped inside MuJoCo's RK4 around its rigid-body dynamics, against ``simulate``;
* a real plant's 4-DOF rigid body (payload, driven theta4, spline as a tendon) against both
  engines, from models built body by body (verify_plant.py; no rows for a robot without
  ``[drives.4]``);
* the drives against MuJoCo's own ``dcmotor`` actuator (resistance, inductance, motor constant,
  gear, on-board controller, voltage clamp): its equations at random states, and each paper case
  driven by it, with eta = 1 and the coupling off in scarasim;
* group "fmu" (not run by default; needs FMPy and a C compiler): the exported FMU validated and
  simulated by FMPy against ``simulate`` (fmu_verify.py), with the robot's own controller.

Rotor coupling is off in scarasim throughout (``rotor_coupling=False``): the engines model a
rotor as armature only.  Joint limits are disabled in MuJoCo (scarasim has no limit forces) and
its actuators are disabled except in the dcmotor rows.

``tamper(kind, text) -> text`` edits the exported URDF (kind "urdf") or MJCF ("mjcf") before the
engines load it: a hook for showing that the checks fail on a wrong model.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable

import numpy as np

from ..common.errors import ScarasimError
from .verify_base import FAIL, PASS, SKIPPED, Check, _Models, engines  # noqa: F401 (the API)
from .verify_drives import _closed_loop_rows, _dcmotor_rows
from .fmu_verify import fmu_rows
from .verify_plant import plant_rows
from .verify_rigid import _fk_rows, _forward_rows, _inverse_rows, _passive_row

GROUPS = ("fk", "inverse", "forward", "passive", "closed-loop", "dcmotor", "plant", "fmu")
#: Run when no groups are named: all but "fmu" (the exported FMU against FMPy, fmu_verify.py,
#: which needs FMPy and a C compiler; `scarasim verify --fmu` adds it).
DEFAULT_GROUPS = GROUPS[:-1]


def run_checks(robot, *, seed: int = 0, tamper: Callable[[str, str], str] | None = None,
               groups: Iterable[str] | None = None) -> list[Check]:
    """Compare scarasim with Pinocchio and MuJoCo; one :class:`Check` per comparison.

    Parameters
    ----------
    robot : Robot with [links], [drives] and [controller]
    seed : seed of the random states (the checks draw no other random numbers)
    tamper : optional ``f(kind, text) -> text`` applied to the exported URDF ("urdf") and MJCF
        ("mjcf") before the engines load them
    groups : subset of :data:`GROUPS` to run (default :data:`DEFAULT_GROUPS`)

    Raises
    ------
    EngineMissingError if Pinocchio or MuJoCo is missing; MissingDataError if the robot lacks
    dynamics or controller data.
    """
    robot.require_controller()
    groups = tuple(DEFAULT_GROUPS if groups is None else groups)
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        raise ScarasimError(f"unknown check group(s) {', '.join(unknown)}; "
                            f"allowed: {', '.join(GROUPS)}")
    pin = mujoco = models = None
    if set(groups) - {"fmu"}:  # the FMU rows need neither engine
        pin, mujoco = engines()
        models = _Models(robot, tamper, pin, mujoco)
    rng = np.random.default_rng(seed)
    rows: list[Check] = []
    steps = {"fk": lambda: _fk_rows(models, rng), "inverse": lambda: _inverse_rows(models, rng),
             "forward": lambda: _forward_rows(models, rng),
             "passive": lambda: [_passive_row(models, rng)],
             "closed-loop": lambda: _closed_loop_rows(models),
             "dcmotor": lambda: _dcmotor_rows(models, rng),
             "plant": lambda: plant_rows(robot, rng, pin, mujoco),
             "fmu": lambda: fmu_rows(robot, rng)}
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
