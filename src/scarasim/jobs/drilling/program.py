"""What a CAM hole program gives the job: the holes in the board's frame, their tools, and
whatever the program says of each plunge (depth, feed start, dwell, peck).

Readers: :mod:`.excellon` (``.drl``, ``.xln``, ``.exc``) and :mod:`.gcode` (``.nc``, ``.ngc``,
``.gcode``, ``.tap``); :func:`.from_program.read_program` picks one by the file's suffix.  Every error names
``FILE:LINE`` and what is wrong.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ...common.errors import InputError

INCH = 0.0254  # m
MM = 1e-3  # m
#: A word of either format: its letter and the text of its number (checked by NUMBER).
WORD = re.compile(r"([A-Z])([+-]?[0-9]*\.?[0-9]*)")
#: A number as both formats write it: a sign, digits, at most one decimal point.
NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)")


class ProgramError(InputError):
    """A hole program that cannot be read: an unknown code, a coordinate before a tool ..."""


@dataclass(frozen=True)
class ProgramHole:
    """One hole of a program, in the board's frame (m).  ``depth``, ``approach``, ``dwell``
    and ``peck`` are None where the program does not say (Excellon): the job's values apply."""

    line: int  # 1-based line of the program that made the hole
    x: float
    y: float
    tool: int
    depth: float | None = None  # m below the plate surface
    approach: float | None = None  # m above the surface where the plunge at the feed starts
    dwell: float | None = None  # s at the bottom
    peck: float | None = None  # m per peck (G83)


@dataclass(frozen=True)
class Program:
    """A read hole program: its holes in program order and its tool table."""

    source: str
    format: str  # "excellon" or "gcode"
    holes: tuple[ProgramHole, ...]
    tools: dict[int, float] = field(default_factory=dict)  # tool -> diameter, m (if given)
    units: str = "mm"  # as the program was written: "mm" or "inch"


class LineReader:
    """Errors of one program file, each as ``FILE:LINE: what``."""

    def __init__(self, source: str):
        self.source = source
        self.line = 0

    def error(self, what: str) -> ProgramError:
        return ProgramError(f"{self.source}:{self.line}: {what}")


EXCELLON_SUFFIXES = (".drl", ".xln", ".exc", ".txt")
GCODE_SUFFIXES = (".nc", ".ngc", ".gcode", ".tap", ".cnc")
