"""`scarasim tune` hardening: the printed robot-file lines are valid TOML that reproduces the
best values, and gains the objective cannot see are frozen at the robot's values."""

from __future__ import annotations

import copy
import json
import sys

import pytest

from scarasim import cli
from scarasim.jobs import tune
from scarasim.jobs.sweep import Scenario
from scarasim.model.robot import robot_from_dict
from scarasim.motion import scenarios
from scarasim.sim import simulation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PAPER3 = Scenario(kind="paper", case="paper-3", dt_out=5e-3)


def merged(robot, overrides: dict):
    """The robot with a parsed TOML snippet laid over its file (tables merged key by key)."""
    data = copy.deepcopy(robot.to_dict())

    def lay(node: dict, over: dict) -> None:
        for key, value in over.items():
            if isinstance(value, dict):
                assert isinstance(node.get(key), dict), key  # an existing table
                lay(node[key], value)
            else:
                assert key in node, key  # only keys the file has
                node[key] = value

    lay(data, overrides)
    return robot_from_dict(data, source="merged")


def printed_toml(text: str) -> str:
    head = "  robot-file lines with the best values (TOML, to paste over the robot file):\n"
    assert head in text, text
    return text.split(head, 1)[1]


def test_printed_lines_are_toml_that_gives_the_best_values(capsys, paper):
    args = ["tune", "paper-3", "--params",
            "controller.kp.1,controller.kd.1,drives.1.gear_ratio,links.quill.mass,gravity",
            "--objective", "max_tracking_error_theta1_rad", "--budget", "16",
            "--dt-out", "5e-3"]
    assert cli.main(args + ["--json"]) == 0
    best = json.loads(capsys.readouterr().out)["best"]
    assert cli.main(args) == 0
    snippet = printed_toml(capsys.readouterr().out)
    data = tomllib.loads(snippet)
    # full lists (the untuned entries keep the robot's values), one table per section
    assert data["controller"] == {"kp": [best["controller.kp.1"], 1200.0, 3000.0],
                                  "kd": [best["controller.kd.1"], 30.0, 60.0]}
    assert data["drives"] == {"1": {"gear_ratio": best["drives.1.gear_ratio"]}}
    assert data["links"] == {"quill": {"mass": best["links.quill.mass"]}}
    assert data["gravity"] == best["gravity"]
    robot = merged(paper, data)
    assert robot.to_dict() == paper.with_values(best).to_dict()
    # pasted, the lines give exactly the tuned objective
    res = simulation.simulate(robot, scenarios.paper_reference(robot, "paper-3"), dt_out=5e-3)
    tuned = tune.tune(paper, PAPER3, ["controller.kp.1", "controller.kd.1",
                                      "drives.1.gear_ratio", "links.quill.mass", "gravity"],
                      "max_tracking_error_theta1_rad", budget=16)
    assert res.summary["max_tracking_error_theta1_rad"] == tuned.f_best


def test_toml_lines_by_hand(paper):
    from scarasim.cli.tune import _robot_file_toml

    text = _robot_file_toml(paper, ["drives.2.L", "gravity", "controller.kd.3",
                                    "limits.velocity.2"], [2e-3, 9.5, 61.25, 1.75])
    assert text == ("gravity = 9.5\n"
                    "[drives.2]\nL = 0.002\n"
                    "[controller]\nkd = [10.0, 30.0, 61.25]\n"
                    "[limits]\nvelocity = [3.0, 1.75, 0.5, 6.0]\n")
    assert tomllib.loads(text)["limits"]["velocity"] == [3.0, 1.75, 0.5, 6.0]


def test_gains_the_objective_cannot_see_are_frozen(paper):
    """max_path_deviation_mm is the x-y path: the quill's kp3, kd3 move it by < 1e-8 relative
    at +-5 % (integration noise), so they stay at the robot's values and the quill's droop
    stays R m3 g / (k3 eta3 KT kp3) = 3.5 * 0.4 * 9.81 / (66.67 * 1 * 0.047 * 3000) = 1.461 mm."""
    result = tune.tune(paper, PAPER3, ["controller.kp", "controller.kd"],
                       "max_path_deviation_mm", budget=40)
    assert result.frozen == ("controller.kp.3", "controller.kd.3")
    assert result.x_best[2] == 3000.0 and result.x_best[5] == 60.0
    droop = 3.5 * 0.4 * 9.81 / ((2.0 / 0.030) * 1.0 * 0.047 * 3000.0)
    best = paper.with_values(dict(zip(result.keys, result.x_best)))
    res = simulation.simulate(best, scenarios.paper_reference(best, "paper-3"), dt_out=5e-3)
    assert res.summary["final_error_d3_m"] == pytest.approx(-droop, rel=1e-4)
    assert res.summary["max_path_deviation_mm"] == result.f_best
    assert result.f_best < 0.5 * result.f_start  # the four x-y gains are still tuned
    assert result.n_evaluations <= 40  # the 12 probes count in the budget
    assert "frozen" in result.message and "controller.kp.3, controller.kd.3" in result.message


def test_probe_can_be_turned_off_and_a_tiny_budget_skips_it(paper):
    free = tune.tune(paper, PAPER3, ["controller.kp.3"], "max_path_deviation_mm", budget=4,
                     probe=0.0)
    assert free.frozen == ()
    tiny = tune.tune(paper, PAPER3, ["controller.kp.1", "controller.kp.3"],
                     "max_path_deviation_mm", budget=5)
    assert tiny.frozen == () and tiny.n_evaluations <= 5
    assert "too small a budget to probe" in tiny.message
    blind = tune.tune(paper, PAPER3, ["controller.kp.3"], "max_path_deviation_mm", budget=10)
    assert blind.frozen == ("controller.kp.3",) and blind.n_evaluations == 3
    assert blind.x_best == (3000.0,) and blind.f_best == blind.f_start


def test_cli_says_which_gains_are_frozen(capsys):
    code = cli.main(["tune", "paper-3", "--params", "controller.kp.1,controller.kp.3",
                     "--objective", "max_path_deviation_mm", "--budget", "12",
                     "--dt-out", "5e-3"])
    text = capsys.readouterr().out
    assert code == 0
    assert "  controller.kp.3" in text and "frozen" in text
    assert ("  note: frozen at the robot's values: controller.kp.3 (max_path_deviation_mm "
            "changes by less than 1e-05 of its value when it moves by 5 %)") in text
    assert cli.main(["tune", "paper-3", "--params", "controller.kp.3", "--objective",
                     "max_path_deviation_mm", "--probe", "-1"]) == 2
    assert "--probe must be >= 0 and < 1" in capsys.readouterr().err
