"""The simulated robot base: eq. 12 driven through the locomotion controller's first-order
velocity lag, with its acceleration limits."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Tuple

import numpy as np
from numpy.typing import NDArray

from .._validation import finite_tuple, non_negative, positive, real_array

__all__ = ["SimRobot", "SimRobotConfig"]


@dataclass(frozen=True)
class SimRobotConfig:
    """lag: time constant of the body velocity's response to the command (s); accel: the
    locomotion controller's limits on (vx, vy, wz) changes (m/s^2, rad/s^2); radius: the
    footprint's radius for contact checks (m)."""

    lag: float = 0.1
    accel: Tuple[float, float, float] = (1.5, 1.5, 3.0)
    radius: float = 0.3

    def __post_init__(self) -> None:
        non_negative(self.lag, "lag")
        accel = real_array(self.accel, "accel", shape=(3,), allow_nonfinite=False)
        if np.any(accel <= 0):
            raise ValueError(f"accel must be > 0, got {tuple(accel)}")
        object.__setattr__(self, "accel", tuple(float(a) for a in accel))
        positive(self.radius, "radius")


class SimRobot:
    """World pose (x, y, theta) and body velocity (vx, vy, wz), integrated exactly per step for
    a velocity held over it (eq. 12 with the heading's arc)."""

    def __init__(self, pose: Any = (0.0, 0.0, 0.0), config: SimRobotConfig | None = None) -> None:
        self.config = config if config is not None else SimRobotConfig()
        self.pose = np.array(finite_tuple(pose, "pose", ("x", "y", "theta")))
        self.velocity = np.zeros(3)

    def step(self, command: Any, dt: float) -> NDArray[np.float64]:
        """Advance by dt under the body-frame command; returns the new pose."""
        u = real_array(command, "command", shape=(3,), allow_nonfinite=False)
        dt = positive(dt, "dt")
        cfg = self.config
        blend = 1.0 if cfg.lag == 0.0 else 1.0 - math.exp(-dt / cfg.lag)
        step = np.asarray(cfg.accel) * dt
        change = np.clip(blend * (u - self.velocity), -step, step)
        self.velocity = self.velocity + change
        vx, vy, wz = self.velocity
        theta = self.pose[2]
        mid = theta + 0.5 * wz * dt  # the heading at mid-step: second order in the turn
        c, s = math.cos(mid), math.sin(mid)
        self.pose = self.pose + dt * np.array([c * vx - s * vy, s * vx + c * vy, wz])
        return self.pose.copy()
