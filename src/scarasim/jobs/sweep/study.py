"""The study file: reading it and checking every value before anything runs.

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
what is allowed.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any, Mapping

from ...common.errors import InputError, ScarasimError
from ...common.schema import (_MISSING, REQUIRED, AnyOf, Boolean, Integer, List, Number, Range,
                              Reader, String, Table, TableList, Vector)
from ...motion import scenarios
from ...motion.reference import MIN_DURATION_S
from .plan import Parameter, Study, planned_count

#: sim.checks.MAX_SAMPLES, written out: importing sim.checks loads numba, which a dry run does
#: without (tests/test_speed_sweep.py checks the two agree).
MAX_OUTPUT_SAMPLES = 10_000_000
from .run import Scenario, simulate_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 only
    import tomli as tomllib


METHODS = ("grid", "list", "random")
SCALES = ("linear", "log")
SCENARIO_KINDS = ("paper", "motion", "drilling")

STUDY = Table({
    "name": String("study name (default: the file name)", default=None),
    "description": String("what the study asks", default=""),
    "robot": String("robot preset or robot file, relative to the study file (default: paper, "
                    "or the drilling job's robot)", default="paper"),
    "method": String("grid: every combination; list: row i of every parameter; random: "
                     "uniform samples", default="grid", choices=METHODS),
    "samples": Integer("number of random samples (method random)", default=None, minimum=1),
    "seed": Integer("seed of the random samples", default=0, minimum=0),
    "metrics": List("string", "summary keys to collect (list keys by entry: peak_current_a.1)",
                    default=None),
}, "the study: robot, method, metrics", required=False)
_JOINTS, _POSE = "theta1, theta2, d3, theta4", "x, y, z, phi"
SCENARIO = Table({
    "kind": String("paper: a paper case; motion: between two configurations or tool poses; "
                   "drilling: a drilling job", default="paper", choices=SCENARIO_KINDS),
    "case": String("the paper case (kind paper)", default="paper-3",
                   choices=tuple(scenarios.PAPER_CASES)),
    "mode": String("quintic over t_move then hold, or a set-point step", default="quintic",
                   choices=scenarios.MODES),
    "t_move": Number("s", "quintic duration (default 1.5)", default=None, positive=True,
                     minimum=MIN_DURATION_S),
    "t_end": Number("s", "simulated time (default 2.5 for a case, t_move + 1 for a motion)",
                    default=None, positive=True, minimum=MIN_DURATION_S),
    "dt_out": Number("s", "output sample spacing", default=1e-3, positive=True),
    "rotor_coupling": Boolean("the rotors' coupling terms in M(q)", default=True),
    "from": Vector(4, _JOINTS, "start configuration (kind motion)", default=None),
    "to": Vector(4, _JOINTS, "end configuration (kind motion)", default=None),
    "from_pose": Vector(4, _POSE, "start tool pose, instead of from", default=None),
    "to_pose": Vector(4, _POSE, "end tool pose, instead of to", default=None),
    "elbow": String("IK branch of the poses", default="pos", choices=("pos", "neg")),
    "deg": Boolean("angles of from/to and phi of the poses in degrees", default=False),
    "job": String("drilling job file (kind drilling), relative to the study file",
                  default=None),
}, "what each run simulates")
PARAMETER = Table({
    "key": String("dotted robot-file key, lists from 1: drives.1.gear_ratio, controller.kp.1"),
    "values": List("number", "the values (or range)", default=None),
    "range": Range("the key's unit", "[low, high] (with num, or sampled by method random)",
                   default=None),
    "num": Integer("values spread over range (method grid)", default=None, minimum=2),
    "scale": String("spacing of a range", default="linear", choices=SCALES),
}, "one robot-file value to vary", exactly_one=(("values", "range"),))
STUDY_FILE = Table({"study": STUDY, "scenario": SCENARIO,
                    "parameter": AnyOf((TableList(PARAMETER), PARAMETER),
                                       "the values to vary: [[parameter]] tables (or one)")},
                   "a scarasim design study")
_FIELDS = {**STUDY.fields, **SCENARIO.fields, **PARAMETER.fields}

STUDY_TABLES = tuple(STUDY_FILE.fields)
STUDY_KEYS = tuple(STUDY.fields)
PARAMETER_KEYS = tuple(PARAMETER.fields)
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


class StudyError(InputError):
    """A study file is malformed, or a study folder does not match the study."""


# --------------------------------------------------------------------------- loading


def _value(rd: Reader, table: Mapping, where: str, key: str, default: Any = _MISSING):
    """The checked value of one study-file key (its field in STUDY, SCENARIO or PARAMETER)."""
    return rd.value(table, where, key, _FIELDS[key], default)


def load_study(path: str | os.PathLike) -> Study:
    """Read and validate a study file; raises :class:`StudyError` (a ScarasimError) naming the
    file, the key, the value and what is allowed.  Nothing is simulated except a tiny probe of
    the paper robot that lists the summary's metrics."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:  # a binary file, UTF-16, Latin-1 ...
        raise StudyError(f"{path}: not a text (UTF-8) file (byte 0x{exc.object[exc.start]:02x} "
                         f"at position {exc.start}); a study file is TOML text: save it as "
                         "UTF-8") from None
    except OSError as exc:
        raise StudyError(f"{path}: cannot read the study file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{path}: not valid TOML: {exc}") from None
    return study_from_dict(data, path=str(path), text=text)


