"""Axis labels with names and units for study parameters and summary metrics, from one
table: "drives.1.gear_ratio" -> "gear ratio, joint 1 [-]", "peak_current_a.1" -> "peak
current, motor 1 [A]".  A parameter's unit comes from the robot file's schema; a metric's from
the suffix its summary key carries (``_mm``, ``_a``, ...).  An unknown key keeps its own name.
"""

from __future__ import annotations

#: Readable names of robot-file keys and summary metrics (their units come from elsewhere).
NAMES = {
    # robot file: drives, controller, links, geometry
    "gear_ratio": "gear ratio", "worm_wheel_diameter": "worm wheel diameter",
    "efficiency": "transmission efficiency", "Jg": "gearbox inertia Jg",
    "stator_mass": "stator mass", "Vs": "supply voltage Vs", "R": "armature resistance R",
    "L": "armature inductance L", "Ke": "back-EMF constant Ke", "KT": "torque constant KT",
    "Jm": "rotor inertia Jm", "B": "motor friction B", "kp": "proportional gain kp",
    "kd": "derivative gain kd", "ki": "integral gain ki", "kb": "back-calculation gain kb",
    "com": "centre of mass", "main_arm": "main arm", "fore_arm": "fore arm",
    # summary metrics, by their key without the unit suffix
    "max_path_deviation": "largest path deviation", "max_tool_error": "largest tool error",
    "final_tool_error": "final tool error", "supply_energy": "supply energy",
    "settling_time": "settling time", "final_depth_error": "final depth error",
    "peak_current": "peak current", "rms_current": "rms current",
    "peak_voltage": "peak voltage", "saturated_time": "time at the supply limit",
    "max_position_error": "largest position error", "max_depth_error": "largest depth error",
    "cycle_time": "cycle time", "max_tracking_error": "largest tracking error",
    "final_error": "final error",
}
#: Unit suffixes of summary keys and how a label writes them.
UNIT_SUFFIXES = {"mm": "mm", "um": "µm", "m": "m", "rad": "rad", "a": "A", "v": "V",
                 "s": "s", "j": "J", "n": "N"}
#: What the index of a list parameter or metric counts.
_INDEXED = {"drives": "joint", "controller": "joint", "limits": "joint", "metric": "motor"}


def _name(key: str) -> str:
    """NAMES[key], or the longest name that begins the key and the rest in words
    ("max_tracking_error_d3" -> "largest tracking error d3")."""
    if key in NAMES:
        return NAMES[key]
    heads = [h for h in NAMES if key.startswith(h + "_")]
    if heads:
        head = max(heads, key=len)
        return f"{NAMES[head]} {key[len(head) + 1:].replace('_', ' ')}"
    return key.replace("_", " ")


def _schema_unit(parts: list[str]) -> str | None:
    """The unit of a dotted robot-file key in the robot file's schema, "-" for a pure number;
    None when the schema has no such number."""
    from ..model.robot_file import ROBOT_FILE

    node, index = ROBOT_FILE, None
    for part in parts:
        fields = getattr(node, "fields", None)
        if fields is not None and part in fields:
            node = fields[part]
        elif part.isdigit() and getattr(node, "n", None):
            index = int(part) - 1
        else:
            return None
    unit = getattr(node, "unit", None)
    if unit is None:
        return None
    units = [u.strip() for u in unit.split(",")]
    if index is not None and len(units) > 1:
        unit = units[min(index, len(units) - 1)]
    return unit or "-"


def parameter_label(key: str) -> str:
    """A study parameter (a dotted robot-file key) as "name, joint N [unit]"."""
    parts = key.split(".")
    unit = _schema_unit(parts)
    if unit is None:
        return key
    index = next((p for p in parts if p.isdigit()), None)
    names = [p for p in parts if not p.isdigit()]
    section = names[0]
    # the last name says what the number is; the body ("main arm") when there is one between
    name = _name(names[-1]) if len(names) < 3 else f"{_name(names[1])} {_name(names[-1])}"
    where = f", {_INDEXED.get(section, section)} {index}" if index else ""
    return f"{name}{where} [{unit}]"


def metric_label(key: str) -> str:
    """A summary metric ("peak_current_a.1") as "peak current, motor 1 [A]"."""
    base, _, index = key.partition(".")
    stem, _, suffix = base.rpartition("_")
    if not stem or suffix not in UNIT_SUFFIXES:
        return key
    where = f", {_INDEXED['metric']} {index}" if index else ""
    return f"{_name(stem)}{where} [{UNIT_SUFFIXES[suffix]}]"


def axis_label(key: str) -> str:
    """The label of a study column: a parameter (dotted robot-file key) or a metric."""
    label = parameter_label(key)
    return label if label != key else metric_label(key)


def value_text(key: str, value: float) -> str:
    """A parameter or metric with its value, "gear ratio, joint 1 = 90" ("= 2.5 A" with a
    unit)."""
    label = axis_label(key)
    name, _, unit = label.rpartition(" [")
    if not name:
        return f"{key} = {value:.4g}"
    unit = unit.rstrip("]")
    return f"{name} = {value:.4g}" + ("" if unit == "-" else f" {unit}")
