"""What the robot's sensors report, simulated: noisy, biased measurements for the force
estimator, in two fidelities.

- `RobotSensors` reads the MuJoCo hexapod (`HexapodSim`) and produces a `Measurement` with
  motor-torque noise and per-joint bias (torques from currents), IMU noise, encoder noise and
  state-estimator velocity noise, for the full estimation pipeline (`ForceEstimator`).
- `StandingForceSensing` is the cheap path for the planning simulator: from the true base wrench
  and the hexapod's standing-pose J^T it forms tau_obs with the same noise model and runs the same
  RLS estimator, so closed-loop runs see the estimator's real lag and noise without MuJoCo physics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from .._validation import integer_at_least, non_negative, real_array
from ..force.estimation import (
    N_DOF,
    N_MOTORS,
    EstimatorConfig,
    GeneralisedJacobian,
    Measurement,
    WrenchRls,
)


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations (white noise, per sample) and bias bounds of the robot's sensors.

    torque_sigma / torque_bias: motor torque from current, N m (bias uniform in +-torque_bias
    per joint, fixed per robot); encoder_sigma rad; joint_vel_sigma rad/s; gyro_sigma rad/s;
    accel_sigma m/s^2; orientation_sigma rad; velocity_sigma m/s (state estimator).
    """

    torque_sigma: float = 0.05
    torque_bias: float = 0.03
    encoder_sigma: float = 2e-4
    joint_vel_sigma: float = 0.01
    gyro_sigma: float = 0.005
    accel_sigma: float = 0.05
    orientation_sigma: float = 0.002
    velocity_sigma: float = 0.01

    def __post_init__(self) -> None:
        for name in (
            "torque_sigma",
            "torque_bias",
            "encoder_sigma",
            "joint_vel_sigma",
            "gyro_sigma",
            "accel_sigma",
            "orientation_sigma",
            "velocity_sigma",
        ):
            non_negative(getattr(self, name), name)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


class RobotSensors:
    """Noisy measurements of a `HexapodSim`, taken at the state of its last physics step."""

    def __init__(self, sim: Any, noise: Optional[SensorNoise] = None, seed: int = 0) -> None:
        self.sim = sim
        self.noise = noise or SensorNoise()
        seed = integer_at_least(seed, "seed", 0)
        self.rng = np.random.default_rng(seed)
        self.torque_bias = self.rng.uniform(-1.0, 1.0, N_MOTORS) * self.noise.torque_bias
        m = sim.model
        self._quat = m.sensor("imu_quat").adr[0]
        self._gyro = m.sensor("imu_gyro").adr[0]
        self._acc = m.sensor("imu_acc").adr[0]

    def read(self) -> Measurement:
        sim, n, rng = self.sim, self.noise, self.rng
        d = sim.data
        qpos, qvel = sim.pre_qpos, sim.pre_qvel  # the state the sensors were evaluated at
        tilt = rng.normal(size=3) * n.orientation_sigma
        quat = _quat_mul(
            d.sensordata[self._quat : self._quat + 4], np.concatenate([[1.0], 0.5 * tilt])
        )
        return Measurement(
            base_quat=quat / np.linalg.norm(quat),
            base_velocity=qvel[:3] + rng.normal(size=3) * n.velocity_sigma,
            gyro=d.sensordata[self._gyro : self._gyro + 3] + rng.normal(size=3) * n.gyro_sigma,
            accel=d.sensordata[self._acc : self._acc + 3] + rng.normal(size=3) * n.accel_sigma,
            joint_pos=qpos[sim.joint_qpos] + rng.normal(size=N_MOTORS) * n.encoder_sigma,
            joint_vel=qvel[sim.joint_dof] + rng.normal(size=N_MOTORS) * n.joint_vel_sigma,
            motor_torque=sim.applied_torque
            + self.torque_bias
            + rng.normal(size=N_MOTORS) * n.torque_sigma,
            cane_angle=float(qpos[sim.cane_qpos] + rng.normal() * n.encoder_sigma),
            cane_rate=float(qvel[sim.cane_dof] + rng.normal() * n.joint_vel_sigma),
        )


