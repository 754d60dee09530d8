"""`scarasim verify`'s plant rows (engines/verify_plant.py): the 4-DOF rigid body with payload,
driven theta4 and spline against MuJoCo and Pinocchio, and a wrong model failing them."""

from __future__ import annotations

import numpy as np
import pytest

import scarasim

mujoco = pytest.importorskip("mujoco")
pinocchio = pytest.importorskip("pinocchio")

from scarasim.engines import verify_plant  # noqa: E402
from scarasim.engines.verify import run_checks  # noqa: E402


def test_scara600_plant_rows_pass():
    rows = verify_plant.plant_rows(scarasim.load_robot("scara600"), np.random.default_rng(3),
                                   pinocchio, mujoco)
    assert [r.engine for r in rows] == ["MuJoCo", "MuJoCo", "Pinocchio", "Pinocchio"]
    assert all(r.passed for r in rows), rows


@pytest.mark.parametrize("old, new", [
    ('<tendon><fixed name="screw" armature="', '<tendon><fixed name="screw" armature="1'),
    ('<body name="payload" pos="0.02', '<body name="payload" pos="0.021'),
])
def test_a_wrong_mujoco_model_fails_the_rows(monkeypatch, old, new):
    real = verify_plant.plant_mjcf

    def tampered(robot):
        text = real(robot)
        assert old in text
        return text.replace(old, new)

    monkeypatch.setattr(verify_plant, "plant_mjcf", tampered)
    rows = verify_plant.plant_rows(scarasim.load_robot("scara600"), np.random.default_rng(3),
                                   pinocchio, mujoco)
    assert not all(r.passed for r in rows if r.engine == "MuJoCo")


def test_paper_robot_has_no_plant_rows(paper):
    assert run_checks(paper, groups=["plant"]) == []


def test_exported_plant_mjcf_carries_payload_fourth_actuator_and_every_armature():
    """export.plant_mjcf: MuJoCo's actuator forces are G^T tau_m (drive 3 through the spline's
    tendon), the rotors' armature and the payload's mass are in its mass matrix."""
    from scarasim.engines import export
    from scarasim.model import rigid4

    robot = scarasim.load_robot("scara600")
    model = mujoco.MjModel.from_xml_string(export.plant_mjcf(robot))
    data = mujoco.MjData(model)
    assert model.nu == 4 and model.ntendon == 1
    tau_m = np.array([0.3, -0.2, 0.11, 0.07])
    data.ctrl[:] = tau_m
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_actuator, rigid4.transmission(robot).T @ tau_m,
                               rtol=1e-12)
    M = np.zeros((4, 4))
    mujoco.mj_fullM(model, data, M) if not hasattr(data, "qM") else mujoco.mj_fullM(
        model, M, data.qM)
    np.testing.assert_allclose(M, rigid4.mass_matrix(robot, data.qpos, rotor_coupling=False),
                               rtol=1e-12)
    assert M[2, 2] == pytest.approx(0.8 + 2.0 + robot.drives[2].Jr * (1.5 * 2 * np.pi / 0.02) ** 2)


def test_plant_mjcf_needs_a_fourth_drive(paper):
    from scarasim.common.errors import InputError
    from scarasim.engines import export

    with pytest.raises(InputError, match="plant_mjcf needs"):
        export.plant_mjcf(paper)
