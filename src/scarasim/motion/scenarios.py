"""Named scenarios: the paper's three simulations (docs/model.md, section 9)."""

from __future__ import annotations

from dataclasses import dataclass

from . import trajectory
from ..common.errors import InputError


@dataclass(frozen=True)
class PaperCase:
    name: str
    q_start: tuple[float, float, float, float]
    q_end: tuple[float, float, float, float]
    figure: str  # the paper's figure


# theta4 is not given by the paper: it is held at 0.
PAPER_CASES = {
    "paper-1": PaperCase("paper-1", (1.6493, 1.475, 0.0, 0.0), (1.6493, 2.6178, 0.0, 0.0), "6"),
    "paper-2": PaperCase("paper-2", (3.0142, 2.4495696, 0.0, 0.0),
                         (0.794125, 2.4495696, 0.0, 0.0), "7"),
    "paper-3": PaperCase("paper-3", (0.232, 1.3521, 0.0, 0.0), (2.4695, 2.0944, 0.0, 0.0), "8"),
}
T_MOVE = 1.5  # s, quintic duration
T_END = 2.5  # s, simulated time
MODES = ("quintic", "step")


def paper_reference(robot, case: str, *, mode: str = "quintic", t_move: float = T_MOVE,
                    t_end: float = T_END) -> trajectory.Reference:
    """The reference of a paper case: a quintic over t_move then hold, or a step at t = 0."""
    if case not in PAPER_CASES:
        raise InputError(f"unknown case '{case}'; allowed: {', '.join(PAPER_CASES)}")
    c = PAPER_CASES[case]
    if mode == "quintic":
        if t_move > t_end:
            raise InputError(f"move time {t_move} s is longer than the end time {t_end} s")
        return trajectory.quintic(robot, c.q_start, c.q_end, t_move, t_final=t_end)
    if mode == "step":
        return trajectory.step(robot, c.q_start, c.q_end, t_final=t_end)
    raise InputError(f"unknown mode '{mode}'; allowed: {', '.join(MODES)}")
