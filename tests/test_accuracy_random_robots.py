"""Accuracy at the default tolerances on robots no one has tuned for: random robots around the
paper's (every parameter x0.5 .. x2), random moves, quintic and step, against DOP853 at
rtol = atol = 1e-12 (the reference solution of test_simulation.py).  Targets as for the paper's
cases: 1e-6 rad and 1e-8 m.

The clamps are the hard part: when a drive leaves (or enters) its +-Vs clamp the right-hand
side has a corner, which the embedded error estimate does not see.  The integrator locates
each corner and ends a step there (kernel.clamp_event).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scarasim.motion import trajectory
from scarasim.sim.simulation import simulate
from test_simulation import assert_meets_the_targets

#: Scaled by a factor drawn in 0.5 .. 2 (geometry, inertial data, drives, gains).
SCALED = (
    ["geometry.L1", "geometry.L2"]
    + [f"links.{link}.{k}" for link in ("main_arm", "fore_arm") for k in ("mass", "com",
                                                                         "inertia")]
    + ["links.quill.mass", "links.quill.inertia"]
    + [f"drives.{j}.{k}" for j in (1, 2, 3) for k in ("Vs", "R", "L", "Ke", "KT", "Jm", "B")]
    + ["drives.1.gear_ratio", "drives.2.gear_ratio", "drives.3.worm_wheel_diameter",
       "drives.1.Jg", "drives.2.Jg", "drives.2.stator_mass", "drives.3.stator_mass"]
    + [f"controller.{g}.{j}" for g in ("kp", "kd") for j in (1, 2, 3)]
)
EFFICIENCIES = [f"drives.{j}.efficiency" for j in (1, 2, 3)]  # drawn in 0.5 .. 1


def _value(data: dict, key: str) -> float:
    node = data
    for part in key.split("."):
        node = node[int(part) - 1] if isinstance(node, list) else node[part]
    return float(node)


@st.composite
def robots_and_moves(draw, base):
    data = base.to_dict()
    values = {k: _value(data, k) * draw(st.floats(0.5, 2.0)) for k in SCALED}
    values.update({k: draw(st.floats(0.5, 1.0)) for k in EFFICIENCIES})
    joint = st.tuples(st.floats(-3.0, 3.0), st.floats(-2.5, 2.5), st.floats(0.0, 0.075),
                      st.just(0.0))
    return (base.with_values(values), np.array(draw(joint)), np.array(draw(joint)),
            draw(st.sampled_from(["quintic", "step"])))


def test_the_draws_stay_within_the_robot_file_rules(paper):
    """Every scaled key exists in the paper's robot file (a typo would silently add a key), and
    the robots at both ends of the draws load without an error or a warning."""
    data = paper.to_dict()
    for key in SCALED + EFFICIENCIES:
        assert _value(data, key) >= 0.0, key
    for factor, eta in ((0.5, 0.5), (2.0, 1.0)):
        values = {k: _value(data, k) * factor for k in SCALED}
        values.update({k: eta for k in EFFICIENCIES})
        robot = paper.with_values(values)
        assert robot.warnings == () and robot.drives[0].efficiency == eta


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_default_tolerances_meet_the_targets_on_random_robots(paper, data):
    robot, q0, q1, mode = data.draw(robots_and_moves(paper))
    ref = (trajectory.step(robot, q0, q1, t_final=2.5) if mode == "step"
           else trajectory.quintic(robot, q0, q1, 1.5, t_final=2.5))
    assert_meets_the_targets(robot, ref, simulate(robot, ref))


@pytest.mark.parametrize("q0, q1", [
    ((0.232, 1.3521, 0.0, 0.0), (2.4695, 2.0944, 0.09, 0.0)),  # paper-3's poses, quill down
    ((0.0, 1.0, 0.08, 0.0), (0.0, 1.0, 0.0, 0.0)),  # the quill alone, up
])
def test_quill_steps_on_the_asymmetric_robot(q0, q1):
    """Motor 3 leaves its clamp mid-step: before the corners were located these missed the
    1e-8 m target (7.4e-8 and 1.1e-8 m), and tightening d3's atol alone made it worse."""
    from scarasim import load_robot
    from scarasim.sim.simulation import DEFAULT_ATOL

    robot = load_robot(Path(__file__).parent / "data" / "asym.toml")
    ref = trajectory.step(robot, q0, q1, t_final=2.5)
    errors = []
    for scale in (1.0, 0.1, 0.01):
        atol = DEFAULT_ATOL.copy()
        atol[2] *= scale
        errors.append(assert_meets_the_targets(robot, ref, simulate(robot, ref, atol=atol))[2])
    assert max(errors) < 1e-9, errors  # tightening d3's atol does not make it worse
