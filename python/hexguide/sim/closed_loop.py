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
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..controller import GuideController, GuideStatus
from .lidar import Lidar
from .robot import SimRobot
from .user import CaneUser
from .world import World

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
    """One tick of a closed-loop run."""

    t: float
    pose: NDArray[np.float64]
    user: NDArray[np.float64]
    cane_angle: float
    command: NDArray[np.float64]
    status: GuideStatus
    robot_clearance: float
    user_clearance: float


@dataclass
class _Scan:
    stamp: float
    deliver_at: float
    points: NDArray[np.float32]


@dataclass
class ClosedLoop:
    """Runs `controller` against `world` at `tick` s per command and `scan_period` s per scan.

    `robot_radius` and the user's radius (from `user`) define contact: a clearance below zero
    is a collision. `injected` counts the faults by kind.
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

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        if self.lidar is None:
            self.lidar = Lidar(seed=self.seed)
        self.robot = SimRobot(self.start)
        self.user = CaneUser(self.start)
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
        visible = World(
            statics=tuple(self.world.shapes_at(self.t)) + self.user.shapes(pose),
        )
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
        command, status = self.controller.step(
            self.t,
            pose,
            cloud=None if cloud is None else cloud.points,
            cloud_stamp=None if cloud is None else cloud.stamp,
            cane_angle=phi if self.measure_cane else None,
        )
        record = TickRecord(
            t=self.t,
            pose=np.array(pose),
            user=self.user.position.copy(),
            cane_angle=phi,
            command=command,
            status=status,
            robot_clearance=self.clearance(np.array(pose[:2])) - self.robot_radius,
            user_clearance=self.clearance(self.user.position) - self.user.config.radius,
        )
        self.records.append(record)
        self.robot.step(command, self.tick)
        self.user.follow(tuple(self.robot.pose))
        self.t += self.tick
        return record

    def clearance(self, point: NDArray[np.float64]) -> float:
        """The distance from `point` to the nearest shape of the world now (inf if none)."""
        shapes = self.world.shapes_at(self.t)
        if not shapes:
            return math.inf
        return min(shape.distance(float(point[0]), float(point[1])) for shape in shapes)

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
