"""The drilling job: the shipped example meets its targets, bad jobs fail with the named cause
(before simulating, or after with the cause in the summary), the optimized hole order is never
longer than the given one, outputs and the command line."""

from __future__ import annotations

import copy
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scarasim.jobs import drilling
from scarasim.cli import main
from scarasim.views import drill_report

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "drill_job.toml"
L1, L2 = 0.25, 0.15


def _example_dict() -> dict:
    with open(EXAMPLE, "rb") as fh:
        return tomllib.load(fh)


def _job(changes=None, holes=None, drop=(), source="test-job.toml") -> drilling.Job:
    """The example job with some keys changed ('plate.safe_z': -0.03, ...)."""
    data = _example_dict()
    for dotted, value in (changes or {}).items():
        node = data
        *path, last = dotted.split(".")
        for p in path:
            node = node.setdefault(p, {})
        node[last] = value
    for dotted in drop:
        node = data
        *path, last = dotted.split(".")
        for p in path:
            node = node[p]
        del node[last]
    if holes is not None:
        data["holes"] = holes
    return drilling.job_from_dict(data, source=source)


def _toml_text(data: dict) -> str:
    """A small TOML writer for job dicts (scalars, lists, tables, the [[holes]] array)."""
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = [f"{k} = {val(v)}" for k, v in data.items() if not isinstance(v, (dict, list))
             or (isinstance(v, list) and not (v and isinstance(v[0], dict)))]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{kk} = {val(vv)}" for kk, vv in v.items()]
    for h in data.get("holes", []):
        lines.append("[[holes]]")
        lines += [f"{kk} = {val(vv)}" for kk, vv in h.items()]
    return "\n".join(lines) + "\n"


TWO_HOLES = [{"x": 0.27, "y": -0.06, "depth": 0.008}, {"x": 0.30, "y": 0.0, "depth": 0.012}]


@pytest.fixture(scope="module")
def example():
    job = drilling.load_job(EXAMPLE)
    return job, drilling.simulate_job(job)


# --------------------------------------------------------------------------- the example


def test_example_job_meets_its_targets(example):
    job, res = example
    assert len(job.holes) >= 8
    s = res.summary
    assert s["success"], s["failures"]
    assert s["holes_ok"] == len(job.holes) == len(res.holes)
    for h in res.holes:
        assert h.xy_error_mm <= 0.05
        assert abs(h.depth_error_mm) <= 0.1
    assert max(s["saturated_fraction"]) <= 0.10
    assert s["max_position_error_mm"] == pytest.approx(max(h.xy_error_mm for h in res.holes))
    assert s["max_depth_error_mm"] == pytest.approx(max(abs(h.depth_error_mm)
                                                        for h in res.holes))
    # the example's controller is the job's PID, not the robot file's PD
    assert s["controller"].startswith("PID")


def test_reached_points_by_hand_from_the_joint_samples(example):
    job, res = example
    r = res.result
    for h in res.holes:
        k = int(np.argmin(np.abs(r.t - h.t_dwell_end_s)))
        q1, q2, d3 = r["q1"][k], r["q2"][k], r["q3"][k]
        x = L1 * math.cos(q1) + L2 * math.cos(q1 + q2)  # eq. 5, d1 = d4 = 0
        y = L1 * math.sin(q1) + L2 * math.sin(q1 + q2)
        assert h.xy_error_mm == pytest.approx(1e3 * math.hypot(x - h.x, y - h.y), abs=1e-12)
        assert h.depth_error_mm == pytest.approx(1e3 * (-d3 - (job.surface_z - h.depth)),
                                                 abs=1e-12)
        # at the end of the dwell the quill is at rest
        assert abs(r["qd3"][k]) < 1e-4


