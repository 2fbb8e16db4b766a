"""`GuideRecorder`: the guide loop's ticks into an MCAP file, off the control thread.

The controller calls `record(...)` once per tick. That call, on the control thread, only takes
copies of what the next tick would overwrite (the cloud, the perception grid) and the obstacles
given to the planner, and puts one item on a bounded queue; when the queue is full the tick is
not recorded and counted (`dropped`), so a slow disk can never stall the loop. A writer thread
turns the items into Foxglove messages and writes them. `record` never raises: an error is
counted (`errors`, `last_error`) and the tick goes on.
"""

from __future__ import annotations

import json
import math
import os
import queue
import threading
from dataclasses import dataclass, fields
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema

from ..controller.status import GuideStatus
from . import foxglove
from .topics import TOPICS

COMPRESSIONS = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
_PROTOBUF_TYPES = {
    "foxglove.FrameTransform": foxglove.FrameTransform,
    "foxglove.PointCloud": foxglove.PointCloud,
    "foxglove.Grid": foxglove.Grid,
    "foxglove.SceneUpdate": foxglove.SceneUpdate,
    "foxglove.PoseInFrame": foxglove.PoseInFrame,
}
_STOP = object()
#: Niceness added to the writer thread (Linux), so that it yields the CPU to the control loop.
WRITER_NICENESS = 10


@dataclass
class _Tick:
    """What one tick hands the writer thread."""

    t: float
    pose: Optional[np.ndarray]
    user: Optional[np.ndarray]
    command: np.ndarray
    status: GuideStatus
    cloud: Optional[Tuple[float, np.ndarray]] = None
    grid: Optional[Tuple[float, Tuple[float, float], float, np.ndarray, np.ndarray]] = None
    obstacles: Optional[np.ndarray] = None
    route: Optional[np.ndarray] = None


