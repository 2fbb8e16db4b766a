"""The estimation pipeline and the simulated force paths, against MuJoCo's own physics and
batch least squares."""

import dataclasses

import numpy as np
import pytest

pytest.importorskip("mujoco")
import mujoco

from hexguide.force.estimation import (
    N_DOF,
    EstimatorConfig,
    ForceEstimator,
    GeneralisedJacobian,
    Measurement,
    WrenchRls,
)
from hexguide.sim.force_sensing import RobotSensors, SensorNoise, StandingForceSensing
from hexguide.sim.hexapod import HexapodSim

QUIET = SensorNoise(**{f.name: 0.0 for f in dataclasses.fields(SensorNoise)})


def exact_sample(sim, jac):
    """(H, tau_obs) at the state of the last physics step, with MuJoCo's true qacc."""
    q, v = sim.pre_qpos, sim.pre_qvel
    jac.set_state(
        q[3:7],
        v[:3],
        v[3:6],
        q[sim.joint_qpos],
        v[sim.joint_dof],
        q[sim.cane_qpos],
        v[sim.cane_dof],
    )
    tau = np.zeros(N_DOF)
    tau[jac.motor_rows] = sim.applied_torque
    return jac.regressor(), jac.tau_dyn(sim.data.qacc.copy()) - tau


def test_regressor_has_the_structure_of_eq3():
    sim = HexapodSim()
    jac = GeneralisedJacobian()
    for _ in range(200):
        sim.step()
    H, _ = exact_sample(sim, jac)
    rot = sim.data.xmat[sim.base_body].reshape(3, 3)
    # J^T = [[I (in the base frame), J_bl^T], [0, J_foot^T]]
    np.testing.assert_allclose(H[:3, :3], rot, atol=1e-12)
    np.testing.assert_allclose(H[3:6, 3:6], np.eye(3), atol=1e-12)
    np.testing.assert_array_equal(H[6:, :6], 0.0)
    # Each foot's force only loads its own leg's three motors.
    for leg in range(6):
        cols = slice(6 + 3 * leg, 9 + 3 * leg)
        others = [r for r in range(6, 24) if not 6 + 3 * leg <= r < 9 + 3 * leg]
        np.testing.assert_array_equal(H[others, cols], 0.0)
    assert np.linalg.cond(H) < 1e4


def test_exact_sample_recovers_mujoco_contact_forces_and_the_user_wrench():
    sim = HexapodSim()
    jac = GeneralisedJacobian()
    wrench = np.array([12.0, -7.0, 0.0, 0.0, 0.0, 2.5])
    sim.set_user_wrench(wrench)
    for _ in range(800):
        sim.step()
    H, tau_obs = exact_sample(sim, jac)
    lam = np.linalg.solve(H, tau_obs)
    np.testing.assert_allclose(lam[:6], wrench, atol=0.05)
    # Feet: MuJoCo's contact forces (world frame), summed per foot geom.
    d = sim.data
    feet = {
        sim.model.geom(f"{leg}_foot").id: i
        for i, leg in enumerate(("LF", "LM", "LR", "RF", "RM", "RR"))
    }
    truth = np.zeros((6, 3))
    local = np.zeros(6)
    for c in range(d.ncon):
        con = d.contact[c]
        mujoco.mj_contactForce(sim.model, d, c, local)
        frame = con.frame.reshape(3, 3)
        force = frame.T @ local[:3]
        if con.geom2 in feet:
            truth[feet[con.geom2]] += force
        elif con.geom1 in feet:
            truth[feet[con.geom1]] -= force
    np.testing.assert_allclose(lam[6:].reshape(6, 3), truth, atol=0.2)
    assert truth[:, 2].sum() == pytest.approx(float(np.sum(sim.model.body_mass)) * 9.81, rel=1e-2)


def test_feet_per_sample_equals_batch_least_squares_with_free_foot_forces():
    rng = np.random.default_rng(4)
    cfg = EstimatorConfig(forgetting=0.9, base_sigma=0.7, torque_sigma=0.1, prior_sigma=1e3)
    est = WrenchRls(cfg)
    w_true = np.array([20.0, -4.0, 3.0, 0.5, -0.2, 5.0])
    sig = np.concatenate([np.full(6, 0.7), np.full(18, 0.1)])
    samples = []
    for _ in range(12):
        H = rng.normal(size=(24, 24)) + 4 * np.eye(24)
        f = rng.normal(size=18) * 30.0  # the foot forces change at every sample
        y = H @ np.concatenate([w_true, f]) + rng.normal(size=24) * sig
        samples.append((H, y))
        out = est.update(H, y)
    # Batch: unknowns w (6) and f_1..f_N (18 each), rows weighted alpha^(N-n) / sigma^2.
    n = len(samples)
    rows, rhs = [], []
    for k, (H, y) in enumerate(samples):
        scale = np.sqrt(0.9 ** (n - 1 - k)) / sig
        block = np.zeros((24, 6 + 18 * n))
        block[:, :6] = H[:, :6]
        block[:, 6 + 18 * k : 24 + 18 * k] = H[:, 6:]
        rows.append(block * scale[:, None])
        rhs.append(y * scale)
    prior = np.zeros((6, 6 + 18 * n))
    prior[:, :6] = np.eye(6) * np.sqrt(0.9**n) / 1e3
    a = np.vstack([*rows, prior])
    b = np.concatenate([*rhs, np.zeros(6)])
    ref = np.linalg.lstsq(a, b, rcond=None)[0][:6]
    np.testing.assert_allclose(out, ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())