def test_cycle_timing_by_hand(example, paper):
    job, res = example
    plan = res.plan
    # hole 1: rapid move from home (0.8 v, 0.5 a; synchronized trapezoid), settle, approach
    # 8 mm (triangular at 2.5 m/s^2), plunge 10 mm at 10 mm/s, dwell, retract 18 mm at 0.1 m/s
    q_home = paper.ik([0.26, -0.09, -0.035, 0.0], elbow="pos")[0].q
    q_hole = paper.ik([0.24, -0.06, -0.035, 0.0], elbow="pos")[0].q
    d = np.abs(q_hole - q_home)[:2]
    v, a = 0.8 * np.array([3.0, 1.5]), 0.5 * np.array([20.0, 20.0])
    vs, as_ = np.min(v / d), np.min(a / d)
    rapid = 2 / math.sqrt(as_) if vs * vs / as_ >= 1 else 1 / vs + vs / as_
    approach = 2 * math.sqrt(0.008 / 2.5)
    plunge = 0.010 / 0.010 + 0.010 / 2.5
    retract = 0.018 / 0.1 + 0.1 / 2.5
    first = res.holes[0]
    assert first.number == 1
    assert first.time_s == pytest.approx(rapid + 0.05 + approach + plunge + 0.30 + retract,
                                         abs=1e-12)
    assert first.t_dwell_end_s == pytest.approx(rapid + 0.05 + approach + plunge + 0.30,
                                                abs=1e-12)
    # holes follow one another; the cycle ends with the return home
    for a_, b_ in zip(plan.holes[:-1], plan.holes[1:]):
        assert b_.t_start == pytest.approx(a_.t_end, abs=1e-12)
    assert res.summary["cycle_time_s"] > plan.holes[-1].t_end
    assert res.summary["cycle_time_s"] == pytest.approx(res.result.t[-1], abs=1e-9)


def test_cycle_tolerances_agree_with_a_tight_run():
    job = _job(holes=TWO_HOLES)
    loose = drilling.simulate_job(job)
    tight = drilling.simulate_job(job, rtol=1e-9, atol_scale=0.1)
    for a, b in zip(loose.holes, tight.holes):
        assert a.xy_error_mm == pytest.approx(b.xy_error_mm, abs=1e-6)
        assert a.depth_error_mm == pytest.approx(b.depth_error_mm, abs=1e-6)


# --------------------------------------------------------------------------- failures


def test_pd_under_the_thrust_fails_after_simulation_with_the_cause():
    # constant thrust, a long dwell: the PD quill settles R3 (F0 - m3 g)/(k3 eta3 KT3 Kp3) short
    job = _job({"thrust.per_feed": 0.0, "drilling.dwell": 1.0}, holes=TWO_HOLES[:1])
    res = drilling.simulate_job(job, controller="pd")
    hand = 3.5 * (8.0 - 0.4 * 9.81) / (2 / 0.030 * 1.0 * 0.047 * 3000.0) * 1e3  # mm
    assert res.holes[0].depth_error_mm == pytest.approx(hand, abs=1e-4)
    assert res.summary["pd_steady_depth_error_mm"] == pytest.approx(hand, abs=1e-12)
    assert not res.success
    text = " ".join(res.summary["failures"])
    assert "hole 1: depth error +1.518 mm" in text and "too shallow" in text
    assert "PD quill settles 1.518 mm short" in text
    # PID on the same job: fine
    assert drilling.simulate_job(job, controller="pid").success


