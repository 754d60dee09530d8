"""Design studies: the closed loop run many times over robot-file values, locally or on Dask.

A study file (TOML) names the robot, the scenario, the parameters to vary and the metrics to
collect::

    [study]
    name = "gear_vs_gain"
    robot = "paper"                  # preset name or robot file (relative to the study file)
    method = "grid"                  # grid: every combination; list: row i of every
                                     # parameter; random: uniform samples (seeded)
    metrics = ["max_path_deviation_mm", "peak_current_a.1", "supply_energy_j"]

    [scenario]
    kind = "paper"                   # paper | motion | drilling
    case = "paper-3"

    [[parameter]]
    key = "drives.1.gear_ratio"      # any numeric robot-file value by its dotted key
    values = [45, 90, 180]

    [[parameter]]
    key = "controller.kp.1"          # lists are indexed from 1, as joints are
    range = [150, 2400]
    num = 5
    scale = "log"

:func:`load_study` validates all of it before any run (unknown keys, empty ranges, non-numeric
values, keys the robot does not have, unknown metrics), naming the file, the key, the value and
what is allowed.  :func:`run_study` computes the runs on a local process pool or an existing
Dask scheduler and streams one row per run (the varied values, the metrics, ``status`` "ok" or
"failed" and the ``error`` text) to ``DIR/results.parquet``.

Crash safety: each finished chunk of runs is written at once as ``DIR/parts/part-*.parquet``
(temporary name, then rename), and the parts are folded into ``DIR/results.parquet`` (again
renamed into place) every couple of seconds and at the end, after which the folded parts are
deleted.  A SIGKILL at any moment leaves every run whose result reached the study process in
``results.parquet`` or in a part file; :func:`read_results` merges both, and ``resume=True``
computes only the runs whose id (a hash of the parameter values) is missing.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import socket
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..common.errors import InputError, ScarasimError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 only
    import tomli as tomllib

METHODS = ("grid", "list", "random")
SCALES = ("linear", "log")
SCENARIO_KINDS = ("paper", "motion", "drilling")
STUDY_TABLES = ("study", "scenario", "parameter")
STUDY_KEYS = ("name", "description", "robot", "method", "samples", "seed", "metrics")
PARAMETER_KEYS = ("key", "values", "range", "num", "scale")
_COMMON_SCENARIO_KEYS = ("kind", "mode", "t_move", "t_end", "dt_out", "rotor_coupling")
SCENARIO_KEYS = {
    "paper": _COMMON_SCENARIO_KEYS + ("case",),
    "motion": _COMMON_SCENARIO_KEYS + ("from", "to", "from_pose", "to_pose", "elbow", "deg"),
    "drilling": ("kind", "job"),
}
#: Collected when a study names no metrics (list metrics expand to one column per motor).
DEFAULT_METRICS = ("max_path_deviation_mm", "max_tool_error_mm", "peak_current_a",
                   "supply_energy_j", "settling_time_s")
#: Columns every results table has besides the parameters and the metrics.
RUN_COLUMNS = ("run_id", "index", "status", "error", "wall_time_s", "computed_at", "worker")
MAX_RUNS = 1_000_000
DASK_CONNECT_TIMEOUT_S = 10.0  # give up on an unreachable scheduler after this long
WORKER_START_S = 1.5  # a spawned worker's start: imports and the kernels from numba's cache
AUTO_PROBE_RUNS = 2  # runs timed in-process before deciding how many processes to start
CONSOLIDATE_EVERY_S = 2.0  # how often the part files are folded into results.parquet
RESULTS_FILE = "results.parquet"
PARTS_DIR = "parts"
STUDY_RECORD = "study.json"
LOCK_FILE = ".lock"


class StudyError(InputError):
    """A study file is malformed, or a study folder does not match the study."""


# --------------------------------------------------------------------------- the study


@dataclass(frozen=True)
class Parameter:
    """One varied robot-file value: explicit ``values``, or a ``low``..``high`` range sampled
    with ``num`` points (grid) or at random (random), on a linear or log scale."""

    key: str
    values: tuple[float, ...] | None = None
    low: float | None = None
    high: float | None = None
    num: int | None = None
    scale: str = "linear"


@dataclass(frozen=True)
class Scenario:
    """What one run simulates.

    ``kind`` "paper": a paper case (``case``, ``mode``, ``t_move``, ``t_end``, s);
    "motion": a quintic (or step) between two joint configurations ``q_from``, ``q_to``
    (rad, rad, m, rad) or two tool poses ``pose_from``, ``pose_to`` (x, y, z in m, phi in rad)
    solved by IK on the run's robot with ``elbow``; "drilling": the job file ``job_path``
    (scarasim.drilling).  ``dt_out`` (s) spaces the output samples the metrics are read off.
    """

    kind: str = "paper"
    case: str = "paper-3"
    mode: str = "quintic"
    t_move: float = 1.5
    t_end: float = 2.5
    dt_out: float = 1e-3
    rotor_coupling: bool = True
    q_from: tuple[float, ...] | None = None
    q_to: tuple[float, ...] | None = None
    pose_from: tuple[float, ...] | None = None
    pose_to: tuple[float, ...] | None = None
    elbow: str = "pos"
    job_path: str | None = None

    def describe(self) -> str:
        if self.kind == "paper":
            return f"{self.case} ({self.mode})"
        if self.kind == "drilling":
            return f"drilling job {self.job_path}"
        ends = ("poses" if self.pose_from is not None else "configurations")
        return f"motion between two {ends} ({self.mode}, {self.t_move:g} s)"


@dataclass(frozen=True)
class Run:
    """One planned run: its place in the plan, its id (a hash of the values) and the values."""

    index: int
    run_id: str
    values: tuple[tuple[str, float], ...]

    def as_dict(self) -> dict[str, float]:
        return dict(self.values)


@dataclass(frozen=True)
class RunSetup:
    """Everything a worker needs besides the runs (picklable: it travels to the workers)."""

    robot: Any  # the base Robot
    scenario: Scenario
    metrics: tuple[str, ...]
    job: Any = None  # a loaded drilling job, for kind "drilling"


@dataclass(frozen=True)
class Study:
    """A validated study file.  ``metrics`` are expanded (``peak_current_a`` becomes
    ``peak_current_a.1`` .. ``.3``)."""

    path: str
    name: str
    description: str
    robot: Any
    robot_ref: str
    scenario: Scenario
    parameters: tuple[Parameter, ...]
    metrics: tuple[str, ...]
    method: str = "grid"
    samples: int | None = None
    seed: int = 0
    text: str = field(default="", repr=False)
    job: Any = field(default=None, repr=False)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.parameters)

    @property
    def setup(self) -> RunSetup:
        return RunSetup(robot=self.robot, scenario=self.scenario, metrics=self.metrics,
                        job=self.job)

    def record(self) -> dict[str, Any]:
        """A JSON-ready description of everything that decides the results (study.json)."""
        rec = {
            "name": self.name, "description": self.description, "study_file": self.path,
            "robot": self.robot_ref, "robot_data": self.robot.to_dict(),
            "scenario": asdict(self.scenario), "method": self.method, "samples": self.samples,
            "seed": self.seed, "parameters": [asdict(p) for p in self.parameters],
            "metrics": list(self.metrics),
        }
        if self.scenario.kind == "drilling" and self.scenario.job_path:
            with open(self.scenario.job_path, "rb") as fh:
                rec["job_sha256"] = hashlib.sha256(fh.read()).hexdigest()
        return rec

    @property
    def fingerprint(self) -> str:
        rec = self.record()
        rec.pop("study_file")
        rec.pop("description")
        return hashlib.sha256(_canonical_json(rec).encode()).hexdigest()[:16]


def _canonical_json(value) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def run_id(values: Mapping[str, float]) -> str:
    """Stable id of a run: a hash of its parameter values (order of the keys ignored).

    >>> run_id({"controller.kp.1": 600, "drives.1.gear_ratio": 90.0})
    '72c613a7bc80fa52'
    >>> run_id({"drives.1.gear_ratio": 90, "controller.kp.1": 600.0})
    '72c613a7bc80fa52'
    """
    canon = _canonical_json(sorted((k, repr(float(v))) for k, v in values.items()))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------- loading


class _StudyChecker:
    """Checks values of a parsed study file; every message names file, key, value, allowed."""

    def __init__(self, path: str):
        self.path = path

    def fail(self, where: str, message: str) -> StudyError:
        return StudyError(f"{self.path}: {where}: {message}")

    def only_keys(self, table: Mapping, where: str, allowed: Sequence[str]) -> None:
        for key in table:
            if key not in allowed:
                raise StudyError(f"{self.path}: unknown key '{key}' in {where}; "
                                 f"allowed: {', '.join(allowed)}")

    def number(self, table: Mapping, where: str, key: str, default=None, *,
               positive: bool = False) -> float:
        value = table.get(key, default)
        if value is None:
            raise self.fail(f"{where} {key}", "missing: a number is required")
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise self.fail(f"{where} {key} = {value!r}", "must be a finite number")
        if positive and not value > 0:
            raise self.fail(f"{where} {key} = {value!r}", "must be > 0")
        return float(value)

    def integer(self, table: Mapping, where: str, key: str, default=None, *,
                minimum: int = 0) -> int:
        value = table.get(key, default)
        if value is None:
            raise self.fail(f"{where} {key}", f"missing: an integer >= {minimum} is required")
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(f"{where} {key} = {value!r}", f"must be an integer >= {minimum}")
        return value

    def string(self, table: Mapping, where: str, key: str, default: str,
               choices: Sequence[str] | None = None) -> str:
        value = table.get(key, default)
        if not isinstance(value, str) or (choices is not None and value not in choices):
            allowed = f"one of {', '.join(choices)}" if choices else "a string"
            raise self.fail(f"{where} {key} = {value!r}", f"must be {allowed}")
        return value

    def boolean(self, table: Mapping, where: str, key: str, default: bool) -> bool:
        value = table.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(f"{where} {key} = {value!r}", "must be true or false")
        return value

    def vector(self, table: Mapping, where: str, key: str, n: int, what: str):
        value = table.get(key)
        if value is None:
            return None
        if (not isinstance(value, list) or len(value) != n
                or any(isinstance(x, bool) or not isinstance(x, (int, float))
                       or not math.isfinite(x) for x in value)):
            raise self.fail(f"{where} {key} = {value!r}", f"must be {n} finite numbers ({what})")
        return tuple(float(x) for x in value)


def load_study(path: str | os.PathLike) -> Study:
    """Read and validate a study file; raises :class:`StudyError` (a ScarasimError) naming the
    file, the key, the value and what is allowed.  Nothing is simulated except a tiny probe of
    the paper robot that lists the summary's metrics."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(f"{path}: cannot read the study file: "
                         f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{path}: not valid TOML: {exc}") from None
    return study_from_dict(data, path=str(path), text=text)


