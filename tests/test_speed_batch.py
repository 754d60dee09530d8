"""simulate_batch(keep="metrics") (issue 15): the variants in chunks, only the metrics kept;
the metrics equal the full mode's bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import scarasim
from scarasim.common.errors import InputError
from scarasim.motion import scenarios
from scarasim.sim import batch


@pytest.fixture(scope="module")
def case():
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-3")
    table = {"controller.kp.1": [300.0, 500.0, 700.0, 900.0, 1100.0],
             "drives.2.gear_ratio": [150.0, 180.0, 200.0, 230.0, 260.0],
             "links.quill.mass": [0.2, 0.4, 0.5, 0.6, 0.8]}
    return robot, ref, table


def test_metrics_only_equals_the_full_mode_bit_for_bit(case, monkeypatch):
    robot, ref, table = case
    full = scarasim.simulate_batch(robot, ref, table, t_end=0.3)
    monkeypatch.setattr(batch, "METRICS_CHUNK", 2)  # 5 variants: chunks of 2, 2 and 1
    lean = scarasim.simulate_batch(robot, ref, table, t_end=0.3, keep="metrics")
    assert lean.states is None and lean.voltages is None and lean.forces is None
    assert lean.robots == () and len(lean) == 5
    np.testing.assert_array_equal(lean.success, full.success)
    np.testing.assert_array_equal(lean.t, full.t)
    assert list(lean.metrics) == list(full.metrics)
    for name, values in full.metrics.items():
        assert lean.metrics[name].shape == values.shape
        np.testing.assert_array_equal(lean.metrics[name], values, err_msg=name)
    # the metrics are of these variants: different gains give different errors
    assert len(set(full.metrics["max_tracking_error"][:, 0].tolist())) == 5
    assert set(lean.table()) == set(full.table())
    assert "5 variants" in repr(lean)


def test_metrics_only_has_no_result(case):
    robot, ref, table = case
    lean = scarasim.simulate_batch(robot, ref, {"controller.kp.1": [400.0]}, t_end=0.1,
                                   keep="metrics")
    with pytest.raises(InputError, match="kept only its metrics"):
        lean.result(0)


def test_keep_must_be_known(case):
    robot, ref, _ = case
    with pytest.raises(InputError, match=r"keep must be 'all' or 'metrics'; got 'states'"):
        scarasim.simulate_batch(robot, ref, {"controller.kp.1": [400.0]}, keep="states")
