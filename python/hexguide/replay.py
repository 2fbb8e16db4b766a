"""`hexguide replay FILE`: a recorded robot run through the guide loop, offline.

FILE is a ROS 2 bag (a directory with sqlite3 or MCAP storage, or a bare `.db3`/`.mcap` file),
read with the `rosbags` library: no ROS installation is needed. The topics, named in the YAML
configuration's `replay` section (`ReplayConfig`), are

- `pose`: nav_msgs/msg/Odometry, or tf2_msgs/msg/TFMessage (the map -> base_link transform);
  every message is a control tick, at the message's log time, with the pose at its stamp;
- `cloud`: sensor_msgs/msg/PointCloud2 in the body frame (float32 or float64 x, y, z), handed to
  the first tick at or after its log time, one per tick, oldest first, at its header stamp;
- `joint_states`: sensor_msgs/msg/JointState with the 18 motors (position, velocity, effort) and
  the cane joint; with the newest `imu` (sensor_msgs/msg/Imu) and the newest Odometry twist, each
  becomes one `force.Measurement` for the wrench estimator;
- `cane_angle`: std_msgs/msg/Float64, or the cane joint's position in a JointState;
- `route`: nav_msgs/msg/Path, the route followed from the tick after it arrives.

Missing topics are simply not fed (no clouds: the robot never moves off; no joints: no force
path). The run writes the same metrics (`run_metrics`) and figures (`write_run_report`) as a
simulated run (`hexguide run guide-loop`).
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Deque, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .force.dynamics import CANE_JOINT, JOINT_NAMES

__all__ = ["ReplayConfig", "ReplayRun", "replay", "run_metrics", "write_run_report"]

#: A fallback stretch longer than this fails a run (docs/design.md, "Simulation").
MAX_FALLBACK_STRETCH = 5.0
#: The goal counts as reached within this distance of the route's end (m).
GOAL_TOLERANCE = 0.5


@dataclass(frozen=True)
class ReplayConfig:
    """Topics and frames of a recorded run (`hexguide replay`; the `replay` section of the
    configuration). Empty topic names are not read."""

    pose: str = "/odom"
    cloud: str = "/points"
    joint_states: str = "/joint_states"
    imu: str = "/imu"
    cane_angle: str = "/cane_angle"
    route: str = "/route"
    map_frame: str = "map"
    base_frame: str = "base_link"
    cane_joint: str = CANE_JOINT

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            if not isinstance(getattr(self, name), str):
                raise TypeError(f"{name} must be a string, got {getattr(self, name)!r}")
        if not self.pose:
            raise ValueError("pose must name a topic: its messages are the ticks")
        if not self.map_frame or not self.base_frame:
            raise ValueError("map_frame and base_frame must not be empty")


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _rotation(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _seconds(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


_POINT_TYPES = {7: "<f4", 8: "<f8"}


def cloud_points(message: Any) -> np.ndarray:
    """(n, 3) float32 x, y, z of a sensor_msgs/PointCloud2 (NaN rows kept: no-returns)."""
    offsets: Dict[str, Tuple[int, str]] = {}
    for field in message.fields:
        if field.name in ("x", "y", "z"):
            if field.datatype not in _POINT_TYPES:
                raise ValueError(f"PointCloud2 field {field.name} has datatype {field.datatype}")
            kind = _POINT_TYPES[field.datatype]
            offsets[field.name] = (field.offset, (">" if message.is_bigendian else "<") + kind[1:])
    if set(offsets) != {"x", "y", "z"}:
        raise ValueError(
            f"PointCloud2 needs x, y and z fields, has {[f.name for f in message.fields]}"
        )
    n = message.width * message.height
    dtype = np.dtype(
        {
            "names": ["x", "y", "z"],
            "formats": [offsets[a][1] for a in "xyz"],
            "offsets": [offsets[a][0] for a in "xyz"],
            "itemsize": message.point_step,
        }
    )
    raw = np.asarray(message.data, dtype=np.uint8)
    if message.row_step == message.point_step * message.width:
        rows = np.frombuffer(raw.tobytes(), dtype=dtype, count=n)
    else:  # padded rows
        per_row = raw.reshape(message.height, message.row_step)[
            :, : message.point_step * message.width
        ]
        rows = np.frombuffer(per_row.tobytes(), dtype=dtype, count=n)
    return np.stack([rows["x"], rows["y"], rows["z"]], axis=1).astype(np.float32)


@dataclass
class _Event:
    log_t: float
    kind: str
    value: Any


class _BagEvents:
    """The configured topics of a bag, deserialised and converted, in log-time order."""

    def __init__(self, path: Path, config: ReplayConfig) -> None:
        self.path = path
        self.config = config

    def __iter__(self) -> Any:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        cfg = self.config
        wanted = {
            cfg.pose: "pose",
            cfg.cloud: "cloud",
            cfg.joint_states: "joints",
            cfg.imu: "imu",
            cfg.route: "route",
        }
        # The cane angle may share the joint states' topic.
        cane_topic = cfg.cane_angle
        with AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            topics = {name for name in (*wanted, cane_topic) if name}
            connections = [c for c in reader.connections if c.topic in topics]
            for connection, log_ns, raw in reader.messages(connections=connections):
                message = reader.deserialize(raw, connection.msgtype)
                log_t = log_ns * 1e-9
                kind = wanted.get(connection.topic)
                if connection.topic == cane_topic:
                    angle = self._cane(message, connection.msgtype)
                    if angle is not None:
                        yield _Event(log_t, "cane", angle)
                if kind is None:
                    continue
                event = self._convert(kind, message, connection.msgtype, log_t)
                if event is not None:
                    yield event

    def _cane(self, message: Any, msgtype: str) -> Optional[float]:
        if msgtype == "std_msgs/msg/Float64":
            return float(message.data)
        if msgtype == "sensor_msgs/msg/JointState" and self.config.cane_joint in message.name:
            return float(message.position[list(message.name).index(self.config.cane_joint)])
        return None

    def _convert(self, kind: str, message: Any, msgtype: str, log_t: float) -> Optional[_Event]:
        cfg = self.config
        if kind == "pose":
            if msgtype == "nav_msgs/msg/Odometry":
                p = message.pose.pose
                twist = message.twist.twist.linear
                return _Event(
                    log_t,
                    "pose",
                    (
                        _seconds(message.header.stamp),
                        np.array([p.position.x, p.position.y, _yaw(p.orientation)]),
                        np.array([twist.x, twist.y, twist.z]),
                    ),
                )
            if msgtype in ("tf2_msgs/msg/TFMessage", "tf/tfMessage"):
                for tf in message.transforms:
                    if tf.header.frame_id == cfg.map_frame and tf.child_frame_id == cfg.base_frame:
                        tr = tf.transform.translation
                        pose = np.array([tr.x, tr.y, _yaw(tf.transform.rotation)])
                        return _Event(log_t, "pose", (_seconds(tf.header.stamp), pose, None))
                return None
            raise ValueError(f"pose topic {cfg.pose} has type {msgtype}: expected Odometry or TF")
        if kind == "cloud":
            return _Event(log_t, "cloud", (_seconds(message.header.stamp), cloud_points(message)))
        if kind == "imu":
            o, g, a = message.orientation, message.angular_velocity, message.linear_acceleration
            return _Event(
                log_t,
                "imu",
                (
                    _seconds(message.header.stamp),
                    np.array([o.w, o.x, o.y, o.z]),
                    np.array([g.x, g.y, g.z]),
                    np.array([a.x, a.y, a.z]),
                ),
            )
        if kind == "joints":
            names = list(message.name)
            if not set(JOINT_NAMES) <= set(names):
                return None  # a JointState without the motors (e.g. the cane alone)
            index = [names.index(n) for n in JOINT_NAMES]
            cane = names.index(cfg.cane_joint) if cfg.cane_joint in names else None
            position = np.asarray(message.position, dtype=float)
            velocity = np.asarray(message.velocity, dtype=float)
            effort = np.asarray(message.effort, dtype=float)
            return _Event(
                log_t,
                "joints",
                (
                    _seconds(message.header.stamp),
                    position[index],
                    velocity[index] if velocity.size else np.zeros(18),
                    effort[index] if effort.size else np.full(18, np.nan),
                    0.0 if cane is None else float(position[cane]),
                    0.0 if cane is None or not velocity.size else float(velocity[cane]),
                ),
            )
        if kind == "route":
            points = [(p.pose.position.x, p.pose.position.y) for p in message.poses]
            return _Event(log_t, "route", np.array(points, dtype=float).reshape(-1, 2))
        return None


@dataclass
class ReplayRun:
    """The replayed run: one `sim.closed_loop.TickRecord` per tick (clearances NaN: a recorded
    run has no world to measure them in), the controller, and the last route followed."""

    records: List[Any]
    controller: Any
    route: Any


def replay(path: Any, config: Optional[Any] = None, route: Optional[Any] = None) -> ReplayRun:
    """Run the guide loop over the recorded bag at `path` with `config` (a GuideConfig; its
    `replay` section names the topics). `route` (a Route) is followed until the bag brings one."""
    from .controller import GuideConfig, GuideController
    from .force.estimation import Measurement
    from .planning import Route
    from .sim.closed_loop import TickRecord

    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or path, got {type(path).__name__}")
    path = Path(path)
    if not path.exists():
        raise ValueError(f"path {str(path)!r} does not exist")
    if config is None:
        config = GuideConfig()
    if not isinstance(config, GuideConfig):
        raise TypeError(f"config must be a GuideConfig, got {type(config).__name__}")
    if route is not None and not isinstance(route, Route):
        raise TypeError(f"route must be a Route or None, got {type(route).__name__}")
    controller = GuideController(config, route=route)
    user = config.user
    clouds: Deque[Tuple[float, np.ndarray]] = deque()
    joints: List[Tuple[Any, ...]] = []
    imus: List[Tuple[Any, ...]] = []
    velocity_body = np.zeros(3)
    cane: Optional[float] = None
    last_cane = 0.0
    records: List[Any] = []

    def measurements() -> List[Any]:
        """The tick's joint samples, each with the IMU sample of its stamp (or the newest
        before it) and the base velocity of the tick's odometry."""
        out = []
        imus.sort(key=lambda sample: sample[0])
        for stamp, q, qd, tau, phi, phi_rate in sorted(joints, key=lambda sample: sample[0]):
            before = [sample for sample in imus if sample[0] <= stamp] or imus[:1]
            if not before:
                continue  # no IMU yet: the sample cannot be used
            _, quat, gyro, accel = before[-1]
            out.append(
                Measurement(
                    base_quat=quat,
                    base_velocity=_rotation(*quat) @ velocity_body,
                    gyro=gyro,
                    accel=accel,
                    joint_pos=q,
                    joint_vel=qd,
                    motor_torque=tau,
                    cane_angle=phi,
                    cane_rate=phi_rate,
                )
            )
        return out

    def tick(event: _Event) -> None:
        nonlocal joints, imus, cane, last_cane, velocity_body
        stamp, pose, twist = event.value
        if twist is not None:
            velocity_body = twist
        samples = measurements()
        joints = []
        imus = imus[-1:]  # the newest stays for the next tick's first samples
        cloud = clouds.popleft() if clouds else None
        command, status = controller.step(
            event.log_t,
            pose,
            pose_stamp=stamp,
            cloud=None if cloud is None else cloud[1],
            cloud_stamp=None if cloud is None else cloud[0],
            joints=samples if samples else None,
            cane_angle=cane,
        )
        if cane is not None and math.isfinite(cane) and abs(cane) <= math.pi:
            last_cane = cane
        cane = None
        records.append(
            TickRecord(
                t=status.t,
                pose=np.asarray(pose, dtype=float),
                user=_user_position(pose, last_cane, user.hinge_offset, user.cane_length),
                cane_angle=last_cane,
                command=command,
                status=status,
                robot_clearance=math.nan,
                user_clearance=math.nan,
            )
        )

    # A tick runs once every message logged at its time has been read: a bag orders messages
    # of equal time in no particular way.
    pending: Optional[_Event] = None
    for event in _BagEvents(path, config.replay):
        if pending is not None and (event.log_t > pending.log_t or event.kind == "pose"):
            tick(pending)
            pending = None
        if event.kind == "pose":
            pending = event
        elif event.kind == "cloud":
            clouds.append(event.value)
        elif event.kind == "imu":
            imus.append(event.value)
        elif event.kind == "cane":
            cane = event.value
        elif event.kind == "route":
            if event.value.shape[0] >= 2:
                controller.set_route(Route(event.value))
        elif event.kind == "joints":
            joints.append(event.value)
    if pending is not None:
        tick(pending)
    return ReplayRun(records=records, controller=controller, route=controller.route)


