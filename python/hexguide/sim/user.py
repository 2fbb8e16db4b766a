"""The simulated user on the cane: a trailer behind the robot, and the shapes the LiDAR sees.

The cane is rigid and pivots at its hinge on the robot's rear; the user walks at its far end and
is pulled along it, like a trailer: each step the user moves towards the hinge's new position
until the cane's length is restored. The user therefore cuts corners. The planner's trailer
model predicts that with the continuous trailer equation instead (docs/mpc.md): two models of
the same physics, not one copied into the other. The cane angle phi, measured at the hinge, is
reported as the robot's encoder would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Tuple

import numpy as np
from numpy.typing import NDArray

from .._validation import finite_tuple, positive
from .world import Box, Cylinder

__all__ = ["CaneUser", "CaneUserConfig"]


@dataclass(frozen=True)
class CaneUserConfig:
    """hinge_offset: robot centre to hinge (m); cane_length: hinge to the user's centre (m);
    radius, height: the user's footprint and height (m); cane_width, cane_height: the cane as
    the LiDAR sees it (m)."""

    hinge_offset: float = 0.3
    cane_length: float = 0.6
    radius: float = 0.25
    height: float = 1.7
    cane_width: float = 0.04
    cane_height: float = 1.0

    def __post_init__(self) -> None:
        for name in ("cane_length", "radius", "height", "cane_width", "cane_height"):
            positive(getattr(self, name), name)
        if self.hinge_offset < 0:
            raise ValueError(f"hinge_offset must be >= 0, got {self.hinge_offset}")


class CaneUser:
    """The user's world position behind a robot at `robot_pose`, starting on a straight cane."""

    def __init__(self, robot_pose: Any, config: CaneUserConfig | None = None) -> None:
        self.config = config if config is not None else CaneUserConfig()
        x, y, theta = finite_tuple(robot_pose, "robot_pose", ("x", "y", "theta"))
        back = self.config.hinge_offset + self.config.cane_length
        self.position = np.array([x - back * math.cos(theta), y - back * math.sin(theta)])
        self._theta = theta

    def hinge(self, robot_pose: Any) -> NDArray[np.float64]:
        x, y, theta = robot_pose
        off = self.config.hinge_offset
        return np.array([x - off * math.cos(theta), y - off * math.sin(theta)])

    def follow(self, robot_pose: Any) -> NDArray[np.float64]:
        """Move behind the robot's new pose; returns the user's position."""
        hinge = self.hinge(robot_pose)
        away = self.position - hinge
        norm = float(np.hypot(*away))
        if norm < 1e-9:
            theta = robot_pose[2]
            away, norm = np.array([-math.cos(theta), -math.sin(theta)]), 1.0
        self.position = hinge + self.config.cane_length * away / norm
        self._theta = float(robot_pose[2])
        return self.position.copy()

    def cane_angle(self, robot_pose: Any) -> float:
        """phi: the cane's angle from straight behind, positive when the user is to the robot's
        right of the straight line (the direction (cos(theta+phi), sin(theta+phi)) points from
        the user to the hinge)."""
        to_hinge = self.hinge(robot_pose) - self.position
        return math.remainder(math.atan2(to_hinge[1], to_hinge[0]) - robot_pose[2], 2 * math.pi)

    def shapes(self, robot_pose: Any) -> Tuple[Cylinder, Box]:
        """The user and the cane as world shapes for the LiDAR."""
        cfg = self.config
        hinge = self.hinge(robot_pose)
        mid = 0.5 * (hinge + self.position)
        direction = hinge - self.position
        yaw = math.atan2(direction[1], direction[0])
        user = Cylinder((float(self.position[0]), float(self.position[1])), cfg.radius, cfg.height)
        cane = Box(
            (float(mid[0]), float(mid[1])),
            (cfg.cane_length, cfg.cane_width),
            yaw,
            cfg.cane_height,
        )
        return user, cane


@dataclass(frozen=True)
class Push:
    """A scripted wrench on the robot through the cane, in the robot's base frame: (Fx, Fy) N
    and the twist Mz N m, held from t0 to t1 s with 0.3 s ramps at both ends."""

    t0: float
    t1: float
    force: Tuple[float, float] = (0.0, 0.0)
    twist: float = 0.0
    ramp: float = 0.3

    def scale(self, t: float) -> float:
        if t <= self.t0 or t >= self.t1:
            return 0.0
        rise = min(1.0, (t - self.t0) / self.ramp) if self.ramp > 0 else 1.0
        fall = min(1.0, (self.t1 - t) / self.ramp) if self.ramp > 0 else 1.0
        return min(rise, fall)


@dataclass(frozen=True)
class Intent:
    """The user wants to walk along the world direction `heading` (rad) at `speed` (m/s) from
    t0 to t1, and pushes the cane in proportion to the mismatch between that and how the user
    actually moves (`gain` N per m/s), saturating at `max_force` N; the twist follows the
    heading error (`twist_gain` N m per rad, at most `max_twist`)."""

    heading: float
    speed: float
    t0: float = 0.0
    t1: float = math.inf
    gain: float = 60.0
    max_force: float = 30.0
    twist_gain: float = 4.0
    max_twist: float = 3.0


def user_wrench(
    t: float,
    robot_pose: Any,
    user_velocity: NDArray[np.float64],
    pushes: Tuple[Push, ...] = (),
    intents: Tuple[Intent, ...] = (),
) -> NDArray[np.float64]:
    """The true wrench (6,) the user puts on the robot's base at time t (base frame)."""
    theta = float(robot_pose[2])
    c, s = math.cos(theta), math.sin(theta)
    fx = fy = mz = 0.0
    for push in pushes:
        k = push.scale(t)
        fx += k * push.force[0]
        fy += k * push.force[1]
        mz += k * push.twist
    for intent in intents:
        if not intent.t0 <= t < intent.t1:
            continue
        want = intent.speed * np.array([math.cos(intent.heading), math.sin(intent.heading)])
        world = intent.gain * (want - np.asarray(user_velocity, dtype=float))
        norm = float(np.hypot(*world))
        if norm > intent.max_force:
            world *= intent.max_force / norm
        fx += c * world[0] + s * world[1]
        fy += -s * world[0] + c * world[1]
        error = math.remainder(intent.heading - theta, 2.0 * math.pi)
        mz += float(np.clip(intent.twist_gain * error, -intent.max_twist, intent.max_twist))
    return np.array([fx, fy, 0.0, 0.0, 0.0, mz])
