"""`scarasim schema robot|job|study`: the JSON Schema of an input file, for editors."""

from __future__ import annotations

import importlib
import json

from ._common import _emit

#: file kind -> (module, name of its field tree, title)
SCHEMAS = {
    "robot": ("scarasim.model.robot_file", "ROBOT_FILE", "scarasim robot file"),
    "job": ("scarasim.jobs.drilling.job_file", "JOB_FILE", "scarasim drilling job file"),
    "study": ("scarasim.jobs.sweep.study", "STUDY_FILE", "scarasim study file"),
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "schema", help="print the JSON Schema of a robot, job or study file",
        description="Print the JSON Schema (draft 2020-12) of an input file: every key with its "
                    "type, unit, range and default.  Editors use it to complete and check TOML "
                    "files (e.g. Taplo / Even Better TOML: a '#:schema FILE' first line).  The "
                    "same field descriptions check the files when scarasim loads them; rules "
                    "that need the robot or the model (a hole within reach, a thrust the quill "
                    "can push) are checked by scarasim only.")
    p.add_argument("kind", choices=tuple(SCHEMAS), help="which file")
    p.add_argument("--out", metavar="FILE", help="write to FILE (atomically) instead of stdout")
    p.set_defaults(func=cmd_schema)


def schema_of(kind: str) -> dict:
    from ..common.schema import json_schema

    module, name, title = SCHEMAS[kind]
    return json_schema(getattr(importlib.import_module(module), name), title=title)


def cmd_schema(args) -> int:
    _emit(json.dumps(schema_of(args.kind), indent=2) + "\n", args.out,
          f"JSON Schema of the {args.kind} file")
    return 0
