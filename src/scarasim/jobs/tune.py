"""A small optimiser over robot-file values (typically controller gains) for one scenario.

``tune(robot, scenario, keys, objective)`` minimizes a summary metric (e.g.
``max_path_deviation_mm``) over bounded values with scipy.optimize and reports the best values
found and the metric before and after.  The search runs in a unit box: each value is mapped
from its bounds linearly, or logarithmically when the lower bound is > 0 (gains spread over
decades).  A run that fails (diverges, leaves the robot's validation) scores ``FAILED_SCORE``;
the budget caps the number of simulations exactly.

Before the search each value is probed (moved by +-5 %): one whose move the objective does not
see (the quill's gains for an x-y path deviation) is frozen at the robot's value, since any
value would do for the objective and the search would drift it where other metrics suffer.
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
PROBE = 0.05  # the sensitivity probe moves each value by this fraction, both ways
# a probe changing the objective by less than this share of it is integration noise (at the
# default tolerances ~1e-8 on paper-3; a gain the objective sees moves it by > 1e-3 at 5 %)
INSENSITIVE_REL = 1e-5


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
    frozen: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def message(self) -> str:
        """The notes in one line ('' if none)."""
        return "; ".join(self.notes)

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
         budget: int = 60, seed: int = 0, maximize: bool = False, job=None,
         probe: float = PROBE, on_run: Callable[[], None] | None = None) -> TuneResult:
    """Minimize (or maximize) a summary metric of ``scenario`` over robot-file values.

    Parameters
    ----------
    robot : the starting Robot (its values are "before")
    scenario : sweep.Scenario (a paper case, a motion, a drilling job)
    keys : dotted keys; a list key (``controller.kp``) stands for all its entries
    objective : a summary metric, ``name`` or ``name.i`` (e.g. ``peak_current_a.1``)
    bounds : {key: (low, high)}; a list key's bounds apply to each entry; default the robot's
        value / 4 .. * 4
    method, budget, seed : see :func:`minimize_bounded`; budget counts simulations (the
        probe's included)
    probe : each value is first moved by this fraction both ways (two simulations); if the
        objective does not change (by :data:`INSENSITIVE_REL` of it), the value is frozen at
        the robot's.  0: no probe.
    on_run : called after each new simulation (a progress bar counts them)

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
    if not 0.0 <= probe < 1.0:
        raise InputError(f"probe must be >= 0 and < 1 (a fraction of each value); got {probe}")
    spans = resolve_bounds(robot, names, bounds or {})
    runs = _Runs(RunSetup(robot=robot, scenario=scenario, metrics=(objective,), job=job),
                 names, objective, -1.0 if maximize else 1.0, on_run)
    start = np.array([check_robot_key(robot, k) for k in names], float)
    start_row = runs.row(start)
    if start_row["status"] != "ok":
        raise ScarasimError(f"the scenario fails with the robot file's values, so there is "
                            f"nothing to start from: {start_row['error']}")
    frozen, notes = _freeze_unseen(runs, start, spans, probe, budget)
    free = [j for j in range(len(names)) if names[j] not in frozen]
    x_best = start.copy()
    if free:
        x_best, clipped = _search(runs, start, free, spans, method, budget, seed)
        if clipped:
            notes.insert(0, "the robot file's values lie outside the bounds: the search "
                         "started from them clipped into the bounds")
    best_row = runs.row(x_best)
    if runs.sign * start_row[objective] <= runs.score(x_best):  # the file's values beat all
        x_best, best_row = start, start_row
    return TuneResult(keys=tuple(names), bounds=tuple(spans), objective=objective,
                      method=method, x_start=tuple(float(v) for v in start),
                      f_start=float(start_row[objective]),
                      x_best=tuple(float(v) for v in x_best),
                      f_best=float(best_row[objective]), n_evaluations=len(runs.rows),
                      start_row=start_row, best_row=best_row, frozen=tuple(frozen),
                      notes=tuple(notes))


class _Runs:
    """The scenario's runs at value vectors, each simulated once (scipy revisits points; a
    simulation is deterministic)."""

    def __init__(self, setup: RunSetup, names: Sequence[str], objective: str, sign: float,
                 on_run: Callable[[], None] | None = None):
        self.setup, self.names, self.objective, self.sign = setup, list(names), objective, sign
        self.on_run = on_run
        self.rows: dict[str, dict] = {}

    def row(self, x) -> dict:
        values = dict(zip(self.names, (float(v) for v in x)))
        rid = run_id(values)
        if rid not in self.rows:
            self.rows[rid] = run_one(self.setup, Run(index=len(self.rows), run_id=rid,
                                                     values=tuple(values.items())))
            if self.on_run is not None:
                self.on_run()
        return self.rows[rid]

    def score(self, x) -> float:
        row = self.row(x)
        value = row[self.objective]
        ok = row["status"] == "ok" and math.isfinite(value)
        return self.sign * value if ok else FAILED_SCORE


def _freeze_unseen(runs: _Runs, start: np.ndarray, spans, probe: float,
                   budget: int) -> tuple[list[str], list[str]]:
    """The keys whose +-probe move leaves the objective unchanged, and the notes to say so."""
    n = len(start)
    if probe == 0.0:
        return [], []
    if budget < 2 + 2 * n:  # the start, two probes per value, one search step
        return [], [f"too small a budget to probe which values the objective sees "
                    f"({budget} simulations; the probe needs {2 * n} after the start and the "
                    f"search one more): every value is tuned"]
    f0 = runs.score(start)
    frozen = []
    for j, (lo, hi) in enumerate(spans):
        step = probe * abs(start[j]) if start[j] != 0 else probe * (hi - lo)
        changes = []
        for moved in (start[j] - step, start[j] + step):
            x = start.copy()
            x[j] = moved
            changes.append(abs(runs.score(x) - f0))  # a failed probe: FAILED_SCORE, seen
        if max(changes) <= INSENSITIVE_REL * abs(f0):
            frozen.append(runs.names[j])
    if not frozen:
        return [], []
    moves = "it moves" if len(frozen) == 1 else "each moves"
    return frozen, [f"frozen at the robot's values: {', '.join(frozen)} ({runs.objective} "
                    f"changes by less than {INSENSITIVE_REL:g} of its value when {moves} by "
                    f"{100 * probe:g} %)"]


def _search(runs: _Runs, start: np.ndarray, free: list[int], spans, method: str, budget: int,
            seed: int) -> tuple[np.ndarray, bool]:
    """The best point over the free values (the others at the start), and whether the start
    lay outside the bounds (the search then starts from it clipped)."""
    free_spans = [spans[j] for j in free]

    def full(x_free) -> np.ndarray:
        x = start.copy()
        x[free] = x_free
        return x

    # the search's first call is the start, already simulated: one more call than is left
    left = budget - len(runs.rows) + 1
    x_free, _, _ = minimize_bounded(lambda xf: runs.score(full(xf)), start[free], free_spans,
                                    method=method, budget=left, seed=seed)
    box = _UnitBox(free_spans)
    clipped = not np.allclose(box.to_values(box.to_unit(start[free])), start[free],
                              rtol=1e-12, atol=0.0)
    return full(x_free), clipped