def _json_value(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return [_json_value(float(v)) for v in value.ravel()]
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    if hasattr(value, "__dataclass_fields__"):
        return {f.name: _json_value(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, (np.floating, np.integer)):
        return _json_value(value.item())
    return value


def status_json(status: GuideStatus) -> Dict[str, Any]:
    """The status as JSON-ready values (non-finite numbers as null, arrays as lists)."""
    return _json_value(status)


def _status_schema() -> bytes:
    kinds = {float: "number", int: "integer", bool: "boolean", str: "string"}
    properties: Dict[str, Any] = {}
    for f in fields(GuideStatus):
        hint = str(f.type)
        kind = next((v for k, v in kinds.items() if hint == k.__name__), None)
        if kind == "number":
            properties[f.name] = {"type": ["number", "null"]}
        elif kind is not None:
            properties[f.name] = {"type": kind}
        elif hint.startswith(("Tuple", "NDArray")):
            properties[f.name] = {"type": "array"}
        else:
            properties[f.name] = {"type": "object"}
    schema = {
        "title": "hexguide.GuideStatus",
        "description": "One GuideController tick's status (docs/controller.md)",
        "type": "object",
        "properties": properties,
    }
    return json.dumps(schema).encode()


class GuideRecorder:
    """Records the guide loop into the MCAP file `path` (see `TOPICS` for what).

    Parameters
    ----------
    path : the file to write (created or truncated).
    queue_size : ticks that may wait for the writer thread before ticks are dropped.
    compression : "zstd" (default), "lz4" or "none" for the MCAP chunks.
    prediction_stride : draw every this many predicted steps of each obstacle.

    Use as a context manager, or call `close()` to finish the file.
    """

    def __init__(
        self,
        path: Any,
        queue_size: int = 1024,
        compression: str = "zstd",
        prediction_stride: int = 5,
    ) -> None:
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a str or path, got {type(path).__name__}")
        if isinstance(queue_size, bool) or not isinstance(queue_size, int) or queue_size < 1:
            raise ValueError(f"queue_size must be an int >= 1, got {queue_size!r}")
        if compression not in COMPRESSIONS:
            raise ValueError(
                f"compression must be one of {tuple(COMPRESSIONS)}, got {compression!r}"
            )
        if (
            isinstance(prediction_stride, bool)
            or not isinstance(prediction_stride, int)
            or prediction_stride < 1
        ):
            raise ValueError(f"prediction_stride must be an int >= 1, got {prediction_stride!r}")
        self.path = os.fspath(path)
        self.prediction_stride = prediction_stride
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, compression=COMPRESSIONS[compression])
        self._writer.start(profile="", library="hexguide")
        self._channels: Dict[str, int] = {}
        schema_ids: Dict[str, int] = {}
        for topic, (schema, _) in TOPICS.items():
            if schema not in schema_ids:
                if schema in _PROTOBUF_TYPES:
                    schema_ids[schema] = register_schema(self._writer, _PROTOBUF_TYPES[schema])
                else:
                    schema_ids[schema] = self._writer.register_schema(
                        name=schema, encoding="jsonschema", data=_status_schema()
                    )
            encoding = "protobuf" if schema in _PROTOBUF_TYPES else "json"
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding=encoding, schema_id=schema_ids[schema]
            )
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self.ticks = 0
        self.dropped = 0
        self.errors = 0
        self.last_error = ""
        self.messages: Dict[str, int] = {topic: 0 for topic in TOPICS}
        self._watched: List[int] = []
        self._perceived: Any = None
        self._route: Any = None
        self._cane = 0.0
        self._closed = False
        self._thread = threading.Thread(target=self._drain, name="hexguide-recorder", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ the control thread
    def _watch(self, controller: Any) -> None:
        """See each perception result of `controller` as it is made (its grids are the stage's
        buffers, overwritten by the next cloud), without changing what perception returns."""
        perception = controller.perception
        process = perception.process

        def observed(cloud: Any, pose: Any) -> Any:
            result = process(cloud, pose)
            self._perceived = result
            return result

        perception.process = observed
        self._watched.append(id(controller))

    def record(
        self,
        controller: Any,
        command: np.ndarray,
        status: GuideStatus,
        *,
        t: Any = None,
        pose: Any = None,
        pose_stamp: Any = None,
        cloud: Any = None,
        cloud_stamp: Any = None,
        joints: Any = None,
        cane_angle: Any = None,
    ) -> None:
        """One tick, as `GuideController.step` received and answered it (called by the
        controller). Never raises."""
        del t, pose_stamp, joints  # status.t is the tick's time; the force path is in status
        try:
            if self._closed:
                return
            if id(controller) not in self._watched:
                # From the next tick on: this one's perception ran before the recorder saw the
                # controller, so its cloud and grid are not recorded.
                self._watch(controller)
            self._record(controller, pose, cloud, cloud_stamp, cane_angle, command, status)
        except Exception as error:  # a recording fault must never reach the robot's loop
            self.errors += 1
            self.last_error = f"{type(error).__name__}: {error}"

    def _record(
        self,
        controller: Any,
        pose: Any,
        cloud: Any,
        cloud_stamp: Any,
        cane_angle: Any,
        command: np.ndarray,
        status: GuideStatus,
    ) -> None:
        t = float(status.t)
        item = _Tick(t=t, pose=None, user=None, command=np.array(command), status=status)
        try:
            p = np.array(pose, dtype=np.float64)
            if p.shape == (3,) and np.isfinite(p).all():
                item.pose = p
        except (TypeError, ValueError):
            pass
        if cane_angle is not None:
            try:
                value = float(cane_angle)
                if math.isfinite(value) and abs(value) <= math.pi:
                    self._cane = value
            except (TypeError, ValueError):
                pass
        if item.pose is not None:
            item.user = self._user_pose(controller, item.pose)
        perceived, self._perceived = self._perceived, None
        if perceived is not None and "perception" in status.ran and cloud is not None:
            stamp = t if cloud_stamp is None else float(cloud_stamp)
            item.cloud = (stamp, np.array(cloud, dtype=np.float32))
            item.grid = (
                stamp,
                perceived.origin,
                float(perceived.resolution),
                np.array(perceived.binary),
                np.array(perceived.elevation),
            )
        if status.mpc_ran:
            item.obstacles = controller.obstacles_at(t)
        if controller.route is not self._route:
            self._route = controller.route
            if controller.route is not None:
                item.route = np.array(controller.route.waypoints, dtype=np.float64)
        try:
            self._queue.put_nowait(item)
            self.ticks += 1
        except queue.Full:
            self.dropped += 1

    def _user_pose(self, controller: Any, pose: np.ndarray) -> np.ndarray:
        """The user at the cane's far end: hinge `hinge_offset` behind the centre, the cane at
        the measured angle (the body filter's geometry)."""
        user = controller.config.user
        x, y, theta = pose
        hx = x - user.hinge_offset * math.cos(theta)
        hy = y - user.hinge_offset * math.sin(theta)
        heading = theta + self._cane
        return np.array(
            [
                hx - user.cane_length * math.cos(heading),
                hy - user.cane_length * math.sin(heading),
                heading,
            ]
        )

    # ------------------------------------------------------------------ the writer thread
    def _write(self, topic: str, t: float, data: bytes) -> None:
        ns = round(t * 1e9)
        self._writer.add_message(
            channel_id=self._channels[topic], log_time=ns, publish_time=ns, data=data
        )
        self.messages[topic] += 1

    def _write_tick(self, item: _Tick) -> None:
        t = item.t
        if item.route is not None:
            self._write("/hexguide/route", t, foxglove.route(t, item.route).SerializeToString())
        if item.pose is not None:
            self._write("/tf", t, foxglove.frame_transform(t, item.pose).SerializeToString())
            msg = foxglove.pose_in_frame(t, item.pose)
            self._write("/hexguide/robot_pose", t, msg.SerializeToString())
        if item.user is not None:
            msg = foxglove.pose_in_frame(t, item.user)
            self._write("/hexguide/user_pose", t, msg.SerializeToString())
        if item.cloud is not None:
            stamp, points = item.cloud
            self._write(
                "/hexguide/cloud", t, foxglove.point_cloud(stamp, points).SerializeToString()
            )
        if item.grid is not None:
            stamp, origin, resolution, binary, elevation = item.grid
            msg = foxglove.grid(stamp, origin, resolution, binary, elevation)
            self._write("/hexguide/grid", t, msg.SerializeToString())
        if item.obstacles is not None:
            msg = foxglove.obstacles(t, item.obstacles, self.prediction_stride)
            self._write("/hexguide/obstacles", t, msg.SerializeToString())
        arrows = foxglove.arrows(t, item.status.wrench, item.command)
        self._write("/hexguide/arrows", t, arrows.SerializeToString())
        self._write("/hexguide/status", t, json.dumps(status_json(item.status)).encode())

    def _drain(self) -> None:
        try:  # Linux: below the control loop's priority, so writing yields to the tick
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), WRITER_NICENESS)
        except (AttributeError, OSError):
            pass
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            try:
                self._write_tick(item)
            except Exception as error:  # keep writing the ticks after a bad one
                self.errors += 1
                self.last_error = f"{type(error).__name__}: {error}"

    # ------------------------------------------------------------------ lifetime
    @property
    def pending(self) -> int:
        """Ticks waiting for the writer thread."""
        return self._queue.qsize()

    def close(self) -> None:
        """Write what is queued, finish the file (index and footer) and close it."""
        if self._closed:
            return
        self._closed = True
        self._queue.put(_STOP)
        self._thread.join()
        self._writer.finish()
        self._file.close()

    def __enter__(self) -> GuideRecorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