@pytest.mark.parametrize("changes,holes,match", [
    ({}, TWO_HOLES + [{"x": 0.45, "y": 0.0, "depth": 0.01}],
     r"test-job.toml: hole 3 \(x = 0.45, y = 0 m\) is outside the workspace.*0.05 m beyond"),
    ({}, [{"x": 0.05, "y": 0.02, "depth": 0.01}], r"hole 1 .* outside the workspace"),
    ({}, TWO_HOLES + [{"x": 0.3, "y": 0.05, "depth": 0.04}],
     r"hole 3 .*depth = 0.04 m .* d3 = 0.085 m, beyond the quill stroke \[0, 0.075\] m"),
    ({"thrust.force": 30.0}, None,
     r"\[thrust\] force = 30 N .* is more than the quill drive can push: at most 21.4"),
    ({"drilling.feed": -0.01}, None, r"\[drilling\] feed = -0.01: must be > 0"),
    ({"drilling.dwell": -1.0}, None, r"\[drilling\] dwell = -1.0: must be >= 0"),
    ({"plate.safe_z": -0.05}, None, r"\[plate\] safe_z = -0.05: must be above the plate"),
    ({"plate.safe_z": 0.01}, None, r"safe_z = 0.01 m needs d3 = -0.01 m, above the quill stroke"),
    ({"plate.approach": 0.02}, None, r"\[plate\] approach = 0.02: must be <= safe_z"),
    ({"order": "fastest"}, None, r"order = 'fastest': must be one of given, shortest"),
    ({"elbow": "both"}, None, r"elbow = 'both': must be one of pos, neg"),
    ({"drilling.speed": 1.0}, None, r"unknown key 'speed' in \[drilling\]; allowed: feed"),
    ({"colour": "red"}, None, r"unknown key 'colour' in the top level"),
    ({"rapid.velocity": [1.0, 2.0]}, None, r"\[rapid\] velocity = \[1.0, 2.0\]: must be 4"),
    ({"rapid.velocity_scale": 1.5}, None, r"velocity_scale = 1.5: must be <= 1"),
    ({"thrust.force": "strong"}, None, r"\[thrust\] force = 'strong': must be a finite number"),
    ({"controller.type": "pi"}, None, r"\[controller\] type = 'pi': must be one of pd, pid"),
    ({"robot": "nosuchbot"}, None, r"robot = 'nosuchbot': .*no such file"),
    ({"home": [0.5, 0.0]}, None, r"home \(x = 0.5, y = 0 m\) is outside the workspace"),
    ({}, [], r"\[\[holes\]\] = \[\]: at least one hole"),
    ({}, [{"x": 0.3, "y": 0.0}], r"hole 1 depth missing: required"),
    ({}, [{"x": 0.3, "y": 0.0, "depth": 0.0}], r"hole 1 depth = 0.0: must be > 0"),
])
def test_bad_jobs_fail_before_simulating(changes, holes, match):
    with pytest.raises(drilling.JobError, match=match):
        _job(changes, holes=holes)


