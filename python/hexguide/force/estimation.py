"""The user-wrench estimation pipeline as it runs on the robot (paper Section III.A(1)).

From what the robot measures — joint positions and velocities (encoders), motor torques (from
currents), base orientation, angular rate and linear acceleration (IMU) and base velocity (state
estimator) — it evaluates the model's inverse dynamics tau_dyn = M(q) qdd + C(q, qd) + G(q)
(eq. 4) and the generalised Jacobian of eq. 3 from the foot Jacobians (with Pinocchio on the
robot, `dynamics.PinocchioDynamics`; MuJoCo's `dynamics_mujoco.MujocoDynamics` is the
reference), forms tau_obs = tau_dyn - tau and runs the RLS estimator; the first six entries of
the estimate are the user's wrench on the base (eq. 9), in the base frame about the base origin.

The robot's model is the full hexapod with the cane: the cane is a passive, spring-loaded yaw
hinge with an encoder, so the model has 25 DOF. Its dynamics are evaluated with the measured
cane angle, rate and (differenced) acceleration, and the cane's own row is dropped: the cane's
inertia then reaches the base rows through M(q) and C(q, qd) exactly, while the spring torque
(which acts on the cane row only) needs no model. What remains is the paper's 24 x 24 problem
(6 base + 18 motor rows; 6 wrench + 18 foot-force unknowns). The wrench the user puts on the
handle acts on the base rows as the same wrench moved to the base origin, so the base columns of
J^T are those of a wrench at the base.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from .._validation import in_interval, positive, real_array
from .dynamics import PinocchioDynamics
from .dynamics_mujoco import MujocoDynamics
from .rls import RlsEstimator

N_DOF = 24
N_MOTORS = 18
FORMULATIONS = ("feet-per-sample", "joint")
DYNAMICS = ("pinocchio", "mujoco")


@dataclass(frozen=True)
class EstimatorConfig:
    """Parameters of the wrench estimator.

    Attributes
    ----------
    dt : float
        Estimator period, s.
    forgetting : float
        RLS alpha in (0, 1].
    base_sigma : float
        Expected noise of the six base rows of tau_obs (N or N m), from the IMU-derived base
        acceleration times the body's inertia; weights those rows in D.
    torque_sigma : float
        Expected noise of a motor torque, N m; weights the 18 joint rows in D.
    prior_sigma : float
        Standard deviation of the prior on Lambda (P_0 = prior_sigma^2 I), N.
    accel_filter : float
        Time constant of the first-order low-pass on the differentiated joint velocities, gyro
        rate and measured base acceleration, s (0 disables it).
    formulation : str
        "joint": the paper's RLS on all 24 unknowns of eq. 2 (6 wrench + 18 foot forces), which
        assumes the foot forces as constant over the forgetting memory as the wrench.
        "feet-per-sample" (default): the same weighted least squares with the foot forces free
        at every sample — each sample is projected onto the part of tau_obs the feet cannot
        explain, and the RLS runs on the 6 wrench unknowns. While walking the foot forces move
        between tripods every half cycle, faster than the memory, and the joint form is biased.
    dynamics : str
        The rigid-body dynamics library that evaluates tau_dyn and J^T: "pinocchio" (default,
        the robot's) or "mujoco" (the simulator's; the two agree to 1e-9, tested).
    """

    dt: float = 0.002
    forgetting: float = 0.98
    base_sigma: float = 0.5
    torque_sigma: float = 0.05
    prior_sigma: float = 100.0
    accel_filter: float = 0.004
    formulation: str = "feet-per-sample"
    dynamics: str = "pinocchio"

    def __post_init__(self) -> None:
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}")
        if self.dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {DYNAMICS}, got {self.dynamics!r}")
        positive(self.dt, "dt")
        in_interval(self.forgetting, "forgetting", 0.0, 1.0, True, False)
        positive(self.base_sigma, "base_sigma")
        positive(self.torque_sigma, "torque_sigma")
        positive(self.prior_sigma, "prior_sigma")
        in_interval(self.accel_filter, "accel_filter", 0.0, 1.0, False, False)

    def sigmas(self) -> np.ndarray:
        """(24,) expected noise of each row of tau_obs: base rows then joint rows."""
        return np.concatenate([np.full(6, self.base_sigma), np.full(N_MOTORS, self.torque_sigma)])

    def weight(self) -> np.ndarray:
        """D = diag of inverse variances, base rows then joint rows."""
        return np.diag(1.0 / self.sigmas() ** 2)

    def make_rls(self) -> RlsEstimator:
        """The 24-unknown RLS of the paper's formulation (weight D, P_0 = prior_sigma^2 I)."""
        return RlsEstimator(
            N_DOF,
            self.forgetting,
            weight=self.weight(),
            initial_covariance=np.eye(N_DOF) * self.prior_sigma**2,
        )


