"""The FMI 2.0 FMU of the closed loop: its C right-hand side against kernel.rhs, its
modelDescription against kernel.pack, and FMPy (an independent FMI host with its own CVODE)
simulating the paper's cases against scarasim.simulate."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from scarasim import load_robot, simulate
from scarasim.cli.main import main
from scarasim.engines import fmu
from scarasim.engines.fmu_verify import sample_errors
from scarasim.engines.fmu_vars import REF_INPUTS, REF_QUINTIC, REF_STEP
from scarasim.motion import reference as refmod
from scarasim.motion.scenarios import PAPER_CASES, paper_reference
from scarasim.sim import kernel

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

needs_cc = pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc")),
                              reason="no C compiler")


@pytest.fixture(scope="module")
def robot():
    return load_robot("paper")


@pytest.fixture(scope="module")
def fmus(robot, tmp_path_factory):
    """One FMU per kind, built once."""
    d = tmp_path_factory.mktemp("fmu")
    out = {}
    for kind in fmu.KINDS:
        out[kind] = d / f"{kind}.fmu"
        fmu.build_fmu(robot, out[kind], kind=kind)
    return out


@pytest.fixture(scope="module")
def cloop(fmus, tmp_path_factory):
    """The built binary's right-hand side, by ctypes."""
    d = tmp_path_factory.mktemp("so")
    with zipfile.ZipFile(fmus["both"]) as z:
        name = next(n for n in z.namelist() if n.startswith("binaries/"))
        z.extract(name, d)
    return fmu.CLoop(d / name)


def _random_pack(robot, rng):
    """P of the robot with random gains, integral action, anti-windup, forces and thrust."""
    ctl = robot.controller
    variant = rng.integers(4)
    kw = dict(kp=np.array(ctl.kp) * rng.uniform(0.2, 5, 3),
              kd=np.array(ctl.kd) * rng.uniform(0.2, 5, 3),
              ki=rng.uniform(0, 200, 3) if variant else np.zeros(3),
              external_force=rng.normal(0, 2, 3),
              gravity_feedforward=bool(rng.integers(2)), force_feedforward=bool(rng.integers(2)))
    if rng.integers(2):
        kw["thrust"] = (rng.uniform(-0.01, 0.02), rng.uniform(0, 50), rng.uniform(0, 500))
    P = kernel.pack(robot, rotor_coupling=bool(rng.integers(2)), **kw)
    for j in range(3):  # the anti-windup rule as a code, as pack writes it
        P[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_AW] = float(variant % 3)
        P[kernel.P_DRIVE + j * kernel.P_STRIDE + kernel.D_KB] = rng.uniform(0, 3)
    return P


def _random_state(rng):
    x = np.concatenate([rng.uniform(-2.5, 2.5, 2), rng.uniform(-0.02, 0.05, 1),
                        rng.normal(0, 3, 3) * [1, 1, 0.1], rng.normal(0, 3, 3),
                        rng.normal(0, 0.2, 3)])
    return x


def _kernel_dx(t, x, P, ref):
    dx = np.empty(kernel.NX)
    kernel.rhs(t, x, P, np.ascontiguousarray(ref.breaks), np.ascontiguousarray(ref.coefs), dx)
    return dx


def _close(a, b, rel=1e-12):
    scale = np.maximum(np.abs(b), 1e-300)
    return np.all(np.abs(a - b) <= rel * scale + 1e-300)


