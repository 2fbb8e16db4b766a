"""`GuideController`: one control tick from the robot's sensor data to a safe body-frame command.

Each input arrives at its own rate and is optional except the tick's time and pose:

- a point cloud (about 10 Hz) with its own stamp: the user's and the cane's returns are removed,
  perception runs with the pose interpolated at the cloud's stamp, and the tracker takes the
  ellipses at that stamp;
- joint measurements at the force loop's rate (one or several per tick): the wrench estimator
  and the compliance velocity;
- the cane angle, when it is measured.

The FC-MPC runs once per planner step (`mpc.dt`) and its plan is held in between: the command is
the plan's input for the time elapsed since it was made. Obstacle predictions are advanced from
the cloud's stamp to the command's time; the route is followed from the pose at command time.
Every command is clipped to the robot's velocity limits and rate-limited by its acceleration
limits over the time since the previous tick, so every stop the watchdogs order is smooth. Bad
sensor data never raises: it is dropped, counted and named in the status. See docs/controller.md.
"""

from __future__ import annotations

import math
import time
from collections import Counter, deque
from dataclasses import dataclass
from itertools import islice
from typing import Any, Deque, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from ..force import ForceCompliance, Measurement
from ..perception import BodyFilter, Perception
from ..planning import FCMPC, MPCSolution, Route
from ..planning.detour import Detour
from ..planning.mpc.kinematics import rollout
from ..recording.session import active_recorder
from ..tracking import ObstacleTracker
from .config import GuideConfig
from .status import Drop, GuideStatus, Watchdog

__all__ = ["GuideController"]

#: Poses kept for interpolating the pose at a cloud's stamp (s).
_POSE_HISTORY = 2.0
#: A cloud stamp may lead the tick's time by this much (clock skew between computers).
_FUTURE_TOLERANCE = 0.02
#: Tick period assumed before two ticks have been seen, and when a tick's time is rejected.
_NOMINAL_TICK = 0.02
# No static structure seen yet (read only: it is never written, only replaced).
_NO_STRUCTURE = np.zeros((0, 5))
_NO_STRUCTURE.flags.writeable = False


def _finite_float(value: Any) -> Optional[float]:
    if isinstance(value, bool):
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _finite_vector(value: Any, size: int) -> Optional[NDArray[np.float64]]:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if array.shape != (size,) or not np.isfinite(array).all():
        return None
    return array.copy()


