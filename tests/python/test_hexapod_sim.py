import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from hexguide.force.robot_model import COXA, FEMUR, MODEL_PATH, TIBIA
from hexguide.sim.hexapod import GaitConfig, HexapodSim, leg_ik


def forward_leg(q):
    coxa, femur, tibia = q
    reach = COXA + FEMUR * math.cos(femur) + TIBIA * math.cos(femur + tibia)
    z = -FEMUR * math.sin(femur) - TIBIA * math.sin(femur + tibia)
    return np.array([reach * math.cos(coxa), reach * math.sin(coxa), z])


def test_model_is_shipped_with_the_package_and_has_the_issue_dimensions():
    assert MODEL_PATH.is_file() and MODEL_PATH.parent.name == "models"
    sim = HexapodSim()
    m = sim.model
    assert m.nu == 18 and m.nv == 25 and m.nq == 26  # free base + 18 motors + cane hinge
    assert 8.0 < float(np.sum(m.body_mass)) < 15.0
    assert all(m.actuator_trntype == 0) and np.all(m.actuator_gear[:, 0] == 1.0)
    assert len(sim.foot_sites) == 6


@pytest.mark.parametrize("target", [(0.2, 0.0, -0.12), (0.18, 0.06, -0.10), (0.15, -0.05, -0.14)])
def test_leg_ik_inverts_the_leg_kinematics(target):
    q = leg_ik(np.array(target))
    np.testing.assert_allclose(forward_leg(q), target, atol=1e-12)


def test_ik_matches_mujoco_foot_positions():
    sim = HexapodSim()
    d = sim.data
    rot = d.xmat[sim.base_body].reshape(3, 3)
    for i, site in enumerate(sim.foot_sites):
        rel = rot.T @ (d.site_xpos[site] - d.xpos[sim.base_body])
        np.testing.assert_allclose(rel, sim.gait.feet[i], atol=1e-9)


def test_standing_is_stable():
    sim = HexapodSim()
    for _ in range(2000):
        sim.step()
    assert abs(sim.data.qpos[2] - sim.gait.config.body_height) < 0.01
    assert np.linalg.norm(sim.base_velocity()) < 1e-3
    assert not sim.gait.active


@pytest.mark.parametrize(
    "command", [(0.3, 0.0, 0.0), (-0.2, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, 0.5)]
)
def test_tripod_gait_follows_velocity_commands(command):
    sim = HexapodSim()
    for _ in range(500):
        sim.step(command)
    start_xy = sim.data.qpos[:2].copy()
    v = []
    for _ in range(2000):
        sim.step(command)
        v.append(sim.base_velocity())
    mean = np.mean(v, axis=0)
    cmd = np.array(command)
    assert np.all(np.abs(mean - cmd) <= 0.2 * np.abs(cmd).max() + 0.02), mean
    assert abs(sim.data.qpos[2] - sim.gait.config.body_height) < 0.02
    if command[2] == 0:
        moved = sim.data.qpos[:2] - start_xy
        assert np.linalg.norm(moved) == pytest.approx(2.0 * np.linalg.norm(cmd[:2]), rel=0.2)


def test_gait_stops_after_the_command_ends():
    sim = HexapodSim()
    for _ in range(1000):
        sim.step((0.3, 0.0, 0.0))
    for _ in range(1500):
        sim.step((0.0, 0.0, 0.0))
    assert not sim.gait.active
    assert np.linalg.norm(sim.base_velocity()) < 0.01
    np.testing.assert_allclose(sim.gait.feet, sim.gait.nominal, atol=0.01)


def test_user_wrench_at_the_handle_reaches_the_base():
    sim = HexapodSim()
    sim.set_user_wrench([0.0, 0.0, 0.0, 0.0, 0.0, 4.0])
    # The generalised force on the base equals the wrench moved to the base origin.
    sim.step()
    gen = sim.data.qfrc_applied
    np.testing.assert_allclose(gen[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(gen[3:6], [0.0, 0.0, 4.0], atol=1e-9)  # base frame
    with pytest.raises(ValueError, match="wrench_base"):
        sim.set_user_wrench([1.0, 2.0])


def test_gait_config_validation():
    with pytest.raises(ValueError, match="period"):
        GaitConfig(period=0.0)
    with pytest.raises(ValueError, match="max_velocity"):
        GaitConfig(max_velocity=(0.1, -0.1, 0.1))