@needs_cc
@pytest.mark.parametrize("mode", ["quintic", "step", "inputs"])
def test_c_rhs_equals_kernel_rhs_at_random_states(robot, cloop, mode):
    """The C right-hand side is kernel.rhs, to 1e-12 relative, at 300 random states, times,
    references and parameter vectors (gains, PID with each anti-windup rule, thrust,
    feed-forward, rotor coupling on and off): a divergence of the two is caught here."""
    rng = np.random.default_rng({"quintic": 1, "step": 2, "inputs": 3}[mode])
    lo, hi = np.array(robot.limits.theta1), np.array(robot.limits.theta2)
    n_clamped = 0
    for _ in range(300):
        P = _random_pack(robot, rng)
        q0 = np.array([rng.uniform(*lo), rng.uniform(*hi), rng.uniform(0, 0.02), 0.0])
        q1 = np.array([rng.uniform(*lo), rng.uniform(*hi), rng.uniform(0, 0.02), 0.3])
        T = rng.uniform(0.2, 3)
        t = rng.choice([rng.uniform(-0.5, T + 1), 0.0, T])
        par = np.concatenate([q0, q1, [T]])
        x = _random_state(rng)
        if mode == "quintic":
            ref, c_mode, inputs = refmod.quintic(robot, q0, q1, T), REF_QUINTIC, None
        elif mode == "step":
            ref, c_mode, inputs = refmod.step(robot, q0, q1, t_final=T), REF_STEP, None
        else:  # the inputs as a piece whose value and slope at its start are (r, rd)
            r, rd = rng.normal(0, 1, 4), rng.normal(0, 2, 4)
            coefs = np.zeros((1, 6, 4))
            coefs[0, 0], coefs[0, 1] = r, rd
            ref = refmod.Reference(np.array([t, t + 1.0]), coefs, q0)
            c_mode, inputs = REF_INPUTS, np.concatenate([r, rd])
        dx_c, V = cloop.rhs(t, x, P, par, c_mode, inputs)
        dx_k = _kernel_dx(t, x, P, ref)
        assert _close(dx_c, dx_k), (mode, t, x, dx_c - dx_k)
        vs = P[kernel.P_DRIVE + np.arange(3) * kernel.P_STRIDE + kernel.D_VS]
        n_clamped += int(np.any(np.abs(V) == vs))
    assert n_clamped > 30  # the clamp's branches were exercised


@needs_cc
def test_c_rhs_sees_a_changed_kernel_coefficient(robot, cloop):
    """The comparison is sharp: one coefficient off by 1e-9 shows."""
    P = kernel.pack(robot)
    ref = refmod.quintic(robot, [0.2, 1.0, 0.0, 0.0], [1.0, 2.0, 0.01, 0.0], 1.0)
    x = _random_state(np.random.default_rng(5))
    par = np.concatenate([ref.q_start, ref.q_end, [1.0]])
    P2 = P.copy()
    P2[kernel.P_H] *= 1 + 1e-9
    assert _close(cloop.rhs(0.4, x, P, par, REF_QUINTIC)[0], _kernel_dx(0.4, x, P, ref))
    assert not _close(cloop.rhs(0.4, x, P2, par, REF_QUINTIC)[0], _kernel_dx(0.4, x, P, ref))


@needs_cc
@pytest.mark.parametrize("kind", fmu.KINDS)
def test_fmpy_validates_the_fmu(fmus, kind):
    assert validate_fmu(str(fmus[kind])) == []