def study_from_dict(data: Mapping[str, Any], *, path: str = "<study>", text: str = "") -> Study:
    """Validate a parsed study (see :func:`load_study`)."""
    from ..model.robot import load_robot

    chk = _StudyChecker(path)
    base_dir = Path(path).parent if path != "<study>" else Path(".")
    chk.only_keys(data, "the study file (top level)", STUDY_TABLES)
    if not isinstance(data.get("study", {}), dict):
        raise chk.fail("[study]", "must be a table")
    st = data.get("study", {})
    chk.only_keys(st, "[study]", STUDY_KEYS)
    name = chk.string(st, "[study]", "name", Path(path).stem)
    description = chk.string(st, "[study]", "description", "")
    scenario, job = _load_scenario(chk, data.get("scenario"), base_dir)
    if job is not None and "robot" not in st:  # a drilling study varies the job's robot
        robot, robot_ref = job.robot, f"the job's ({job.robot.name})"
    else:
        robot_ref = chk.string(st, "[study]", "robot", "paper")
        local = base_dir / robot_ref
        try:
            robot = load_robot(local if local.is_file() else robot_ref)
            robot.require_controller()
        except ScarasimError as exc:
            raise chk.fail(f"[study] robot = {robot_ref!r}", str(exc)) from None
    method = chk.string(st, "[study]", "method", "grid", METHODS)
    samples = None
    if method == "random":
        samples = chk.integer(st, "[study]", "samples", minimum=1)
    elif "samples" in st:
        raise chk.fail("[study] samples", f"only with method = 'random' (method is '{method}')")
    seed = chk.integer(st, "[study]", "seed", 0, minimum=0)
    parameters = _load_parameters(chk, data.get("parameter"), robot, method)
    catalog = _metric_catalog(robot, scenario, job)
    metrics = _load_metrics(chk, st.get("metrics", list(DEFAULT_METRICS)), catalog)
    study = Study(path=path, name=name, description=description, robot=robot,
                  robot_ref=robot_ref, scenario=scenario, parameters=parameters, metrics=metrics,
                  method=method, samples=samples, seed=seed, text=text, job=job)
    n = planned_count(study)
    if n > MAX_RUNS:
        raise chk.fail("[[parameter]]", f"the plan has {n} runs; at most {MAX_RUNS} allowed")
    return study


