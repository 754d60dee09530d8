"""The planned robot variants checked against the robot file before any run.

A value the robot file refuses (a gear ratio of -30) makes its runs fail; :func:`check_variants`
builds the variants' robots (``robot.with_values``, ~0.15 ms each) so that a dry run says so,
and a study whose every variant is refused stops before it runs.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from ...common.errors import ScarasimError
from .plan import Run, Study
from .study import StudyError

CHECK_LIMIT = 20_000  # variants built one by one: about 3 s at most
MAX_CORNER_PARAMETERS = 10  # 2^10 corners; with more parameters only the two extreme ones


@dataclass(frozen=True)
class VariantCheck:
    """What :func:`check_variants` built: how many variants (``what`` they are), how many the
    robot file refuses, the first refused one with the robot file's message, and what becomes
    of them (``fate``)."""

    checked: int
    what: str
    refused: int = 0
    first: str = ""
    fate: str = "they are recorded as failed runs"

    def warning(self, path: str) -> str:
        """'' if every variant is accepted, else one line for the user."""
        if not self.refused:
            return ""
        return (f"{path}: the robot file refuses {self.refused} of the {self.checked} "
                f"{self.what} ({self.fate}); first: {self.first}")

    def summary(self) -> str:
        return f"robot file: accepts each of the {self.checked} {self.what}"


def check_variants(study: Study, runs: Sequence[Run]) -> VariantCheck:
    """Build the robot of every planned variant (of at most :data:`CHECK_LIMIT`; beyond, of the
    grid's edges) or, for random samples, of the corners of the ranges.

    Raises StudyError when every one is refused (every run would fail); else the returned
    check counts the refused ones and names the first.
    """
    candidates, what, fate = _candidates(study, runs)
    refused, first = 0, ""
    for label, values in candidates:
        try:
            study.robot.with_values(values)
        except ScarasimError as exc:
            refused += 1
            first = first or f"{label} ({_shown(values)}): {exc}"
    if candidates and refused == len(candidates):
        raise StudyError(f"{study.path}: [[parameter]]: the robot file refuses each of the "
                         f"{refused} {what}, so every run would fail; first: {first}")
    return VariantCheck(checked=len(candidates), what=what, refused=refused, first=first,
                        fate=fate)


def _shown(values: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in values.items())


def _candidates(study: Study, runs: Sequence[Run]):
    """(label, values) pairs to build, what they are, and what becomes of refused ones."""
    if study.method == "random":  # the samples lie between the ends
        corners = [("range end", c) for c in _corners(study, [(p.low, p.high)
                                                              for p in study.parameters])]
        return corners, "range ends", "samples near them are recorded as failed runs"
    if len(runs) <= CHECK_LIMIT:
        return [(f"run {r.index}", r.as_dict()) for r in runs], "planned variants", \
            "they are recorded as failed runs"
    if study.method == "grid":
        return (_grid_edges(study), "variants at the edges of the grid (each value once, "
                "the corners)", "they are recorded as failed runs")
    step = len(runs) / CHECK_LIMIT  # a list's rows, evenly spread
    spread = [runs[int(i * step)] for i in range(CHECK_LIMIT)]
    return [(f"run {r.index}", r.as_dict()) for r in spread], \
        f"planned variants checked (one in {step:.3g})", "they are recorded as failed runs"


def _corners(study: Study, ends: Sequence[tuple[float, float]]) -> list[dict[str, float]]:
    return [dict(zip(study.keys, combo)) for combo in _end_combinations(ends)]


def _end_combinations(ends: Sequence[tuple]) -> list[tuple]:
    """Every combination of the parameters' (low, high) ends, or only all-low and all-high
    with many parameters."""
    if len(ends) > MAX_CORNER_PARAMETERS:
        return [tuple(lo for lo, _ in ends), tuple(hi for _, hi in ends)]
    return list(itertools.product(*ends))


def _grid_edges(study: Study) -> list[tuple[str, dict[str, float]]]:
    """Grid runs with each value of each parameter once (the others at their first value) and
    the grid's corners (each parameter at its smallest or largest value), in plan order,
    labelled with their run index."""
    values = [p.values for p in study.parameters]
    positions = set()
    for j, vals in enumerate(values):
        for i in range(len(vals)):
            positions.add(tuple(i if k == j else 0 for k in range(len(values))))
    positions.update(_end_combinations([(v.index(min(v)), v.index(max(v))) for v in values]))
    # the plan's grid order: the last parameter varies fastest
    strides = [math.prod(len(v) for v in values[j + 1:]) for j in range(len(values))]
    out = []
    for pos in sorted(positions):
        index = sum(i * s for i, s in zip(pos, strides))
        out.append((f"run {index}", {p.key: p.values[i] for p, i in zip(study.parameters, pos)}))
    return out