def _user_position(pose: Sequence[float], phi: float, hinge: float, cane: float) -> np.ndarray:
    x, y, theta = (float(v) for v in pose)
    hx, hy = x - hinge * math.cos(theta), y - hinge * math.sin(theta)
    return np.array([hx - cane * math.cos(theta + phi), hy - cane * math.sin(theta + phi)])


# ---------------------------------------------------------------------- metrics and figures
# One function for the metrics of a run, simulated or replayed; a shared metrics module can
# take its place without changing its callers.


def _finite_min(values: Sequence[float]) -> Optional[float]:
    finite = [v for v in values if math.isfinite(v)]
    return min(finite) if finite else None


def run_metrics(records: Sequence[Any], route: Optional[Any] = None) -> Dict[str, Any]:
    """The metrics of a run from its tick records (`sim.closed_loop.TickRecord`): what the
    controller did (duration, path, speeds, accelerations, barrier values, fallback stretches,
    watchdogs, drops) and, where the records have them (a simulated world), the clearances and
    the trial's success (no contact, no fallback stretch over 5 s, the goal reached)."""
    if not records:
        raise ValueError("records must not be empty")
    t = np.array([r.t for r in records])
    poses = np.array([r.pose for r in records])
    commands = np.array([r.command for r in records])
    statuses = [r.status for r in records]
    steps = np.diff(t)
    accelerations = (
        np.abs(np.diff(commands, axis=0)) / steps[:, None] if steps.size else np.zeros((0, 3))
    )
    fallback = np.array([s.infeasible for s in statuses])
    longest = current = 0.0
    for k in range(1, len(records)):
        current = current + steps[k - 1] if fallback[k] and fallback[k - 1] else 0.0
        longest = max(longest, current)
    watchdogs: Dict[str, int] = {}
    for s in statuses:
        for name in s.watchdogs:
            watchdogs[name] = watchdogs.get(name, 0) + 1
    metrics: Dict[str, Any] = {
        "ticks": len(records),
        "duration": float(t[-1] - t[0]),
        "path_length": float(np.sum(np.hypot(*np.diff(poses[:, :2], axis=0).T))),
        "final_pose": [float(v) for v in poses[-1]],
        "mean_speed": float(np.mean(np.hypot(commands[:, 0], commands[:, 1]))),
        "max_command": [float(v) for v in np.max(np.abs(commands), axis=0)],
        "max_acceleration": [float(v) for v in np.max(accelerations, axis=0)]
        if accelerations.size
        else [0.0, 0.0, 0.0],
        "min_h_robot": _finite_min([s.h_robot_min for s in statuses]),
        "min_h_user": _finite_min([s.h_user_min for s in statuses]),
        "plans": int(sum(s.mpc_ran for s in statuses)),
        "median_iterations": float(np.median([s.iterations for s in statuses if s.mpc_ran] or [0])),
        "fallback_time": float(np.sum(steps[fallback[1:]])) if steps.size else 0.0,
        "longest_fallback": float(longest),
        "watchdog_ticks": dict(sorted(watchdogs.items())),
        "drops": dict(sorted(statuses[-1].drop_counts.items())),
        "max_obstacles": int(max(s.n_obstacles for s in statuses)),
    }
    goal = None
    if route is not None:
        goal = float(np.hypot(*(poses[-1, :2] - np.asarray(route.waypoints)[-1])))
    metrics["goal_distance"] = goal
    robot_clear = _finite_min([r.robot_clearance for r in records])
    user_clear = _finite_min([r.user_clearance for r in records])
    metrics["min_robot_clearance"] = robot_clear
    metrics["min_user_clearance"] = user_clear
    if robot_clear is None or user_clear is None or goal is None:
        metrics["success"] = None  # no world to judge contact in, or no goal
    else:
        metrics["success"] = bool(
            robot_clear > 0.0
            and user_clear > 0.0
            and longest <= MAX_FALLBACK_STRETCH
            and goal <= GOAL_TOLERANCE
        )
    return metrics