def _load_scenario(chk: _StudyChecker, sc, base_dir: Path) -> tuple[Scenario, Any]:
    from ..motion import scenarios

    if sc is None:
        raise chk.fail("[scenario]", "missing: give kind = 'paper' (with case), 'motion' "
                       "or 'drilling'")
    if not isinstance(sc, dict):
        raise chk.fail("[scenario]", "must be a table")
    kind = chk.string(sc, "[scenario]", "kind", "paper", SCENARIO_KINDS)
    chk.only_keys(sc, f"[scenario] (kind '{kind}')", SCENARIO_KEYS[kind])
    if kind == "drilling":
        job_ref = chk.string(sc, "[scenario]", "job", "")
        if not job_ref:
            raise chk.fail("[scenario] job", "missing: the drilling job file")
        try:
            from . import drilling
        except ImportError:
            raise chk.fail("[scenario] kind = 'drilling'", "this scarasim has no drilling "
                           "module (scarasim.drilling)") from None
        job_path = base_dir / job_ref if (base_dir / job_ref).is_file() else Path(job_ref)
        try:
            job = drilling.load_job(job_path)
        except ScarasimError as exc:
            raise chk.fail(f"[scenario] job = {job_ref!r}", str(exc)) from None
        return Scenario(kind="drilling", job_path=str(job_path)), job

    where = "[scenario]"
    mode = chk.string(sc, where, "mode", "quintic", scenarios.MODES)
    rotor_coupling = chk.boolean(sc, where, "rotor_coupling", True)
    dt_out = chk.number(sc, where, "dt_out", 1e-3, positive=True)
    if kind == "paper":
        case = chk.string(sc, where, "case", "paper-3", tuple(scenarios.PAPER_CASES))
        t_move = chk.number(sc, where, "t_move", scenarios.T_MOVE, positive=True)
        t_end = chk.number(sc, where, "t_end", scenarios.T_END, positive=True)
        if mode == "quintic" and t_move > t_end:
            raise chk.fail(f"{where} t_move = {t_move:g}", f"longer than t_end = {t_end:g} s")
        if dt_out >= t_end:
            raise chk.fail(f"{where} dt_out = {dt_out:g}", f"must be < t_end = {t_end:g} s")
        return Scenario(kind="paper", case=case, mode=mode, t_move=t_move, t_end=t_end,
                        dt_out=dt_out, rotor_coupling=rotor_coupling), None

    deg = chk.boolean(sc, where, "deg", False)
    q_from = chk.vector(sc, where, "from", 4, "theta1, theta2, d3, theta4")
    q_to = chk.vector(sc, where, "to", 4, "theta1, theta2, d3, theta4")
    p_from = chk.vector(sc, where, "from_pose", 4, "x, y, z, phi")
    p_to = chk.vector(sc, where, "to_pose", 4, "x, y, z, phi")
    for a, b in (("from", "from_pose"), ("to", "to_pose")):
        if (sc.get(a) is None) == (sc.get(b) is None):
            raise chk.fail(where, f"give exactly one of {a} (joint values) and {b} "
                           "(x, y, z, phi of the tool)")
    if deg:
        rad = math.pi / 180.0
        q_from = q_from and (q_from[0] * rad, q_from[1] * rad, q_from[2], q_from[3] * rad)
        q_to = q_to and (q_to[0] * rad, q_to[1] * rad, q_to[2], q_to[3] * rad)
        p_from = p_from and (*p_from[:3], p_from[3] * rad)
        p_to = p_to and (*p_to[:3], p_to[3] * rad)
    elbow = chk.string(sc, where, "elbow", "pos", ("pos", "neg"))
    t_move = chk.number(sc, where, "t_move", 1.5, positive=True)
    t_end = chk.number(sc, where, "t_end", t_move + 1.0, positive=True)
    if mode == "quintic" and t_move > t_end:
        raise chk.fail(f"{where} t_move = {t_move:g}", f"longer than t_end = {t_end:g} s")
    if dt_out >= t_end:
        raise chk.fail(f"{where} dt_out = {dt_out:g}", f"must be < t_end = {t_end:g} s")
    return Scenario(kind="motion", mode=mode, t_move=t_move, t_end=t_end, dt_out=dt_out,
                    rotor_coupling=rotor_coupling, q_from=q_from, q_to=q_to, pose_from=p_from,
                    pose_to=p_to, elbow=elbow), None


def _load_parameters(chk: _StudyChecker, raw, robot, method: str) -> tuple[Parameter, ...]:
    if raw is None:
        raise chk.fail("[[parameter]]", "missing: add at least one [[parameter]] table with "
                       "key and values (or range)")
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise chk.fail("[[parameter]]", "must be one or more [[parameter]] tables")
    params: list[Parameter] = []
    for n, table in enumerate(raw, start=1):
        if not isinstance(table, dict):
            raise chk.fail(f"[[parameter]] {n}", "must be a table")
        where = f"[[parameter]] {n}"
        chk.only_keys(table, where, PARAMETER_KEYS)
        key = table.get("key")
        if not isinstance(key, str) or not key:
            raise chk.fail(f"{where} key", f"missing or not a string ({key!r}): a dotted "
                           "robot-file key such as drives.1.gear_ratio or controller.kp.1")
        where = f"[[parameter]] {n} (key '{key}')"
        if key in RUN_COLUMNS or any(p.key == key for p in params):
            raise chk.fail(where, "the key is given twice" if key not in RUN_COLUMNS
                           else f"'{key}' is a reserved column name")
        current = check_robot_key(robot, key, where=f"{chk.path}: {where}")
        params.append(_load_parameter(chk, table, key, where, method, current))
    if method == "list":
        lengths = {p.key: len(p.values) for p in params}
        if len(set(lengths.values())) > 1:
            shown = ", ".join(f"{k}: {v}" for k, v in lengths.items())
            raise chk.fail("[[parameter]]", f"method 'list' needs the same number of values "
                           f"for every parameter; got {shown}")
    return tuple(params)


