"""The validation layer (common/schema.py) and the published JSON Schemas.

The JSON Schema is checked by an independent validator (the `jsonschema` package): every file
scarasim accepts, it accepts; the files scarasim refuses for a key's type, range or name, it
refuses too.  Rules across keys (a hole within reach) are scarasim's alone.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import jsonschema
import pytest

from scarasim.cli import main
from scarasim.cli.schema import SCHEMAS, schema_of
from scarasim.common.errors import InputError
from scarasim.common.schema import (Boolean, Integer, Number, Range, Reader, String, Table,
                                    Vector, json_schema)
from scarasim.model.robot import PRESET_DIR

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from test_robot_file import BAD_CASES, edited  # noqa: E402

# The robot cases a per-key schema can see: a type, a bound, an unknown or missing key.  Not:
# min < max of a range, which transmission goes with which joint, [controller] needing
# [links], and TOML's inf (JSON numbers are finite, so a JSON document cannot hold one).
SCHEMA_VISIBLE = {c[0] for c in BAD_CASES} - {
    "theta1-reversed", "d3-empty", "theta4-rad-reversed", "controller-without-drives",
    "drive3-gear-ratio", "drive1-worm-wheel", "inf-for-gravity"}


def _validator(kind):
    schema = schema_of(kind)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


# --------------------------------------------------------------------------- the reader


def test_reader_messages_one_format():
    rd = Reader("f.toml")
    spec = Table({"a": Number("m", positive=True), "n": Integer(minimum=2, default=3),
                  "s": String(choices=("x", "y"), default="x"), "b": Boolean(default=False),
                  "v": Vector(2, "m", default=None, positive=True), "r": Range("rad", default=None)})
    assert rd.read({"a": 1, "r": [0, 1]}, "[t]", spec) == {
        "a": 1.0, "n": 3, "s": "x", "b": False, "v": None, "r": (0.0, 1.0)}
    cases = [
        ({}, "f.toml: [t] a missing: required: a number m"),
        ({"a": 0}, "f.toml: [t] a = 0: must be > 0 m"),
        ({"a": "1"}, "f.toml: [t] a = '1': must be a finite number m"),
        ({"a": True}, "f.toml: [t] a = True: must be a finite number m"),
        ({"a": 1, "n": 1}, "f.toml: [t] n = 1: must be an integer >= 2"),
        ({"a": 1, "s": "z"}, "f.toml: [t] s = 'z': must be one of x, y"),
        ({"a": 1, "b": 1}, "f.toml: [t] b = 1: must be true or false"),
        ({"a": 1, "v": [1, -1]}, "f.toml: [t] v = [1, -1]: must be 2 finite numbers > 0 (m)"),
        ({"a": 1, "r": [1, 0]}, "f.toml: [t] r = [1, 0]: min must be < max (rad)"),
        ({"a": 1, "c": 5}, "f.toml: unknown key 'c' in [t]; allowed: a, n, s, b, v, r "
                           "(got c = 5)"),
    ]
    for data, message in cases:
        with pytest.raises(InputError) as err:
            rd.read(data, "[t]", spec)
        assert str(err.value) == message


def test_reader_error_class_and_nan():
    class MyError(InputError):
        pass

    with pytest.raises(MyError, match="x = nan: must be a finite number"):
        Reader("f", MyError).read({"x": float("nan")}, "", Table({"x": Number()}))


# --------------------------------------------------------------------------- JSON Schema


@pytest.mark.parametrize("kind", sorted(SCHEMAS))
def test_schema_is_valid_json_schema(kind):
    _validator(kind)


@pytest.mark.parametrize("path", sorted(PRESET_DIR.glob("*.toml")) + [ROOT / "tests/data/asym.toml"],
                         ids=lambda p: p.name)
def test_robot_files_pass_the_schema(path):
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    assert list(_validator("robot").iter_errors(data)) == []


@pytest.mark.parametrize("case", [c for c in BAD_CASES if c[0] in SCHEMA_VISIBLE],
                         ids=lambda c: c[0])
def test_bad_robot_files_fail_the_schema(case):
    _, base, old, new, _ = case
    data = tomllib.loads(edited(base, old, new))
    assert list(_validator("robot").iter_errors(data)), "the schema accepted a bad file"


EXAMPLES = {"job": sorted(ROOT.glob("examples/*job*.toml")),
            "study": sorted(ROOT.glob("examples/study*.toml"))}


@pytest.mark.parametrize("kind, path", [(k, p) for k, ps in EXAMPLES.items() for p in ps],
                         ids=lambda x: getattr(x, "name", x))
def test_example_files_pass_the_schema(kind, path):
    with open(path, "rb") as fh:
        assert list(_validator(kind).iter_errors(tomllib.load(fh))) == []


@pytest.mark.parametrize("kind, section, key, value", [
    ("job", "drilling", "feed", -0.01), ("job", "drilling", "speed", 1.0),
    ("job", "plate", "safe_z", "high"), ("job", None, "order", "fastest"),
    ("job", "rapid", "velocity", [1.0, 2.0]), ("job", "controller", "kp", [1.0]),
    ("job", None, "holes", []),
    ("study", "study", "method", "sobol"), ("study", "study", "nmae", "x"),
    ("study", "scenario", "t_end", -1), ("study", "scenario", "kind", "teleport"),
    ("study", "study", "seed", 1.5),
])
def test_bad_job_and_study_values_fail_the_schema_and_the_loader(kind, section, key, value):
    from scarasim.jobs import drilling, sweep

    path = EXAMPLES[kind][0]
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    (data[section] if section else data)[key] = value
    assert list(_validator(kind).iter_errors(data)), "the schema accepted a bad file"
    load = (lambda: drilling.job_from_dict(data, source=str(path), base_dir=path.parent)) \
        if kind == "job" else (lambda: sweep.study_from_dict(data, path=str(path)))
    with pytest.raises(InputError) as err:
        load()
    assert key in str(err.value) and "\n" not in str(err.value)


def test_schema_carries_units_defaults_and_rules():
    s = schema_of("robot")
    drive = s["properties"]["drives"]["properties"]["2"]
    assert drive["properties"]["L"]["description"].endswith("[H]")
    assert drive["properties"]["Jg"]["default"] == 0.0
    assert drive["properties"]["efficiency"]["maximum"] == 1.0
    assert {"required": ["worm_wheel_diameter"]} in drive["allOf"][0]["oneOf"]
    assert s["properties"]["controller"]["properties"]["kb"]["default"] == [10.0, 10.0, 10.0]


def test_json_schema_of_a_small_tree():
    spec = Table({"k": Vector(3, "V/rad", "gains", minimum=0.0)}, "t")
    assert json_schema(spec, title="x") == {
        "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "x",
        "type": "object", "description": "t", "required": ["k"], "additionalProperties": False,
        "properties": {"k": {"type": "array", "items": {"type": "number", "minimum": 0.0},
                             "minItems": 3, "maxItems": 3, "description": "gains [V/rad]"}}}


# --------------------------------------------------------------------------- the command


def test_study_with_one_parameter_table_passes_the_schema_as_the_loader():
    from scarasim.jobs import sweep

    path = EXAMPLES["study"][0]
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    data["parameter"] = data["parameter"][0]  # [parameter], not [[parameter]]
    assert list(_validator("study").iter_errors(data)) == []
    sweep.study_from_dict(data, path=str(path))
    data["parameter"]["range"] = [1, 2]  # values and range: one of them
    assert list(_validator("study").iter_errors(data))


def test_job_schema_nests_the_robot_controller_keys():
    ctl = schema_of("job")["properties"]["controller"]
    assert set(ctl["properties"]) == set(schema_of("robot")["properties"]["controller"]
                                         ["properties"])
    assert ctl["required"] == []
    # a key the job leaves out keeps the robot's value: the schema must not promise a default
    assert all("default" not in f for f in ctl["properties"].values())
    assert schema_of("job")["properties"]["holes"]["items"]["required"] == ["x", "y", "depth"]


def test_cli_schema_stdout_and_file(tmp_path, capsys):
    assert main(["schema", "robot"]) == 0
    assert json.loads(capsys.readouterr().out) == schema_of("robot")
    out = tmp_path / "robot.schema.json"
    assert main(["schema", "robot", "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == schema_of("robot")
    assert f"wrote {out}" in capsys.readouterr().out


def test_cli_schema_bad_kind_and_unwritable(tmp_path, capsys):
    with pytest.raises(SystemExit) as ei:
        main(["schema", "robots"])
    assert ei.value.code == 2 and "invalid choice: 'robots'" in capsys.readouterr().err
    (tmp_path / "f").write_text("")
    assert main(["schema", "robot", "--out", str(tmp_path / "f" / "x.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("scarasim schema: error: cannot write") and "\n" == err[-1]