def test_bad_job_files(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(drilling.JobError, match="no such file"):
        drilling.load_job(missing)
    broken = tmp_path / "broken.toml"
    broken.write_text("name = \n")
    with pytest.raises(drilling.JobError, match="broken.toml: not valid TOML"):
        drilling.load_job(broken)
    data = _example_dict()
    del data["plate"]
    no_plate = tmp_path / "no_plate.toml"
    no_plate.write_text(_toml_text(data))
    with pytest.raises(drilling.JobError, match=r"no_plate.toml: section \[plate\] missing"):
        drilling.load_job(no_plate)


def test_robot_without_dynamics_or_limits_is_refused(tmp_path, paper):
    with pytest.raises(drilling.JobError, match=r"test-job.toml: robot = 'cobra600' cannot "
                                                r"drill: .*no inertial data"):
        _job({"robot": "cobra600", "plate.surface_z": 0.3, "plate.safe_z": 0.35})
    # a robot file with dynamics but no rate limits needs [rapid] velocity and acceleration
    data = paper.to_dict()
    del data["limits"]["velocity"], data["limits"]["acceleration"]
    robot_file = tmp_path / "slow.toml"
    lim = data["limits"]
    robot_file.write_text(
        "[geometry]\nL1 = 0.25\nL2 = 0.15\n[limits]\n"
        + "".join(f"{k} = {lim[k]}\n" for k in lim)
        + "".join(f"[links.{part}]\n" + "".join(f"{k} = {v}\n" for k, v in vals.items())
                  for part, vals in data["links"].items())
        + "".join(f"[drives.{j}]\n" + "".join(f"{k} = {v}\n" for k, v in vals.items())
                  for j, vals in data["drives"].items())
        + "[controller]\nkp = [600.0, 1200.0, 3000.0]\nkd = [10.0, 30.0, 60.0]\n")
    with pytest.raises(drilling.JobError, match=r"\[rapid\] velocity and acceleration not given "
                                                r"and .*has no \[limits\] velocity"):
        _job({"robot": str(robot_file)})
    job = _job({"robot": str(robot_file), "rapid.velocity": [3.0, 1.5, 0.5, 6.0],
                "rapid.acceleration": [20.0, 20.0, 5.0, 50.0]}, holes=TWO_HOLES)
    assert job.rapid_velocity == pytest.approx((2.4, 1.2, 0.4, 4.8))  # times velocity_scale


def test_simulate_job_argument_errors():
    job = _job(holes=TWO_HOLES[:1])
    with pytest.raises(drilling.JobError, match="controller must be one of pd, pid"):
        drilling.simulate_job(job, controller="lqr")
    with pytest.raises(drilling.JobError, match="order must be one of"):
        drilling.plan_cycle(job, order="random")


def test_a_robot_variant_keeps_the_jobs_controller(paper):
    job = _job(holes=TWO_HOLES[:1])
    heavier = paper.with_values({"links.quill.mass": 0.6})
    res = drilling.simulate_job(job, robot=heavier)
    assert res.job.robot.links.quill.mass == 0.6
    assert res.job.robot.controller.type == "pid"
    assert res.success


# --------------------------------------------------------------------------- hole order


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(polar=st.lists(st.tuples(st.floats(0.20, 0.37), st.floats(-1.2, 1.2)),
                      min_size=2, max_size=9),
       home=st.booleans(), back=st.booleans(), profile=st.sampled_from(("trapezoidal",
                                                                        "quintic")))
def test_shortest_order_is_never_longer_than_the_given(polar, home, back, profile):
    holes = [{"x": r * math.cos(a), "y": r * math.sin(a), "depth": 0.005} for r, a in polar]
    changes = {"return_home": back, "rapid.profile": profile}
    drop = () if home else ("home",)
    if not home:
        changes["return_home"] = False
    job = _job(changes, holes=holes, drop=drop)
    given_plan = drilling.plan_cycle(job, order="given")
    short = drilling.plan_cycle(job, order="shortest")
    assert sorted(short.order) == list(range(1, len(holes) + 1))
    assert short.rapid_time_s <= given_plan.rapid_time_s + 1e-9
    assert short.reference.breaks[-1] <= given_plan.reference.breaks[-1] + 1e-9


def test_shortest_order_on_a_line_is_the_sorted_order():
    xs = [0.30, 0.22, 0.34, 0.26, 0.32, 0.24, 0.28]
    holes = [{"x": x, "y": 0.05, "depth": 0.005} for x in xs]
    job = _job({"home": [0.20, 0.05], "return_home": False}, holes=holes)
    plan = drilling.plan_cycle(job, order="shortest")
    visited = [xs[n - 1] for n in plan.order]
    assert visited == sorted(xs)


def test_shortest_order_on_random_cost_matrices():
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(3, 10))
        pts = rng.uniform(size=(n, 2))
        cost = np.linalg.norm(pts[:, None] - pts[None, :], axis=-1)
        end = 0 if rng.random() < 0.5 else None
        order = drilling.shortest_order(cost, start=0, end=end)
        assert sorted(order) == list(range(1, n))
        ident = list(range(1, n))
        assert drilling.route_cost(cost, order, start=0, end=end) <= \
            drilling.route_cost(cost, ident, start=0, end=end) + 1e-12


# --------------------------------------------------------------------------- outputs and CLI


def test_outputs_are_written_and_agree(example, tmp_path):
    job, res = example
    written = drill_report.write_outputs(res, tmp_path / "run")
    out = tmp_path / "run"
    for name in ("holes.csv", "summary.json", "timeseries.csv", "kinematic.csv", "plate.png",
                 "drives.png"):
        assert name in written and (out / name).stat().st_size > 0
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left over
    rows = (out / "holes.csv").read_text().splitlines()
    assert len(rows) == 1 + len(job.holes)
    head = rows[0].split(",")
    first = dict(zip(head, rows[1].split(",")))
    assert float(first["xy_error_mm"]) == pytest.approx(res.holes[0].xy_error_mm, rel=1e-8)
    assert float(first["peak_current3_a"]) == pytest.approx(res.holes[0].peak_current_a[2],
                                                            rel=1e-8)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is True
    assert summary["cycle_time_s"] == pytest.approx(res.summary["cycle_time_s"])
    assert len(summary["holes"]) == len(job.holes)
    ts = (out / "timeseries.csv").read_text().splitlines()
    assert len(ts) == 1 + len(res.result.t)