@pytest.mark.parametrize("formulation", ["feet-per-sample", "joint"])
def test_standing_force_path_converges_and_lags_like_the_estimator(formulation):
    cfg = EstimatorConfig(formulation=formulation)
    quiet = StandingForceSensing(cfg, QUIET)
    wrench = np.array([20.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    w = np.zeros((1400, 6))
    w[200:] = wrench
    est = quiet.run(w)
    np.testing.assert_allclose(est[-1], wrench, atol=1e-6)
    # Just after the step the forgetting RLS has not caught up — the lag the planner sees —
    # and the remaining error shrinks by alpha per sample.
    alpha = cfg.forgetting
    assert 0.0 < est[200][0] < 0.1 * 20.0
    gap = 20.0 - est[200:260, 0]
    np.testing.assert_allclose(gap[1:] / gap[:-1], alpha, rtol=1e-3)
    noisy = StandingForceSensing(cfg, SensorNoise(), seed=3)
    noisy.zero()
    w = np.zeros((1000, 6))
    w[500:, 5] = 5.0
    est = noisy.run(w)
    settled = est[500 + int(0.3 / cfg.dt) :, 5]
    assert np.sqrt(np.mean((settled - 5.0) ** 2)) < 0.1 * 5.0
    assert np.std(est[:500, 0]) > 0  # noise is present


def test_standing_foot_forces_balance_gravity_and_the_wrench():
    path = StandingForceSensing(noise=QUIET)
    w = np.array([10.0, 5.0, -20.0, 0.0, 0.0, 3.0])
    f = path.foot_forces(w).reshape(6, 3)
    weight = float(np.sum(HexapodSim().model.body_mass)) * 9.81
    # The ground takes the weight and the user's push: the foot forces sum to -F (+ weight).
    np.testing.assert_allclose(f.sum(axis=0), [-w[0], -w[1], weight - w[2]], rtol=1e-6, atol=1e-6)


def test_pipeline_standing_estimate_is_accurate():
    sim = HexapodSim()
    sensors = RobotSensors(sim, seed=1)
    est = ForceEstimator()
    wrench = np.array([0.0, 15.0, 0.0, 0.0, 0.0, 0.0])
    log = []
    for k in range(3000):
        if k == 1000:
            sim.set_user_wrench(wrench)
        sim.step()
        if k % 2:
            log.append(est.update(sensors.read()))
            if k == 899:
                est.zero()
    log = np.array(log)
    tail = log[-500:]
    rms = np.sqrt(np.mean((tail - wrench) ** 2, axis=0))
    assert rms[1] < 0.05 * 15.0 and rms[0] < 1.0 and rms[5] < 0.3


def make_measurement(**changes):
    base = dict(
        base_quat=np.array([1.0, 0, 0, 0]),
        base_velocity=np.zeros(3),
        gyro=np.zeros(3),
        accel=np.array([0, 0, 9.81]),
        joint_pos=np.zeros(18),
        joint_vel=np.zeros(18),
        motor_torque=np.zeros(18),
    )
    base.update(changes)
    return Measurement(**base)


@pytest.mark.parametrize(
    "field, value",
    [
        ("motor_torque", np.full(18, np.nan)),
        ("joint_vel", np.r_[np.zeros(17), np.inf]),
        ("base_quat", np.array([np.nan, 0, 0, 0])),
        ("base_quat", np.zeros(4)),
        ("cane_angle", np.nan),
    ],
)
def test_nonfinite_measurements_are_rejected_and_counted(field, value):
    est = ForceEstimator()
    est.update(make_measurement())
    before = est.wrench
    out = est.update(make_measurement(**{field: value}))
    np.testing.assert_array_equal(out, before)
    assert est.rejected == 1 and np.all(np.isfinite(out))


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("motor_torque", np.zeros(17), "motor_torque must have shape"),
        ("joint_pos", np.zeros((18, 1)), "joint_pos must have shape"),
        ("base_quat", np.zeros(3), "base_quat must have shape"),
    ],
)
def test_measurement_shapes_are_checked(field, value, match):
    with pytest.raises(ValueError, match=match):
        ForceEstimator().update(make_measurement(**{field: value}))


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(forgetting=0.0), "forgetting"),
        (dict(forgetting=1.5), "forgetting"),
        (dict(formulation="kalman"), "formulation"),
        (dict(torque_sigma=0.0), "torque_sigma"),
        (dict(accel_filter=-1.0), "accel_filter"),
    ],
)
def test_estimator_config_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        EstimatorConfig(**kw)


def test_estimator_rejects_a_config_or_measurement_of_another_type():
    with pytest.raises(TypeError, match="config must be an EstimatorConfig"):
        ForceEstimator(config={"dt": 0.002})
    with pytest.raises(TypeError, match="z must be a Measurement, got dict"):
        ForceEstimator().update({"gyro": np.zeros(3)})


def test_standing_path_rejects_bad_wrench():
    path = StandingForceSensing(noise=QUIET)
    with pytest.raises(ValueError, match="wrench"):
        path.step(np.zeros(3))
    with pytest.raises(ValueError, match="wrench must be finite"):
        path.step(np.full(6, np.nan))
