"""Issue 8 correctness (not speed): the batch equals one-by-one runs, and the compiled kernel
equals the very same code run as plain Python (NUMBA_DISABLE_JIT=1, in a subprocess)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import scarasim
from scarasim.sim import kernel
from scarasim.motion import scenarios
from scarasim.sim.simulation import simulate


@pytest.fixture(scope="module")
def robot():
    return scarasim.load_robot("paper")


def test_batch_equals_one_by_one(robot):
    ref = scenarios.paper_reference(robot, "paper-3")
    rng = np.random.default_rng(7)
    n = 12
    table = {"controller.kp.1": rng.uniform(300, 900, n),
             "controller.kd.2": rng.uniform(10, 40, n),
             "drives.1.gear_ratio": rng.uniform(60, 120, n),
             "links.quill.mass": rng.uniform(0.2, 0.8, n),
             "geometry.L2": rng.uniform(0.12, 0.18, n)}
    batch = scarasim.simulate_batch(robot, ref, table)
    assert len(batch) == n and batch.success.all()
    for b in range(n):
        variant = robot.with_values(batch.overrides[b])
        one = simulate(variant, ref)
        np.testing.assert_allclose(batch.states[b][:, :9],
                                   one.array(["q1", "q2", "q3", "qd1", "qd2", "qd3",
                                              "i1", "i2", "i3"]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.voltages[b], one.array(["v1", "v2", "v3"]), atol=1e-12)
        s = one.summary
        for j, name in enumerate(("theta1_rad", "theta2_rad", "d3_m")):
            assert batch.metrics["final_error"][b, j] == pytest.approx(
                s[f"final_error_{name}"], rel=1e-12, abs=1e-15)
            assert batch.metrics["max_tracking_error"][b, j] == pytest.approx(
                s[f"max_tracking_error_{name}"], rel=1e-12)
        for key in ("peak_current_a", "rms_current_a", "peak_voltage_v", "saturated_time_s"):
            np.testing.assert_allclose(batch.metrics[key][b], s[key], rtol=1e-12, atol=1e-15)
        for key in ("max_tool_error_mm", "supply_energy_j", "settling_time_s"):
            assert batch.metrics[key][b] == pytest.approx(s[key], rel=1e-12, abs=1e-15)
        full = batch.result(b)
        assert full.summary["max_path_deviation_mm"] == pytest.approx(
            s["max_path_deviation_mm"], rel=1e-12)
    # the variants really differ
    assert np.ptp(batch.metrics["peak_current_a"][:, 2]) > 0.1


def test_batch_list_form_and_bad_overrides(robot):
    ref = scenarios.paper_reference(robot, "paper-1")
    batch = scarasim.simulate_batch(robot, ref, [{}, {"controller.kp.2": 900.0}])
    assert batch.metrics["max_tracking_error"][0, 1] < batch.metrics["max_tracking_error"][1, 1] \
        or batch.metrics["max_tracking_error"][0, 1] > batch.metrics["max_tracking_error"][1, 1]
    with pytest.raises(scarasim.RobotFileError, match="nope"):
        scarasim.simulate_batch(robot, ref, [{"drives.1.nope": 1.0}])
    with pytest.raises(scarasim.RobotFileError, match="must be > 0"):
        scarasim.simulate_batch(robot, ref, {"drives.2.L": [1e-3, 0.0]})
    with pytest.raises(scarasim.InputError, match="equal lengths"):
        scarasim.simulate_batch(robot, ref, {"controller.kp.1": [1, 2], "controller.kp.2": [3]})
    with pytest.raises(scarasim.InputError, match="at least one"):
        scarasim.simulate_batch(robot, ref, [])


_PLAIN_SCRIPT = r"""
import json, sys
import numpy as np
import scarasim
from scarasim.sim import kernel
from scarasim.motion import scenarios
from scarasim.model import fastkin
from scarasim.sim.simulation import simulate
assert not kernel.COMPILED
robot = scarasim.load_robot("paper")
out = {}
for case, mode in (("paper-3", "quintic"), ("paper-2", "step")):
    r = simulate(robot, scenarios.paper_reference(robot, case, mode=mode), dt_out=0.01)
    out[case + mode] = r.array(["q1", "q2", "q3", "i1", "i2", "i3", "v1"]).tolist()
rng = np.random.default_rng(5)
ref = scenarios.paper_reference(robot, "paper-3")
P = kernel.pack(robot, external_force=(0.1, -0.2, 3.0), thrust=(0.01, 20.0, 100.0))
X = np.column_stack([rng.uniform(-3, 3, (300, 2)), rng.uniform(0, 0.07, 300),
                     rng.uniform(-5, 5, (300, 3)), rng.uniform(-8, 8, (300, 3)),
                     rng.uniform(-1, 1, (300, 3))])
