"""Moving people and vehicles of a simulated trial: scripted ones, and ones that react to the
robot, the user and each other with a social-force model.

A scripted agent follows its waypoints (or a constant velocity) at its speed from its start
time, whatever happens. A reactive agent walks towards its next waypoint with the same desired
speed but is pushed away from other agents, the robot and the user by the exponential repulsion
of Helbing and Molnar's social-force model, relaxing to its desired velocity with time constant
`tau`. The model is written here (a few lines of numpy) rather than taken from a package: the
Python implementations of it on PyPI are unmaintained and bring dependencies the simulator does
not otherwise need. See docs/simulation.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from .world import Cylinder

__all__ = ["Agent", "Crowd", "SocialForce"]


@dataclass(frozen=True)
class SocialForce:
    """Parameters of the reactive agents (SI units): relaxation time `tau`, repulsion strength
    `strength` (m/s^2) and range `reach` (m), the largest speed as a multiple of the desired one
    (`max_speed_factor`), how far ahead (s) agents anticipate the others' motion, and the
    sideways share of the repulsion from what lies ahead (`evasion`)."""

    tau: float = 0.5
    strength: float = 2.1
    reach: float = 0.3
    max_speed_factor: float = 1.3
    anticipation: float = 0.5
    evasion: float = 1.0


@dataclass
class Agent:
    """One person or vehicle, an upright cylinder on the ground.

    waypoints: (n, 2) points walked in order from `start`; an empty list with `velocity` set is
    a constant-velocity walker. `start_time`: before it the agent stands at its start. `loop`:
    walk back to the first waypoint after the last. `reactive`: social force on.
    """

    start: Tuple[float, float]
    radius: float
    height: float
    speed: float
    waypoints: Tuple[Tuple[float, float], ...] = ()
    velocity: Optional[Tuple[float, float]] = None
    start_time: float = 0.0
    reactive: bool = False
    loop: bool = False
    kind: str = "pedestrian"

    def __post_init__(self) -> None:
        self.position = np.array(self.start, dtype=float)
        self.current_velocity = np.zeros(2)
        self._target = 0

    def desired_velocity(self, t: float) -> NDArray[np.float64]:
        if t < self.start_time:
            return np.zeros(2)
        if not self.waypoints:
            return np.array(self.velocity if self.velocity is not None else (0.0, 0.0))
        while True:
            goal = np.array(self.waypoints[self._target])
            away = goal - self.position
            distance = float(np.hypot(*away))
            if distance > 0.05:
                return self.speed * away / distance
            if self._target + 1 < len(self.waypoints):
                self._target += 1
            elif self.loop:
                self._target = 0
            else:
                return np.zeros(2)
            if len(self.waypoints) == 1:
                return np.zeros(2)

    def shape(self) -> Cylinder:
        return Cylinder(
            (float(self.position[0]), float(self.position[1])), self.radius, self.height
        )


class Crowd:
    """All the agents of a trial, stepped together."""

    def __init__(self, agents: Sequence[Agent], model: Optional[SocialForce] = None) -> None:
        self.agents: List[Agent] = list(agents)
        self.model = model if model is not None else SocialForce()

    def shapes(self) -> List[Cylinder]:
        return [agent.shape() for agent in self.agents]

    def step(
        self,
        t: float,
        dt: float,
        bodies: Sequence[Tuple[NDArray[np.float64], float, NDArray[np.float64]]] = (),
    ) -> None:
        """Advance by dt at time t. `bodies`: (position, radius, velocity) of the robot and the
        user, which reactive agents avoid and scripted ones ignore."""
        if not self.agents:
            return
        m = self.model
        positions = np.array([a.position for a in self.agents])
        velocities = np.array([a.current_velocity for a in self.agents])
        radii = np.array([a.radius for a in self.agents])
        others_p = [positions]
        others_r = [radii]
        others_v = [velocities]
        for position, radius, velocity in bodies:
            others_p.append(np.asarray(position, dtype=float)[None])
            others_r.append(np.array([radius]))
            others_v.append(np.asarray(velocity, dtype=float)[None])
        all_p = np.concatenate(others_p)
        all_r = np.concatenate(others_r)
        all_v = np.concatenate(others_v)
        for i, agent in enumerate(self.agents):
            desired = agent.desired_velocity(t)
            if not agent.reactive or t < agent.start_time:
                agent.current_velocity = desired
                agent.position = agent.position + dt * desired
                continue
            force = (desired - agent.current_velocity) / m.tau
            # anticipate where the others will be, so a crossing is avoided early
            ahead = all_p + m.anticipation * all_v - (agent.position + m.anticipation * desired)
            gap = np.hypot(ahead[:, 0], ahead[:, 1])
            mask = np.ones(len(all_p), dtype=bool)
            mask[i] = False
            gap = np.where(gap < 1e-9, 1e-9, gap)
            push = m.strength * np.exp((all_r + agent.radius - gap) / m.reach)
            away = -ahead[mask] / gap[mask, None]
            force += (push[mask, None] * away).sum(axis=0)
            # people step aside rather than stop: what lies ahead also pushes sideways (to the
            # right, as a convention), which breaks the head-on deadlock of the plain model
            heading = desired / max(float(np.hypot(*desired)), 1e-9)
            in_front = np.clip(-(away @ heading), 0.0, None)
            sideways = np.stack([away[:, 1], -away[:, 0]], axis=1)
            force += m.evasion * ((push[mask] * in_front)[:, None] * sideways).sum(axis=0)
            velocity = agent.current_velocity + dt * force
            limit = m.max_speed_factor * max(agent.speed, float(np.hypot(*desired)), 1e-9)
            speed = float(np.hypot(*velocity))
            if speed > limit:
                velocity *= limit / speed
            agent.current_velocity = velocity
            agent.position = agent.position + dt * velocity

    @staticmethod
    def heading_for(
        position: Sequence[float], target: Sequence[float], speed: float
    ) -> Tuple[float, float]:
        """The constant velocity that takes `position` straight at `target` at `speed`."""
        dx, dy = target[0] - position[0], target[1] - position[1]
        norm = math.hypot(dx, dy)
        return (speed * dx / norm, speed * dy / norm) if norm > 0 else (0.0, 0.0)