def _load_parameter(chk: _StudyChecker, table: Mapping, key: str, where: str, method: str,
                    current: float) -> Parameter:
    has_values, has_range = "values" in table, "range" in table
    if has_values == has_range:
        need = "range = [low, high]" if method == "random" else \
            "values = [...] or range = [low, high] with num"
        raise chk.fail(where, f"give exactly one of values and range ({need})")
    scale = chk.string(table, where, "scale", "linear", SCALES)
    if has_values:
        if method == "random":
            raise chk.fail(f"{where} values", "method 'random' samples a range: give "
                           "range = [low, high] instead")
        if "num" in table or "scale" in table:
            raise chk.fail(where, "num and scale go with range, not with values")
        values = table["values"]
        if not isinstance(values, list) or not values:
            raise chk.fail(f"{where} values = {values!r}", "must be a non-empty list of numbers")
        out = []
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise chk.fail(f"{where} values: {v!r}", "not a finite number; every value "
                               f"must be a number (the robot's is {current:g})")
            out.append(float(v))
        dup = sorted({v for v in out if out.count(v) > 1})
        if dup and method == "grid":
            raise chk.fail(f"{where} values", f"{', '.join(f'{v:g}' for v in dup)} given "
                           "more than once")
        return Parameter(key=key, values=tuple(out))
    rng = table["range"]
    if (not isinstance(rng, list) or len(rng) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float))
                   or not math.isfinite(v) for v in rng)):
        raise chk.fail(f"{where} range = {rng!r}", "must be [low, high], two finite numbers")
    low, high = float(rng[0]), float(rng[1])
    if not low < high:
        raise chk.fail(f"{where} range = {rng!r}", "empty range: low must be < high")
    if scale == "log" and low <= 0:
        raise chk.fail(f"{where} range = {rng!r}", "scale 'log' needs low > 0")
    if method == "random":
        if "num" in table:
            raise chk.fail(f"{where} num", "method 'random' draws [study] samples values; "
                           "num goes with method 'grid'")
        return Parameter(key=key, low=low, high=high, scale=scale)
    if method == "list":
        raise chk.fail(f"{where} range", "method 'list' takes values = [...] (one per run)")
    num = chk.integer(table, where, "num", minimum=2)
    return Parameter(key=key, values=_spaced(low, high, num, scale), low=low, high=high,
                     num=num, scale=scale)


def _spaced(low: float, high: float, num: int, scale: str) -> tuple[float, ...]:
    """num values from low to high, linear or geometric, rounded to 12 significant digits (so
    that 1000 is 1000 and not 999.9999999999998: the values name the runs)."""
    import numpy as np

    raw = np.geomspace(low, high, num) if scale == "log" else np.linspace(low, high, num)
    return tuple(float(f"{v:.12g}") for v in raw)


def check_robot_key(robot, key: str, *, where: str = "") -> float:
    """The robot's current value at a dotted key; StudyError if the key does not name a
    numeric robot-file value (the message lists what is there).

    >>> from scarasim import load_robot
    >>> check_robot_key(load_robot("paper"), "drives.1.gear_ratio")
    90.0
    """
    from ..common.errors import RobotFileError

    prefix = f"{where}: " if where else ""
    node: Any = robot.to_dict()
    walked: list[str] = []
    for part in key.split("."):
        here = ".".join(walked) or "the robot file"
        if isinstance(node, dict):
            if part not in node:
                have = [k for k in node if k not in ("name", "description")]
                raise StudyError(f"{prefix}robot '{robot.name}' has no key '{key}': no "
                                 f"'{part}' in {here}; have: {', '.join(map(str, have))}")
            node = node[part]
        elif isinstance(node, list):
            if not part.isdigit() or not 1 <= int(part) <= len(node):
                raise StudyError(f"{prefix}key '{key}': '{part}' must be an index "
                                 f"1..{len(node)} into {here}")
            node = node[int(part) - 1]
        else:
            raise StudyError(f"{prefix}key '{key}': {here} is a single value; nothing below it")
        walked.append(part)
    if isinstance(node, list):
        raise StudyError(f"{prefix}key '{key}' holds a list of {len(node)} values; address one "
                         f"as {key}.1 .. {key}.{len(node)}")
    if isinstance(node, dict):
        raise StudyError(f"{prefix}key '{key}' is a section; have: {', '.join(node)}")
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise StudyError(f"{prefix}key '{key}' = {node!r} is not a number; only numeric "
                         "robot-file values can be varied")
    try:  # the key must survive the robot's own validation
        robot.with_values({key: node})
    except RobotFileError as exc:
        raise StudyError(f"{prefix}key '{key}': {exc}") from None
    return float(node)


# --------------------------------------------------------------------------- metrics


def _metric_catalog(robot, scenario: Scenario, job) -> dict[str, int | None]:
    """Numeric summary keys of the scenario's simulate: name -> list length, or None for a
    scalar.  A closed-loop summary comes from a 10 ms probe of the paper robot; a drilling
    summary from one run of the job on the study's robot."""
    if scenario.kind == "drilling":
        try:
            summary = dict(simulate_scenario(robot, scenario, job=job).summary)
        except ScarasimError as exc:
            raise StudyError(f"the drilling job does not run on the base robot, so its "
                             f"metrics cannot be listed: {exc}") from None
    else:
        summary = _probe_summary()
    catalog: dict[str, int | None] = {}
    for name, value in summary.items():
        if isinstance(value, (int, float)):  # bool included: 0/1
            catalog[name] = None
        elif (isinstance(value, (list, tuple)) and value
              and all(isinstance(v, (int, float)) for v in value)):
            catalog[name] = len(value)
    return catalog


_PROBE: dict[str, Any] = {}


def _probe_summary() -> dict[str, Any]:
    if "summary" not in _PROBE:  # a cache of a constant (the summary's keys), not state
        from ..motion import scenarios
        from ..sim import simulation
        from ..model.robot import load_robot

        paper = load_robot("paper")
        ref = scenarios.paper_reference(paper, "paper-1", t_move=0.005, t_end=0.01)
        _PROBE["summary"] = dict(simulation.simulate(paper, ref, dt_out=1e-3).summary)
    return _PROBE["summary"]