def study_from_dict(data: Mapping[str, Any], *, path: str = "<study>", text: str = "") -> Study:
    """Validate a parsed study (see :func:`load_study`)."""
    from ...model.robot import load_robot

    rd = Reader(path, StudyError, unknown_top="the study file (top level)")
    base_dir = Path(path).parent if path != "<study>" else Path(".")
    rd.only_keys(data, "the study file (top level)", STUDY_TABLES)
    st = rd.table(data, "", "study", required=False)
    rd.only_keys(st, "[study]", STUDY_KEYS)
    name = _value(rd, st, "[study]", "name", Path(path).stem)
    description = _value(rd, st, "[study]", "description")
    scenario, job = _load_scenario(rd, data.get("scenario"), base_dir)
    if job is not None and "robot" not in st:  # a drilling study varies the job's robot
        robot, robot_ref = job.robot, f"the job's ({job.robot.name})"
    else:
        robot_ref = _value(rd, st, "[study]", "robot")
        local = base_dir / robot_ref
        try:
            robot = load_robot(local if local.is_file() else robot_ref)
            robot.require_controller()
        except ScarasimError as exc:
            raise rd.problem(f"[study] robot = {robot_ref!r}", str(exc)) from None
    method = _value(rd, st, "[study]", "method")
    samples = None
    if method == "random":
        samples = _value(rd, st, "[study]", "samples", REQUIRED)
    elif "samples" in st:
        raise rd.problem("[study] samples", f"only with method = 'random' (method is '{method}')")
    seed = _value(rd, st, "[study]", "seed")
    parameters = _load_parameters(rd, data.get("parameter"), robot, method)
    catalog = _metric_catalog(robot, scenario, job)
    metrics = _load_metrics(rd, st.get("metrics", list(DEFAULT_METRICS)), catalog)
    study = Study(path=path, name=name, description=description, robot=robot,
                  robot_ref=robot_ref, scenario=scenario, parameters=parameters, metrics=metrics,
                  method=method, samples=samples, seed=seed, text=text, job=job)
    n = planned_count(study)
    if n > MAX_RUNS:
        raise rd.problem("[[parameter]]", f"the plan has {n} runs; at most {MAX_RUNS} allowed")
    return study


