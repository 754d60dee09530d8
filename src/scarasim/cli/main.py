"""The `scarasim` command line: a thin layer over the library.

Exit status: 0 on success, 2 on a user error (one line on stderr, no traceback), 1 when a check
(`verify`) fails.  Heavy modules are imported inside the commands that need them, and only
the command module named on the command line is loaded (:data:`COMMAND_OF`), so that
`scarasim fk` starts fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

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
    "schema", "warmup")

#: Command name -> its module, so that ``scarasim fk ...`` loads only cli/fk.py (the other
#: modules' imports are not paid for); tests/test_speed_cli.py checks it against the parsers.
COMMAND_OF: dict[str, str] = {name: name for name in COMMAND_MODULES if name != "sweep_plot"}
COMMAND_OF["sweep-plot"] = "sweep_plot"


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The whole parser; with ``argv`` starting with a command name, only that command's."""
    parser = _Parser(prog="scarasim",
                     description="Model, simulate and verify SCARA robots driven by DC servo "
                                 "motors.  SI units (rad, m) unless --deg is given.")
    parser.add_argument("--version", action="version", version=f"scarasim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    first = argv[0] if argv else None
    modules = (COMMAND_OF[first],) if first in COMMAND_OF else COMMAND_MODULES
    for name in modules:
        importlib.import_module(f"scarasim.cli.{name}").register(sub)
    return parser


def _announce_compilation() -> None:
    """On a terminal, one line while the kernels compile (the first run after install)."""
    if not sys.stderr.isatty():
        return
    if "scarasim.common.jit" in sys.modules:  # already loaded (main() called in-process)
        sys.modules["scarasim.common.jit"].announce_compilation()
    else:  # numba loads only with a command that needs it
        from ..common import notices

        notices.announce_compilation = True


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` and return its exit status.

    Without ``argv`` (the ``scarasim`` program, ``python -m scarasim``) the command line is
    ``sys.argv`` and the process ends here once the command is done (:func:`_exit_now`)."""
    if argv is None:
        _one_blas_thread()
        _exit_now(_run(sys.argv[1:]))
    return _run(list(argv))


def _one_blas_thread() -> None:
    """One OpenBLAS thread for the program (unless the environment says otherwise), set
    before numpy loads: its arrays are small, and OpenBLAS's idle threads spin for 0.1 s of
    CPU as numpy loads, on the cores the command and its figure server need."""
    import os

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _exit_now(code: int) -> NoReturn:
    """End the process with ``code``: other threads joined, the exit handlers run (clean-up of
    multiprocessing, logging) and the output flushed, but without the interpreter's teardown,
    which frees numba's and matplotlib's modules object by object: 0.3-0.4 s of CPU, a third
    of a short command, for nothing a later process sees."""
    import atexit
    import os
    import threading

    try:
        for thread in threading.enumerate():
            if thread is not threading.current_thread() and not thread.daemon:
                thread.join()
        atexit._run_exitfuncs()  # (CPython's; each handler's error is printed, not raised)
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # a closed pipe or stream: nothing left to say
                pass
        os._exit(0 if code is None else int(code))


def _run(argv: list[str]) -> int:
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    _announce_compilation()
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