class WrenchRls:
    """The RLS of eqs. 5-9 fed with (H = J^T, tau_obs), in either formulation of
    `EstimatorConfig.formulation`; `wrench` is the base wrench (eq. 9)."""

    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        self._sqrt_d = 1.0 / config.sigmas()
        if config.formulation == "joint":
            self.rls = config.make_rls()
        else:
            # Whitened 6-row samples: unit weight.
            self.rls = RlsEstimator(
                6, config.forgetting, initial_covariance=np.eye(6) * config.prior_sigma**2
            )
        self._last_h: Optional[np.ndarray] = None
        self._q2t = np.zeros((6, N_DOF))
        self._hw = np.zeros((6, 6))

    def reset(self) -> None:
        self.rls.reset()

    @property
    def wrench(self) -> np.ndarray:
        return self.rls.estimate[:6]

    def update(self, H: np.ndarray, tau_obs: np.ndarray) -> np.ndarray:
        """One sample; H (24, 24), tau_obs (24,). Non-finite samples are rejected by the RLS."""
        if self.config.formulation == "joint":
            return self.rls.update(H, tau_obs)[:6]
        if not (np.isfinite(H).all() and np.isfinite(tau_obs).all()):
            return self.rls.update(np.full((6, 6), np.nan), np.zeros(6))[:6]
        # With W = D^(1/2): the columns of Q2 span the complement of W H_feet, so Q2^T W tau_obs
        # = Q2^T W H_base w + unit-variance noise, free of the foot forces.
        if self._last_h is None or not np.array_equal(H, self._last_h):
            wh = H * self._sqrt_d[:, None]
            q, _ = np.linalg.qr(wh[:, 6:], mode="complete")
            q2t = np.ascontiguousarray(q[:, 18:].T)
            # A fixed pose (the cheap standing path) reuses the projection.
            self._last_h, self._q2t, self._hw = np.array(H), q2t, q2t @ wh[:, :6]
        return self.rls.update(self._hw, self._q2t @ (self._sqrt_d * tau_obs))


@dataclass
class Measurement:
    """One sample of what the robot measures (all arrays float64).

    base_quat (4,) w, x, y, z orientation (IMU); base_velocity (3,) linear velocity in the world
    frame (state estimator); gyro (3,) angular rate in the base frame; accel (3,) specific force
    in the base frame (accelerometer, gravity included); joint_pos, joint_vel, motor_torque (18,)
    in the model's leg order (LF, LM, LR, RF, RM, RR; coxa, femur, tibia); cane_angle and
    cane_rate from the cane hinge's encoder (rad, rad/s).
    """

    base_quat: np.ndarray
    base_velocity: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    motor_torque: np.ndarray
    cane_angle: float = 0.0
    cane_rate: float = 0.0


def make_dynamics(name: str = "pinocchio") -> Any:
    """The robot's dynamics from the named library: "pinocchio" (the robot's) or "mujoco" (the
    simulator's, the reference)."""
    if name == "pinocchio":
        return PinocchioDynamics()
    if name == "mujoco":
        return MujocoDynamics()
    raise ValueError(f"dynamics must be one of {DYNAMICS}, got {name!r}")


# The MuJoCo path under the name the simulator's force sensing knows it by.
GeneralisedJacobian = MujocoDynamics