def _allowed_metrics(catalog: Mapping[str, int | None]) -> str:
    return ", ".join(name if n is None else f"{name}[.1..{n}]" for name, n in catalog.items())


def _load_metrics(chk: _StudyChecker, raw, catalog) -> tuple[str, ...]:
    if not isinstance(raw, list) or not raw or not all(isinstance(m, str) for m in raw):
        raise chk.fail(f"[study] metrics = {raw!r}", "must be a non-empty list of names; "
                       f"allowed: {_allowed_metrics(catalog)}")
    out: list[str] = []
    for name in raw:
        for m in expand_metric(name, catalog, where=f"{chk.path}: [study] metrics"):
            if m not in out:
                out.append(m)
    return tuple(out)


def expand_metric(name: str, catalog: Mapping[str, int | None], *, where: str = "") -> list[str]:
    """A metric name as result columns: a scalar as is, a list metric as ``name.1`` ..
    ``name.n`` (or the one element named); StudyError for a name the summary lacks."""
    prefix = f"{where}: " if where else ""
    if name in catalog:
        n = catalog[name]
        return [name] if n is None else [f"{name}.{i}" for i in range(1, n + 1)]
    base, _, index = name.rpartition(".")
    if base in catalog and catalog[base] is not None:
        n = catalog[base]
        if index.isdigit() and 1 <= int(index) <= n:
            return [name]
        raise StudyError(f"{prefix}metric '{name}': '{base}' has {n} entries (one per motor); "
                         f"address them as {base}.1 .. {base}.{n}")
    raise StudyError(f"{prefix}unknown metric '{name}'; allowed: {_allowed_metrics(catalog)}")


def metric_value(summary: Mapping[str, Any], name: str) -> float:
    """A metric off a summary: ``name`` or ``name.i`` (1-based) for a per-motor list.

    >>> metric_value({"peak_current_a": [0.4, 0.1, 1.5], "supply_energy_j": 14.2},
    ...              "peak_current_a.3")
    1.5
    """
    if name in summary:
        return float(summary[name])
    base, _, index = name.rpartition(".")
    return float(summary[base][int(index) - 1])


# --------------------------------------------------------------------------- planning


def planned_count(study: Study) -> int:
    """Number of runs the study plans."""
    if study.method == "random":
        return int(study.samples)
    if study.method == "list":
        return len(study.parameters[0].values)
    return math.prod(len(p.values) for p in study.parameters)


def plan_runs(study: Study) -> list[Run]:
    """The runs of a study in plan order.  Grid: every combination, the last parameter
    varying fastest; list: run i takes value i of every parameter; random: ``samples``
    uniform draws (log-uniform on scale 'log') from numpy's generator seeded with ``seed``.
    Runs with identical values (possible with 'list') are planned once."""
    keys = study.keys
    if study.method == "grid":
        rows: Iterable[Sequence[float]] = itertools.product(*(p.values for p in study.parameters))
    elif study.method == "list":
        rows = zip(*(p.values for p in study.parameters))
    else:
        import numpy as np

        u = np.random.default_rng(study.seed).uniform(size=(study.samples, len(keys)))
        cols = []
        for j, p in enumerate(study.parameters):
            if p.scale == "log":
                cols.append(np.exp(math.log(p.low) + u[:, j] * math.log(p.high / p.low)))
            else:
                cols.append(p.low + u[:, j] * (p.high - p.low))
        rows = [tuple(float(c[i]) for c in cols) for i in range(study.samples)]
    runs, seen = [], set()
    for row in rows:
        values = dict(zip(keys, (float(v) for v in row)))
        rid = run_id(values)
        if rid in seen:
            continue
        seen.add(rid)
        runs.append(Run(index=len(runs), run_id=rid, values=tuple(values.items())))
    return runs


# --------------------------------------------------------------------------- one run


def scenario_reference(robot, scenario: Scenario):
    """The joint reference of a paper or motion scenario for this robot (IK on this robot for
    pose targets: a changed arm length can make a target unreachable)."""
    from ..motion import scenarios, trajectory

    if scenario.kind == "paper":
        return scenarios.paper_reference(robot, scenario.case, mode=scenario.mode,
                                         t_move=scenario.t_move, t_end=scenario.t_end)
    if scenario.kind != "motion":
        raise InputError(f"scenario kind '{scenario.kind}' has no joint reference")
    ends = []
    for q, pose in ((scenario.q_from, scenario.pose_from), (scenario.q_to, scenario.pose_to)):
        if q is None:
            q = robot.ik(list(pose), elbow=scenario.elbow)[0].q
        ends.append(q)
    if scenario.mode == "step":
        return trajectory.step(robot, ends[0], ends[1], t_final=scenario.t_end)
    return trajectory.quintic(robot, ends[0], ends[1], scenario.t_move, t_final=scenario.t_end)


@dataclass(frozen=True)
class Outcome:
    """What one scenario run gave: its summary, whether the scenario succeeded (and why not),
    and whether the simulation itself completed (its metrics mean something)."""

    summary: Mapping[str, Any]
    success: bool
    message: str
    simulated: bool


def simulate_scenario(robot, scenario: Scenario, *, job=None) -> Outcome:
    """Simulate one scenario on one robot.

    A drilling job can fail its tolerances with a complete simulation (``simulated`` True:
    the metrics say by how much); a diverged closed loop has ``simulated`` False.
    """
    if scenario.kind == "drilling":
        from . import drilling

        # the robot's [controller] goes in again as controller=: simulate_job applies the job's
        # [controller] keys over robot=, which would undo a swept gain the job also sets
        result = drilling.simulate_job(job, robot=robot,
                                       controller=robot.to_dict().get("controller", {}))
        summary = dict(result.summary)
        inner = getattr(result, "result", None)
        return Outcome(summary=summary, success=bool(summary.get("success", True)),
                       message=str(summary.get("message", "")),
                       simulated=bool(getattr(inner, "success", True)))
    from ..sim import simulation

    reference = scenario_reference(robot, scenario)
    result = simulation.simulate(robot, reference, dt_out=scenario.dt_out,
                                 rotor_coupling=scenario.rotor_coupling)
    return Outcome(summary=result.summary, success=result.success, message=result.message,
                   simulated=result.success)


