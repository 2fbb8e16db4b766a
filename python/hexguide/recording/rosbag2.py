"""`Rosbag2Recorder`: what the guide loop was given, tick by tick, as a ROS 2 bag of standard
messages, written with the `rosbags` library (no ROS installation), the way a robot's
`ros2 bag record` of its sensor topics would hold it. `hexguide replay` reads it back.

Hand it to `GuideController(..., recorder=)` like `GuideRecorder`. Per tick it writes, stamped in
the robot's clock and logged at the tick's time:

- the pose as nav_msgs/Odometry (map -> base_link; the twist is the base velocity of the tick's
  last joint sample, in base_link) on `replay.pose`;
- a new cloud as sensor_msgs/PointCloud2 (float32 x, y, z; base_link, stamped at its own time)
  on `replay.cloud`;
- each joint sample as sensor_msgs/JointState (18 motors and the cane: position, velocity,
  effort) on `replay.joint_states` and sensor_msgs/Imu (orientation, gyro, accelerometer) on
  `replay.imu`, spread over the tick at the estimator's period;
- the cane angle as std_msgs/Float64 on `replay.cane_angle`;
- the route, when it changes, as nav_msgs/Path on `replay.route`.

Inputs the controller would drop are written as given, as a robot's bag would hold them, as
long as they fit the message (a pose or cloud of the wrong shape is left out).
"""

from __future__ import annotations

import math
import os
from typing import Any, Dict, List, Optional

import numpy as np

from ..force.dynamics import CANE_JOINT, JOINT_NAMES
from ..force.estimation import Measurement

STORAGES = ("sqlite3", "mcap")


def yaw_quaternion(yaw: float) -> Dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(0.5 * yaw), "w": math.cos(0.5 * yaw)}


