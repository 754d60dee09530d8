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
