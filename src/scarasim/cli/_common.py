"""What every command shares: the parser with one-line errors, argument readers, UserError."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from ..common.errors import ScarasimError

DEG = math.pi / 180.0


class UserError(ScarasimError):
    """A bad command-line argument found after parsing."""


# Numbers such as -1e-3, -inf or -.5 are values, not options.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$",
                              re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (usage is one `--help` away)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):  # noqa: D401
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _numbers(texts, names) -> list[float]:
    """Positional numbers, with an error that names the argument."""
    out = []
    for text, name in zip(texts, names):
        try:
            value = float(text)
        except ValueError:
            raise UserError(f"{name} = '{text}' is not a number") from None
        if not math.isfinite(value):
            raise UserError(f"{name} = '{text}' is not a finite number")
        out.append(value)
    return out


def _four_positionals(p: argparse.ArgumentParser, names, helps) -> None:
    # four separate positionals: argparse cannot format nargs=4 with a tuple metavar
    for name, text in zip(names, helps):
        p.add_argument(name, help=text)


def _robot_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="paper", metavar="NAME|FILE",
                   help="robot preset name or robot TOML file (default: paper)")


def _fmt(v: float) -> str:
    return f"{v:.10g}"


def _joint_values(values, deg: bool) -> list[float]:
    q = list(values)
    if deg:
        q[0] *= DEG
        q[1] *= DEG
        q[3] *= DEG
    return q


def _check_out_dir(path) -> None:
    """Fail before any work when the output folder cannot be one."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"--out {path}: exists and is not a folder")


def _positive(value, name):
    if not (math.isfinite(value) and value > 0):
        raise UserError(f"{name} must be a positive number of seconds; got {value:g}")


def _emit(text: str, out: str | None, what: str) -> None:
    """Print ``text``, or write it atomically to ``out`` and say so."""
    if out is None:
        print(text, end="")
        return
    from ..common.fileio import write_text

    try:
        write_text(out, text)
    except OSError as exc:
        raise UserError(f"cannot write {out}: {exc.strerror or exc}") from None
    print(f"wrote {out} ({what})")


FIGURE_FORMATS = ("png", "svg", "pdf")
MIN_DPI, MAX_DPI = 20, 1200


def _dpi(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number of dots per "
                                         "inch") from None
    if not MIN_DPI <= value <= MAX_DPI:
        raise argparse.ArgumentTypeError(f"allowed {MIN_DPI} to {MAX_DPI}; got {value}")
    return value


def _figure_args(p: argparse.ArgumentParser, default_dpi: int, *, default_format="png",
                 format_help: str = "") -> None:
    """--figure-format png|svg|pdf and --dpi N, for every command that writes figures
    (read them back as args.figure_format and args.dpi)."""
    p.add_argument("--figure-format", choices=FIGURE_FORMATS, default=default_format,
                   help=format_help or "file format of the figures (default png)")
    p.add_argument("--dpi", type=_dpi, default=default_dpi, metavar="N",
                   help=f"resolution of the figures in dots per inch, {MIN_DPI} to {MAX_DPI} "
                   f"(default {default_dpi}; SVG and PDF stay vector drawings)")


def _figure_file(path: str, fmt: str | None, option: str) -> str:
    """A figure file's name checked against --figure-format (None: any of the formats; the
    suffix names the format)."""
    allowed = (fmt,) if fmt else FIGURE_FORMATS
    if Path(path).suffix.lower().lstrip(".") not in allowed:
        ends = f".{fmt}" if fmt else ".png, .pdf or .svg"
        why = f"--figure-format {fmt}" if fmt else "the figure's format follows the suffix"
        raise UserError(f"{option} {path}: must end in {ends} ({why})")
    return path