class ForceEstimator:
    """The on-robot wrench estimator: measurements in, base wrench out.

    Call `update(measurement)` once per estimator period `config.dt`. Accelerations come from
    the IMU (base linear acceleration) and from differencing (angular and joint accelerations),
    all passed through the same first-order low-pass so that they stay in step.
    """

    def __init__(
        self, config: Optional[EstimatorConfig] = None, dynamics: Optional[Any] = None
    ) -> None:
        if config is None:
            config = EstimatorConfig()
        if not isinstance(config, EstimatorConfig):
            raise TypeError(f"config must be an EstimatorConfig, got {type(config).__name__}")
        self.config = config
        # `dynamics`: a ready PinocchioDynamics or MujocoDynamics; else the one config names.
        if dynamics is None:
            dynamics = make_dynamics(config.dynamics)
        elif not isinstance(dynamics, (PinocchioDynamics, MujocoDynamics)):
            raise TypeError(
                "dynamics must be a PinocchioDynamics or MujocoDynamics, "
                f"got {type(dynamics).__name__}"
            )
        self.jacobian = dynamics
        self.rls = WrenchRls(self.config)
        self._gravity = np.array([0.0, 0.0, -9.81])
        self.reset()

    def reset(self) -> None:
        self.rls.reset()
        self._prev_rates: Optional[np.ndarray] = None
        self._acc = np.zeros(N_DOF + 1)
        self.tare = np.zeros(6)
        self.last_tau_obs = np.zeros(N_DOF)
        self.rejected = 0

    @property
    def wrench(self) -> np.ndarray:
        """(6,) the estimated user wrench on the base, minus the tare."""
        return self.rls.wrench - self.tare

    def zero(self) -> None:
        """Tare: take the current estimate as the no-user offset (the motor-torque biases seen
        through the standing pose); call while nobody holds the cane."""
        self.tare = self.rls.wrench.copy()

    def update(self, z: Measurement) -> np.ndarray:
        """Add one measurement; returns the (6,) wrench estimate (base frame)."""
        if not isinstance(z, Measurement):
            raise TypeError(f"z must be a Measurement, got {type(z).__name__}")
        cfg = self.config
        quat = real_array(z.base_quat, "base_quat", shape=(4,))
        vel = real_array(z.base_velocity, "base_velocity", shape=(3,))
        gyro = real_array(z.gyro, "gyro", shape=(3,))
        accel = real_array(z.accel, "accel", shape=(3,))
        q = real_array(z.joint_pos, "joint_pos", shape=(N_MOTORS,))
        qd = real_array(z.joint_vel, "joint_vel", shape=(N_MOTORS,))
        tau_m = real_array(z.motor_torque, "motor_torque", shape=(N_MOTORS,))
        cane = real_array([z.cane_angle, z.cane_rate], "cane_angle and cane_rate", shape=(2,))
        jac = self.jacobian
        values = np.concatenate([quat, vel, gyro, accel, q, qd, tau_m, cane])
        if not np.isfinite(values).all() or np.linalg.norm(quat) < 1e-6:
            # A sample the RLS must reject: it counts it and keeps its estimate.
            self.rls.update(np.full((N_DOF, N_DOF), np.nan), np.zeros(N_DOF))
            self.rejected += 1
            return self.wrench
        jac.set_state(quat, vel, gyro, q, qd, cane[0], cane[1])
        rot = jac.base_rotation
        # Accelerations in this order: base linear (IMU), base angular, motors, cane.
        rates = np.concatenate([gyro, qd, cane[1:]])
        raw = np.empty(N_DOF + 1)
        raw[:3] = rot @ accel + self._gravity
        if self._prev_rates is None:
            raw[3:] = 0.0
        else:
            raw[3:] = (rates - self._prev_rates) / cfg.dt
        self._prev_rates = rates
        if cfg.accel_filter > 0:
            a = cfg.dt / (cfg.dt + cfg.accel_filter)
            self._acc += a * (raw - self._acc)
        else:
            self._acc = raw
        qacc = np.empty(N_DOF + 1)
        qacc[:6] = self._acc[:6]
        qacc[jac.joint_dof] = self._acc[6:-1]
        qacc[jac.cane_dof] = self._acc[-1]
        tau = np.zeros(N_DOF)
        tau[jac.motor_rows] = tau_m
        tau_obs = jac.tau_dyn(qacc) - tau
        self.last_tau_obs = tau_obs
        self.rls.update(jac.regressor(), tau_obs)
        return self.wrench