def write_run_report(
    records: Sequence[Any], out_dir: Any, route: Optional[Any] = None, title: str = "run"
) -> Dict[str, Any]:
    """`metrics.json`, `trajectory.png` (route, robot and user paths) and `timeline.png`
    (command, barrier values, speed scale) of a run into `out_dir`; returns the metrics."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = run_metrics(records, route)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    t = np.array([r.t for r in records])
    poses = np.array([r.pose for r in records])
    users = np.array([r.user for r in records])
    fig, ax = plt.subplots(figsize=(8, 5))
    if route is not None:
        wp = np.asarray(route.waypoints)
        ax.plot(wp[:, 0], wp[:, 1], "--", color="tab:green", label="route")
    ax.plot(poses[:, 0], poses[:, 1], color="tab:blue", label="robot")
    ax.plot(users[:, 0], users[:, 1], color="tab:orange", label="user")
    # Equal axes with at least 2 m either side of the paths, so a straight run is not a line.
    xy = np.vstack([poses[:, :2], users])
    low, high = xy.min(axis=0) - 1.0, xy.max(axis=0) + 1.0
    centre, half = 0.5 * (low + high), np.maximum(0.5 * (high - low), 2.0)
    ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
    ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "trajectory.png", dpi=120)
    plt.close(fig)
    commands = np.array([r.command for r in records])
    h_robot = [r.status.h_robot_min for r in records]
    h_user = [r.status.h_user_min for r in records]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for k, name in enumerate(("vx (m/s)", "vy (m/s)", "wz (rad/s)")):
        axes[0].plot(t, commands[:, k], label=name)
    axes[0].legend()
    axes[0].set_ylabel("command")
    axes[1].plot(t, [h if math.isfinite(h) else np.nan for h in h_robot], label="robot")
    axes[1].plot(t, [h if math.isfinite(h) else np.nan for h in h_user], label="user")
    axes[1].set_ylabel("min barrier h (m)")
    axes[1].legend()
    axes[2].plot(t, [r.status.speed_scale for r in records])
    axes[2].set_ylim(-0.05, 1.05)
    axes[2].set_ylabel("speed scale")
    axes[2].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "timeline.png", dpi=120)
    plt.close(fig)
    return metrics
