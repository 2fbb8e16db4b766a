"""The user-wrench estimation pipeline as it runs on the robot (paper Section III.A(1)).

From what the robot measures — joint positions and velocities (encoders), motor torques (from
currents), base orientation, angular rate and linear acceleration (IMU) and base velocity (state
estimator) — it evaluates the model's inverse dynamics tau_dyn = M(q) qdd + C(q, qd) + G(q)
(eq. 4), the generalised Jacobian of eq. 3 from the foot Jacobians, forms
tau_obs = tau_dyn - tau and runs the RLS estimator; the first six entries of the estimate are
the user's wrench on the base (eq. 9), in the base frame about the base origin.

The robot's model is the simulator's model with the cane hinge removed: the cane is a stiff,
spring-loaded yaw hinge, so the estimator treats it as welded to the base at its neutral angle
and the wrench the user puts on the handle reaches the base through it (24 DOF: 6 base + 18
motors, as in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ._validation import in_interval, positive, real_array
from .force import RlsEstimator

N_DOF = 24
N_MOTORS = 18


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
    """

    dt: float = 0.002
    forgetting: float = 0.98
    base_sigma: float = 0.5
    torque_sigma: float = 0.05
    prior_sigma: float = 100.0
    accel_filter: float = 0.004

    def __post_init__(self) -> None:
        positive(self.dt, "dt")
        in_interval(self.forgetting, "forgetting", 0.0, 1.0, True, False)
        positive(self.base_sigma, "base_sigma")
        positive(self.torque_sigma, "torque_sigma")
        positive(self.prior_sigma, "prior_sigma")
        in_interval(self.accel_filter, "accel_filter", 0.0, 1.0, False, False)

    def weight(self) -> np.ndarray:
        """D = diag of inverse variances, base rows then joint rows."""
        sig = np.concatenate([np.full(6, self.base_sigma), np.full(N_MOTORS, self.torque_sigma)])
        return np.diag(1.0 / sig**2)

    def make_rls(self) -> RlsEstimator:
        return RlsEstimator(
            N_DOF,
            self.forgetting,
            weight=self.weight(),
            initial_covariance=np.eye(N_DOF) * self.prior_sigma**2,
        )


@dataclass
class Measurement:
    """One sample of what the robot measures (all arrays float64).

    base_quat (4,) w, x, y, z orientation (IMU); base_velocity (3,) linear velocity in the world
    frame (state estimator); gyro (3,) angular rate in the base frame; accel (3,) specific force
    in the base frame (accelerometer, gravity included); joint_pos, joint_vel, motor_torque (18,)
    in the model's leg order (LF, LM, LR, RF, RM, RR; coxa, femur, tibia).
    """

    base_quat: np.ndarray
    base_velocity: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    motor_torque: np.ndarray


def estimation_model(path: Optional[Any] = None) -> Any:
    """The robot's 24-DOF model: the hexapod with the cane welded at its neutral angle."""
    import mujoco

    from .sim.hexapod import MODEL_PATH

    spec = mujoco.MjSpec.from_file(str(MODEL_PATH if path is None else path))
    spec.delete(spec.joint("cane_yaw"))
    return spec.compile()


class GeneralisedJacobian:
    """tau_dyn and H = J^T (eq. 3) of the 24-DOF model at a given state.

    Columns of H: the base wrench (Fx, Fy, Fz, Mx, My, Mz) in the base frame about the base
    origin, then the world-frame forces at the six foot contact points (bottom of each sphere).
    """

    def __init__(self, model: Optional[Any] = None) -> None:
        import mujoco

        from .sim.hexapod import FOOT_RADIUS, LEGS

        self._mj = mujoco
        self.model = estimation_model() if model is None else model
        if self.model.nv != N_DOF:
            raise ValueError(f"model must have {N_DOF} DOF, got {self.model.nv}")
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.base_body = m.body("base").id
        self.foot_sites = [m.site(f"{leg}_foot").id for leg in LEGS]
        self.foot_bodies = [int(m.site_bodyid[s]) for s in self.foot_sites]
        self.foot_radius = FOOT_RADIUS
        names = [f"{leg}_{j}" for leg in LEGS for j in ("coxa", "femur", "tibia")]
        self.joint_qpos = np.array([m.joint(n).qposadr[0] for n in names])
        self.joint_dof = np.array([m.joint(n).dofadr[0] for n in names])
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._mq = np.zeros(m.nv)

    def set_state(
        self,
        quat: np.ndarray,
        base_vel: np.ndarray,
        gyro: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
    ) -> None:
        d = self.data
        d.qpos[:3] = (0.0, 0.0, 0.14)  # the dynamics do not depend on the base position
        d.qpos[3:7] = quat / np.linalg.norm(quat)
        d.qpos[self.joint_qpos] = q
        d.qvel[:3] = base_vel
        d.qvel[3:6] = gyro  # a free joint's angular velocity is in the body frame
        d.qvel[self.joint_dof] = qd
        self._mj.mj_fwdPosition(self.model, d)
        self._mj.mj_fwdVelocity(self.model, d)

    def tau_dyn(self, qacc: np.ndarray) -> np.ndarray:
        """M(q) qacc + C(q, qd) + G(q) at the state last set (passive forces excluded)."""
        self._mj.mj_mulM(self.model, self.data, self._mq, qacc)
        return self._mq + self.data.qfrc_bias

    def regressor(self) -> np.ndarray:
        """(24, 24) H = J^T at the state last set."""
        mj, m, d = self._mj, self.model, self.data
        h = np.empty((N_DOF, N_DOF))
        rot = d.xmat[self.base_body].reshape(3, 3)
        mj.mj_jac(m, d, self._jacp, self._jacr, d.xpos[self.base_body], self.base_body)
        h[:, 0:3] = self._jacp.T @ rot
        h[:, 3:6] = self._jacr.T @ rot
        for i, (site, body) in enumerate(zip(self.foot_sites, self.foot_bodies)):
            point = d.site_xpos[site] - np.array([0.0, 0.0, self.foot_radius])
            mj.mj_jac(m, d, self._jacp, None, point, body)
            h[:, 6 + 3 * i : 9 + 3 * i] = self._jacp.T
        return h

    def motor_rows(self) -> np.ndarray:
        return self.joint_dof


