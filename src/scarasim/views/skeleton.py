"""The robot drawn as points: the sizes a drawing adds to the robot file, and the joints'
positions.  No matplotlib: shared by the animation and the browser page's API (scarasim.views.gui), so
both draw the same points.

Drawing choices that the robot file does not fix: the base is drawn as a pedestal from the
floor (a little below the lowest tool position, or z = 0) up to the arm plane z = d1, with a
radius of 6 % of the reach L1 + L2; the quill is a rod whose bottom (the flange) sits at
z = d1 - d3 and whose length is the stroke plus 10 % of L2, so its travel shows in the side and
3d views; the tool runs from the flange down to the tool point, z = d1 - d3 - d4 (eq. 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import InputError


@dataclass(frozen=True)
class DrawingScale:
    """Sizes of the drawn parts that the robot file does not fix, in m (see module text)."""

    reach: float  # L1 + L2
    base_radius: float
    floor_z: float
    quill_length: float


def drawing_scale(robot) -> DrawingScale:
    """Drawing sizes derived from the robot's geometry and limits.

    >>> from scarasim import load_robot
    >>> s = drawing_scale(load_robot("paper"))
    >>> round(s.reach, 3), round(s.base_radius, 3), round(s.floor_z, 3), round(s.quill_length, 3)
    (0.4, 0.024, -0.095, 0.09)
    """
    g, lim = robot.geometry, robot.limits
    reach = g.L1 + g.L2
    lowest_tool = g.d1 - lim.d3[1] - g.d4
    return DrawingScale(reach=reach, base_radius=0.06 * reach,
                        floor_z=min(0.0, lowest_tool) - 0.05 * reach,
                        quill_length=(lim.d3[1] - lim.d3[0]) + 0.1 * g.L2)


def robot_skeleton(robot, q) -> dict[str, np.ndarray]:
    """The points a drawing of the robot joins, in the base frame (m).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (4,) or (N, 4)
        (theta1, theta2, d3, theta4) in rad, rad, m, rad.

    Returns
    -------
    dict of ndarray, each (3,) or (N, 3) unless noted:
        ``floor`` (base pedestal foot), ``shoulder`` (joint 1, on the arm plane z = d1),
        ``elbow`` (joint 2), ``wrist`` (fore-arm end, on the quill axis), ``quill_top``,
        ``flange`` (quill bottom, z = d1 - d3), ``tool`` (the tool point of eq. 5),
        ``tool_axis`` ((2,) or (N, 2): unit x axis of the tool frame in the x-y plane,
        (cos phi, sin phi)), and ``phi`` (() or (N,), rad).

    >>> from scarasim import load_robot
    >>> s = robot_skeleton(load_robot("paper"), [0.0, np.pi / 2, 0.01, 0.0])
    >>> s["elbow"].round(6).tolist(), s["tool"].round(6).tolist()
    ([0.25, 0.0, 0.0], [0.25, 0.15, -0.01])
    """
    from ..model.kinematics import tool_pose

    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != 4:
        raise InputError(f"q must hold four joint values (theta1, theta2, d3, theta4); "
                         f"got shape {q.shape}")
    g = robot.geometry
    scale = drawing_scale(robot)
    pose = tool_pose(robot, q)  # (..., 4): x, y, z, phi
    t1, d3 = q[..., 0], q[..., 2]
    zeros = np.zeros(q.shape[:-1])
    arm_z = zeros + g.d1

    def point(x, y, z):
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1).astype(float)

    x, y = pose[..., 0], pose[..., 1]
    flange_z = g.d1 - d3
    return {
        "floor": point(zeros, zeros, zeros + scale.floor_z),
        "shoulder": point(zeros, zeros, arm_z),
        "elbow": point(g.L1 * np.cos(t1), g.L1 * np.sin(t1), arm_z),
        "wrist": point(x, y, arm_z),
        "quill_top": point(x, y, flange_z + scale.quill_length),
        "flange": point(x, y, flange_z),
        "tool": point(x, y, pose[..., 2]),
        "tool_axis": np.stack([np.cos(pose[..., 3]), np.sin(pose[..., 3])], axis=-1),
        "phi": pose[..., 3],
    }
