"""A control law of one's own on a real plant (sim/plant_user_law.py): the robot file's sampled
PD written as a user's law, compiled or in Python, gives the file's own sampled run bit for bit
(encoder, delay, current limit, flexible drives, the spline and a driven theta4 all on, as
scara600 has them); the law's memory and its slow flag; bad answers refused in one line."""

from __future__ import annotations

import numba
import numpy as np
import pytest

import scarasim
from scarasim.common.errors import InputError
from scarasim.model.robot import robot_from_dict
from scarasim.motion.trajectory import quintic
from scarasim.sim import plant_kernel as pk
from scarasim.sim.simulation import simulate

CHANNELS = [f"{c}{j}" for c in ("q", "qd", "i", "v", "p", "w", "limited") for j in (1, 2, 3, 4)]


def _robot(controller: dict):
    data = scarasim.load_robot("scara600").to_dict()
    data["controller"] = controller
    return robot_from_dict(data, source="<test>")


def _move(robot):
    return quintic(robot, [0.0, 0.5, 0.0, 0.0], [0.6, -0.3, 0.05, 1.0], 0.15, t_final=0.25)


@numba.njit
def pd_law(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
    """The file's PD (kp, kd, its feed-forward voltage in S), as plant_servo.law computes it."""
    for j in range(4):
        v[j] = S[j] * (r[j] - q[j]) + S[4 + j] * (rd[j] - qd[j]) + S[8 + j]
    mem[0] += 1.0
    if slow:
        mem[1] += 1.0


def _gains(robot) -> np.ndarray:
    P = pk.pack(robot)
    o = [pk.P_DRIVE + j * pk.P_STRIDE for j in range(4)]
    return np.array([P[k + pk.D_KP] for k in o] + [P[k + pk.D_KD] for k in o]
                    + [P[k + pk.D_VFF] for k in o])


def _python_pd(S):
    def law(t, q, qd, i, refs):
        r, rd, _ = refs
        return [S[j] * (r[j] - q[j]) + S[4 + j] * (rd[j] - qd[j]) + S[8 + j] for j in range(4)]
    return law


@pytest.fixture(scope="module")
def sampled_pd():
    """scara600 under its file's PD sampled at 2 kHz with an encoder and a delay, and the move."""
    robot = _robot({"kp": [3000.0, 1500.0, 8000.0], "kd": [60.0, 20.0, 120.0],
                    "gravity_feedforward": True, "sample_rate": 2000.0, "delay": True,
                    "encoder_counts": 4096})
    assert robot.plant.drive4 is not None and robot.plant.spline is not None
    return robot, _move(robot), simulate(robot, _move(robot))


def test_the_files_pd_as_a_users_law_gives_the_same_run_bit_for_bit(sampled_pd):
    robot, ref, file_run = sampled_pd
    assert file_run.success, file_run.message
    S = _gains(robot)
    assert np.all(S[:4] > 0)  # drive 4 driven, its gains the file's rule
    for law in (pd_law, _python_pd(S)):
        own = simulate(robot, ref, controller=law, controller_params=S, controller_memory=2)
        assert own.success, own.message
        for name in CHANNELS:
            assert np.array_equal(own[name], file_run[name]), name
    assert own.summary["controller"] == "user" and own.summary["sample_rate_hz"] == 2000.0
    assert file_run.summary["controller"] != "user"


def test_the_law_is_called_at_each_instant():
    """With a cascade file the law is called at the current loop's rate; a continuous file's
    robot runs it at 8 kHz (a Python law's calls counted)."""
    calls = []

    def counting(t, q, qd, i, refs):
        calls.append(t)
        return [0.0] * 4

    robot = _robot({"type": "cascade", "sample_rate": 1000.0, "current_sample_rate": 4000.0})
    res = scarasim.simulate(robot, _move(robot), t_end=0.05, controller=counting)
    assert res.success
    assert len(calls) == 200 and calls[0] == 0.0 and abs(calls[-1] - 0.04975) < 1e-12
    assert res.summary["sample_rate_hz"] == 1000.0
    continuous = _robot({"kp": [3000.0, 1500.0, 8000.0], "kd": [60.0, 20.0, 120.0]})
    calls.clear()
    scarasim.simulate(continuous, _move(continuous), t_end=0.01, controller=counting)
    assert len(calls) == 80  # 8 kHz


def test_a_laws_memory_and_slow_flag(monkeypatch):
    from scarasim.sim import plant_user_law

    kept = {}
    real = plant_user_law.integrate_user_law

    def spy(robot, x0, P, run, breaks, coefs, state_bound, law, S, mem):
        out = real(robot, x0, P, run, breaks, coefs, state_bound, law, S, mem)
        kept["mem"] = mem.copy()
        return out

    monkeypatch.setattr(plant_user_law, "integrate_user_law", spy)
    robot = _robot({"type": "cascade", "sample_rate": 1000.0, "current_sample_rate": 4000.0})
    S = np.zeros(12)
    res = simulate(robot, _move(robot), t_end=0.05, controller=pd_law, controller_params=S,
                   controller_memory=2)
    assert res.success
    assert kept["mem"].tolist() == [200.0, 50.0]  # every 0.25 ms; slow every 1 ms


@pytest.mark.parametrize("answer, says", [
    ((0.0, 0.0, 0.0), "it must return four finite voltages, one per drive slot"),
    ((0.0, np.nan, 0.0, 0.0), "it must return four finite voltages"),
])
def test_a_python_law_with_a_bad_answer_is_one_line(answer, says):
    robot = _robot({"kp": [3000.0, 1500.0, 8000.0], "kd": [60.0, 20.0, 120.0]})
    with pytest.raises(InputError, match=says) as err:
        simulate(robot, _move(robot), t_end=0.01, controller=lambda *a: answer)
    assert "\n" not in str(err.value) and "t = 0 s" in str(err.value)


def test_a_compiled_law_writing_nan_is_one_line():
    @numba.njit
    def bad(t, slow, q, qd, i, r, rd, rdd, S, mem, v):
        v[1] = np.nan if t > 0.001 else 0.0

    robot = _robot({"kp": [3000.0, 1500.0, 8000.0], "kd": [60.0, 20.0, 120.0]})
    with pytest.raises(InputError, match="controller wrote voltages .* they must be finite"):
        simulate(robot, _move(robot), t_end=0.01, controller=bad)
    with pytest.raises(InputError, match="controller must be a callable"):
        simulate(robot, _move(robot), t_end=0.01, controller=3.0)


def test_without_a_fourth_drive_its_slot_reads_the_reference_and_is_not_applied():
    """The paper robot with a payload (a plant whose theta4 stays kinematic): the file's PD
    as a law gives the file's sampled run bit for bit, whatever the law writes in slot 4;
    the slot reads theta4's reference and no current."""
    data = scarasim.load_robot("paper").to_dict()
    data["payload"] = {"mass": 1.5, "offset": [0.02, 0.0]}
    data["controller"] = {**data["controller"], "sample_rate": 4000.0}
    robot = robot_from_dict(data, source="<test>")
    assert robot.plant is not None and robot.plant.drive4 is None
    ref = quintic(robot, [0.0, 0.5, 0.0, 0.0], [0.6, -0.3, 0.05, 1.0], 0.15, t_final=0.25)
    file_run = simulate(robot, ref)
    S = _gains(robot)
    assert S[3] == 0.0 and S[7] == 0.0
    seen = []

    def law(t, q, qd, i, refs):
        seen.append((q[3], qd[3], i[3], refs[0][3]))
        v = _python_pd(S)(t, q, qd, i, refs)
        return v[:3] + [1e6]  # (slot 4: not applied)

    own = simulate(robot, ref, controller=law)
    for name in CHANNELS[:12] + [f"v{j}" for j in (1, 2, 3)]:
        assert np.array_equal(own[name], file_run[name]), name
    assert all(q4 == r4 and c4 == 0.0 for q4, _, c4, r4 in seen)
    assert abs(seen[-1][0] - 1.0) < 1e-12 and seen[-1][1] == 0.0  # held at the end


def test_under_a_cascade_file_the_speed_is_read_at_the_position_loops_instants():
    """As on the paper's plant (servo.measure): an encoder's speed is its backward difference
    over the slow period, read at the slow instants and held between them; the position is
    read at every call."""
    from scarasim.sim.plant_servo import encoder_steps

    robot = _robot({"type": "cascade", "sample_rate": 1000.0, "current_sample_rate": 4000.0,
                    "encoder_counts": 4096})
    step = encoder_steps(robot.controller.servo, pk.pack(robot))[0]
    seen = []

    def law(t, q, qd, i, refs):
        seen.append((q[0], qd[0]))
        return [4.0, 0.0, 0.0, 0.0]  # (joint 1 turns)

    res = simulate(robot, _move(robot), t_end=0.05, controller=law)
    assert res.success and len(seen) == 200
    q, qd = np.array(seen).T
    for k in range(1, 200):
        if k % 4:
            assert qd[k] == qd[k - 1], k  # held between the slow instants
        else:
            assert qd[k] == (q[k] - q[k - 4]) / 1e-3, k  # over the slow period
    counts = q / step
    assert np.all(np.abs(counts - np.round(counts)) < 1e-9) and np.ptp(q) > 10 * step
    assert len(set(q[1::4]) | set(q[::4])) > len(set(q[::4]))  # positions read between them


def test_a_law_of_ones_own_replaces_a_computed_torque_file_with_a_model_error():
    """model_error concerns the file's computed torque, which a law of one's own replaces:
    not refused then (the file's own controller is, in one line)."""
    robot = _robot({"type": "computed-torque", "feedback": "pd", "kp": [3000.0, 1500.0, 8000.0],
                    "kd": [60.0, 20.0, 120.0], "sample_rate": 1000.0,
                    "model_error": {"scale": 1.1}})
    res = simulate(robot, _move(robot), t_end=0.01, controller=lambda *a: [0.0] * 4)
    assert res.success and res.summary["controller"] == "user"
    with pytest.raises(InputError, match="model_error runs on the paper's plant only"):
        simulate(robot, _move(robot), t_end=0.01)