def run_one(setup: RunSetup, run: Run) -> dict[str, Any]:
    """Compute one run; never raises for a failing run: the row says ``status`` "failed" and
    ``error`` why (the robot's validation, IK, a diverged simulation, a drilling job out of
    tolerance ...).  Metrics are NaN unless the simulation completed (a drilling job out of
    tolerance keeps them: they say by how much)."""
    started = time.time()
    clock = time.perf_counter()
    metrics = dict.fromkeys(setup.metrics, math.nan)
    status, error = "ok", ""
    try:
        robot = setup.robot.with_values(run.as_dict())
        outcome = simulate_scenario(robot, setup.scenario, job=setup.job)
        if outcome.simulated:
            metrics = {m: metric_value(outcome.summary, m) for m in setup.metrics}
        if not outcome.success:
            status, error = "failed", outcome.message or "simulation failed"
    except ScarasimError as exc:
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # noqa: BLE001 - an engine failure must not stop the study
        status, error = "failed", f"unexpected {type(exc).__name__}: {exc}"
    return {"run_id": run.run_id, "index": run.index, **run.as_dict(), **metrics,
            "status": status, "error": error, "wall_time_s": time.perf_counter() - clock,
            "computed_at": started, "worker": f"{socket.gethostname()}:{os.getpid()}"}


def run_chunk(runs: Sequence[Run], setup: RunSetup) -> list[dict[str, Any]]:
    """Compute a chunk of runs (the unit of work sent to a process or a Dask worker)."""
    return [run_one(setup, r) for r in runs]


# --------------------------------------------------------------------------- results on disk


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise ScarasimError("sweeps write Parquet and need pyarrow: "
                            "pip install 'scarasim[sweep]'") from None
    return pyarrow


def results_schema(keys: Sequence[str], metrics: Sequence[str]):
    """The pyarrow schema of a study's results table, in column order."""
    pa = _pyarrow()
    fields = [pa.field("run_id", pa.string()), pa.field("index", pa.int64())]
    fields += [pa.field(k, pa.float64()) for k in keys]
    fields += [pa.field(m, pa.float64()) for m in metrics]
    fields += [pa.field("status", pa.string()), pa.field("error", pa.string()),
               pa.field("wall_time_s", pa.float64()), pa.field("computed_at", pa.float64()),
               pa.field("worker", pa.string())]
    return pa.schema(fields)


def _write_table(path: Path, rows: list[dict], schema) -> None:
    from ..common.fileio import atomic_path

    pa = _pyarrow()
    table = pa.Table.from_pylist(rows, schema=schema)
    with atomic_path(path) as tmp:
        pa.parquet.write_table(table, tmp)


def _part_files(out_dir: Path) -> list[Path]:
    parts = out_dir / PARTS_DIR
    return sorted(parts.glob("part-*.parquet")) if parts.is_dir() else []


def read_results(out_dir: str | os.PathLike) -> list[dict[str, Any]]:
    """Every recorded run of a study folder, one dict per run, in plan order.

    Reads ``results.parquet`` and the part files not yet folded into it (a study killed
    part-way), each run once.  Safe while a study is writing the folder.
    """
    pa = _pyarrow()
    out_dir = Path(out_dir)
    for _attempt in range(20):  # a part can vanish between listing and reading: list again
        try:
            files = ([out_dir / RESULTS_FILE] if (out_dir / RESULTS_FILE).is_file() else [])
            files += _part_files(out_dir)
            rows: dict[str, dict] = {}
            for f in files:
                for row in pa.parquet.read_table(f).to_pylist():
                    rows.setdefault(row["run_id"], row)
            return sorted(rows.values(), key=lambda r: r["index"])
        except FileNotFoundError:
            time.sleep(0.05)
    raise ScarasimError(f"{out_dir}: the results keep changing under the reader; try again")


class _ResultStore:
    """Rows of a study folder: part files as chunks finish, folded into results.parquet."""

    def __init__(self, out_dir: Path, schema, *, interval: float = CONSOLIDATE_EVERY_S):
        self.out_dir = out_dir
        self.schema = schema
        self.interval = interval
        self.rows: dict[str, dict] = {}
        self.unfolded: list[Path] = []
        self.session = f"{int(time.time() * 1000):x}-{os.getpid()}"
        self.seq = 0
        self.last_fold = time.monotonic()

    def load_existing(self) -> None:
        names = set(self.schema.names)
        for row in read_results(self.out_dir):
            self.rows[row["run_id"]] = {k: row.get(k) for k in names}
        self.unfolded = _part_files(self.out_dir)

    def add(self, rows: list[dict]) -> None:
        self.seq += 1
        part = self.out_dir / PARTS_DIR / f"part-{self.session}-{self.seq:05d}.parquet"
        _write_table(part, rows, self.schema)
        self.unfolded.append(part)
        for row in rows:
            self.rows.setdefault(row["run_id"], row)
        if time.monotonic() - self.last_fold >= self.interval:
            self.fold()

    def fold(self) -> None:
        """Rewrite results.parquet with every row, then drop the parts it now holds."""
        ordered = sorted(self.rows.values(), key=lambda r: r["index"])
        _write_table(self.out_dir / RESULTS_FILE, ordered, self.schema)
        for part in self.unfolded:
            try:
                part.unlink()
            except FileNotFoundError:
                pass
        self.unfolded = []
        self.last_fold = time.monotonic()


# --------------------------------------------------------------------------- progress


class Progress:
    """A progress line on a stream (stderr): runs done, failed, rate and the time left.

    On a terminal the line redraws in place; elsewhere (a log) a line every few seconds.
    """

    def __init__(self, total: int, *, stream=None, enabled: bool = True, every_s: float = 5.0):
        self.total = total
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s if not self.tty else 0.1
        self.start = time.monotonic()
        self.last = -math.inf
        self.done = 0
        self.failed = 0

    def update(self, ok: int, failed: int) -> None:
        self.done += ok + failed
        self.failed += failed
        now = time.monotonic()
        if self.done >= self.total or now - self.last >= self.every_s:
            self.last = now
            self._draw(now)

    def line(self, now: float | None = None) -> str:
        now = time.monotonic() if now is None else now
        elapsed = now - self.start
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = _clock(left) if math.isfinite(left) else "--:--"
        return (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs, "
                f"{self.failed} failed, {rate:.2f} runs/s, "
                + (f"ETA {eta}" if self.done < self.total else f"took {_clock(elapsed)}"))

    def _draw(self, now: float) -> None:
        if not self.enabled:
            return
        end = "" if self.tty and self.done < self.total else "\n"
        self.stream.write(("\r" if self.tty else "") + "sweep " + self.line(now) + end)
        self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


