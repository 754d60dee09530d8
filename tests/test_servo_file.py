"""The sampled controllers' [controller] keys: each bad value one line naming the key and what
is allowed; the paper's PD file keeps the continuous loop (no sampled settings)."""

from __future__ import annotations

import numpy as np
import pytest

from scarasim.common.errors import InputError, RobotFileError
from scarasim.model.robot import robot_from_dict
from scarasim.motion import trajectory
from scarasim.sim.simulation import simulate

PD = {"kp": [600.0, 1200.0, 3000.0], "kd": [10.0, 30.0, 60.0]}


def _load(paper, controller):
    data = paper.to_dict()
    data["controller"] = controller
    return robot_from_dict(data, source="r.toml")


BAD = [
    ({"type": "fuzzy"}, "[controller] type = 'fuzzy': must be one of pd, pid, cascade, "
                        "computed-torque"),
    ({**PD, "sample_rate": -5.0}, "[controller] sample_rate = -5.0: must be > 0 Hz"),
    ({**PD, "sample_rate": "fast"}, "[controller] sample_rate = 'fast': must be a finite number"),
    ({**PD, "sample_rate": 1e9}, "[controller] sample_rate = 1000000000.0: must be <= 1e+07 Hz"),
    ({"type": "cascade", "sample_rate": 8000.0, "current_sample_rate": 12000.0},
     "[controller] current_sample_rate = 12000.0: must be a whole multiple of sample_rate = "
     "8000 Hz"),
    ({"type": "cascade", "sample_rate": 8000.0, "current_sample_rate": 4000.0},
     "[controller] current_sample_rate = 4000.0: must be a whole multiple of sample_rate"),
    ({**PD, "sample_rate": 1000.0, "delay": 1}, "[controller] delay = 1: must be true or false"),
    ({**PD, "sample_rate": 1000.0, "encoder_counts": 0},
     "[controller] encoder_counts = 0: must be an integer >= 1"),
    ({**PD, "sample_rate": 1000.0, "encoder_counts": 409.6},
     "[controller] encoder_counts = 409.6: must be an integer >= 1"),
    ({**PD, "delay": True}, "r.toml: [controller] delay needs sample_rate (Hz)"),
    ({**PD, "encoder_counts": 4096}, "encoder_counts needs sample_rate (Hz)"),
    ({"type": "cascade", "position_gain": [1.0, 2.0]},
     "[controller] position_gain = [1.0, 2.0]: must be 3 finite numbers > 0"),
    ({"type": "cascade", "velocity_gain": [1.0, -2.0, 3.0]},
     "[controller] velocity_gain = [1.0, -2.0, 3.0]: must be 3 finite numbers > 0"),
    ({"type": "cascade", "velocity_integral_gain": [1.0, 0.0, 3.0]},
     "velocity_integral_gain = [1.0, 0.0, 3.0]: must be 3 finite numbers > 0"),
    ({"type": "cascade", "current_gain": "high"}, "[controller] current_gain = 'high': must be"),
    ({"type": "cascade", "current_integral_gain": [1.0, 2.0, float("nan")]},
     "current_integral_gain = [1.0, 2.0, nan]: must be 3 finite numbers"),
    ({"type": "cascade", "current_limit": [0.0, 1.0, 1.0]},
     "[controller] current_limit = [0.0, 1.0, 1.0]: must be 3 finite numbers > 0 and <= 1e+09 (A)"),
    ({**PD, "current_gain": [1.0, 1.0, 1.0]},
     "[controller] current_gain is a cascade gain; set type = 'cascade'"),
    ({"type": "cascade", **PD}, "[controller] kp is a PD gain; the cascade uses position_gain"),
    ({"type": "cascade", "ki": [1.0, 1.0, 1.0]}, "[controller] ki is given but type is "
                                                 "'cascade'"),
    ({"kd": [1.0, 1.0, 1.0]}, "[controller] kp missing: required: 3 finite numbers"),
    ({"type": "computed-torque", "kp": [1.0, 1.0, 1.0]}, "[controller] kd missing: required"),
    ({**PD, "feedback": "cascade"}, "[controller] feedback is for type = 'computed-torque'"),
    ({"type": "computed-torque", "feedback": "lqr"},
     "[controller] feedback = 'lqr': must be one of pd, cascade"),
    ({**PD, "model_error": {"scale": 1.1}},
     "[controller] model_error is for type = 'computed-torque'"),
    ({"type": "computed-torque", **PD, "model_error": {"scale": 0.0}},
     "[controller] model_error = {'scale': 0.0}: must be an inline table of factors > 0"),
    ({"type": "computed-torque", **PD, "model_error": {"mas": 1.2}},
     "model_error = {'mas': 1.2}: must be an inline table of factors > 0 and <= 100 out of "
     "scale, mass, inertia, rotor_inertia, friction"),
    ({"type": "computed-torque", **PD, "model_error": 1.1},
     "[controller] model_error = 1.1: must be an inline table of factors"),
    ({"type": "cascade", "sampel_rate": 1000.0}, "unknown key 'sampel_rate' in [controller]"),
]


@pytest.mark.parametrize("controller, words", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_controller_keys_give_one_line_naming_the_key(paper, controller, words):
    with pytest.raises(RobotFileError) as err:
        _load(paper, controller)
    text = str(err.value)
    assert "\n" not in text and text.startswith("r.toml: ")
    assert words in text


def test_the_paper_pd_stays_continuous(paper):
    assert paper.controller.servo is None
    assert _load(paper, dict(PD)).controller.servo is None
    sampled = _load(paper, {**PD, "sample_rate": 1000.0})
    assert sampled.controller.servo.sample_rate == 1000.0
    assert sampled.controller.servo.cascade is None


def test_cascade_alone_gets_the_defaults(paper):
    s = _load(paper, {"type": "cascade"}).controller.servo
    assert (s.sample_rate, s.current_sample_rate, s.delay, s.encoder_counts) == (
        8000.0, 8000.0, False, None)
    fast = _load(paper, {"type": "cascade", "sample_rate": 4000.0,
                         "current_sample_rate": 16000.0}).controller.servo
    assert fast.current_per_sample == 4


def test_user_controller_errors_are_one_line(paper):
    hold = trajectory.hold(paper, [0.0, 1.0, 0.0, 0.0], 0.01)
    with pytest.raises(InputError, match="controller must be a callable"):
        simulate(paper, hold, controller=3.0)
    with pytest.raises(InputError, match=r"controller returned .* at t = 0 s; it must return "
                                         r"three finite voltages"):
        simulate(paper, hold, controller=lambda t, q, qd, i, ref: np.zeros(2))
    with pytest.raises(InputError, match="three finite voltages"):
        simulate(paper, hold, controller=lambda t, q, qd, i, ref: [np.nan, 0.0, 0.0])


def test_schema_publishes_the_new_keys():
    from scarasim.common.schema import json_schema
    from scarasim.model.robot_file import ROBOT_FILE

    props = json_schema(ROBOT_FILE)["properties"]["controller"]["properties"]
    assert props["type"]["enum"] == ["pd", "pid", "cascade", "computed-torque"]
    assert props["model_error"]["properties"]["scale"]["exclusiveMinimum"] == 0
    assert props["encoder_counts"]["type"] == "integer"