T = rng.uniform(-0.1, 2.6, 300)
dx = np.empty((300, kernel.NX))
for n in range(300):
    kernel.rhs(T[n], X[n], P, ref.breaks, ref.coefs, dx[n])
out["rhs"] = dx.tolist()
rng = np.random.default_rng(3)
q = np.column_stack([rng.uniform(-3, 3, 5000), rng.uniform(-2.5, 2.5, 5000),
                     rng.uniform(0, 0.07, 5000), rng.uniform(-6, 6, 5000)])
out["fk"] = fastkin.fk(robot, q).tolist()
p = robot.tool_pose(q)
ik = fastkin.ik(robot, p, elbow="both")
out["ik"] = np.nan_to_num(ik.q, nan=1e300).tolist()
json.dump(out, sys.stdout)
"""


def test_compiled_equals_plain_python(robot):
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    p = subprocess.run([sys.executable, "-c", _PLAIN_SCRIPT], capture_output=True, text=True,
                       env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    plain = json.loads(p.stdout)
    from scarasim.model import fastkin

    assert kernel.COMPILED
    # the right-hand side at random states: compiled (FMA, reassociation) vs plain Python
    rng = np.random.default_rng(5)
    ref = scenarios.paper_reference(robot, "paper-3")
    P = kernel.pack(robot, external_force=(0.1, -0.2, 3.0), thrust=(0.01, 20.0, 100.0))
    X = np.column_stack([rng.uniform(-3, 3, (300, 2)), rng.uniform(0, 0.07, 300),
                         rng.uniform(-5, 5, (300, 3)), rng.uniform(-8, 8, (300, 3)),
                         rng.uniform(-1, 1, (300, 3))])
    T = rng.uniform(-0.1, 2.6, 300)
    dx = np.empty((300, kernel.NX))
    for n in range(300):
        kernel.rhs(T[n], X[n], P, ref.breaks, ref.coefs, dx[n])
    np.testing.assert_allclose(dx, np.array(plain["rhs"]), rtol=1e-12, atol=1e-9)
    # whole runs: the same algorithm; a step accepted on one side of the error test and
    # rejected on the other may shift the trajectory by up to the integrator's tolerance
    for case, mode in (("paper-3", "quintic"), ("paper-2", "step")):
        r = simulate(robot, scenarios.paper_reference(robot, case, mode=mode), dt_out=0.01)
        got = r.array(["q1", "q2", "q3", "i1", "i2", "i3", "v1"])
        np.testing.assert_allclose(got[:, :3], np.array(plain[case + mode])[:, :3], rtol=0,
                                   atol=1e-7)
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-3, 3, 5000), rng.uniform(-2.5, 2.5, 5000),
                         rng.uniform(0, 0.07, 5000), rng.uniform(-6, 6, 5000)])
    np.testing.assert_allclose(fastkin.fk(robot, q), np.array(plain["fk"]), rtol=0, atol=1e-12)
    ik = fastkin.ik(robot, robot.tool_pose(q), elbow="both")
    np.testing.assert_allclose(np.nan_to_num(ik.q, nan=1e300), np.array(plain["ik"]),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["paper", "cobra600"])
def test_compiled_kinematics_equal_numpy_on_random_inputs(name):
    from scarasim.model import fastkin, kinematics

    robot = scarasim.load_robot(name)
    rng = np.random.default_rng(11)
    n = 50_000
    lo, hi = np.array(robot.limits.lower), np.array(robot.limits.upper)
    q = lo + (hi - lo) * rng.random((n, 4))
    q[:100] *= 40.0  # far outside any range: the reduction of sincos still holds
    T = kinematics.fk(robot, q)  # dispatches to fastkin for a batch this large
    np.testing.assert_allclose(T, kinematics._fk_numpy(robot, q), rtol=0, atol=1e-12)
    p = kinematics.tool_pose(robot, q[100:])
    p = np.concatenate([p, [[1.0, 1.0, 0.0, 0.0], [np.nan, 0.1, 0.0, 0.0]]])  # unreachable
    for elbow in ("pos", "neg", "both"):
        fast = fastkin.ik(robot, p, elbow=elbow)
        ref = kinematics._ik_batch_numpy(robot, p, elbow)
        np.testing.assert_array_equal(fast.reachable, ref.reachable)
        np.testing.assert_array_equal(fast.within_limits, ref.within_limits)
        np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-12)  # NaN where NaN
    assert not fast.reachable[-1].any() and not fast.reachable[-2].any()
