"""The `scarasim` command line: a thin layer over the library.

Exit status: 0 on success, 2 on a user error (one line on stderr, no traceback), 1 when a check
(`verify`) fails.  Heavy modules are imported inside the commands that need them, so that
`scarasim fk` starts fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..common.version import __version__
from ..common.errors import ScarasimError
from ._common import _Parser

#: The command modules of this folder, in the order of ``scarasim --help``.  Each defines
#: ``register(subparsers)``, which adds its parser(s) with ``set_defaults(func=...)``; a command
#: function takes the parsed args and returns the exit status.
COMMAND_MODULES: tuple[str, ...] = (
    "robot", "fk", "ik", "workspace", "drives", "simulate", "demo",
    "animate", "sweep", "sweep_plot", "tune", "gui", "drill", "plan", "export", "verify",
    "loop", "cycle",
    "examples",
    "schema")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="scarasim",
                     description="Model, simulate and verify SCARA robots driven by DC servo "
                                 "motors.  SI units (rad, m) unless --deg is given.")
    parser.add_argument("--version", action="version", version=f"scarasim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    for name in COMMAND_MODULES:
        importlib.import_module(f"scarasim.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScarasimError as exc:
        print(f"scarasim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `scarasim ... | head`: the reader left; nothing to report
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:  # a folder that is a file, a full disk, no permission ...
        where = f": {exc.filename}" if exc.filename else ""
        print(f"scarasim {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("scarasim: interrupted", file=sys.stderr)
        return 130
