"""A robot: its parameters (immutable), loading robot files, the built-in presets.

:func:`load_robot` reads a preset (``paper``, ``cobra600``) or a TOML robot file; the file's
sections, keys and checks are in :mod:`scarasim.model.robot_file`.  The :class:`Robot` methods
(fk, ik, mass_matrix, ...) are shortcuts to :mod:`kinematics` and :mod:`dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..common.errors import MissingDataError, RobotFileError
from ..common.schema import read_toml
from .parameters import (ANTI_WINDUP, CONTROLLER_TYPES, Controller, Drive,  # noqa: F401
                         Geometry, JointLimits, Link, Links)
from .robot_file import parse_robot

PRESET_DIR = Path(__file__).with_name("presets")
JOINT_NAMES = ("theta1", "theta2", "d3", "theta4")


def preset_names() -> list[str]:
    """Names of the built-in robot presets."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


@dataclass(frozen=True)
class Robot:
    """A SCARA robot's parameters, immutable.  State (q, qd, ...) is always passed in."""

    name: str
    geometry: Geometry
    limits: JointLimits
    links: Links | None = None
    drives: tuple[Drive, Drive, Drive] | None = None
    controller: Controller | None = None
    gravity: float = 9.81
    description: str = ""
    #: plant options (model/plant.py: drive 4, spline, payload, flexible joints, friction,
    #: current limits); None for a paper-like robot, which runs sim/kernel.py unchanged
    plant: Any = None
    source: str = field(default="<dict>", compare=False)
    #: values the file may hold but real machines rarely have (``scarasim robot check``)
    warnings: tuple[str, ...] = field(default=(), compare=False, repr=False)
    _data: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    # -- data access -------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The validated robot file as a plain nested dict (a copy)."""
        return _copy_plain(self._data)

    def with_values(self, values: Mapping[str, float]) -> "Robot":
        """A new robot with some values replaced by dotted key.

        ``drives.2.gear_ratio``, ``links.quill.mass``, ``controller.kp.1`` (lists are indexed
        from 1, as joints are numbered).  The result is validated like a file.

        >>> r = load_robot("paper").with_values({"drives.1.gear_ratio": 100})
        >>> r.drives[0].gear_ratio
        100.0
        """
        data = self.to_dict()
        for key, value in values.items():
            _set_dotted(data, key, value, self.source)
        return robot_from_dict(data, source=f"{self.source} (modified)")

    def require_dynamics(self) -> None:
        """Raise MissingDataError naming the sections dynamics needs and this robot lacks."""
        missing = [s for s, v in (("[links]", self.links), ("[drives]", self.drives)) if v is None]
        if missing:
            raise MissingDataError(
                f"robot '{self.name}' ({self.source}) has no inertial data for dynamics: "
                f"add the section(s) {', '.join(missing)} (see `scarasim robot show paper`)"
            )

    def require_controller(self) -> None:
        self.require_dynamics()
        if self.controller is None:
            raise MissingDataError(
                f"robot '{self.name}' ({self.source}) has no [controller] section: "
                "add kp and kd (three gains each) to simulate it in closed loop"
            )

    # -- kinematics (kinematics.py) ------------------------------------------------------------

    def fk(self, q):
        """Tool pose T04 (eq. 5); see :func:`scarasim.model.kinematics.fk`."""
        from . import kinematics

        return kinematics.fk(self, q)

    def tool_pose(self, q):
        """(x, y, z, phi) of the tool; see :func:`scarasim.model.kinematics.tool_pose`."""
        from . import kinematics

        return kinematics.tool_pose(self, q)

    def ik(self, target, *, elbow: str = "both"):
        """Closed-form IK (eq. 10-27); see :func:`scarasim.model.kinematics.ik`."""
        from . import kinematics

        return kinematics.ik(self, target, elbow=elbow)

    def jacobian(self, q):
        """Analytic Jacobian of (x, y, z, phi); see :func:`scarasim.model.kinematics.jacobian`."""
        from . import kinematics

        return kinematics.jacobian(self, q)

    def ik_velocity(self, q, xd):
        """Joint velocities for a tool velocity (eq. 28-37)."""
        from . import kinematics

        return kinematics.ik_velocity(self, q, xd)

    def ik_acceleration(self, q, qd, xdd):
        """Joint accelerations for a tool acceleration (eq. 38-41)."""
        from . import kinematics

        return kinematics.ik_acceleration(self, q, qd, xdd)

    def within_limits(self, q):
        """Boolean (...,) mask: every joint of q within its limits."""
        from . import kinematics

        return kinematics.within_limits(self, q)

    # -- dynamics (dynamics.py) ----------------------------------------------------------------

    def mass_matrix(self, q, *, rotor_coupling: bool = True):
        """M(q), 3x3 over (theta1, theta2, d3); see :func:`scarasim.model.dynamics.mass_matrix`."""
        from . import dynamics

        return dynamics.mass_matrix(self, q, rotor_coupling=rotor_coupling)

    def bias(self, q, qd):
        """Coriolis, centrifugal and gravity terms; see :func:`scarasim.model.dynamics.bias`."""
        from . import dynamics

        return dynamics.bias(self, q, qd)

    def inverse_dynamics(self, q, qd, qdd, *, rotor_coupling: bool = True):
        """Joint forces tau = M qdd + bias; see :func:`scarasim.model.dynamics.inverse_dynamics`."""
        from . import dynamics

        return dynamics.inverse_dynamics(self, q, qd, qdd, rotor_coupling=rotor_coupling)

    def forward_dynamics(self, q, qd, tau, *, rotor_coupling: bool = True):
        """Joint accelerations for joint forces; see :func:`scarasim.model.dynamics.forward_dynamics`."""
        from . import dynamics

        return dynamics.forward_dynamics(self, q, qd, tau, rotor_coupling=rotor_coupling)

    def paper_coefficients(self, q):
        """The paper's b11 ... b34 (eq. 42-44); see :func:`scarasim.model.dynamics.paper_coefficients`."""
        from . import dynamics

        return dynamics.paper_coefficients(self, q)