class Rosbag2Recorder:
    """Writes the controller's inputs into a new ROS 2 bag directory `path`.

    Parameters
    ----------
    path : the bag directory to create (must not exist).
    topics : a `replay.ReplayConfig` with the topic names and frames (its defaults if None).
    storage : "sqlite3" (rosbag2's default) or "mcap".
    estimator_dt : the period the joint samples of one tick are spread at (s).
    """

    def __init__(
        self,
        path: Any,
        topics: Optional[Any] = None,
        storage: str = "sqlite3",
        estimator_dt: float = 0.002,
    ) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        from ..replay import ReplayConfig

        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a str or path, got {type(path).__name__}")
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {STORAGES}, got {storage!r}")
        if topics is None:
            topics = ReplayConfig()
        if not isinstance(topics, ReplayConfig):
            raise TypeError(f"topics must be a ReplayConfig, got {type(topics).__name__}")
        if not (isinstance(estimator_dt, (int, float)) and estimator_dt > 0):
            raise ValueError(f"estimator_dt must be a positive number, got {estimator_dt!r}")
        self.topics = topics
        self.estimator_dt = float(estimator_dt)
        self.types = get_typestore(Stores.ROS2_HUMBLE)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(os.fspath(path), version=9, storage_plugin=plugin)
        self._writer.open()
        self._connections: Dict[str, Any] = {}
        self._route: Any = None
        self._velocity = np.zeros(3)
        self._quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.counts: Dict[str, int] = {}
        self.errors = 0
        self.last_error = ""
        self._closed = False

    # ------------------------------------------------------------------ messages
    def _time(self, t: float) -> Any:
        ns = round(t * 1e9)
        return self.types.types["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )

    def _header(self, t: float, frame: str) -> Any:
        return self.types.types["std_msgs/msg/Header"](stamp=self._time(t), frame_id=frame)

    def _put(self, topic: str, msgtype: str, message: Any, log_t: float) -> None:
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.types
            )
        data = self.types.serialize_cdr(message, msgtype)
        self._writer.write(self._connections[topic], round(log_t * 1e9), data)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _pose_msg(self, x: float, y: float, yaw: float) -> Any:
        t = self.types.types
        q = yaw_quaternion(yaw)
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](**q),
        )

    def _odometry(self, t: float, stamp: float, pose: np.ndarray) -> None:
        ty = self.types.types
        vector = ty["geometry_msgs/msg/Vector3"]
        # The twist of nav_msgs/Odometry is in the child frame.
        w, x, y, z = self._quat / np.linalg.norm(self._quat)
        rot = _rotation(w, x, y, z)
        body = rot.T @ self._velocity
        message = ty["nav_msgs/msg/Odometry"](
            header=self._header(stamp, self.topics.map_frame),
            child_frame_id=self.topics.base_frame,
            pose=ty["geometry_msgs/msg/PoseWithCovariance"](
                pose=self._pose_msg(float(pose[0]), float(pose[1]), float(pose[2])),
                covariance=np.zeros(36),
            ),
            twist=ty["geometry_msgs/msg/TwistWithCovariance"](
                twist=ty["geometry_msgs/msg/Twist"](
                    linear=vector(x=float(body[0]), y=float(body[1]), z=float(body[2])),
                    angular=vector(x=0.0, y=0.0, z=0.0),
                ),
                covariance=np.zeros(36),
            ),
        )
        self._put(self.topics.pose, "nav_msgs/msg/Odometry", message, t)

    def _cloud(self, t: float, stamp: float, points: np.ndarray) -> None:
        ty = self.types.types
        field = ty["sensor_msgs/msg/PointField"]
        xyz = np.ascontiguousarray(points, dtype="<f4")
        message = ty["sensor_msgs/msg/PointCloud2"](
            header=self._header(stamp, self.topics.base_frame),
            height=1,
            width=xyz.shape[0],
            fields=[field(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")],
            is_bigendian=False,
            point_step=12,
            row_step=12 * xyz.shape[0],
            data=np.frombuffer(xyz.tobytes(), dtype=np.uint8),
            is_dense=bool(np.isfinite(xyz).all()),
        )
        self._put(self.topics.cloud, "sensor_msgs/msg/PointCloud2", message, t)

    def _joint_sample(self, t: float, stamp: float, z: Measurement) -> None:
        ty = self.types.types
        names = [*JOINT_NAMES, CANE_JOINT]
        message = ty["sensor_msgs/msg/JointState"](
            header=self._header(stamp, self.topics.base_frame),
            name=names,
            position=np.append(np.asarray(z.joint_pos, dtype=float), float(z.cane_angle)),
            velocity=np.append(np.asarray(z.joint_vel, dtype=float), float(z.cane_rate)),
            effort=np.append(np.asarray(z.motor_torque, dtype=float), 0.0),
        )
        self._put(self.topics.joint_states, "sensor_msgs/msg/JointState", message, t)
        vector = ty["geometry_msgs/msg/Vector3"]
        quat = np.asarray(z.base_quat, dtype=float)
        gyro = np.asarray(z.gyro, dtype=float)
        accel = np.asarray(z.accel, dtype=float)
        imu = ty["sensor_msgs/msg/Imu"](
            header=self._header(stamp, self.topics.base_frame),
            orientation=ty["geometry_msgs/msg/Quaternion"](
                w=float(quat[0]), x=float(quat[1]), y=float(quat[2]), z=float(quat[3])
            ),
            orientation_covariance=np.zeros(9),
            angular_velocity=vector(x=float(gyro[0]), y=float(gyro[1]), z=float(gyro[2])),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=vector(x=float(accel[0]), y=float(accel[1]), z=float(accel[2])),
            linear_acceleration_covariance=np.zeros(9),
        )
        self._put(self.topics.imu, "sensor_msgs/msg/Imu", imu, t)

    def _route_msg(self, t: float, waypoints: np.ndarray) -> None:
        ty = self.types.types
        poses = [
            ty["geometry_msgs/msg/PoseStamped"](
                header=self._header(t, self.topics.map_frame),
                pose=self._pose_msg(float(p[0]), float(p[1]), 0.0),
            )
            for p in waypoints
        ]
        message = ty["nav_msgs/msg/Path"](
            header=self._header(t, self.topics.map_frame), poses=poses
        )
        self._put(self.topics.route, "nav_msgs/msg/Path", message, t)

    # ------------------------------------------------------------------ the recorder's call
    def record(
        self,
        controller: Any,
        command: np.ndarray,
        status: Any,
        *,
        t: Any = None,
        pose: Any = None,
        pose_stamp: Any = None,
        cloud: Any = None,
        cloud_stamp: Any = None,
        joints: Any = None,
        cane_angle: Any = None,
    ) -> None:
        """One tick's inputs, as `GuideController.step` received them. Never raises."""
        del t, command  # status.t is the tick's accepted time
        try:
            if self._closed:
                return
            self._record(
                controller, pose, pose_stamp, cloud, cloud_stamp, joints, cane_angle, status
            )
        except Exception as error:  # a recording fault must never reach the robot's loop
            self.errors += 1
            self.last_error = f"{type(error).__name__}: {error}"

    def _record(
        self,
        controller: Any,
        pose: Any,
        pose_stamp: Any,
        cloud: Any,
        cloud_stamp: Any,
        joints: Any,
        cane_angle: Any,
        status: Any,
    ) -> None:
        now = float(status.t)
        if controller.route is not self._route:
            self._route = controller.route
            if controller.route is not None:
                self._route_msg(now, np.asarray(controller.route.waypoints))
        samples: List[Measurement] = []
        if isinstance(joints, Measurement):
            samples = [joints]
        elif isinstance(joints, (list, tuple)):
            samples = [z for z in joints if isinstance(z, Measurement)]
        for i, z in enumerate(samples):
            stamp = now - (len(samples) - 1 - i) * self.estimator_dt
            self._joint_sample(now, stamp, z)
            self._velocity = np.asarray(z.base_velocity, dtype=float)
            self._quat = np.asarray(z.base_quat, dtype=float)
        if cane_angle is not None:
            try:
                value = float(cane_angle)
            except (TypeError, ValueError):
                value = math.nan
            message = self.types.types["std_msgs/msg/Float64"](data=value)
            self._put(self.topics.cane_angle, "std_msgs/msg/Float64", message, now)
        if cloud is not None:
            points = np.asarray(cloud)
            if points.ndim == 2 and points.shape[1] == 3:
                stamp = now if cloud_stamp is None else float(cloud_stamp)
                self._cloud(now, stamp, points)
        p = np.asarray(pose, dtype=float) if _is_numeric(pose) else None
        if p is not None and p.shape == (3,):
            stamp = now if pose_stamp is None or not _is_numeric(pose_stamp) else float(pose_stamp)
            self._odometry(now, stamp, p)

    def close(self) -> None:
        """Finish the bag (metadata.yaml)."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    def __enter__(self) -> Rosbag2Recorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _is_numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _rotation(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
