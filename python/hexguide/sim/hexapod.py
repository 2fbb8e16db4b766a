"""The simulated HexGuide-like hexapod in MuJoCo: model loading, a standing controller (joint PD
on inverse-kinematics targets plus gravity compensation) and a tripod gait that follows body
velocity commands (vx, vy, wz) — the locomotion controller of the robot, for simulation.

The model and the leg geometry are the robot side's (`hexguide.force.robot_model`): a free base
(6 DOF), six coxa-femur-tibia legs (18 motor joints) and the guide cane on a spring-loaded yaw
hinge at the rear (1 passive DOF): nv = 25.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Tuple

import numpy as np

from .._validation import in_interval, positive, real_array
from ..force.robot_model import (
    COXA,
    FEMUR,
    FOOT_RADIUS,
    HIP_YAW,
    HIPS,
    LEGS,
    TIBIA,
    TRIPODS,
    load_model,
)


def leg_ik(foot_leg: np.ndarray) -> np.ndarray:
    """Joint angles (coxa, femur, tibia) putting the foot centre at `foot_leg`, given in the
    leg's hip frame (x outward, z up). Knee-up solution; targets beyond reach are pulled in."""
    x, y, z = foot_leg
    coxa = math.atan2(y, x)
    reach = math.hypot(x, y) - COXA
    down = -z
    d2 = reach * reach + down * down
    d2 = min(max(d2, (TIBIA - FEMUR + 1e-3) ** 2), (FEMUR + TIBIA - 1e-3) ** 2)
    cos_t = (d2 - FEMUR**2 - TIBIA**2) / (2.0 * FEMUR * TIBIA)
    tibia = math.acos(max(-1.0, min(1.0, cos_t)))
    femur = math.atan2(down, reach) - math.atan2(
        TIBIA * math.sin(tibia), FEMUR + TIBIA * math.cos(tibia)
    )
    return np.array([coxa, femur, tibia])


@dataclass(frozen=True)
class GaitConfig:
    """Tripod gait and joint controller parameters.

    Attributes
    ----------
    period : float
        Gait cycle, s (each tripod swings for half of it).
    step_height : float
        Swing foot lift, m.
    body_height : float
        Base origin above the ground while standing, m.
    foot_reach : float
        Horizontal distance from hip to the nominal foot, m.
    kp, kd : float
        Joint PD gains, N m/rad and N m s/rad.
    max_velocity : tuple of 3 floats
        Command limits on |vx|, |vy| (m/s) and |wz| (rad/s).
    """

    period: float = 0.5
    step_height: float = 0.035
    body_height: float = 0.14
    foot_reach: float = 0.21
    kp: float = 60.0
    kd: float = 1.2
    max_velocity: Tuple[float, float, float] = (0.45, 0.3, 0.8)

    def __post_init__(self) -> None:
        positive(self.period, "period")
        in_interval(self.step_height, "step_height", 0.0, 0.1, False, False)
        in_interval(self.body_height, "body_height", 0.05, 0.24, False, False)
        in_interval(self.foot_reach, "foot_reach", 0.1, 0.29, False, False)
        positive(self.kp, "kp")
        positive(self.kd, "kd")
        limits = real_array(self.max_velocity, "max_velocity", shape=(3,), allow_nonfinite=False)
        if np.any(limits <= 0):
            raise ValueError(f"max_velocity must be > 0, got {tuple(limits)}")
        object.__setattr__(self, "max_velocity", tuple(float(v) for v in limits))