# --------------------------------------------------------------------------- loading


def load_robot(name_or_path: str | Path) -> Robot:
    """Load a preset by name (``paper``, ``cobra600``) or a robot TOML file by path.

    >>> robot = load_robot("paper")
    >>> robot.geometry.L1, robot.drives[1].gear_ratio
    (0.25, 220.0)
    """
    text = str(name_or_path)
    path = Path(text)
    if text in preset_names() and not path.is_file():
        path = PRESET_DIR / f"{text}.toml"
    elif not path.is_file():
        hint = "" if text.endswith(".toml") else f", nor a preset ({', '.join(preset_names())})"
        raise RobotFileError(f"robot '{text}': no such file{hint}")
    data = read_toml(path, RobotFileError)
    return robot_from_dict(data, source=str(path), default_name=path.stem)


def robot_from_dict(data: Mapping[str, Any], *, source: str = "<dict>",
                    default_name: str = "robot") -> Robot:
    """Validate a robot description (the parsed TOML) and build a :class:`Robot`."""
    data = _copy_plain(dict(data))
    return Robot(**parse_robot(data, source, default_name), source=source, _data=data)


def _copy_plain(obj):
    """Copy of a parsed TOML tree (dicts, lists, scalars): deepcopy without its memo, faster."""
    if isinstance(obj, dict):  # plain dict check: typing.Mapping's isinstance is slow
        return {k: _copy_plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_copy_plain(v) for v in obj]
    return obj


def _set_dotted(data: dict, key: str, value: Any, source: str) -> None:
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or not 1 <= int(part) <= len(node):
                raise RobotFileError(f"{source}: key '{key}': '{part}' must be an index "
                                     f"1..{len(node)}")
            if last:
                node[int(part) - 1] = value
            else:
                node = node[int(part) - 1]
        elif isinstance(node, dict):
            if part not in node and not last:
                raise RobotFileError(f"{source}: key '{key}': no '{part}' here; "
                                     f"have: {', '.join(map(str, node))}")
            if last:  # a new key is allowed here; validation rejects unknown ones
                node[part] = value
            else:
                node = node[part]
        else:
            raise RobotFileError(f"{source}: key '{key}': '{part}' goes below a number")
