"""The robot's dynamics from Pinocchio against MuJoCo's on the same model file, the model's
explicit inertials against the geoms they were derived from, and the estimator on either."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")
import mujoco

from hexguide.force.dynamics import PinocchioDynamics
from hexguide.force.dynamics_mujoco import MujocoDynamics
from hexguide.force.estimation import EstimatorConfig, ForceEstimator, Measurement
from hexguide.force.robot_model import MODEL_PATH

PIN = PinocchioDynamics()
MJ = MujocoDynamics()

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def vectors(n, scale):
    return hnp.arrays(np.float64, n, elements=finite).map(lambda v: v * scale)


quaternions = hnp.arrays(np.float64, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 0.1)


@settings(max_examples=60, deadline=None)
@given(
    quat=quaternions,
    base_vel=vectors(3, 2.0),
    gyro=vectors(3, 4.0),
    q=vectors(18, 1.5),
    qd=vectors(18, 8.0),
    cane=st.floats(-1.0, 1.0),
    cane_rate=st.floats(-5.0, 5.0),
    qacc=vectors(25, 30.0),
)
def test_pinocchio_equals_mujoco_on_random_states(
    quat, base_vel, gyro, q, qd, cane, cane_rate, qacc
):
    for dyn in (PIN, MJ):
        dyn.set_state(quat, base_vel, gyro, q, qd, cane, cane_rate)
    np.testing.assert_allclose(PIN.tau_dyn(qacc), MJ.tau_dyn(qacc), rtol=0, atol=1e-9)
    np.testing.assert_allclose(PIN.regressor(), MJ.regressor(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(PIN.base_rotation, MJ.base_rotation, rtol=0, atol=1e-12)


def test_at_rest_the_base_carries_the_robots_weight_in_any_pose():
    # Analytic: with no motion, the base's force rows are the weight, whatever the pose.
    rng = np.random.default_rng(3)
    total_mass = 7.0 + 6 * (0.10 + 0.25 + 0.13 + 0.02) + 0.3
    for _ in range(10):
        PIN.set_state(
            rng.normal(size=4), np.zeros(3), np.zeros(3), rng.uniform(-1, 1, 18), np.zeros(18)
        )
        np.testing.assert_allclose(
            PIN.tau_dyn(np.zeros(25))[:3], [0.0, 0.0, total_mass * 9.81], atol=1e-10
        )


def test_a_pure_base_acceleration_needs_mass_times_acceleration():
    # Analytic: every link rigidly carried along (qd = 0, joint qacc = 0, no rotation) takes
    # F = m a on top of the weight, in the world frame, for any base orientation.
    rng = np.random.default_rng(4)
    total_mass = 10.3
    for _ in range(5):
        acc = rng.normal(size=3) * 3.0
        qacc = np.concatenate([acc, np.zeros(22)])
        PIN.set_state(
            rng.normal(size=4),
            rng.normal(size=3),
            np.zeros(3),
            rng.uniform(-1, 1, 18),
            np.zeros(18),
        )
        np.testing.assert_allclose(
            PIN.tau_dyn(qacc)[:3], total_mass * (acc + np.array([0.0, 0.0, 9.81])), atol=1e-10
        )


def test_explicit_inertials_are_those_of_the_geoms():
    # MuJoCo derives each body's inertia from the geoms when the <inertial> lines are removed.
    text = re.sub(r"\s*<inertial [^>]*/>", "", MODEL_PATH.read_text())
    derived = mujoco.MjModel.from_xml_string(text)
    shipped = mujoco.MjModel.from_xml_path(str(MODEL_PATH))

    def full_inertia(m, b):
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.body_iquat[b])
        rot = rot.reshape(3, 3)
        return rot @ np.diag(m.body_inertia[b]) @ rot.T

    assert derived.nbody == shipped.nbody
    for b in range(1, shipped.nbody):
        assert shipped.body_mass[b] == pytest.approx(derived.body_mass[b], rel=1e-12)
        np.testing.assert_allclose(shipped.body_ipos[b], derived.body_ipos[b], atol=1e-12)
        np.testing.assert_allclose(
            full_inertia(shipped, b), full_inertia(derived, b), rtol=1e-10, atol=1e-15
        )


def _measurements(n, seed):
    rng = np.random.default_rng(seed)
    q0 = np.tile([0.0, 0.5, 1.2], 6)
    for k in range(n):
        s = 0.002 * k
        yield Measurement(
            base_quat=np.array([1.0, 0.02 * np.sin(s), 0.01, 0.0]),
            base_velocity=np.array([0.2, 0.0, 0.0]) + rng.normal(size=3) * 0.01,
            gyro=rng.normal(size=3) * 0.05,
            accel=np.array([0.0, 0.0, 9.81]) + rng.normal(size=3) * 0.05,
            joint_pos=q0 + 0.1 * np.sin(3 * s + np.arange(18)),
            joint_vel=0.3 * np.cos(3 * s + np.arange(18)),
            motor_torque=rng.normal(size=18),
            cane_angle=0.1 * np.sin(s),
            cane_rate=0.1 * np.cos(s),
        )


@pytest.mark.parametrize("formulation", ["feet-per-sample", "joint"])
def test_the_estimator_gives_the_same_wrench_on_either_library(formulation):
    on_pin = ForceEstimator(EstimatorConfig(formulation=formulation, dynamics="pinocchio"))
    on_mj = ForceEstimator(EstimatorConfig(formulation=formulation, dynamics="mujoco"))
    assert isinstance(on_pin.jacobian, PinocchioDynamics)
    assert isinstance(on_mj.jacobian, MujocoDynamics)
    for z in _measurements(200, seed=5):
        np.testing.assert_allclose(on_pin.update(z), on_mj.update(z), rtol=0, atol=1e-7)
        np.testing.assert_allclose(on_pin.last_tau_obs, on_mj.last_tau_obs, rtol=0, atol=1e-9)


def test_a_dynamics_library_is_named_or_given():
    with pytest.raises(ValueError, match="dynamics"):
        EstimatorConfig(dynamics="rbdl")
    with pytest.raises(TypeError, match="dynamics"):
        ForceEstimator(dynamics="pinocchio")
    est = ForceEstimator(dynamics=PIN)
    assert est.jacobian is PIN


def test_the_model_file_must_have_the_robots_joints(tmp_path):
    path = tmp_path / "other.xml"
    path.write_text(
        '<mujoco><worldbody><body name="base"><freejoint name="base"/>'
        '<geom type="sphere" size="0.1" mass="1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ValueError, match="25 DOF"):
        PinocchioDynamics(path)
