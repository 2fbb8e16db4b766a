"""The robot's rigid-body dynamics for the wrench estimator, from Pinocchio.

The estimator needs, at each measured state, tau_dyn = M(q) qacc + C(q, qd) + G(q) and the
generalised Jacobian H = J^T of eq. 3. Both come from the robot's description, the MJCF file the
simulator also loads (`robot_model.MODEL_PATH`), read by Pinocchio's MJCF parser.

One set of generalised coordinates is shared by every dynamics backend (this one and the MuJoCo
reference in `dynamics_mujoco.py`), 25 velocities in this order:

- 0:3 the base's linear velocity in the world frame,
- 3:6 the base's angular velocity in the base frame (what the gyro measures),
- 6:24 the 18 motors in `robot_model.LEGS` order (coxa, femur, tibia of each leg),
- 24 the cane hinge.

`tau_dyn` and `regressor` return the 24 rows of the base and the motors (the cane's row is
dropped, see `estimation`); generalised forces are dual to those velocities, so the base's first
three rows are a world-frame force. The columns of H are the base wrench (Fx, Fy, Fz, Mx, My, Mz)
in the base frame about the base origin, then the world-frame forces at the bottom of each foot.

Pinocchio's free-flyer velocity is the base twist in the base frame; the conversion to the shared
coordinates is exact: with R the base orientation, v_pin = T v with T = diag(R^T, I), so the
base's linear acceleration is a_pin = R^T a_world - omega x v_body and a generalised force is
tau = T^T tau_pin, i.e. R times Pinocchio's first three rows.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from .robot_model import FOOT_RADIUS, LEGS, MODEL_PATH

N_VELOCITIES = 25
N_ROWS = 24
JOINT_NAMES = tuple(f"{leg}_{part}" for leg in LEGS for part in ("coxa", "femur", "tibia"))
CANE_JOINT = "cane_yaw"
# Indices into the shared (25,) velocity vector.
MOTOR_DOF = np.arange(6, 24)
CANE_DOF = 24


class PinocchioDynamics:
    """tau_dyn and H = J^T of the robot's model at a measured state, from Pinocchio.

    `set_state` takes the state as the robot measures it; `tau_dyn(qacc)` and `regressor()`
    evaluate at the state last set. Attributes `motor_rows` (where each motor sits among the
    24 rows) and `cane_dof` follow the shared coordinates of this module.
    """

    motor_rows = MOTOR_DOF
    joint_dof = MOTOR_DOF
    cane_dof = CANE_DOF

    def __init__(self, path: Optional[Any] = None) -> None:
        import pinocchio

        self._pin = pinocchio
        self.model = pinocchio.buildModelFromMJCF(str(MODEL_PATH if path is None else path))
        m = self.model
        if m.nv != N_VELOCITIES:
            raise ValueError(f"model must have {N_VELOCITIES} DOF, got {m.nv}")
        self.data = m.createData()
        self.base_joint = m.getJointId("base")
        if m.joints[self.base_joint].nv != 6 or m.idx_vs[self.base_joint] != 0:
            raise ValueError("model's first joint must be the free base")
        joint_ids = [m.getJointId(name) for name in (*JOINT_NAMES, CANE_JOINT)]
        if any(j >= m.njoints for j in joint_ids):
            raise ValueError(f"model lacks one of the joints {(*JOINT_NAMES, CANE_JOINT)}")
        # Shared coordinate k lives at Pinocchio's velocity index self._v_index[k].
        self._v_index = np.concatenate([np.arange(6), [m.idx_vs[j] for j in joint_ids]])
        self._q_index = np.array([m.idx_qs[j] for j in joint_ids])
        self._rows = self._v_index[:N_ROWS]
        self.foot_frames = [
            m.getFrameId(f"{leg}_foot", pinocchio.FrameType.OP_FRAME) for leg in LEGS
        ]
        if any(f >= m.nframes for f in self.foot_frames):
            raise ValueError("model lacks the foot sites <leg>_foot")
        self.foot_radius = FOOT_RADIUS
        self._q = pinocchio.neutral(m)
        self._v = np.zeros(m.nv)
        self._a = np.zeros(m.nv)
        self._rot = np.eye(3)
        self._omega = np.zeros(3)
        self._v_body = np.zeros(3)
        self._jacobians_ready = False
        self._permuted = not np.array_equal(self._v_index, np.arange(m.nv))
        # H's base columns never change: a wrench at the base origin in the base frame enters
        # the free flyer's rows as itself.
        self._h = np.zeros((m.nv, N_ROWS))
        self._h[:6, :6] = np.eye(6)

    @property
    def base_rotation(self) -> np.ndarray:
        """(3, 3) base-to-world rotation at the state last set."""
        return self._rot

    def set_state(
        self,
        quat: np.ndarray,
        base_vel: np.ndarray,
        gyro: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        cane: float = 0.0,
        cane_rate: float = 0.0,
    ) -> None:
        """Base orientation (w, x, y, z), world linear velocity, body angular rate, motor
        angles and rates (18,), cane angle and rate."""
        w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
        self._rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        self._q[:3] = (0.0, 0.0, 0.14)  # the dynamics do not depend on the base position
        self._q[3:7] = (x, y, z, w)  # Pinocchio stores (x, y, z, w)
        self._q[self._q_index[:-1]] = q
        self._q[self._q_index[-1]] = cane
        self._omega = np.asarray(gyro, dtype=float)
        self._v_body = self._rot.T @ np.asarray(base_vel, dtype=float)
        self._v[:3] = self._v_body
        self._v[3:6] = self._omega
        self._v[self._v_index[6:-1]] = qd
        self._v[self._v_index[-1]] = cane_rate
        self._jacobians_ready = False

    def _to_shared_rows(self, tau_pin: np.ndarray) -> np.ndarray:
        """Pinocchio's generalised force (nv,) or (nv, k) -> the shared 24 rows."""
        out = tau_pin[self._rows] if self._permuted else tau_pin[:N_ROWS].copy()
        out[:3] = self._rot @ out[:3]
        return out

    def tau_dyn(self, qacc: np.ndarray) -> np.ndarray:
        """(24,) rows of M(q) qacc + C(q, qd) + G(q) at the state last set, for the (25,)
        `qacc` in the shared coordinates."""
        qacc = np.asarray(qacc, dtype=float)
        a = self._a
        if self._permuted:
            a[self._v_index] = qacc
        else:
            a[:] = qacc
        (wx, wy, wz), (vx, vy, vz) = self._omega, self._v_body
        a[:3] = self._rot.T @ qacc[:3] - (wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx)
        tau = self._pin.rnea(self.model, self.data, self._q, self._v, a)
        return self._to_shared_rows(tau)

    def regressor(self) -> np.ndarray:
        """(24, 24) H = J^T at the state last set."""
        pin, m, d = self._pin, self.model, self.data
        if not self._jacobians_ready:
            pin.computeJointJacobians(m, d, self._q)
            pin.updateFramePlacements(m, d)
            self._jacobians_ready = True
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        jac = np.stack([pin.getFrameJacobian(m, d, f, world) for f in self.foot_frames])
        # The contact point sits r below the site in the world: v = v_site + omega x (0, 0, -r).
        point = jac[:, :3].copy()
        point[:, 0] -= self.foot_radius * jac[:, 4]
        point[:, 1] += self.foot_radius * jac[:, 3]
        h = self._h
        h[:, 6:] = point.transpose(2, 0, 1).reshape(m.nv, 18)
        return self._to_shared_rows(h)