def _load_scenario(rd: Reader, sc, base_dir: Path) -> tuple[Scenario, Any]:
    if sc is None:
        raise rd.problem("[scenario]", "missing: give kind = 'paper' (with case), 'motion' "
                         "or 'drilling'")
    sc = rd.table({"scenario": sc}, "", "scenario")
    kind = _value(rd, sc, "[scenario]", "kind")
    rd.only_keys(sc, f"[scenario] (kind '{kind}')", SCENARIO_KEYS[kind])
    if kind == "drilling":
        job_ref = _value(rd, sc, "[scenario]", "job", "")
        if not job_ref:
            raise rd.problem("[scenario] job", "missing: the drilling job file")
        from .. import drilling

        job_path = base_dir / job_ref if (base_dir / job_ref).is_file() else Path(job_ref)
        try:
            job = drilling.load_job(job_path)
        except ScarasimError as exc:
            raise rd.problem(f"[scenario] job = {job_ref!r}", str(exc)) from None
        return Scenario(kind="drilling", job_path=str(job_path)), job

    where = "[scenario]"
    mode = _value(rd, sc, where, "mode")
    rotor_coupling = _value(rd, sc, where, "rotor_coupling")
    dt_out = _value(rd, sc, where, "dt_out")
    if kind == "paper":
        case = _value(rd, sc, where, "case")
        t_move = _value(rd, sc, where, "t_move", scenarios.T_MOVE)
        t_end = _value(rd, sc, where, "t_end", scenarios.T_END)
        _check_times(rd, mode, t_move, t_end, dt_out)
        return Scenario(kind="paper", case=case, mode=mode, t_move=t_move, t_end=t_end,
                        dt_out=dt_out, rotor_coupling=rotor_coupling), None

    deg = _value(rd, sc, where, "deg")
    q_from = _value(rd, sc, where, "from")
    q_to = _value(rd, sc, where, "to")
    p_from = _value(rd, sc, where, "from_pose")
    p_to = _value(rd, sc, where, "to_pose")
    for a, b in (("from", "from_pose"), ("to", "to_pose")):
        if (sc.get(a) is None) == (sc.get(b) is None):
            raise rd.problem(where, f"give exactly one of {a} (joint values) and {b} "
                             "(x, y, z, phi of the tool)")
    if deg:
        rad = math.pi / 180.0
        q_from = q_from and (q_from[0] * rad, q_from[1] * rad, q_from[2], q_from[3] * rad)
        q_to = q_to and (q_to[0] * rad, q_to[1] * rad, q_to[2], q_to[3] * rad)
        p_from = p_from and (*p_from[:3], p_from[3] * rad)
        p_to = p_to and (*p_to[:3], p_to[3] * rad)
    elbow = _value(rd, sc, where, "elbow")
    t_move = _value(rd, sc, where, "t_move", 1.5)
    t_end = _value(rd, sc, where, "t_end", t_move + 1.0)
    _check_times(rd, mode, t_move, t_end, dt_out)
    return Scenario(kind="motion", mode=mode, t_move=t_move, t_end=t_end, dt_out=dt_out,
                    rotor_coupling=rotor_coupling, q_from=q_from, q_to=q_to, pose_from=p_from,
                    pose_to=p_to, elbow=elbow), None


def _check_times(rd: Reader, mode: str, t_move: float, t_end: float, dt_out: float) -> None:
    """The rules across the scenario's times (each is checked alone by its field)."""
    if mode == "quintic" and t_move > t_end:
        raise rd.problem(f"[scenario] t_move = {t_move:g}", f"longer than t_end = {t_end:g} s")
    if dt_out >= t_end:
        raise rd.problem(f"[scenario] dt_out = {dt_out:g}", f"must be < t_end = {t_end:g} s")
    if t_end / dt_out > MAX_OUTPUT_SAMPLES:
        raise rd.problem(f"[scenario] dt_out = {dt_out:g}", f"t_end / dt_out = "
                         f"{t_end / dt_out:.3g} output samples; at most {MAX_OUTPUT_SAMPLES:.0e}")


def _load_parameters(rd: Reader, raw, robot, method: str) -> tuple[Parameter, ...]:
    if raw is None:
        raise rd.problem("[[parameter]]", "missing: add at least one [[parameter]] table with "
                         "key and values (or range)")
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise rd.problem("[[parameter]]", "must be one or more [[parameter]] tables")
    params: list[Parameter] = []
    for n, table in enumerate(raw, start=1):
        if not isinstance(table, dict):
            raise rd.problem(f"[[parameter]] {n}", "must be a table")
        where = f"[[parameter]] {n}"
        rd.only_keys(table, where, PARAMETER_KEYS)
        key = table.get("key")
        if not isinstance(key, str) or not key:
            raise rd.problem(f"{where} key", f"missing or not a string ({key!r}): a dotted "
                             "robot-file key such as drives.1.gear_ratio or controller.kp.1")
        where = f"[[parameter]] {n} (key '{key}')"
        if key in RUN_COLUMNS or any(p.key == key for p in params):
            raise rd.problem(where, "the key is given twice" if key not in RUN_COLUMNS
                             else f"'{key}' is a reserved column name")
        current = check_robot_key(robot, key, where=f"{rd.source}: {where}")
        params.append(_load_parameter(rd, table, key, where, method, current))
    if method == "list":
        lengths = {p.key: len(p.values) for p in params}
        if len(set(lengths.values())) > 1:
            shown = ", ".join(f"{k}: {v}" for k, v in lengths.items())
            raise rd.problem("[[parameter]]", f"method 'list' needs the same number of values "
                             f"for every parameter; got {shown}")
    return tuple(params)


