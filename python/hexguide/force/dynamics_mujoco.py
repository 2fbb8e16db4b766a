"""The same dynamics as `dynamics.PinocchioDynamics`, from MuJoCo: the reference the Pinocchio
path is tested and benchmarked against, and the simulator's own view of the robot.

MuJoCo is imported on use; the robot side does not need it (see `dynamics` for the shared
coordinates both backends use).
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from .dynamics import CANE_DOF, CANE_JOINT, JOINT_NAMES, MOTOR_DOF, N_ROWS, N_VELOCITIES
from .robot_model import FOOT_RADIUS, LEGS, load_model


class MujocoDynamics:
    """tau_dyn and H = J^T of the robot's model at a measured state, from MuJoCo.

    The interface and the coordinates are those of `dynamics.PinocchioDynamics`. `model` is an
    MjModel (the shipped hexapod by default); `data` is its MjData at the state last set.
    """

    motor_rows = MOTOR_DOF
    joint_dof = MOTOR_DOF
    cane_dof = CANE_DOF

    def __init__(self, model: Optional[Any] = None) -> None:
        import mujoco

        self._mj = mujoco
        self.model = load_model() if model is None else model
        m = self.model
        if m.nv != N_VELOCITIES:
            raise ValueError(f"model must have {N_VELOCITIES} DOF, got {m.nv}")
        self.data = mujoco.MjData(m)
        self.base_body = m.body("base").id
        self.foot_sites = [m.site(f"{leg}_foot").id for leg in LEGS]
        self.foot_bodies = [int(m.site_bodyid[s]) for s in self.foot_sites]
        self.foot_radius = FOOT_RADIUS
        joints = [m.joint(name) for name in (*JOINT_NAMES, CANE_JOINT)]
        # Shared coordinate k lives at MuJoCo's DOF self._dof[k].
        self._dof = np.concatenate([np.arange(6), [j.dofadr[0] for j in joints]]).astype(int)
        self._qpos = np.array([j.qposadr[0] for j in joints])
        self._rows = self._dof[:N_ROWS]
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._mq = np.zeros(m.nv)
        self._qacc = np.zeros(m.nv)

    @property
    def base_rotation(self) -> np.ndarray:
        """(3, 3) base-to-world rotation at the state last set."""
        return self.data.xmat[self.base_body].reshape(3, 3)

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
        d = self.data
        d.qpos[:3] = (0.0, 0.0, 0.14)  # the dynamics do not depend on the base position
        d.qpos[3:7] = quat / np.linalg.norm(quat)
        d.qpos[self._qpos[:-1]] = q
        d.qpos[self._qpos[-1]] = cane
        d.qvel[:3] = base_vel
        d.qvel[3:6] = gyro  # a free joint's angular velocity is in the body frame
        d.qvel[self._dof[6:-1]] = qd
        d.qvel[self._dof[-1]] = cane_rate
        self._mj.mj_fwdPosition(self.model, d)
        self._mj.mj_fwdVelocity(self.model, d)

    def tau_dyn(self, qacc: np.ndarray) -> np.ndarray:
        """(24,) rows of M(q) qacc + C(q, qd) + G(q) at the state last set, for the (25,)
        `qacc` in the shared coordinates."""
        self._qacc[self._dof] = qacc
        self._mj.mj_mulM(self.model, self.data, self._mq, self._qacc)
        return (self._mq + self.data.qfrc_bias)[self._rows]

    def regressor(self) -> np.ndarray:
        """(24, 24) H = J^T at the state last set."""
        mj, m, d = self._mj, self.model, self.data
        h = np.empty((m.nv, N_ROWS))
        rot = self.base_rotation
        mj.mj_jac(m, d, self._jacp, self._jacr, d.xpos[self.base_body], self.base_body)
        h[:, 0:3] = self._jacp.T @ rot
        h[:, 3:6] = self._jacr.T @ rot
        for i, (site, body) in enumerate(zip(self.foot_sites, self.foot_bodies)):
            point = d.site_xpos[site] - np.array([0.0, 0.0, self.foot_radius])
            mj.mj_jac(m, d, self._jacp, None, point, body)
            h[:, 6 + 3 * i : 9 + 3 * i] = self._jacp.T
        return h[self._rows]