def test_cli_drill_json_and_exit_status(tmp_path, capsys):
    data = _example_dict()
    data["holes"] = copy.deepcopy(TWO_HOLES)
    job_file = tmp_path / "small.toml"
    job_file.write_text(_toml_text(data))
    rc = main(["drill", str(job_file), "--out", str(tmp_path / "a"), "--json", "--no-figures",
               "--order", "shortest"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("x", "y", "xy_error_mm", "depth_error_mm", "time_s"):
        assert key in out["holes"][0]
    assert out["cycle_time_s"] > 0 and out["success"] is True
    # PD misses the depth target: exit 1, the causes printed
    rc = main(["drill", str(job_file), "--out", str(tmp_path / "b"), "--no-figures",
               "--controller", "pd"])
    text = capsys.readouterr().out
    assert rc == 1
    assert "targets NOT met" in text and "too shallow" in text
    assert (tmp_path / "b" / "holes.csv").is_file()
    # a bad job: one line on stderr, exit 2, nothing simulated
    data["drilling"]["feed"] = -0.01
    bad = tmp_path / "bad.toml"
    bad.write_text(_toml_text(data))
    rc = main(["drill", str(bad), "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "[drilling] feed = -0.01" in err
    assert not (tmp_path / "c").exists()


def test_cli_plan_commands(tmp_path, capsys):
    csv = tmp_path / "line.csv"
    rc = main(["plan", "line", "--from", "0.3", "0", "-0.01", "0", "--to", "0.25", "0.15",
               "-0.01", "0", "--out", str(csv), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert rc == 0 and info["kind"] == "cartesian-line" and info["max_deviation_m"] < 1e-9
    rows = csv.read_text().splitlines()
    assert rows[0] == "t,q1,q2,q3,q4" and len(rows) == 1 + info["samples"]
    rc = main(["plan", "joint", "--from", "0", "1", "0", "0", "--to", "1", "1", "0", "0",
               "--json"])
    info = json.loads(capsys.readouterr().out)
    assert rc == 0 and info["duration_s"] == pytest.approx(1 / 3 + 3 / 20)
    rc = main(["plan", "arc", "--from", "0.35", "0", "-0.01", "0", "--center", "0", "0",
               "--sweep", "90", "--deg", "--elbow", "neg"])
    assert rc == 0
    assert "cartesian-arc reference" in capsys.readouterr().out
    rc = main(["plan", "line", "--from", "0.3", "0", "-0.01", "0", "--to", "0.5", "0.15",
               "-0.01", "0"])
    err = capsys.readouterr().err
    assert rc == 2 and "leaves the workspace at s = " in err
    rc = main(["plan", "joint", "--from", "0", "1", "0", "0", "--to", "1", "1", "0", "0",
               "--robot", "cobra600"])
    assert rc == 2 and "[limits] velocity" in capsys.readouterr().err


def test_controller_overrides_switch_type_and_feedforward():
    job = _job(holes=TWO_HOLES[:1])
    # PD with the thrust and gravity fed forward: the known thrust model is cancelled exactly
    res = drilling.simulate_job(job, controller={"type": "pd", "force_feedforward": True,
                                                 "gravity_feedforward": True})
    assert res.job.robot.controller.type == "pd" and res.job.robot.controller.ki == (0, 0, 0)
    assert res.success
    # (without feed-forward the error is 1.5 mm; what is left is the integrator's tolerance)
    assert abs(res.holes[0].depth_error_mm) < 1e-4
    # a job without [controller] drills with the robot's PD; "pid" brings the default ki
    plain = _job(holes=TWO_HOLES[:1], drop=("controller",))
    assert plain.robot.controller.type == "pd"
    pid = drilling.simulate_job(plain, controller="pid")
    assert pid.job.robot.controller.ki == drilling.DEFAULT_PID_KI
    assert pid.success


def test_job_pickles_and_summary_is_plain_json(example):
    import pickle

    job, res = example
    again = pickle.loads(pickle.dumps(job))  # sweeps send jobs to worker processes
    assert again == job
    assert again.controller_overrides == {"type": "pid", "ki": [0.0, 0.0, 60000.0],
                                          "anti_windup": "clamping"}
    assert isinstance(res.summary, dict)
    assert json.loads(json.dumps(res.summary))["cycle_time_s"] == res.summary["cycle_time_s"]
    assert res.message == "ok"
