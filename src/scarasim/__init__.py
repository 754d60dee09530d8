"""scarasim: model, simulate and verify SCARA robots driven by DC servo motors.

>>> import scarasim
>>> robot = scarasim.load_robot("paper")
>>> robot.fk([0.0, 0.0, 0.0, 0.0])[:3, 3].tolist()
[0.4, 0.0, 0.0]
"""

from __future__ import annotations

from .common.errors import (InputError, JointLimitError, MissingDataError, RobotFileError,
                     ScarasimError, SimulationError, SingularityError, UnreachableError)
from .common.version import __version__


__all__ = [
    "Robot", "load_robot", "preset_names", "robot_from_dict", "simulate", "simulate_batch",
    "linearize",
    "ScarasimError", "RobotFileError", "MissingDataError", "UnreachableError", "JointLimitError",
    "SingularityError", "InputError", "SimulationError",
]


def __getattr__(name: str):
    # Heavy modules (numpy, numba, scipy) load only when asked for: a command starts its figure
    # workers before it imports numpy, and `scarasim fk` starts fast.
    if name in ("Robot", "load_robot", "preset_names", "robot_from_dict"):
        from .model import robot as _robot

        return getattr(_robot, name)
    if name in ("simulate", "kinematic_run"):
        from .sim import simulation as _sim

        return getattr(_sim, name)
    if name == "simulate_batch":
        from .sim.batch import simulate_batch

        return simulate_batch
    if name == "linearize":
        from .sim.linearize import linearize

        return linearize
    raise AttributeError(f"module 'scarasim' has no attribute {name!r}")
