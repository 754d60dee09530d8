"""The records a job is made of: its holes and its drills."""

from __future__ import annotations

from dataclasses import dataclass

# Plausible range: a value outside it is a typing error, not a job
HEIGHT_M = 10.0  # |z| of the plate, |x|, |y| of a hole


@dataclass(frozen=True)
class Hole:
    """A hole of the job: position of its centre on the plate and its depth (m)."""

    number: int  # 1-based, as listed in the job file or the program
    x: float
    y: float
    depth: float
    tool: int = 0  # 0: the job's one tool ([[holes]])
    line: int = 0  # the program's line (0: a [[holes]] table)
    approach: float | None = None  # m, the program's R plane (None: the job's approach)
    dwell: float | None = None  # s, the program's G82 P (None: the job's dwell)
    peck: float | None = None  # m per peck, G83 Q (None: one plunge)


@dataclass(frozen=True)
class Tool:
    """A drill of the job: its diameter (m, from the program's tool table, or None) and the
    thrust on the quill while it cuts, -(force + per_feed d3') N."""

    number: int
    diameter: float | None
    depth: float | None  # m, the job's depth for this tool's holes (Excellon)
    force: float
    per_feed: float
