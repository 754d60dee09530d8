"""A small optimiser over robot-file values (typically controller gains) for one scenario.

``tune(robot, scenario, keys, objective)`` minimizes a summary metric (e.g.
``max_path_deviation_mm``) over bounded values with scipy.optimize and reports the best values
found and the metric before and after.  The search runs in a unit box: each value is mapped
from its bounds linearly, or logarithmically when the lower bound is > 0 (gains spread over
decades).  A run that fails (diverges, leaves the robot's validation) scores ``FAILED_SCORE``;
the budget caps the number of simulations exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..common.errors import InputError, ScarasimError
from .sweep import Run, RunSetup, Scenario, check_robot_key, expand_metric, run_id, run_one
from .sweep.study import _metric_catalog

METHODS = ("powell", "nelder-mead", "l-bfgs-b", "de")
FAILED_SCORE = 1e12  # a failed run's objective: worse than any real one, finite for scipy
DEFAULT_SPAN = 4.0  # default bounds: the robot's value / 4 .. * 4


class _BudgetSpent(Exception):
    pass


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.  ``x_start`` is the robot file's values (clipped into the
    bounds to start the search), ``f_start`` the objective there, ``x_best``/``f_best`` the
    best found; ``summary_*`` the scenario's summaries at both."""

    keys: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    objective: str
    method: str
    x_start: tuple[float, ...]
    f_start: float
    x_best: tuple[float, ...]
    f_best: float
    n_evaluations: int
    start_row: Mapping[str, Any]
    best_row: Mapping[str, Any]
    message: str = ""

    @property
    def improvement(self) -> float:
        """Relative change of the objective, (f_best - f_start) / |f_start|."""
        return (self.f_best - self.f_start) / abs(self.f_start) if self.f_start else 0.0


def expand_keys(robot, keys: Sequence[str]) -> list[str]:
    """Dotted keys with lists expanded: ``controller.kp`` -> ``controller.kp.1`` .. ``.3``.

    >>> from scarasim import load_robot
    >>> expand_keys(load_robot("paper"), ["controller.kp", "controller.kd.2"])
    ['controller.kp.1', 'controller.kp.2', 'controller.kp.3', 'controller.kd.2']
    """
    out: list[str] = []
    data = robot.to_dict()
    for key in keys:
        node: Any = data
        for part in key.split("."):
            if isinstance(node, dict) and part in node:
                node = node[part]
            elif isinstance(node, list) and part.isdigit() and 1 <= int(part) <= len(node):
                node = node[int(part) - 1]
            else:
                node = None
                break
        names = ([f"{key}.{i}" for i in range(1, len(node) + 1)] if isinstance(node, list)
                 else [key])
        for name in names:
            check_robot_key(robot, name)
            if name in out:
                raise InputError(f"--params: '{name}' is given twice")
            out.append(name)
    if not out:
        raise InputError("--params: give at least one key, e.g. controller.kp,controller.kd")
    return out