class ForceEstimator:
    """The on-robot wrench estimator: measurements in, base wrench out.

    Call `update(measurement)` once per estimator period `config.dt`. Accelerations come from
    the IMU (base linear acceleration) and from differencing (angular and joint accelerations),
    all passed through the same first-order low-pass so that they stay in step.
    """

    def __init__(
        self, config: Optional[EstimatorConfig] = None, model: Optional[Any] = None
    ) -> None:
        self.config = config or EstimatorConfig()
        self.jacobian = GeneralisedJacobian(model)
        self.rls = self.config.make_rls()
        self._gravity = np.array([0.0, 0.0, -9.81])
        self.reset()

    def reset(self) -> None:
        self.rls.reset()
        self._prev_gyro: Optional[np.ndarray] = None
        self._prev_qd: Optional[np.ndarray] = None
        self._acc = np.zeros(N_DOF)
        self.tare = np.zeros(6)
        self.last_tau_obs = np.zeros(N_DOF)

    @property
    def wrench(self) -> np.ndarray:
        """(6,) the estimated user wrench on the base, minus the tare."""
        return self.rls.estimate[:6] - self.tare

    def zero(self) -> None:
        """Tare: take the current estimate as the no-user offset (the motor-torque biases seen
        through the standing pose); call while nobody holds the cane."""
        self.tare = self.rls.estimate[:6].copy()

    def update(self, z: Measurement) -> np.ndarray:
        """Add one measurement; returns the (6,) wrench estimate (base frame)."""
        cfg = self.config
        quat = real_array(z.base_quat, "base_quat", shape=(4,))
        vel = real_array(z.base_velocity, "base_velocity", shape=(3,))
        gyro = real_array(z.gyro, "gyro", shape=(3,))
        accel = real_array(z.accel, "accel", shape=(3,))
        q = real_array(z.joint_pos, "joint_pos", shape=(N_MOTORS,))
        qd = real_array(z.joint_vel, "joint_vel", shape=(N_MOTORS,))
        tau_m = real_array(z.motor_torque, "motor_torque", shape=(N_MOTORS,))
        jac = self.jacobian
        if not np.isfinite(quat).all() or np.linalg.norm(quat) < 1e-6:
            # A sample the RLS must reject: it counts it and keeps its estimate.
            self.rls.update(np.full((N_DOF, N_DOF), np.nan), np.zeros(N_DOF))
            return self.wrench
        jac.set_state(quat, vel, gyro, q, qd)
        rot = jac.data.xmat[jac.base_body].reshape(3, 3)
        raw = np.empty(N_DOF)
        raw[:3] = rot @ accel + self._gravity
        if self._prev_gyro is None:
            raw[3:6] = 0.0
            raw[6:] = 0.0
        else:
            raw[3:6] = (gyro - self._prev_gyro) / cfg.dt
            raw[6:] = (qd - self._prev_qd) / cfg.dt
        self._prev_gyro, self._prev_qd = gyro.copy(), qd.copy()
        if cfg.accel_filter > 0:
            a = cfg.dt / (cfg.dt + cfg.accel_filter)
            self._acc += a * (raw - self._acc)
        else:
            self._acc = raw
        qacc = np.empty(N_DOF)
        qacc[:6] = self._acc[:6]
        qacc[jac.joint_dof] = self._acc[6:]
        tau = np.zeros(N_DOF)
        tau[jac.joint_dof] = tau_m
        tau_obs = jac.tau_dyn(qacc) - tau
        self.last_tau_obs = tau_obs
        self.rls.update(jac.regressor(), tau_obs)
        return self.wrench
