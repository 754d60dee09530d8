"""Drilling jobs with physically absurd values (feed = 1e-308 ...) are refused by the job
file's ranges with a one-line error; arithmetic that still overflows in a run is a JobError
naming the cause, never a traceback."""

from __future__ import annotations

import copy

import pytest

from scarasim.cli import main
from scarasim.jobs import drilling
from test_drilling import TWO_HOLES, _example_dict, _job, _toml_text


@pytest.mark.parametrize("changes, holes, message", [
    ({"drilling.feed": 1e-308}, None, "[drilling] feed = 1e-308: must be >= 1e-05 m/s"),
    ({"drilling.feed": 5.0}, None, "[drilling] feed = 5.0: must be <= 1 m/s"),
    ({"drilling.dwell": 1e308}, None, "[drilling] dwell = 1e+308: must be <= 60 s"),
    ({"drilling.retract_speed": 1e-300}, None,
     "[drilling] retract_speed = 1e-300: must be >= 1e-05 m/s"),
    ({"plate.surface_z": -1e300, "plate.safe_z": -0.035}, None,
     "[plate] surface_z = -1e+300: must be >= -10 m"),
    ({"plate.safe_z": 1e300}, None, "[plate] safe_z = 1e+300: must be <= 10 m"),
    ({"plate.approach": 1e300}, None, "[plate] approach = 1e+300: must be <= 1 m"),
    ({"rapid.settle": 1e300}, None, "[rapid] settle = 1e+300: must be <= 60 s"),
    ({"rapid.velocity_scale": 1e-300}, None,
     "[rapid] velocity_scale = 1e-300: must be >= 0.001"),
    ({"rapid.acceleration_scale": 1e-300}, None,
     "[rapid] acceleration_scale = 1e-300: must be >= 0.001"),
    ({"rapid.velocity": [1e-300, 1.0, 1.0, 1.0]}, None,
     "[rapid] velocity = [1e-300, 1.0, 1.0, 1.0]: must be 4 finite numbers >= 0.0001 and "
     "<= 100 (rad/s, rad/s, m/s, rad/s)"),
    ({"rapid.acceleration": [1.0, 1e-300, 1.0, 1.0]}, None,
     "[rapid] acceleration = [1.0, 1e-300, 1.0, 1.0]: must be 4 finite numbers >= 0.001 and "
     "<= 10000 (rad/s^2, rad/s^2, m/s^2, rad/s^2)"),
    ({"thrust.force": 1e300}, None, "[thrust] force = 1e+300: must be <= 10000 N"),
    ({"thrust.per_feed": 1e300}, None, "[thrust] per_feed = 1e+300: must be <= 1e+06 N s/m"),
    ({"theta4": 1e300}, None, "theta4 = 1e+300: must be <= 100 rad"),
    ({"output.dt": 1e-300}, None, "[output] dt = 1e-300: must be >= 1e-05 s"),
    ({"tolerance.xy_mm": 1e300}, None, "[tolerance] xy_mm = 1e+300: must be <= 1000 mm"),
    ({}, [{"x": 1e300, "y": 0.0, "depth": 0.01}], "hole 1 x = 1e+300: must be <= 10 m"),
    ({}, [{"x": 0.3, "y": -1e300, "depth": 0.01}], "hole 1 y = -1e+300: must be >= -10 m"),
    ({}, [{"x": 0.3, "y": 0.0, "depth": 1e300}], "hole 1 depth = 1e+300: must be <= 1 m"),
    ({}, [{"x": 0.3, "y": 0.0, "depth": 1e-300}], "hole 1 depth = 1e-300: must be >= 1e-06 m"),
    ({"rapid.velocity": [1e300, 1.0, 1.0, 1.0]}, None,
     "[rapid] velocity = [1e+300, 1.0, 1.0, 1.0]: must be 4 finite numbers >= 0.0001 and <= 100 "
     "(rad/s, rad/s, m/s, rad/s)"),
    ({"rapid.acceleration": [1.0, 1.0, 1.0, 1e300]}, None,
     "[rapid] acceleration = [1.0, 1.0, 1.0, 1e+300]: must be 4 finite numbers >= 0.001 and "
     "<= 10000 (rad/s^2, rad/s^2, m/s^2, rad/s^2)"),
    ({"theta4": 7.0}, None, "theta4 = 7 rad: outside the robot's limits [-6.28319, 6.28319] rad"),
])
def test_absurd_job_values_are_refused_by_their_range(changes, holes, message):
    with pytest.raises(drilling.JobError) as err:
        _job(changes, holes=holes)
    assert str(err.value) == f"test-job.toml: {message}"


def test_cli_feed_1e_308_is_one_line_exit_2(tmp_path, capsys):
    data = _example_dict()
    data["holes"] = copy.deepcopy(TWO_HOLES)
    data["drilling"]["feed"] = 1e-308
    job_file = tmp_path / "job.toml"
    job_file.write_text(_toml_text(data))
    code = main(["drill", str(job_file), "--out", str(tmp_path / "out"), "--no-figures"])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (f"scarasim drill: error: {job_file}: [drilling] feed = 1e-308: must be "
                   ">= 1e-05 m/s\n")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("error", [OverflowError("cannot convert float infinity to integer"),
                                   FloatingPointError("overflow encountered in multiply"),
                                   ZeroDivisionError("float division by zero")])
def test_arithmetic_failures_in_a_run_are_a_job_error_naming_the_cause(monkeypatch, error):
    job = _job(holes=copy.deepcopy(TWO_HOLES))

    def overflowing(*args, **kwargs):
        raise error

    monkeypatch.setattr(drilling.run, "plan_cycle", overflowing)
    with pytest.raises(drilling.JobError) as err:
        drilling.simulate_job(job)
    assert str(err.value) == (
        f"test-job.toml: the drilling cycle cannot be computed with this job's values "
        f"({type(error).__name__}: {error}); check the feed, speeds, times and heights "
        "against `scarasim schema job`")


def test_values_at_the_ends_of_the_ranges_still_load():
    job = _job({"drilling.feed": 1.0, "drilling.dwell": 60.0, "drilling.retract_speed": 10.0,
                "thrust.force": 0.0, "thrust.per_feed": 0.0, "rapid.settle": 60.0, "output.dt": 1e-5},
               holes=copy.deepcopy(TWO_HOLES))
    assert (job.feed, job.dwell, job.retract_speed, job.settle, job.dt_out) == \
        (1.0, 60.0, 10.0, 60.0, 1e-5)