class TripodGait:
    """Foot targets in the base frame for a tripod gait following (vx, vy, wz).

    Stance feet move with the ground (minus the commanded body twist); swing feet travel from
    lift-off to a touchdown point half a stance stroke ahead of nominal, recomputed from the
    current command every step. With a zero command the gait finishes its steps until every foot
    is back at nominal and then stands still.
    """

    def __init__(self, config: Optional[GaitConfig] = None) -> None:
        self.config = config or GaitConfig()
        c = self.config
        nominal = []
        for (hx, hy), yaw in zip(HIPS, HIP_YAW):
            reach = c.foot_reach
            nominal.append(
                [
                    hx + reach * math.cos(yaw),
                    hy + reach * math.sin(yaw),
                    -(c.body_height - FOOT_RADIUS),
                ]
            )
        self.nominal = np.array(nominal)
        self.reset()

    def reset(self) -> None:
        self.feet = self.nominal.copy()
        self.phase = 0.0
        self.active = False
        self._lift = self.nominal.copy()

    @property
    def swinging(self) -> Tuple[int, ...]:
        if not self.active:
            return ()
        return TRIPODS[0] if self.phase < 0.5 else TRIPODS[1]

    def step(self, command: np.ndarray, dt: float) -> np.ndarray:
        """Advance by dt under body velocity `command` (vx, vy, wz); returns (6, 3) foot targets."""
        c = self.config
        v = np.clip(
            np.asarray(command, dtype=float), -np.array(c.max_velocity), np.array(c.max_velocity)
        )
        moving = bool(np.any(np.abs(v) > 1e-3))
        if not self.active:
            if not moving:
                return self.feet.copy()
            self.active = True
            self.phase = 0.0
            self._lift[list(TRIPODS[0])] = self.feet[list(TRIPODS[0])]
        old_phase = self.phase
        self.phase += dt / c.period
        crossed = old_phase < 0.5 <= self.phase or self.phase >= 1.0
        self.phase %= 1.0
        swing = TRIPODS[0] if old_phase < 0.5 else TRIPODS[1]
        stance_time = 0.5 * c.period
        s = ((old_phase % 0.5) + dt / c.period) / 0.5  # swing progress after this step
        s = min(s, 1.0)
        for i in range(6):
            p = self.feet[i]
            if i in swing:
                nom = self.nominal[i]
                stroke = (v[:2] + v[2] * np.array([-nom[1], nom[0]])) * stance_time
                touchdown = nom[:2] + 0.5 * stroke
                blend = s * s * (3.0 - 2.0 * s)
                xy = self._lift[i, :2] + (touchdown - self._lift[i, :2]) * blend
                z = nom[2] + c.step_height * math.sin(math.pi * s)
                self.feet[i] = [xy[0], xy[1], z]
            else:
                vel = v[:2] + v[2] * np.array([-p[1], p[0]])
                self.feet[i, :2] = p[:2] - vel * dt
                self.feet[i, 2] = self.nominal[i, 2]
        if crossed:
            nxt = TRIPODS[1] if swing == TRIPODS[0] else TRIPODS[0]
            for i in swing:
                self.feet[i, 2] = self.nominal[i, 2]
            self._lift[list(nxt)] = self.feet[list(nxt)]
            home = np.max(np.linalg.norm(self.feet - self.nominal, axis=1)) < 0.01
            if not moving and home:
                self.active = False
                self.phase = 0.0
        return self.feet.copy()