# --------------------------------------------------------------------------- executors


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent_pid:  # the study process died (e.g. SIGKILL): stop too
            os._exit(0)


def _worker_init(parent_pid: int) -> None:
    import signal

    # one thread per worker process: the processes are the parallelism (set before the
    # compiled kernels load, whose parallel parts would otherwise start a thread per core)
    for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                 "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the study process's to handle
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _chunks(runs: Sequence[Run], size: int) -> list[list[Run]]:
    return [list(runs[i:i + size]) for i in range(0, len(runs), size)]


def default_chunk_size(n_runs: int, workers: int) -> int:
    """Runs per task: about four tasks per worker (to balance the load), at most 8 runs (so
    that a killed study loses little work in flight).

    >>> default_chunk_size(100, 2), default_chunk_size(5, 4), default_chunk_size(10_000, 8)
    (8, 1, 8)
    """
    return max(1, min(8, math.ceil(n_runs / max(1, 4 * workers))))


def auto_workers(n_runs: int, seconds_per_run: float, cores: int) -> int:
    """Local processes worth starting for ``n_runs`` more runs: 1 (in-process) unless the
    serial time exceeds twice :data:`WORKER_START_S`; else as many as save time, up to the
    cores.  With p processes the runs take about WORKER_START_S + n t / p.

    >>> auto_workers(35, 0.017, 2), auto_workers(400, 0.017, 2), auto_workers(30, 0.34, 8)
    (1, 2, 8)
    """
    serial = n_runs * seconds_per_run
    if serial <= 2.0 * WORKER_START_S or cores <= 1:
        return 1
    # p minimizing START + serial / p over 2..cores, and only if it beats the serial run
    best = min(range(2, cores + 1), key=lambda p: WORKER_START_S * (1 + 0.1 * p) + serial / p)
    return best if WORKER_START_S * (1 + 0.1 * best) + serial / best < serial else 1


def local_workers() -> int:
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _execute_local(chunks, setup: RunSetup, workers: int,
                   on_rows: Callable[[list[dict]], None]) -> list[str]:
    workers = min(workers, len(chunks))
    if workers <= 1:
        for chunk in chunks:
            on_rows(run_chunk(chunk, setup))
        return []
    import concurrent.futures as cf
    import multiprocessing

    # spawn, not fork: the study process has loaded numba (whose parallel kernels use OpenMP,
    # which does not survive a fork); a fresh worker loads the kernels from numba's disk cache
    ctx = multiprocessing.get_context("spawn")
    lost: list[str] = []
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(run_chunk, chunk, setup): chunk for chunk in chunks}
        try:
            for fut in cf.as_completed(futures):
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker: report, go on
                    lost.append(f"{len(futures[fut])} runs: {type(exc).__name__}: {exc}")
                    continue
                on_rows(rows)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return lost


def _dask_client(address: str):
    """A distributed.Client connected to an existing scheduler (one-line error if not)."""
    try:
        from distributed import Client
    except ImportError:
        raise ScarasimError("--dask needs dask.distributed: pip install 'scarasim[sweep]'") \
            from None
    try:
        return Client(address, timeout=f"{DASK_CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScarasimError(f"cannot reach the Dask scheduler at {address}: "
                            f"{type(exc).__name__}: {exc}") from None


def _execute_dask(chunks, setup: RunSetup, client,
                  on_rows: Callable[[list[dict]], None]) -> list[str]:
    from distributed import as_completed

    lost: list[str] = []
    shared = client.scatter(setup, broadcast=True)
    futures = client.map(run_chunk, chunks, setup=shared, pure=False)
    sizes = {f.key: len(c) for f, c in zip(futures, chunks)}
    try:
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker-side failure
                lost.append(f"{sizes[fut.key]} runs: {type(exc).__name__}: {exc}")
                continue
            on_rows(rows)
    except BaseException:
        client.cancel(futures)
        raise
    return lost