def test_sources_only_fmu_needs_no_compiler_and_validates(robot, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    out = tmp_path / "src.fmu"
    names = fmu.build_fmu(robot, out, sources_only=True)
    assert not any(n.startswith("binaries/") for n in names)
    assert {f"sources/{s}" for s in fmu.SOURCES + fmu.HEADERS} <= set(names)
    assert validate_fmu(str(out)) == []


def _model_vars(path):
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return {sv.get("name"): sv for sv in root.iter("ScalarVariable")}, root


@needs_cc
def test_parameters_are_pack_of_the_robot(robot, fmus):
    """Every number of the loop is a parameter whose start value is kernel.pack(robot)'s, at
    the kernel's own offset (value reference); each has a description and its unit is defined."""
    svs, root = _model_vars(fmus["model-exchange"])
    P = kernel.pack(robot)
    by_vr = {int(sv.get("valueReference")): sv for sv in svs.values()
             if sv.find("Real") is not None}
    units = {u.get("name") for u in root.iter("Unit")}
    for off in range(kernel.NP):
        sv = by_vr[off]
        real = sv.find("Real")
        assert sv.get("description")
        assert real.get("unit") is None or real.get("unit") in units
        if sv.get("causality") == "calculatedParameter":  # 1/L, computed by the FMU
            assert sv.get("name").startswith("invL_")
            continue
        assert sv.get("causality") == "parameter"
        assert float(real.get("start")) == P[off], sv.get("name")
    assert float(svs["Kp_2"].find("Real").get("start")) == robot.controller.kp[1]
    assert float(svs["L1"].find("Real").get("start")) == robot.geometry.L1
    for name in ([f"q{j}_ref" for j in range(1, 5)] + [f"qd{j}_ref" for j in range(1, 5)]):
        assert svs[name].get("causality") == "input"
    for name in ([f"q{j}" for j in range(1, 5)] + [f"qd{j}" for j in range(1, 5)]
                 + ["i1", "i2", "i3", "v1", "v2", "v3", "x", "y", "z"]):
        assert svs[name].get("causality") == "output", name
    assert svs["reference"].find("Integer").get("start") == "1"
    assert root.get("numberOfEventIndicators") == "8"


def _start_values(case, mode):
    c = PAPER_CASES[case]
    sv = {f"q0_{j + 1}": c.q_start[j] for j in range(4)}
    sv.update({f"q1_{j + 1}": c.q_end[j] for j in range(4)})
    sv["reference"] = REF_QUINTIC if mode == "quintic" else REF_STEP
    return sv


OUT = ["q1", "q2", "q3", "x", "y", "z", "i1", "v1"]


@needs_cc
@pytest.mark.parametrize("case", list(PAPER_CASES))
@pytest.mark.parametrize("mode", ["quintic", "step"])
def test_fmpy_model_exchange_agrees_with_simulate(robot, fmus, case, mode):
    """FMPy's CVODE (rtol 1e-10) on the model-exchange FMU against scarasim.simulate: within
    1e-6 rad and 1e-8 m over the paper's 2.5 s."""
    res = simulate(robot, paper_reference(robot, case, mode=mode), dt_out=1e-3)
    out = fmpy.simulate_fmu(str(fmus["model-exchange"]), solver="CVode",
                            relative_tolerance=1e-10, stop_time=2.5, output_interval=1e-3,
                            start_values=_start_values(case, mode), output=OUT)
    rad, m = sample_errors(out, res)
    assert rad < 1e-6 and m < 1e-8, (rad, m)
    assert np.max(np.abs(out["v1"])) > 0  # the outputs are live
    assert np.max(np.abs(out["q1"] - PAPER_CASES[case].q_start[0])) > 0.1 or \
        np.max(np.abs(out["q2"] - PAPER_CASES[case].q_start[1])) > 0.1


@needs_cc
@pytest.mark.parametrize("case", list(PAPER_CASES))
def test_fmpy_co_simulation_agrees_with_simulate(robot, fmus, case):
    """The co-simulation FMU's Runge-Kutta 4 (cs_step 1e-5 s) against simulate: quintic and
    step, within 1e-6 rad and 1e-8 m."""
    for mode in ("quintic", "step"):
        res = simulate(robot, paper_reference(robot, case, mode=mode), dt_out=1e-3)
        out = fmpy.simulate_fmu(str(fmus["co-simulation"]), stop_time=2.5, output_interval=1e-3,
                                start_values=_start_values(case, mode), output=OUT)
        rad, m = sample_errors(out, res)
        assert rad < 1e-6 and m < 1e-8, (mode, rad, m)


@needs_cc
def test_reference_inputs_drive_the_loop(robot, fmus):
    """reference = 0: the step of paper-2 given as the inputs q*_ref (constant) agrees with
    simulate's step run."""
    case = "paper-2"
    c = PAPER_CASES[case]
    names = [f"q{j}_ref" for j in range(1, 5)] + [f"qd{j}_ref" for j in range(1, 5)]
    signals = np.array([(0.0, *c.q_end, 0, 0, 0, 0), (2.5, *c.q_end, 0, 0, 0, 0)],
                       dtype=[("time", float)] + [(n, float) for n in names])
    sv = _start_values(case, "step")
    sv["reference"] = REF_INPUTS
    out = fmpy.simulate_fmu(str(fmus["both"]), fmi_type="ModelExchange", solver="CVode",
                            relative_tolerance=1e-10, stop_time=2.5, output_interval=1e-3,
                            start_values=sv, input=signals, output=OUT)
    res = simulate(robot, paper_reference(robot, case, mode="step"), dt_out=1e-3)
    rad, m = sample_errors(out, res)
    assert rad < 1e-6 and m < 1e-8, (rad, m)


def test_no_compiler_is_a_one_line_error(robot, tmp_path, monkeypatch, capsys):
    """PATH without a C compiler: a one-line message naming --sources-only and gcc; exit 2; no
    file left behind."""
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    out = tmp_path / "r.fmu"
    with pytest.raises(fmu.CompilerMissingError, match="--sources-only"):
        fmu.build_fmu(robot, out)
    assert main(["export", "fmu", "--robot", "paper", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "gcc" in err and "--sources-only" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_failing_compiler_leaves_no_file(robot, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")  # a "compiler" that always fails
    out = tmp_path / "r.fmu"
    with pytest.raises(fmu.CompileError, match="failed on the FMU's sources"):
        fmu.build_fmu(robot, out)
    assert list(tmp_path.iterdir()) == []


@needs_cc
def test_cli_writes_the_fmu(tmp_path, capsys):
    out = tmp_path / "paper.fmu"
    assert main(["export", "fmu", "--robot", "paper", "--out", str(out), "--kind",
                 "co-simulation"]) == 0
    assert "wrote" in capsys.readouterr().out
    md = fmpy.read_model_description(str(out))
    assert md.coSimulation is not None and md.modelExchange is None
    assert validate_fmu(str(out)) == []


@pytest.mark.parametrize("argv, text", [
    (["export", "fmu", "--robot", "paper"], "--out"),
    (["export", "urdf", "--robot", "paper", "--kind", "both"], "--kind applies to fmu only"),
    (["export", "urdf", "--robot", "paper", "--sources-only"], "applies to fmu only"),
    (["export", "fmu", "--robot", "paper", "--out", "x.fmu", "--kind", "bogus"], "invalid choice"),
])
def test_cli_refuses_bad_options(argv, text, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if "bogus" in argv:  # argparse's own choice check exits
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    else:
        assert main(argv) == 2
    assert text in capsys.readouterr().err


def test_bad_kind_and_case_raise_input_errors(robot, tmp_path):
    with pytest.raises(fmu.InputError, match="allowed: model-exchange"):
        fmu.build_fmu(robot, tmp_path / "x.fmu", kind="me")
    with pytest.raises(fmu.InputError, match="allowed: paper-1"):
        fmu.build_fmu(robot, tmp_path / "x.fmu", case="paper-9", sources_only=True)


def test_sources_only_fmu_builds_with_fmpys_cmake_and_agrees(robot, tmp_path):
    """The sources alone are enough for another host: FMPy's own build (CMake, its own FMI
    headers) compiles them, and the result simulates paper-1 like simulate."""
    if not (shutil.which("cmake") or (Path(sys.executable).parent / "cmake").exists()):
        pytest.skip("no cmake")
    out = tmp_path / "src.fmu"
    fmu.build_fmu(robot, out, sources_only=True)
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}:{env.get('PATH', '')}"
    proc = subprocess.run([sys.executable, "-m", "fmpy", "compile", str(out)], env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = simulate(robot, paper_reference(robot, "paper-1"), dt_out=1e-3)
    result = fmpy.simulate_fmu(str(out), solver="CVode", relative_tolerance=1e-10,
                               stop_time=2.5, output_interval=1e-3,
                               start_values=_start_values("paper-1", "quintic"), output=OUT)
    rad, m = sample_errors(result, res)
    assert rad < 1e-6 and m < 1e-8, (rad, m)


@needs_cc
@pytest.mark.parametrize("start, text", [({"reference": 5}, "reference must be 0"),
                                         ({"t_move": 0.0}, "t_move must be > 0")])
def test_fmu_refuses_bad_parameters_at_initialization(fmus, start, text):
    """The FMU itself rejects a bad reference mode or move time in fmi2ExitInitializationMode,
    with a logged message."""
    messages = []

    def logger(component, instance, status, category, message):
        messages.append(message.decode())

    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        fmpy.simulate_fmu(str(fmus["model-exchange"]), stop_time=0.1, start_values=start,
                          logger=logger)
    assert any(text in m for m in messages), messages
