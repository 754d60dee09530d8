"""The sampled loop compiled without reference counting (sim/servo.py ``sampled_loop``,
common.jit.jit_borrowing) and with it for a user's compiled law (``sampled_loop_counted``):
their arrays are the caller's (servo.workspace), so a run must free what its compiled callees
allocate, leave the final state in the workspace, and compute the same bits as the same loop
run as Python.

* numba's own allocation counters (NRT statistics): every allocation made during a run, on the
  explicit span and on RODAS4's (rodas_span), and by a user's law that allocates (compiled
  here, in the loop that keeps reference counting), is freed;
* the state left in the workspace is the last output row, on both span integrators;
* the compiled loop equals its Python run (``py_func``, the compiled blocks called from
  Python) bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from scarasim.common.jit import COMPILED
from scarasim.model.robot import robot_from_dict
from scarasim.motion import scenarios
from scarasim.sim import kernel, servo, servo_run
from scarasim.sim.simulation import DEFAULT_RTOL

from _nrt import left_by

pytestmark = pytest.mark.skipif(not COMPILED, reason="numba's allocation counters need numba")

T_END = 0.05


def _robot(paper, controller):
    """The paper robot with these [controller] keys added (a cascade: its keys alone)."""
    data = paper.to_dict()
    kept = {} if controller.get("type") == "cascade" else data["controller"]
    data["controller"] = {**kept, **controller}
    return robot_from_dict(data, source="test")


def _loop_arguments(robot, ref, rate, law=None, S=None, mem=None):
    """sampled_loop's arguments for the robot file's controller (or the law given) over T_END
    with outputs every 1 ms; the workspace last."""
    settings = servo_run.settings_of(robot)
    fast = settings.current_sample_rate if settings.cascade is not None else rate
    P = kernel.pack(robot)
    t = np.linspace(0.0, T_END, int(round(T_END / 1e-3)) + 1)
    if law is None:
        law, S = servo.builtin_law, servo_run.builtin_parameters(robot, P, settings, fast, True)
        mem = np.zeros(servo.NMEM)
    x0 = np.concatenate([ref.q_start[:3], np.zeros(kernel.NX - 3)])
    cfg = servo.loop_config(settings, robot.drives, fast)
    Y, V = np.empty((len(t), kernel.NX)), np.empty((len(t), 3))
    atol = np.full(kernel.NX, 1e-8)
    return (t, servo.plant_parameters(P), np.ascontiguousarray(ref.breaks, dtype=float),
            np.ascontiguousarray(ref.coefs, dtype=float), cfg, law, S, mem, DEFAULT_RTOL, atol,
            0.01, 10**6, 1e6, Y, V, servo.workspace(x0, t, cfg))


@pytest.fixture(scope="module")
def paper3(paper):
    return scenarios.paper_reference(paper, "paper-3")


@pytest.fixture(scope="module")
def allocating_pd():
    """A user's compiled PD that allocates its gains as an array at every call."""
    import numba

    @numba.njit
    def law(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
        gains = np.array([S[0], S[1], S[2], S[3], S[4], S[5]])
        for j in range(3):
            v[j] = gains[j] * (r[j] - q[j]) + gains[3 + j] * (rd[j] - qd[j])
        mem[0] += 1.0

    return law


@pytest.mark.parametrize("rate", [8000.0, 50.0])  # the explicit span; RODAS4 (rodas_span)
def test_a_run_frees_all_it_allocates(paper, paper3, allocating_pd, rate):
    robot = _robot(paper, {"sample_rate": rate})
    gains = np.array(robot.controller.kp + robot.controller.kd, dtype=float)
    for law, S in [(None, None), (allocating_pd, gains)]:
        loop = servo.loop_for(servo.builtin_law if law is None else law)
        assert loop is (servo.sampled_loop if law is None else servo.sampled_loop_counted)
        loop(*_loop_arguments(robot, paper3, rate, law, S, np.zeros(1)))  # (compiled first)
        mem = np.zeros(1)
        args = _loop_arguments(robot, paper3, rate, law, S, mem)
        def check(out):
            status, t_stop, n_acc, _ = out
            assert status == kernel.OK and t_stop == T_END and n_acc > 0

        assert left_by(lambda: loop(*args), check)[0] == (0, 0)
        if law is not None:  # the law ran at every sample: 400 at 8 kHz, 3 at 50 Hz
            assert mem[0] == int(np.ceil(T_END * rate - 1e-9))


@pytest.mark.parametrize("rate", [8000.0, 50.0])
def test_the_final_state_is_left_in_the_workspace(paper, paper3, rate):
    args = _loop_arguments(_robot(paper, {"sample_rate": rate}), paper3, rate)
    Y, work = args[13], args[-1]
    assert servo.sampled_loop(*args)[0] == kernel.OK
    np.testing.assert_array_equal(work[0][:9], Y[-1, :9])
    assert abs(Y[-1, 0] - paper3.q_start[0]) > 1e-4  # the arm moved


def test_the_compiled_loop_equals_its_python_run_bit_for_bit(paper, paper3):
    robot = _robot(paper, {"type": "cascade", "sample_rate": 4000.0,
                           "current_sample_rate": 8000.0, "delay": True,
                           "encoder_counts": 4096})
    compiled = _loop_arguments(robot, paper3, 4000.0)
    python = _loop_arguments(robot, paper3, 4000.0)
    assert servo.sampled_loop(*compiled) == servo.walk_samples.py_func(*python)
    for a, b in [(compiled[13], python[13]), (compiled[14], python[14]),
                 (compiled[7], python[7]), (compiled[-1][0], python[-1][0])]:  # Y, V, mem, x
        np.testing.assert_array_equal(a, b)
    assert np.ptp(compiled[14][:, 0]) > 1.0  # the voltages moved



def test_the_built_in_loop_loads_from_the_disk_cache_in_a_new_process():
    """The built-in law's loop takes no function argument (numba keys one by its address), so
    a later process loads it from the cache instead of compiling it again (about 20 s)."""
    import subprocess
    import sys

    probe = (
        "import scarasim\n"
        "from scarasim.model.robot import robot_from_dict\n"
        "from scarasim.motion import scenarios\n"
        "from scarasim.sim import servo\n"
        "data = scarasim.load_robot('paper').to_dict()\n"
        "data['controller'] = {'type': 'cascade'}\n"
        "robot = robot_from_dict(data, source='probe')\n"
        "assert scarasim.simulate(robot, scenarios.paper_reference(robot, 'paper-3'),\n"
        "                         t_end=0.01).success\n"
        "s = servo.builtin_loop.stats\n"
        "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))\n")
    runs = [subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                           timeout=600) for _ in range(2)]  # the first may compile and save
    assert runs[1].returncode == 0, runs[1].stderr
    hits, misses = map(int, runs[1].stdout.split())
    assert hits >= 1 and misses == 0, runs[1].stdout
