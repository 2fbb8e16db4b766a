"""The guide loop in closed loop with the simulated world: the LiDAR sees the world, the user and
the cane; the controller's command drives the simulated robot; the user follows on the cane.

The clouds reach the controller as a real driver delivers them, with faults drawn from a seeded
`CloudFaults`: some never arrive, some arrive late, some carry extra no-returns and some are
nothing but no-returns. Every fault injected is recorded, so a test can compare what the
controller reports with what was done to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..controller import GuideController, GuideStatus
from .lidar import Lidar
from .pedestrians import Crowd
from .robot import SimRobot, SimRobotConfig
from .user import CaneUser, CaneUserConfig
from .world import Shape, World

__all__ = ["ClosedLoop", "CloudFaults", "TickRecord"]


@dataclass(frozen=True)
class CloudFaults:
    """Probabilities per scan: `drop` (never delivered), `delay` (delivered 1..`max_delay_ticks`
    ticks after its stamp), `nan` (a fraction `nan_fraction` of its rows replaced by NaN),
    `blank` (every row NaN); `very_late` lists scan indices delivered `very_late_by` s late."""

    drop: float = 0.0
    delay: float = 0.0
    max_delay_ticks: int = 3
    nan: float = 0.0
    nan_fraction: float = 0.3
    blank: float = 0.0
    very_late: Tuple[int, ...] = ()
    very_late_by: float = 0.7


@dataclass
class TickRecord:
    """One tick of a closed-loop run. Clearances are surface to surface (m): `robot_clearance`
    and `user_clearance` to anything, the `_static` and `_moving` ones to the static shapes and
    to the agents; `user_robot_gap` between the robot and its own user."""

    t: float
    pose: NDArray[np.float64]
    user: NDArray[np.float64]
    cane_angle: float
    command: NDArray[np.float64]
    status: GuideStatus
    robot_clearance: float
    user_clearance: float
    robot_clearance_static: float = math.inf
    user_clearance_static: float = math.inf
    robot_clearance_moving: float = math.inf
    user_clearance_moving: float = math.inf
    wrench: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    agents: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    user_robot_gap: float = math.inf
    predicted: Optional[NDArray[np.float64]] = None
    plan: Optional[NDArray[np.float64]] = None


@dataclass
class _Scan:
    stamp: float
    deliver_at: float
    points: NDArray[np.float32]


@dataclass
class ClosedLoop:
    """Runs `controller` against `world` at `tick` s per command and `scan_period` s per scan.

    `robot_radius` and the user's radius (from `user`) define contact: a clearance below zero
    is a collision. `injected` counts the faults by kind. `crowd` holds agents that move (and
    may react); `wrench` gives the user's true wrench (6,) on the robot at (t, pose, user
    velocity), which `force_sensing` (a `StandingMeasurements`) turns into joint samples at
    `force_period` s for the controller's estimator.
    """

    world: World
    controller: GuideController
    start: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    tick: float = 0.02
    scan_period: float = 0.1
    faults: CloudFaults = field(default_factory=CloudFaults)
    seed: int = 0
    robot_radius: float = 0.3
    lidar: Optional[Lidar] = None
    measure_cane: bool = True
    crowd: Optional[Crowd] = None
    wrench: Optional[Callable[[float, Any, NDArray[np.float64]], NDArray[np.float64]]] = None
    force_sensing: Any = None
    force_period: float = 0.01
    robot_config: Optional[SimRobotConfig] = None
    user_config: Optional[CaneUserConfig] = None
    keep_plans: bool = False

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        if self.lidar is None:
            self.lidar = Lidar(seed=self.seed)
        self.robot = SimRobot(self.start, self.robot_config)
        self.robot_radius = self.robot.config.radius if self.robot_config else self.robot_radius
        self.user = CaneUser(self.start, self.user_config)
        self._user_velocity = np.zeros(2)
        self._next_force = 0.0
        self.t = 0.0
        self.records: List[TickRecord] = []
        self.injected: Dict[str, int] = {"drop": 0, "delay": 0, "nan": 0, "blank": 0, "late": 0}
        self._pending: List[_Scan] = []
        self._scans = 0
        self._next_scan = 0.0

    def _scan(self) -> None:
        """Take the scan due now and schedule its delivery."""
        assert self.lidar is not None
        pose = tuple(self.robot.pose)
        visible = World(statics=tuple(self.shapes()) + self.user.shapes(pose))
        points = self.lidar.scan(visible, pose)
        index = self._scans
        self._scans += 1
        f, rng = self.faults, self.rng
        if index in f.very_late:
            self.injected["late"] += 1
            self._pending.append(_Scan(self.t, self.t + f.very_late_by, points))
            return
        if rng.random() < f.drop:
            self.injected["drop"] += 1
            return
        if rng.random() < f.blank:
            self.injected["blank"] += 1
            points = np.full_like(points, np.nan)
        elif rng.random() < f.nan:
            self.injected["nan"] += 1
            rows = rng.random(points.shape[0]) < f.nan_fraction
            points = points.copy()
            points[rows] = np.nan
        deliver = self.t
        if rng.random() < f.delay:
            self.injected["delay"] += 1
            deliver += self.tick * int(rng.integers(1, f.max_delay_ticks + 1))
        self._pending.append(_Scan(self.t, deliver, points))

    def step(self) -> TickRecord:
        """One command tick: scan if due, deliver what has arrived, step the controller, move."""
        if self.t >= self._next_scan - 1e-9:
            self._scan()
            self._next_scan += self.scan_period
        arrived = [s for s in self._pending if s.deliver_at <= self.t + 1e-9]
        self._pending = [s for s in self._pending if s.deliver_at > self.t + 1e-9]
        pose = tuple(self.robot.pose)
        phi = self.user.cane_angle(pose)
        command = np.zeros(3)
        status: Optional[GuideStatus] = None
        # One cloud per tick, oldest first, as a driver queue hands them over; the rest wait.
        arrived.sort(key=lambda s: s.deliver_at)
        if len(arrived) > 1:
            self._pending.extend(arrived[1:])
        cloud = arrived[0] if arrived else None
        wrench = np.zeros(6)
        joints = None
        if self.wrench is not None:
            wrench = self.wrench(self.t, pose, self._user_velocity)
            if self.force_sensing is not None:
                joints = []
                while self._next_force <= self.t + 1e-9:
                    joints.append(self.force_sensing.measurement(wrench))
                    self._next_force += self.force_period
        command, status = self.controller.step(
            self.t,
            pose,
            cloud=None if cloud is None else cloud.points,
            cloud_stamp=None if cloud is None else cloud.stamp,
            joints=joints,
            cane_angle=phi if self.measure_cane else None,
        )
        statics = list(self.world.statics)
        moving = self.moving_shapes()
        robot_xy, user_xy = np.array(pose[:2]), self.user.position
        record = TickRecord(
            t=self.t,
            pose=np.array(pose),
            user=user_xy.copy(),
            cane_angle=phi,
            command=command,
            status=status,
            robot_clearance=_clearance(statics, robot_xy) - self.robot_radius,
            user_clearance=_clearance(statics, user_xy) - self.user.config.radius,
            robot_clearance_moving=_clearance(moving, robot_xy) - self.robot_radius,
            user_clearance_moving=_clearance(moving, user_xy) - self.user.config.radius,
            wrench=wrench,
            agents=np.array([[s.center[0], s.center[1], s.radius] for s in moving]).reshape(-1, 3),
            velocity=self.robot.velocity.copy(),
        )
        if self.keep_plans and status.mpc_ran:
            record.predicted = self.controller.obstacles_at(self.t)
            plan = self.controller.plan
            record.plan = None if plan is None else plan.states.copy()
        # the robot and its own user must not touch either (a jackknifed cane brings them close)
        record.user_robot_gap = (
            float(np.hypot(*(robot_xy - user_xy))) - self.robot_radius - self.user.config.radius
        )
        record.robot_clearance_static = record.robot_clearance
        record.user_clearance_static = record.user_clearance
        record.robot_clearance = min(record.robot_clearance, record.robot_clearance_moving)
        record.user_clearance = min(record.user_clearance, record.user_clearance_moving)
        self.records.append(record)
        self.robot.step(command, self.tick)
        before = self.user.position.copy()
        self.user.follow(tuple(self.robot.pose))
        self._user_velocity = (self.user.position - before) / self.tick
        if self.crowd is not None:
            theta = self.robot.pose[2]
            v = self.robot.velocity
            robot_v = np.array(
                [
                    math.cos(theta) * v[0] - math.sin(theta) * v[1],
                    math.sin(theta) * v[0] + math.cos(theta) * v[1],
                ]
            )
            self.crowd.step(
                self.t,
                self.tick,
                [
                    (self.robot.pose[:2].copy(), self.robot_radius, robot_v),
                    (self.user.position.copy(), self.user.config.radius, self._user_velocity),
                ],
            )
        self.t += self.tick
        return record

    def moving_shapes(self) -> List[Shape]:
        """The pedestrians and vehicles now: the world's scripted ones and the crowd's."""
        shapes: List[Shape] = [p.at(self.t) for p in self.world.pedestrians]
        if self.crowd is not None:
            shapes.extend(self.crowd.shapes())
        return shapes

    def shapes(self) -> List[Shape]:
        """Every shape of the world now."""
        return list(self.world.statics) + self.moving_shapes()

    def clearance(self, point: NDArray[np.float64]) -> float:
        """The distance from `point` to the nearest shape of the world now (inf if none)."""
        return _clearance(self.shapes(), point)

    def run(self, seconds: float) -> List[TickRecord]:
        for _ in range(round(seconds / self.tick)):
            self.step()
        return self.records

    def summary(self) -> Dict[str, Any]:
        """Minimum clearances and the final pose of the run so far."""
        return {
            "min_robot_clearance": min(r.robot_clearance for r in self.records),
            "min_user_clearance": min(r.user_clearance for r in self.records),
            "final_pose": self.records[-1].pose,
        }


def _clearance(shapes: List[Shape], point: NDArray[np.float64]) -> float:
    if not shapes:
        return math.inf
    return min(shape.distance(float(point[0]), float(point[1])) for shape in shapes)