# --------------------------------------------------------------------------- the study run


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_study` did: planned runs, runs found from before, runs computed now,
    failed runs (all of them), chunks lost to dead workers, the results rows."""

    planned: int
    reused: int
    computed: int
    failed: int
    lost: tuple[str, ...]
    seconds: float
    where: str
    rows: tuple[dict, ...] = field(repr=False, default=())


def prepare_folder(study: Study, out_dir: Path, *, resume: bool) -> bool:
    """Check the folder against the study; True if it holds earlier runs of the same study.

    Without ``resume``, a folder that already holds a study is refused (nothing is
    overwritten); with it, the folder's study.json must describe the same study.
    """
    record_path = out_dir / STUDY_RECORD
    has_results = (out_dir / RESULTS_FILE).is_file() or bool(_part_files(out_dir))
    if not record_path.is_file():
        if has_results:
            raise StudyError(f"{out_dir} holds results without {STUDY_RECORD}; "
                             "choose another --out")
        return False
    if not resume:
        raise StudyError(f"{out_dir} already holds a study; pass --resume to continue it, or "
                         "choose another --out")
    try:
        old = json.loads(record_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise StudyError(f"{record_path}: unreadable ({exc}); choose another --out") from None
    if old.get("fingerprint") != study.fingerprint:
        new = study.record()
        differs = [k for k in ("robot_data", "scenario", "method", "samples", "seed",
                               "parameters", "metrics", "job_sha256")
                   if _canonical_json(old.get(k)) != _canonical_json(new.get(k))]
        raise StudyError(f"{out_dir} holds a different study ({old.get('name')!r}; differs in: "
                         f"{', '.join(differs) or 'its fingerprint'}); --resume continues the "
                         "same study only: choose another --out")
    return True


def run_study(study: Study, out_dir: str | os.PathLike, *, workers: int | None = None,
              dask_address: str | None = None, resume: bool = False,
              chunk_size: int | None = None, progress: bool = True,
              stream=None) -> SweepOutcome:
    """Compute the study's runs and stream them to ``out_dir/results.parquet``.

    Parameters
    ----------
    study : from :func:`load_study`
    out_dir : the study folder (created); it also gets study.json and a copy of the study file
    workers : local processes (1 runs in-process; default: the first runs are timed
        in-process, then :func:`auto_workers` decides, up to every core this process may use)
    dask_address : ``tcp://host:port`` of an existing Dask scheduler instead of local processes
        (its workers must have scarasim installed)
    resume : continue a study folder, computing only the runs it lacks
    chunk_size : runs per task (default :func:`default_chunk_size`)

    Returns
    -------
    SweepOutcome.  A failing run is a row with status "failed"; it never stops the study.

    Notes
    -----
    Local workers are started with multiprocessing's "spawn" (the compiled kernels' OpenMP
    does not survive a fork), so a script calling this with ``workers > 1`` needs the usual
    ``if __name__ == "__main__":`` guard.  Runs in flight when the process is killed are lost
    (at most one chunk per worker) and computed again by ``resume``.
    """
    out_dir = Path(out_dir)
    if workers is not None:
        workers = int(workers)
        if workers < 1:
            raise InputError(f"workers must be >= 1; got {workers}")
    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"chunk size must be >= 1; got {chunk_size}")
    with folder_lock(out_dir):
        had = prepare_folder(study, out_dir, resume=resume)
        # connect before writing anything: a wrong address leaves the folder as it was
        client = _dask_client(dask_address) if dask_address else None
        try:
            return _run_study(study, out_dir, had, client, dask_address, workers, chunk_size,
                              progress, stream)
        finally:
            if client is not None:
                client.close()


@contextlib.contextmanager
def folder_lock(out_dir: Path):
    """Hold an exclusive lock on a study folder (``DIR/.lock``, flock): a second study on the
    same folder is refused.  The kernel drops the lock when the process ends, however."""
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    with open(out_dir / LOCK_FILE, "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            raise StudyError(f"{out_dir} is in use by another scarasim sweep ({holder}); "
                             "wait for it to finish, or choose another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()}")
        fh.flush()
        try:
            yield
        finally:
            fh.seek(0)
            fh.truncate()
            fcntl.flock(fh, fcntl.LOCK_UN)


def _run_study(study: Study, out_dir: Path, had: bool, client, dask_address, workers,
               chunk_size, progress, stream) -> SweepOutcome:
    from ..common.fileio import write_text

    schema = results_schema(study.keys, study.metrics)
    store = _ResultStore(out_dir, schema)
    if had:
        store.load_existing()
        if store.unfolded:  # a killed study's parts: fold them now
            store.fold()
    rec = study.record()
    rec["fingerprint"] = study.fingerprint
    rec["planned_runs"] = planned_count(study)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text(out_dir / STUDY_RECORD, json.dumps(rec, indent=2, default=str) + "\n")
    if study.text:
        write_text(out_dir / "study.toml", study.text)

    runs = plan_runs(study)
    todo = [r for r in runs if r.run_id not in store.rows]
    reused = len(runs) - len(todo)
    if client is not None:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    else:
        n_workers = local_workers() if workers is None else workers
    size = chunk_size or default_chunk_size(len(todo), n_workers)
    bar = Progress(len(todo), stream=stream, enabled=progress and bool(todo))
    counts = {"computed": 0, "failed": 0}

    def on_rows(rows: list[dict]) -> None:
        store.add(rows)
        failed = sum(r["status"] != "ok" for r in rows)
        counts["computed"] += len(rows)
        counts["failed"] += failed
        bar.update(len(rows) - failed, failed)

    start = time.monotonic()
    try:
        if client is not None:
            lost = _execute_dask(_chunks(todo, size), study.setup, client, on_rows)
            where = f"Dask scheduler {dask_address}"
        else:
            note = ""
            if workers is None and n_workers > 1 and todo:
                # time a few runs here, then start processes only if they pay for themselves
                head, todo = todo[:AUTO_PROBE_RUNS], todo[AUTO_PROBE_RUNS:]
                clock = time.perf_counter()
                on_rows(run_chunk(head, study.setup))
                per_run = (time.perf_counter() - clock) / len(head)
                n_workers = auto_workers(len(todo), per_run, n_workers)
                if n_workers == 1:
                    note = (f" (in-process: {len(head) + len(todo)} runs of "
                            f"{per_run * 1e3:.2g} ms do not pay for starting processes)")
            chunks = _chunks(todo, size)
            n_workers = min(n_workers, max(1, len(chunks)))  # no idle processes to start
            lost = _execute_local(chunks, study.setup, n_workers, on_rows)
            where = f"{n_workers} local worker{'s' if n_workers > 1 else ''}{note}"
    finally:
        store.fold()  # everything received is in results.parquet, also on Ctrl-C
    rows = tuple(sorted(store.rows.values(), key=lambda r: r["index"]))
    return SweepOutcome(planned=len(runs), reused=reused, computed=counts["computed"],
                        failed=sum(r["status"] != "ok" for r in rows), lost=tuple(lost),
                        seconds=time.monotonic() - start, where=where, rows=rows)


def read_study_record(out_dir: str | os.PathLike) -> dict[str, Any]:
    """The study.json of a study folder (parameters, metrics, scenario ...)."""
    path = Path(out_dir) / STUDY_RECORD
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudyError(f"{out_dir}: not a study folder (no {STUDY_RECORD}); make one with "
                         "`scarasim sweep STUDY.toml --out DIR`") from None
    except (OSError, ValueError) as exc:
        raise StudyError(f"{path}: unreadable: {exc}") from None


def pareto_front(a: Sequence[float], b: Sequence[float]) -> list[int]:
    """Indices of the points not dominated when both coordinates are minimized, sorted by a.

    A point is dominated if another is no worse in both and better in one.  NaNs are ignored.

    >>> pareto_front([1, 2, 3, 2, 4], [5, 3, 4, 1, 0])
    [0, 3, 4]
    """
    pts = [(float(x), float(y), i) for i, (x, y) in enumerate(zip(a, b))
           if math.isfinite(float(x)) and math.isfinite(float(y))]
    pts.sort()
    front, best_y = [], math.inf
    for x, y, i in pts:
        if y < best_y:
            front.append(i)
            best_y = y
    return front