def _load_parameter(rd: Reader, table: Mapping, key: str, where: str, method: str,
                    current: float) -> Parameter:
    has_values, has_range = "values" in table, "range" in table
    if has_values == has_range:
        need = "range = [low, high]" if method == "random" else \
            "values = [...] or range = [low, high] with num"
        raise rd.problem(where, f"give exactly one of values and range ({need})")
    scale = _value(rd, table, where, "scale")
    if has_values:
        if method == "random":
            raise rd.problem(f"{where} values", "method 'random' samples a range: give "
                             "range = [low, high] instead")
        if "num" in table or "scale" in table:
            raise rd.problem(where, "num and scale go with range, not with values")
        values = table["values"]
        if not isinstance(values, list) or not values:
            raise rd.problem(f"{where} values = {values!r}", "must be a non-empty list of numbers")
        out = []
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise rd.problem(f"{where} values: {v!r}", "not a finite number; every value "
                                 f"must be a number (the robot's is {current:g})")
            out.append(float(v))
        dup = sorted({v for v in out if out.count(v) > 1})
        if dup and method == "grid":
            raise rd.problem(f"{where} values", f"{', '.join(f'{v:g}' for v in dup)} given "
                             "more than once")
        return Parameter(key=key, values=tuple(out))
    rng = table["range"]
    if (not isinstance(rng, list) or len(rng) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float))
                   or not math.isfinite(v) for v in rng)):
        raise rd.problem(f"{where} range = {rng!r}", "must be [low, high], two finite numbers")
    low, high = float(rng[0]), float(rng[1])
    if not low < high:
        raise rd.problem(f"{where} range = {rng!r}", "empty range: low must be < high")
    if scale == "log" and low <= 0:
        raise rd.problem(f"{where} range = {rng!r}", "scale 'log' needs low > 0")
    if method == "random":
        if "num" in table:
            raise rd.problem(f"{where} num", "method 'random' draws [study] samples values; "
                             "num goes with method 'grid'")
        return Parameter(key=key, low=low, high=high, scale=scale)
    if method == "list":
        raise rd.problem(f"{where} range", "method 'list' takes values = [...] (one per run)")
    num = _value(rd, table, where, "num", REQUIRED)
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
    from ...common.errors import RobotFileError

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


#: The numeric keys of a closed-loop simulate() summary: name -> per-motor list length, or None
#: for a scalar.  Written out so that a dry run needs no simulation (numba would load and run);
#: tests/test_speed_sweep.py checks it against a real summary.
CLOSED_LOOP_CATALOG: dict[str, int | None] = {
    "final_error_theta1_rad": None, "max_tracking_error_theta1_rad": None,
    "final_error_theta2_rad": None, "max_tracking_error_theta2_rad": None,
    "final_error_d3_m": None, "max_tracking_error_d3_m": None, "max_path_deviation_mm": None,
    "max_tool_error_mm": None, "final_tool_error_mm": None, "supply_energy_j": None,
    "settling_time_s": None, "final_depth_error_mm": None, "peak_current_a": 3,
    "rms_current_a": 3, "peak_voltage_v": 3, "saturated_time_s": 3, "left_joint_limits": None,
    "wall_time_s": None, "n_steps": None, "n_rejected": None, "success": None,
    "rotor_coupling": None, "t_end_s": None}


def summary_catalog(summary: Mapping[str, Any]) -> dict[str, int | None]:
    """The numeric keys of a summary: name -> list length, or None for a scalar."""
    catalog: dict[str, int | None] = {}
    for name, value in summary.items():
        if isinstance(value, (int, float)):  # bool included: 0/1
            catalog[name] = None
        elif (isinstance(value, (list, tuple)) and value
              and all(isinstance(v, (int, float)) for v in value)):
            catalog[name] = len(value)
    return catalog


def _metric_catalog(robot, scenario: Scenario, job) -> dict[str, int | None]:
    """Numeric summary keys of the scenario's simulate: for a closed loop
    :data:`CLOSED_LOOP_CATALOG`; for drilling from one run of the job on the study's robot."""
    if scenario.kind != "drilling":
        return dict(CLOSED_LOOP_CATALOG)
    try:
        summary = dict(simulate_scenario(robot, scenario, job=job).summary)
    except ScarasimError as exc:
        raise StudyError(f"the drilling job does not run on the base robot, so its "
                         f"metrics cannot be listed: {exc}") from None
    return summary_catalog(summary)


def _allowed_metrics(catalog: Mapping[str, int | None]) -> str:
    return ", ".join(name if n is None else f"{name}[.1..{n}]" for name, n in catalog.items())


def _load_metrics(rd: Reader, raw, catalog) -> tuple[str, ...]:
    if not isinstance(raw, list) or not raw or not all(isinstance(m, str) for m in raw):
        raise rd.problem(f"[study] metrics = {raw!r}", "must be a non-empty list of names; "
                         f"allowed: {_allowed_metrics(catalog)}")
    out: list[str] = []
    for name in raw:
        for m in expand_metric(name, catalog, where=f"{rd.source}: [study] metrics"):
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


