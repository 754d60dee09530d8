"""Upper ends of the inputs: durations, poses, sweeps, sample counts, step caps, frame rates.

Each of these ended in a Python traceback (OverflowError in T**5 or sweep**2, numpy's
allocation error, numba's integer overflow, Pillow's 16-bit delay) before it was bounded; now
each is one line on stderr and exit 2, or an InputError from the library.
"""

from __future__ import annotations

import pytest

import scarasim
from scarasim import cli
from scarasim.motion import reference, scenarios, trajectory
from scarasim.sim.batch import simulate_batch
from scarasim.sim.simulation import simulate


def one_line_error(capsys, argv, *expected):
    with pytest.raises(SystemExit) as exit_:
        raise SystemExit(cli.main([str(a) for a in argv]))
    out, err = capsys.readouterr()
    assert exit_.value.code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for text in expected:
        assert text in err, err
    return err


@pytest.mark.parametrize("argv, expected", [
    (["simulate", "--from", "0", "0", "0", "0", "--to", "0.1", "0", "0", "0", "--t-move",
      "1e110", "--out", "{tmp}/o"], "longer than MAX_DURATION_S = 1e+07 s"),
    (["plan", "joint", "--from", "0", "1", "0", "0", "--to", "1", "1.2", "0.04", "0.5",
      "--t-move", "1e70", "--profile", "quintic"], "longer than MAX_DURATION_S"),
    (["plan", "line", "--from", "0.3", "0", "-0.01", "0", "--to", "0.25", "0.15", "-0.01", "0",
      "--duration", "1e300"], "longer than MAX_DURATION_S"),
    (["plan", "arc", "--from", "0.3", "0", "-0.02", "0", "--center", "0.25", "0.05", "--sweep",
      "1e300", "--deg"], "arc sweep must be a non-zero angle within +-25.1327 rad"),
    (["plan", "line", "--from", "1e300", "0", "-0.01", "0", "--to", "0.25", "0.15", "-0.01",
      "0"], "line start must be (x, y, z) or (x, y, z, phi), finite, in m and rad, each within"),
    (["plan", "line", "--from", "0.3", "0", "-0.01", "0", "--to", "0.25", "0.15", "-0.01", "0",
      "--out", "{tmp}/p.csv", "--dt", "1e-300"], "samples; at most 1e+07 (a larger --dt)"),
    (["simulate", "paper-3", "--max-steps", "1000000000000000000000000", "--out", "{tmp}/o"],
     "allowed a whole number of steps >= 1 (at most 1e+12)"),
])
def test_upper_ends_are_one_line_errors(tmp_path, capsys, argv, expected):
    one_line_error(capsys, [a.format(tmp=tmp_path) for a in argv], expected)
    assert not (tmp_path / "o").exists() and not (tmp_path / "p.csv").exists()


def test_animate_frame_rate_is_bounded(tmp_path, capsys):
    run = tmp_path / "run"
    assert cli.main(["simulate", "paper-1", "--t-end", "0.2", "--t-move", "0.1", "--out",
                     str(run), "--no-figures", "--dt-out", "0.01"]) == 0
    capsys.readouterr()
    err = one_line_error(capsys, ["animate", run, "--out", tmp_path / "a.gif", "--fps", "1e-3"],
                         "frames per second: allowed 0.01 to 120")
    assert not (tmp_path / "a.gif").exists(), err


def test_library_bounds():
    robot = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(robot, "paper-1", t_move=0.1, t_end=0.2)
    with pytest.raises(scarasim.InputError, match="h_max = 1e-300: allowed a positive largest "
                                                  "step in seconds, at least 1e-09 s"):
        simulate(robot, ref, h_max=1e-300)
    with pytest.raises(scarasim.InputError, match="needs at least one variant"):
        simulate_batch(robot, ref, {"controller.kp.1": []})
    with pytest.raises(scarasim.InputError, match="longer than MAX_DURATION_S"):
        trajectory.quintic(robot, [0, 0, 0, 0], [0.1, 0, 0, 0], 2e7)
    # the bounds themselves are usable values
    assert reference.check_time(reference.MAX_DURATION_S, "t") == 1e7
    long_hold = trajectory.quintic(robot, [0, 0, 0, 0], [0.1, 0, 0, 0], 1.0, t_final=1e7)
    assert long_hold.t_final == 1e7