def parse_bounds(texts: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``KEY=LOW:HIGH`` items (comma- or space-separated) as {key: (low, high)}.

    >>> parse_bounds(["controller.kp=100:5000,controller.kd.3=10:200"])
    {'controller.kp': (100.0, 5000.0), 'controller.kd.3': (10.0, 200.0)}
    """
    out: dict[str, tuple[float, float]] = {}
    for text in texts:
        for item in filter(None, (s.strip() for s in text.split(","))):
            key, eq, span = item.partition("=")
            low, colon, high = span.partition(":")
            try:
                lo, hi = float(low), float(high)
            except ValueError:
                lo = hi = math.nan
            if not (eq and colon and key) or not (math.isfinite(lo) and math.isfinite(hi)):
                raise InputError(f"--bounds '{item}': expected KEY=LOW:HIGH with two numbers, "
                                 "e.g. controller.kp=100:5000")
            if not lo < hi:
                raise InputError(f"--bounds '{item}': empty range, LOW must be < HIGH")
            out[key.strip()] = (lo, hi)
    return out


def resolve_bounds(robot, keys: Sequence[str], given: Mapping[str, tuple[float, float]]
                   ) -> list[tuple[float, float]]:
    """Bounds per expanded key: the most specific given (``controller.kp.1`` over
    ``controller.kp``), else the robot's value / 4 .. * 4."""
    for k in given:
        if not any(key == k or key.startswith(k + ".") for key in keys):
            raise InputError(f"--bounds names '{k}', which is not among --params "
                             f"({', '.join(keys)})")
    out = []
    for key in keys:
        parts = key.split(".")
        match = next((given[".".join(parts[:n])] for n in range(len(parts), 0, -1)
                      if ".".join(parts[:n]) in given), None)
        if match is None:
            value = check_robot_key(robot, key)
            if value <= 0:
                raise InputError(f"'{key}' is {value:g} in the robot file: give --bounds "
                                 f"{key}=LOW:HIGH")
            match = (value / DEFAULT_SPAN, value * DEFAULT_SPAN)
        out.append((float(match[0]), float(match[1])))
    return out


class _UnitBox:
    """Maps the unit box [0, 1]^n onto the bounds (log where the lower bound is > 0)."""

    def __init__(self, bounds: Sequence[tuple[float, float]]):
        self.lo = np.array([b[0] for b in bounds], float)
        self.hi = np.array([b[1] for b in bounds], float)
        self.log = self.lo > 0

    def to_values(self, u) -> np.ndarray:
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        lin = self.lo + u * (self.hi - self.lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            geo = np.exp(np.log(self.lo) + u * np.log(self.hi / self.lo))
        return np.where(self.log, geo, lin)

    def to_unit(self, x) -> np.ndarray:
        x = np.clip(np.asarray(x, float), self.lo, self.hi)
        lin = (x - self.lo) / (self.hi - self.lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            geo = np.log(x / self.lo) / np.log(self.hi / self.lo)
        return np.where(self.log, geo, lin)


def minimize_bounded(fun: Callable[[np.ndarray], float], x0, bounds, *, method: str = "powell",
                     budget: int = 60, seed: int = 0):
    """Minimize ``fun`` over the box ``bounds`` with at most ``budget`` calls of ``fun``.

    Returns (x_best, f_best, n_calls): the best point seen (x0 included).  The search runs in
    the unit box of :class:`_UnitBox`; ``method`` is one of powell, nelder-mead, l-bfgs-b
    (finite differences) or de (scipy's differential evolution, seeded).

    >>> x, f, n = minimize_bounded(lambda v: (v[0] - 3.0) ** 2, [1.0], [(0.0, 10.0)],
    ...                            budget=40)
    >>> round(float(x[0]), 4), n <= 40
    (3.0, True)
    """
    from scipy import optimize

    if method not in METHODS:
        raise InputError(f"method '{method}': allowed {', '.join(METHODS)}")
    if int(budget) < 1:
        raise InputError(f"budget must be >= 1 evaluation; got {budget}")
    box = _UnitBox(bounds)
    best = {"f": math.inf, "x": None, "n": 0}

    def call(x: np.ndarray) -> float:
        if best["n"] >= budget:
            raise _BudgetSpent
        best["n"] += 1
        f = float(fun(x))
        f = f if math.isfinite(f) else FAILED_SCORE
        if f < best["f"]:
            best.update(f=f, x=x)
        return f

    def scored(u) -> float:
        return call(box.to_values(u))

    u0 = box.to_unit(x0)
    unit = [(0.0, 1.0)] * len(u0)
    try:  # x0 itself first (not its round trip through the unit box: the same run, cached)
        call(np.clip(np.asarray(x0, float), box.lo, box.hi))
        if method == "de":
            n = len(u0)
            popsize = max(2, min(10, (budget - 1) // max(1, 4 * n)))
            maxiter = max(1, (budget - 1) // (popsize * n) - 1)
            optimize.differential_evolution(scored, unit, x0=u0, seed=seed, popsize=popsize,
                                            maxiter=maxiter, polish=False, tol=0.0)
        elif method == "l-bfgs-b":
            optimize.minimize(scored, u0, method="L-BFGS-B", bounds=unit,
                              options={"maxfun": budget, "eps": 1e-3})
        elif method == "nelder-mead":
            optimize.minimize(scored, u0, method="Nelder-Mead", bounds=unit,
                              options={"maxfev": budget, "xatol": 1e-4, "fatol": 0.0,
                                       "initial_simplex": _simplex(u0)})
        else:
            optimize.minimize(scored, u0, method="Powell", bounds=unit,
                              options={"maxfev": budget, "xtol": 1e-4, "ftol": 1e-9})
    except _BudgetSpent:
        pass
    return best["x"], best["f"], best["n"]


def _simplex(u0: np.ndarray) -> np.ndarray:
    """A starting simplex spanning a quarter of the unit box from u0 (scipy's default, 5 % of
    u0, is tiny near the box's lower edge)."""
    pts = [u0]
    for j in range(len(u0)):
        p = u0.copy()
        p[j] = u0[j] + 0.25 if u0[j] <= 0.75 else u0[j] - 0.25
        pts.append(p)
    return np.array(pts)


def tune(robot, scenario: Scenario, keys: Sequence[str], objective: str, *,
         bounds: Mapping[str, tuple[float, float]] | None = None, method: str = "powell",
         budget: int = 60, seed: int = 0, maximize: bool = False, job=None) -> TuneResult:
    """Minimize (or maximize) a summary metric of ``scenario`` over robot-file values.

    Parameters
    ----------
    robot : the starting Robot (its values are "before")
    scenario : sweep.Scenario (a paper case, a motion, a drilling job)
    keys : dotted keys; a list key (``controller.kp``) stands for all its entries
    objective : a summary metric, ``name`` or ``name.i`` (e.g. ``peak_current_a.1``)
    bounds : {key: (low, high)}; a list key's bounds apply to each entry; default the robot's
        value / 4 .. * 4
    method, budget, seed : see :func:`minimize_bounded`; budget counts simulations

    Returns
    -------
    TuneResult
    """
    robot.require_controller()
    names = expand_keys(robot, keys)
    catalog = _metric_catalog(robot, scenario, job)
    cols = expand_metric(objective, catalog, where="--objective")
    if len(cols) != 1:
        raise InputError(f"--objective '{objective}' has {len(cols)} entries (one per motor); "
                         f"pick one: {', '.join(cols)}")
    spans = resolve_bounds(robot, names, bounds or {})
    setup = RunSetup(robot=robot, scenario=scenario, metrics=(objective,), job=job)
    sign = -1.0 if maximize else 1.0
    rows: dict[str, dict] = {}

    def evaluate(x) -> dict:
        values = dict(zip(names, (float(v) for v in x)))
        rid = run_id(values)
        if rid not in rows:  # scipy revisits points; a simulation is deterministic
            rows[rid] = run_one(setup, Run(index=len(rows), run_id=rid,
                                           values=tuple(values.items())))
        return rows[rid]

    def score(x) -> float:
        row = evaluate(x)
        value = row[objective]
        return sign * value if row["status"] == "ok" and math.isfinite(value) else FAILED_SCORE

    start = [check_robot_key(robot, k) for k in names]
    start_row = evaluate(start)
    if start_row["status"] != "ok":
        raise ScarasimError(f"the scenario fails with the robot file's values, so there is "
                            f"nothing to start from: {start_row['error']}")
    x_best, f_best, n = minimize_bounded(score, start, spans, method=method, budget=budget,
                                         seed=seed)
    best_row = evaluate(x_best)
    x_search_start = _UnitBox(spans).to_values(_UnitBox(spans).to_unit(start))
    clipped = not np.allclose(x_search_start, start, rtol=1e-12, atol=0.0)
    if sign * start_row[objective] <= f_best:  # the file's values beat everything seen
        x_best, best_row = np.array(start, float), start_row
    message = ("the robot file's values lie outside the bounds: the search started from them "
               "clipped into the bounds" if clipped else "")
    return TuneResult(keys=tuple(names), bounds=tuple(spans), objective=objective,
                      method=method, x_start=tuple(start), f_start=float(start_row[objective]),
                      x_best=tuple(float(v) for v in x_best),
                      f_best=float(best_row[objective]), n_evaluations=len(rows),
                      start_row=start_row, best_row=best_row, message=message)