class StandingForceSensing:
    """The cheap force path: true base wrench -> noisy tau_obs at the standing pose -> RLS.

    The foot forces are the minimum-norm set that keeps the standing robot in equilibrium under
    gravity and the user's wrench; the motor torques are those that hold it (eq. 1 with qdd = 0),
    measured with the bias and noise of `SensorNoise`; the base rows carry the noise of the
    IMU-derived base acceleration times the body's mass and inertia.
    """

    def __init__(
        self,
        config: Optional[EstimatorConfig] = None,
        noise: Optional[SensorNoise] = None,
        seed: int = 0,
    ) -> None:
        from .hexapod import HexapodSim

        self.config = config or EstimatorConfig()
        self.noise = noise or SensorNoise()
        seed = integer_at_least(seed, "seed", 0)
        self.rng = np.random.default_rng(seed)
        sim = HexapodSim()
        jac = GeneralisedJacobian()
        quat = sim.data.qpos[3:7].copy()
        jac.set_state(quat, np.zeros(3), np.zeros(3), sim.data.qpos[sim.joint_qpos], np.zeros(18))
        self.H = jac.regressor()
        self.gravity = jac.tau_dyn(np.zeros(N_DOF + 1))  # G(q) at the standing pose
        base = np.arange(6)
        self._joint_rows = jac.motor_rows
        # Foot forces f from the base rows: H[base, 6:] f = G_base - H[base, :6] w.
        self._foot_map = np.linalg.pinv(self.H[np.ix_(base, np.arange(6, N_DOF))])
        self._base_sigma = np.concatenate(
            [
                np.full(3, float(np.sum(sim.model.body_mass)) * self.noise.accel_sigma),
                np.full(3, 0.1 * self.noise.gyro_sigma / self.config.dt),
            ]
        )
        self.torque_bias = self.rng.uniform(-1.0, 1.0, N_MOTORS) * self.noise.torque_bias
        self.rls = WrenchRls(self.config)
        self.tare = np.zeros(6)

    def foot_forces(self, wrench: np.ndarray) -> np.ndarray:
        """(18,) minimum-norm foot forces balancing gravity and the base wrench."""
        return self._foot_map @ (self.gravity[:6] - self.H[:6, :6] @ wrench)

    def tau_obs(self, wrench: Any) -> np.ndarray:
        """One noisy tau_obs sample for the true base wrench (6,)."""
        w = real_array(wrench, "wrench", shape=(6,), allow_nonfinite=False)
        lam = np.concatenate([w, self.foot_forces(w)])
        clean = self.H @ lam
        noisy = clean.copy()
        noisy[:6] += self.rng.normal(size=6) * self._base_sigma
        # tau_obs = tau_dyn - tau: a torque measured high by b reads as tau_obs low by b.
        noisy[self._joint_rows] -= (
            self.torque_bias + self.rng.normal(size=N_MOTORS) * self.noise.torque_sigma
        )
        return noisy

    def zero(self, samples: int = 250) -> None:
        """Tare with nobody on the cane, as the robot does at start-up."""
        samples = integer_at_least(samples, "samples", 1)
        for _ in range(samples):
            self.rls.update(self.H, self.tau_obs(np.zeros(6)))
        self.tare = self.rls.wrench.copy()

    def step(self, wrench: Any) -> np.ndarray:
        """One estimator period under the true wrench; returns the (6,) estimate."""
        self.rls.update(self.H, self.tau_obs(wrench))
        return self.rls.wrench - self.tare

    def run(self, wrenches: Any) -> np.ndarray:
        """Estimates (n, 6) for a sequence of true wrenches (n, 6), one per period."""
        w = real_array(wrenches, "wrenches", shape=(None, 6), allow_nonfinite=False)
        return np.array([self.step(row) for row in w])


class StandingMeasurements(StandingForceSensing):
    """The standing force path as the robot's sensors report it: for the true user wrench, the
    `Measurement` a standing robot would give (motor torques that hold it against gravity and
    the user, with bias and noise; the IMU at rest with noise), for the controller's own
    estimator (`hexguide.force.ForceEstimator`) to turn back into a wrench. This is how the
    closed-loop simulator's user forces reach the planner: only through joint torques and the
    RLS, as on the robot."""

    def __init__(
        self,
        config: Optional[EstimatorConfig] = None,
        noise: Optional[SensorNoise] = None,
        seed: int = 0,
    ) -> None:
        super().__init__(config, noise, seed)
        from .hexapod import HexapodSim

        sim = HexapodSim()
        self._quat = sim.data.qpos[3:7].copy()
        self._q = sim.data.qpos[sim.joint_qpos].copy()
        w, x, y, z = self._quat / np.linalg.norm(self._quat)
        # the accelerometer's specific force at rest, in the base frame: R^T (0, 0, g)
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        self._specific_force = rot.T @ np.array([0.0, 0.0, 9.81])

    def measurement(self, wrench: Any) -> Measurement:
        """One sample under the true base wrench (6,)."""
        w = real_array(wrench, "wrench", shape=(6,), allow_nonfinite=False)
        n, rng = self.noise, self.rng
        lam = np.concatenate([w, self.foot_forces(w)])
        # tau_obs = tau_dyn - tau at rest, so the motors hold tau = G - J^T lambda (motor rows)
        torque = (self.gravity - self.H @ lam)[self._joint_rows]
        return Measurement(
            base_quat=self._quat.copy(),
            base_velocity=rng.normal(size=3) * n.velocity_sigma,
            gyro=rng.normal(size=3) * n.gyro_sigma,
            accel=self._specific_force + rng.normal(size=3) * n.accel_sigma,
            joint_pos=self._q + rng.normal(size=N_MOTORS) * n.encoder_sigma,
            joint_vel=rng.normal(size=N_MOTORS) * n.joint_vel_sigma,
            motor_torque=torque + self.torque_bias + rng.normal(size=N_MOTORS) * n.torque_sigma,
        )


__all__ = ["RobotSensors", "SensorNoise", "StandingForceSensing", "StandingMeasurements"]