class HexapodSim:
    """The MuJoCo hexapod with its locomotion controller and the user's wrench at the cane.

    `step(command)` advances the physics by one timestep: gait targets -> inverse kinematics ->
    joint PD plus gravity compensation (the stance feet carry the weight evenly) -> motor
    torques. `set_user_wrench` sets the wrench the user applies at the cane handle.
    """

    def __init__(self, gait: Optional[GaitConfig] = None, model_path: Optional[Any] = None) -> None:
        import mujoco

        self._mj = mujoco
        self.model = load_model(model_path)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.gait = TripodGait(gait)
        self.base_body = m.body("base").id
        self.cane_body = m.body("cane").id
        self.handle_site = m.site("handle").id
        self.foot_sites = [m.site(f"{leg}_foot").id for leg in LEGS]
        names = [f"{leg}_{j}" for leg in LEGS for j in ("coxa", "femur", "tibia")]
        self.joint_qpos = np.array([m.joint(n).qposadr[0] for n in names])
        self.joint_dof = np.array([m.joint(n).dofadr[0] for n in names])
        self.actuators = np.array([m.actuator(n).id for n in names])
        self.cane_qpos = int(m.joint("cane_yaw").qposadr[0])
        self.cane_dof = int(m.joint("cane_yaw").dofadr[0])
        self.weight = float(np.sum(m.body_mass)) * 9.81
        self.user_wrench_base = np.zeros(6)
        self.motor_torque = np.zeros(18)
        self.applied_torque = np.zeros(18)
        self._jacp = np.zeros((3, m.nv))
        self.reset()

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self) -> None:
        mj = self._mj
        mj.mj_resetData(self.model, self.data)
        self.gait.reset()
        self.data.qpos[2] = self.gait.config.body_height + 0.002
        self.data.qpos[self.joint_qpos] = self._joint_targets(self.gait.feet)
        mj.mj_forward(self.model, self.data)
        self.user_wrench_base = np.zeros(6)
        self.pre_qpos = self.data.qpos.copy()
        self.pre_qvel = self.data.qvel.copy()

    def _joint_targets(self, feet_base: np.ndarray) -> np.ndarray:
        q = np.empty(18)
        for i in range(6):
            rel = feet_base[i, :2] - HIPS[i]
            cy, sy = math.cos(HIP_YAW[i]), math.sin(HIP_YAW[i])
            leg = np.array([cy * rel[0] + sy * rel[1], -sy * rel[0] + cy * rel[1], feet_base[i, 2]])
            q[3 * i : 3 * i + 3] = leg_ik(leg)
        return q

    def set_user_wrench(self, wrench_base: Any) -> None:
        """The user's wrench, as it acts on the base: (Fx, Fy, Fz, Mx, My, Mz) in the base frame,
        about the base origin. It is applied at the cane handle as the equivalent wrench there."""
        self.user_wrench_base = real_array(
            wrench_base, "wrench_base", shape=(6,), allow_nonfinite=False
        ).copy()

    def _apply_user_wrench(self) -> None:
        d = self.data
        d.qfrc_applied[:] = 0.0
        if not np.any(self.user_wrench_base):
            return
        rot = d.xmat[self.base_body].reshape(3, 3)
        force = rot @ self.user_wrench_base[:3]
        moment_base = rot @ self.user_wrench_base[3:]
        handle = d.site_xpos[self.handle_site]
        moment = moment_base - np.cross(handle - d.xpos[self.base_body], force)
        self._mj.mj_applyFT(self.model, d, force, moment, handle, self.cane_body, d.qfrc_applied)

    def true_base_wrench(self) -> np.ndarray:
        """The user's wrench on the base (base frame, about the base origin): the ground truth."""
        return self.user_wrench_base.copy()

    def base_velocity(self) -> np.ndarray:
        """(vx, vy, wz) of the base in its own frame."""
        d = self.data
        rot = d.xmat[self.base_body].reshape(3, 3)
        v = rot.T @ d.qvel[:3]
        return np.array([v[0], v[1], d.qvel[5]])

    def step(self, command: Any = (0.0, 0.0, 0.0)) -> None:
        mj, m, d = self._mj, self.model, self.data
        feet = self.gait.step(np.asarray(command, dtype=float), self.dt)
        q_des = self._joint_targets(feet)
        q = d.qpos[self.joint_qpos]
        qd = d.qvel[self.joint_dof]
        c = self.gait.config
        tau = c.kp * (q_des - q) - c.kd * qd
        # Gravity compensation: the bias forces of the leg joints minus those the stance feet
        # take when they carry the weight evenly.
        tau += d.qfrc_bias[self.joint_dof]
        swinging = self.gait.swinging
        stance = [i for i in range(6) if i not in swinging]
        f = np.array([0.0, 0.0, self.weight / len(stance)])
        for i in stance:
            mj.mj_jacSite(m, d, self._jacp, None, self.foot_sites[i])
            dofs = self.joint_dof[3 * i : 3 * i + 3]
            tau[3 * i : 3 * i + 3] -= self._jacp[:, dofs].T @ f
        lo, hi = m.actuator_ctrlrange[self.actuators].T
        self.motor_torque = np.clip(tau, lo, hi)
        d.ctrl[self.actuators] = self.motor_torque
        self._apply_user_wrench()
        # The sensors are evaluated at the state the step starts from; keep it for them.
        self.pre_qpos = d.qpos.copy()
        self.pre_qvel = d.qvel.copy()
        self.applied_torque = self.motor_torque.copy()
        mj.mj_step(m, d)