def _wrap_half_turn(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle differences of ellipse orientations, which repeat every pi, into [-pi/2, pi/2)."""
    return (angle + 0.5 * np.pi) % np.pi - 0.5 * np.pi


@dataclass(frozen=True)
class _PlanReport:
    """What the status reports of the plan in use, worked out once per solve rather than on
    every tick that holds the plan."""

    mpc_status: str = ""
    solver_status: str = ""
    iterations: int = 0
    reason: str = ""
    max_slack: float = 0.0
    h_robot_min: float = math.inf
    h_user_min: float = math.inf
    n_obstacles: int = 0
    n_dropped: int = 0

    @classmethod
    def of(cls, plan: MPCSolution) -> _PlanReport:
        return cls(
            mpc_status=plan.status,
            solver_status=plan.solver_status,
            iterations=int(plan.iterations),
            reason=plan.fallback_reason,
            max_slack=float(plan.slack.max()) if plan.slack.size else 0.0,
            h_robot_min=float(plan.h_robot[:, 0].min()) if plan.h_robot.size else math.inf,
            h_user_min=float(plan.h_user[:, 0].min()) if plan.h_user.size else math.inf,
            n_obstacles=int(plan.h_robot.shape[0]),
            n_dropped=int(plan.dropped_obstacles),
        )


_NO_PLAN = _PlanReport()


class _Clock:
    """Wall time of the stages of one tick."""

    def __init__(self) -> None:
        self.timings: dict = {}
        self.ran: List[str] = []
        self._start = time.perf_counter()

    def stage(self, name: str, since: float) -> float:
        now = time.perf_counter()
        self.timings[name] = self.timings.get(name, 0.0) + now - since
        if name not in self.ran:
            self.ran.append(name)
        return now

    def total(self) -> None:
        self.timings["total"] = time.perf_counter() - self._start


class GuideController:
    """The guide loop. Owns perception, tracking, the force path and the planner.

    Parameters
    ----------
    config : GuideConfig (defaults if None).
    route : the global route to follow (a `Route`), or None: the robot then goes where the
        user's forces ask (the reference is the compliance velocity rolled out).
    recorder : handed every tick's inputs, command and status (`recording.GuideRecorder`);
        None: the active `recording.recording_session`'s, if any.

    Not thread-safe: one controller per loop. `step` is the only call a main loop needs.
    """

    def __init__(
        self,
        config: Optional[GuideConfig] = None,
        route: Optional[Route] = None,
        recorder: Optional[Any] = None,
    ) -> None:
        if config is None:
            config = GuideConfig()
        if not isinstance(config, GuideConfig):
            raise TypeError(f"config must be a GuideConfig, got {type(config).__name__}")
        self.config = config
        self.body_filter = BodyFilter(config.user)
        self.perception = Perception(config.perception)
        self.tracker = ObstacleTracker(config.tracking)
        self.planner = FCMPC(config.mpc)
        self.detour = Detour(config.detour)
        self.compliance = ForceCompliance(config.force)
        self._estimator: Any = None  # made on the first joint sample (it loads the robot model)
        limits = config.robot
        self._v_limit = np.array([limits.v_max, limits.v_max, limits.w_max])
        self._a_limit = np.array([limits.a_max, limits.a_max, limits.alpha_max])
        self.set_route(route)
        if recorder is not None and not callable(getattr(recorder, "record", None)):
            raise TypeError(f"recorder must have a record method, got {type(recorder).__name__}")
        self.recorder = recorder if recorder is not None else active_recorder()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every input, track, plan and counter; the robot is taken to be at rest."""
        self.perception.reset()
        self.tracker.reset()
        self.planner.reset()
        self.detour.reset()
        self.compliance.reset()
        if self._estimator is not None:
            self._estimator.reset()
        self._t: Optional[float] = None
        self._tick = _NOMINAL_TICK
        self._command = np.zeros(3)
        self._poses: Deque[Tuple[float, NDArray[np.float64]]] = deque()
        self._pose: Optional[NDArray[np.float64]] = None
        self._pose_stamp = -math.inf
        self._jump_until = -math.inf
        self._cane: Optional[float] = None
        self._cloud_stamp = -math.inf
        self._structure = _NO_STRUCTURE
        self._n_tracks = 0
        self._force_stamp = -math.inf
        self._force_seen = False
        self._force_ok = False
        self._last_joints: Optional[Measurement] = None
        self._wrench = np.zeros(6)
        self._v_tgt = np.zeros(3)
        self._plan: Optional[MPCSolution] = None
        self._plan_t = -math.inf
        self._plan_error = ""
        self._report = _NO_PLAN
        self._s_hint: Optional[float] = None
        self._counts: Counter = Counter()

    def set_route(self, route: Optional[Route]) -> None:
        """Follow `route` from now on (None: follow the user's forces)."""
        if route is not None and not isinstance(route, Route):
            raise TypeError(f"route must be a Route or None, got {type(route).__name__}")
        self.route = route
        self._s_hint = None

    def zero_force(self) -> None:
        """Tare the wrench estimator: take its current estimate as the no-user offset (the
        motor-torque biases seen through the standing pose). Call while nobody holds the cane,
        after a second or so of joint samples."""
        if self._estimator is not None:
            self._estimator.zero()
        self.compliance.reset()
        self._v_tgt = np.zeros(3)
        self._wrench = np.zeros(6)

    @property
    def plan(self) -> Optional[MPCSolution]:
        """The planner's solution in use (None before the first solve or after a reset)."""
        return self._plan

    @property
    def command(self) -> NDArray[np.float64]:
        """(3,) the last command returned."""
        return self._command.copy()

    # ------------------------------------------------------------------ the tick
    def step(
        self,
        t: float,
        pose: Sequence[float],
        *,
        pose_stamp: Optional[float] = None,
        cloud: Any = None,
        cloud_stamp: Optional[float] = None,
        joints: Any = None,
        cane_angle: Optional[float] = None,
    ) -> Tuple[NDArray[np.float64], GuideStatus]:
        """One control tick.

        Parameters
        ----------
        t : the tick's time (s), increasing from tick to tick.
        pose : (3,) the robot's world pose (x, y, theta) from the localiser.
        pose_stamp : the time the pose was measured (default `t`).
        cloud : (n, 3) float32/float64 LiDAR returns in the body frame at `cloud_stamp` (NaN
            rows are no-returns), or None when no new scan arrived this tick.
        cloud_stamp : the scan's time (default `t`).
        joints : a `force.Measurement`, a sequence of them (all samples since the last tick, in
            order), or None.
        cane_angle : the measured cane angle phi (rad), or None when not measured this tick
            (the last measured value is kept).

        Returns
        -------
        command : (3,) body-frame (vx, vy, wz), finite and within the robot's limits.
        status : GuideStatus.
        """
        clock = _Clock()
        drops: List[Drop] = []
        watchdogs: List[str] = []
        now = self._accept_time(t, drops, watchdogs)
        pose_ok = self._accept_pose(now, pose, pose_stamp, drops, watchdogs)
        self._accept_cane(cane_angle, drops)
        if joints is not None:
            since = time.perf_counter()
            self._accept_joints(joints, drops)
            clock.stage("force", since)
        self._update_force(now, watchdogs)
        removed = non_finite = 0
        if cloud is not None:
            removed, non_finite = self._accept_cloud(now, cloud, cloud_stamp, drops, clock)

        mpc_ran = (
            pose_ok and self._pose is not None and now >= self._plan_t + self.config.mpc.dt - 1e-9
        )
        if mpc_ran:
            self._plan_now(now, clock)

        cloud_age = now - self._cloud_stamp
        scale = self._speed_scale(cloud_age, watchdogs)
        target = self._planned_command(now) if pose_ok else np.zeros(3)
        if self._plan is not None and self._plan.fallback:
            watchdogs.append(Watchdog.SOLVER_FALLBACK)
        if self._plan_error:
            watchdogs.append(Watchdog.SOLVER_ERROR)
            target = np.zeros(3)
        command = self._limit(target, scale)
        clock.total()
        for drop in drops:
            self._counts[drop.key] += 1
        status = self._status(
            now, command, clock, drops, watchdogs, scale, cloud_age, mpc_ran, removed, non_finite
        )
        if self.recorder is not None:
            self.recorder.record(
                self,
                command,
                status,
                t=t,
                pose=pose,
                pose_stamp=pose_stamp,
                cloud=cloud,
                cloud_stamp=cloud_stamp,
                joints=joints,
                cane_angle=cane_angle,
            )
        return command.copy(), status

    # ------------------------------------------------------------------ inputs
    def _accept_time(self, t: Any, drops: List[Drop], watchdogs: List[str]) -> float:
        value = _finite_float(t)
        if value is None:
            drops.append(Drop("t", "invalid", f"t must be a finite number, got {t!r}"))
        elif self._t is not None and value <= self._t:
            drops.append(Drop("t", "not_increasing", f"t = {value} after {self._t}"))
            value = None
        if value is None:
            watchdogs.append(Watchdog.CLOCK)
            return (self._t if self._t is not None else 0.0) + self._tick
        if self._t is not None:
            self._tick = min(value - self._t, self.config.watchdog.max_tick)
        self._t = value
        return value

    def _accept_pose(
        self,
        now: float,
        pose: Any,
        pose_stamp: Any,
        drops: List[Drop],
        watchdogs: List[str],
    ) -> bool:
        wd = self.config.watchdog
        value = _finite_vector(pose, 3)
        stamp = now if pose_stamp is None else _finite_float(pose_stamp)
        if value is None:
            drops.append(Drop("pose", "invalid", "pose must be 3 finite numbers (x, y, theta)"))
            watchdogs.append(Watchdog.POSE_INVALID)
            return False
        if stamp is None or stamp > now + _FUTURE_TOLERANCE:
            drops.append(Drop("pose", "bad_stamp", f"pose_stamp {pose_stamp!r} at t = {now}"))
            watchdogs.append(Watchdog.POSE_INVALID)
            return False
        if now - stamp > wd.pose_timeout:
            watchdogs.append(Watchdog.POSE_STALE)
            return False
        if self._pose is not None and stamp > self._pose_stamp:
            elapsed = stamp - self._pose_stamp
            limits = self.config.robot
            moved = float(np.hypot(*(value[:2] - self._pose[:2])))
            turned = abs(math.remainder(float(value[2] - self._pose[2]), 2.0 * math.pi))
            if (
                moved > limits.v_max * math.sqrt(2.0) * elapsed + wd.pose_jump_distance
                or turned > limits.w_max * elapsed + wd.pose_jump_angle
            ):
                drops.append(Drop("pose", "jump", f"moved {moved:.3g} m, turned {turned:.3g} rad"))
                self._on_pose_jump(now)
        if stamp >= self._pose_stamp:
            self._pose, self._pose_stamp = value, stamp
            self._poses.append((stamp, value))
            while self._poses and self._poses[0][0] < stamp - _POSE_HISTORY:
                self._poses.popleft()
        if now < self._jump_until:
            watchdogs.append(Watchdog.POSE_JUMP)
            return False
        return True

    def _on_pose_jump(self, now: float) -> None:
        """The map frame moved under the robot: what was built in it is no longer valid."""
        self._jump_until = now + self.config.watchdog.pose_settle
        self._poses.clear()
        self.perception.reset()
        self.tracker.reset()
        self.planner.reset()
        self._plan = None
        self._plan_t = -math.inf
        self._report = _NO_PLAN
        self._cloud_stamp = -math.inf
        self._structure = _NO_STRUCTURE
        self._n_tracks = 0
        self._s_hint = None

    def _accept_cane(self, cane_angle: Any, drops: List[Drop]) -> None:
        if cane_angle is None:
            return
        value = _finite_float(cane_angle)
        if value is None or abs(value) > math.pi:
            drops.append(Drop("cane_angle", "invalid", f"got {cane_angle!r}"))
            return
        self._cane = value

    def _accept_joints(self, joints: Any, drops: List[Drop]) -> None:
        samples = [joints] if isinstance(joints, Measurement) else joints
        if not isinstance(samples, (list, tuple)):
            drops.append(
                Drop("joints", "invalid", f"expected Measurement(s), got {type(joints).__name__}")
            )
            self._force_ok = False
            return
        for sample in samples:
            if not isinstance(sample, Measurement):
                drops.append(
                    Drop(
                        "joints", "invalid", f"expected a Measurement, got {type(sample).__name__}"
                    )
                )
                self._force_ok = False
                continue
            if self._is_repeat(sample):
                # A driver that lost its sensors repeats its last sample; real torques are never
                # bit-identical twice. A repeat is not fed on and does not count as fresh, so
                # the force watchdog trips after force_timeout of nothing but repeats.
                frozen_for = (self._t or 0.0) - self._force_stamp
                if frozen_for > self.config.watchdog.force_timeout:
                    drops.append(Drop("joints", "frozen", f"unchanged for {frozen_for:.3f} s"))
                continue
            if self._estimator is None:
                from ..force import ForceEstimator

                self._estimator = ForceEstimator(self.config.estimator)
            rejected = self._estimator.rejected
            try:
                wrench = self._estimator.update(sample)
            except (TypeError, ValueError) as error:
                drops.append(Drop("joints", "invalid", str(error)))
                self._force_ok = False
                continue
            self._force_seen = True
            if self._estimator.rejected > rejected or not np.isfinite(wrench).all():
                drops.append(Drop("joints", "rejected", "non-finite sample"))
                self._force_ok = False
                continue
            self._force_ok = True
            self._force_stamp = self._t if self._t is not None else 0.0
            self._wrench = np.asarray(wrench, dtype=np.float64).copy()
            self._v_tgt = self.compliance.update(self._wrench, self._command)

    def _is_repeat(self, sample: Measurement) -> bool:
        last, self._last_joints = self._last_joints, sample
        if last is None:
            return False
        return all(
            np.array_equal(getattr(sample, name), getattr(last, name))
            for name in ("motor_torque", "joint_pos", "joint_vel")
        )

    def _update_force(self, now: float, watchdogs: List[str]) -> None:
        if not self._force_seen:
            return
        if not self._force_ok or now - self._force_stamp > self.config.watchdog.force_timeout:
            watchdogs.append(Watchdog.FORCE)
            if np.any(self._v_tgt):
                self.compliance.reset()
            self._v_tgt = np.zeros(3)

    def _pose_at(self, stamp: float) -> Optional[NDArray[np.float64]]:
        """The pose at `stamp`, interpolated in the history (held at its ends by at most a
        tick); None when the history does not reach it."""
        poses = self._poses
        if not poses:
            return None
        if stamp <= poses[0][0]:
            return poses[0][1] if poses[0][0] - stamp <= self.config.watchdog.max_tick else None
        if stamp >= poses[-1][0]:
            return poses[-1][1] if stamp - poses[-1][0] <= self.config.watchdog.max_tick else None
        for (t0, p0), (t1, p1) in zip(poses, islice(poses, 1, None)):
            if t0 <= stamp <= t1:
                w = (stamp - t0) / (t1 - t0) if t1 > t0 else 0.0
                out = p0 + w * (p1 - p0)
                out[2] = p0[2] + w * math.remainder(float(p1[2] - p0[2]), 2.0 * math.pi)
                return out
        return None

    def _accept_cloud(
        self, now: float, cloud: Any, cloud_stamp: Any, drops: List[Drop], clock: _Clock
    ) -> Tuple[int, int]:
        wd = self.config.watchdog
        stamp = now if cloud_stamp is None else _finite_float(cloud_stamp)
        if stamp is None:
            drops.append(Drop("cloud", "bad_stamp", f"cloud_stamp {cloud_stamp!r}"))
            return 0, 0
        if stamp > now + _FUTURE_TOLERANCE:
            drops.append(Drop("cloud", "bad_stamp", f"cloud_stamp {stamp} after t = {now}"))
            return 0, 0
        if stamp <= self._cloud_stamp:
            drops.append(Drop("cloud", "out_of_order", f"stamp {stamp} <= {self._cloud_stamp}"))
            return 0, 0
        if now - stamp > wd.cloud_max_latency:
            drops.append(Drop("cloud", "late", f"{now - stamp:.3f} s old on arrival"))
            return 0, 0
        pose = self._pose_at(stamp)
        if pose is None:
            drops.append(Drop("cloud", "no_pose", f"no pose at the cloud's stamp {stamp}"))
            return 0, 0
        since = time.perf_counter()
        try:
            kept = self.body_filter(cloud, self._cane)
        except (TypeError, ValueError) as error:
            drops.append(Drop("cloud", "invalid", str(error)))
            return 0, 0
        since = clock.stage("body_filter", since)
        try:
            result = self.perception.process(kept.points, pose)
        except ValueError as error:
            drops.append(Drop("cloud", "no_returns", str(error)))
            return kept.n_removed, int(kept.points.shape[0])
        since = clock.stage("perception", since)
        # Static structure is taken as the map holds it; the tracker follows the rest, so that
        # the pieces a wall or a post is cut into from scan to scan never become tracks whose
        # jumps read as motion, and retires the tracks of what has become structure.
        structure = result.ellipse_structure
        self._structure = result.ellipses[structure]
        tracked = self.tracker.update(stamp, result.ellipses[~structure], settled=self._structure)
        # tracks are born and die only in an update: counted here, not asked for every tick
        self._n_tracks = tracked.tracks_confirmed
        clock.stage("tracking", since)
        self._cloud_stamp = stamp
        return kept.n_removed, result.n_non_finite

    # ------------------------------------------------------------------ planning
    def obstacles_at(self, now: float) -> NDArray[np.float64]:
        """The obstacles at now, now + dt, ..., now + Z dt (dt = mpc.dt): (m, Z+1, 5)
        ellipses. First the tracked ones, predicted by the tracker from the stamp of its last
        cloud and interpolated in time, then the static structure of the last cloud, the same
        at every step. This is what the planner is given."""
        cfg = self.config.mpc
        tracked = self._tracked_at(now)
        if self._structure.shape[0] == 0:
            return tracked
        structure = np.repeat(self._structure[:, None, :], cfg.horizon + 1, axis=1)
        return np.concatenate([tracked, structure])

    def _tracked_at(self, now: float) -> NDArray[np.float64]:
        cfg = self.config.mpc
        last = self.tracker.last_time
        if last is None:
            return np.zeros((0, cfg.horizon + 1, 5))
        lag = max(now - last, 0.0)
        offset = lag / cfg.dt
        steps = cfg.horizon + math.ceil(offset) + 1
        _, ellipses = self.tracker.predict(steps, cfg.dt)
        if ellipses.shape[0] == 0:
            return np.zeros((0, cfg.horizon + 1, 5))
        position = offset + np.arange(cfg.horizon + 1)
        i0 = np.minimum(np.floor(position).astype(np.int64), steps - 1)
        w = (position - i0)[None, :, None]
        e0, e1 = ellipses[:, i0], ellipses[:, np.minimum(i0 + 1, steps)]
        delta = e1 - e0
        delta[..., 4] = _wrap_half_turn(delta[..., 4])
        # a near-circle whose axis labels swap between samples is not interpolated
        swapped = np.abs(delta[..., 4]) > 0.25 * np.pi
        delta[swapped] = 0.0
        out = e0 + w * delta
        return np.ascontiguousarray(out)

    def _push_goal(
        self, pose: NDArray[np.float64], obstacles: NDArray[np.float64], clock: _Clock
    ) -> NDArray[np.float64]:
        """The velocity the planner tracks: the compliance velocity, led round static obstacles
        on its line when the push is the only guide (FC and OA on, no route; planning/detour.py)."""
        cfg = self.config.mpc
        if self.route is not None or cfg.agents == 0 or not cfg.fc_on:
            self.detour.reset()
            return self._v_tgt
        since = time.perf_counter()
        statics = obstacles[cfg.static_obstacles(obstacles), 0]
        clearance = max(cfg.d_safe_robot, cfg.d_safe_user) + self.config.detour.margin
        goal = self.detour.steer(pose, self._v_tgt, statics, clearance)
        clock.stage("detour", since)
        return goal

    def _reference(
        self, pose: NDArray[np.float64], goal: NDArray[np.float64], clock: _Clock
    ) -> NDArray[np.float64]:
        cfg = self.config.mpc
        since = time.perf_counter()
        if self.route is None:
            reference = rollout(pose, np.repeat(goal[None], cfg.horizon, axis=0), cfg.dt)
        else:
            reference, self._s_hint = self.route.reference(
                pose[:2], cfg.horizon, cfg.dt, self.config.route.speed, self._s_hint
            )
            # the route's heading unwrapped next to the robot's, so the error is the short way
            reference[:, 2] += 2.0 * math.pi * round((pose[2] - reference[0, 2]) / (2 * math.pi))
        clock.stage("route", since)
        return reference

    def _plan_now(self, now: float, clock: _Clock) -> None:
        assert self._pose is not None
        pose = self._pose
        since = time.perf_counter()
        obstacles = self.obstacles_at(now)
        clock.stage("prediction", since)
        goal = self._push_goal(pose, obstacles, clock)
        reference = self._reference(pose, goal, clock)
        since = time.perf_counter()
        try:
            solution = self.planner.solve(
                pose, goal, reference, obstacles, self._cane, self._command
            )
        except (ValueError, TypeError, ArithmeticError, RuntimeError) as error:
            self._plan_error = f"{type(error).__name__}: {error}"
            self._plan = None
            self._report = _PlanReport(mpc_status="error", reason=self._plan_error)
            self.planner.reset()
            clock.stage("mpc", since)
            return
        clock.stage("mpc", since)
        self._plan_error = ""
        self._plan = solution
        self._plan_t = now
        self._report = _PlanReport.of(solution)

    def _planned_command(self, now: float) -> NDArray[np.float64]:
        if self._plan is None:
            return np.zeros(3)
        dt = self.config.mpc.dt
        k = min(int((now - self._plan_t) / dt + 1e-9), self._plan.inputs.shape[0] - 1)
        if now - self._plan_t >= dt * self._plan.inputs.shape[0]:
            return np.zeros(3)  # the plan ran out
        return self._plan.inputs[k].copy()

    # ------------------------------------------------------------------ output
    def _speed_scale(self, cloud_age: float, watchdogs: List[str]) -> float:
        wd = self.config.watchdog
        if cloud_age <= wd.cloud_slow_after:
            return 1.0
        if cloud_age >= wd.cloud_stop_after:
            watchdogs.append(Watchdog.CLOUD_STOP)
            return 0.0
        watchdogs.append(Watchdog.CLOUD_SLOW)
        return (wd.cloud_stop_after - cloud_age) / (wd.cloud_stop_after - wd.cloud_slow_after)

    def _limit(self, target: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
        if not np.isfinite(target).all():
            target = np.zeros(3)
        cap = self._v_limit * scale
        target = np.clip(target, -cap, cap)
        step = self._a_limit * self._tick
        command = self._command + np.clip(target - self._command, -step, step)
        command = np.clip(command, -self._v_limit, self._v_limit)
        self._command = command
        return command

    def _status(
        self,
        now: float,
        command: NDArray[np.float64],
        clock: _Clock,
        drops: List[Drop],
        watchdogs: List[str],
        scale: float,
        cloud_age: float,
        mpc_ran: bool,
        removed: int,
        non_finite: int,
    ) -> GuideStatus:
        report = self._report
        return GuideStatus(
            t=now,
            command=command.copy(),
            ran=tuple(clock.ran),
            dropped=tuple(drops),
            drop_counts=dict(self._counts),
            watchdogs=tuple(watchdogs),
            speed_scale=scale,
            cloud_age=cloud_age,
            pose_age=now - self._pose_stamp,
            mpc_ran=mpc_ran,
            plan_age=now - self._plan_t,
            mpc_status=report.mpc_status,
            solver_status=report.solver_status,
            iterations=report.iterations,
            fallback_reason=report.reason,
            max_slack=report.max_slack,
            h_robot_min=report.h_robot_min,
            h_user_min=report.h_user_min,
            n_obstacles=report.n_obstacles,
            n_obstacles_dropped=report.n_dropped,
            n_points_removed=removed,
            n_points_non_finite=non_finite,
            wrench=self._wrench.copy(),
            v_tgt=self._v_tgt.copy(),
            detour_turn=self.detour.turn,
            n_structure=int(self._structure.shape[0]),
            n_tracks=self._n_tracks,
            timings=clock.timings,  # the tick's own clock, not kept after it
        )
