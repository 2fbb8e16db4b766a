"""Foxglove messages (protobuf, `foxglove_schemas_protobuf`) from the guide loop's arrays.

Each function takes plain numpy values in the project's conventions (docs/design.md) and returns
one message; none keeps a reference to its inputs.
"""

from __future__ import annotations

import math
from typing import Iterable, Optional, Sequence, Tuple

import numpy as np
from foxglove_schemas_protobuf.ArrowPrimitive_pb2 import ArrowPrimitive
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector2_pb2 import Vector2
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from .topics import BASE_FRAME, MAP_FRAME

ROBOT_COLOUR = (0.2, 0.6, 1.0, 1.0)
USER_COLOUR = (1.0, 0.6, 0.1, 1.0)
OBSTACLE_COLOUR = (0.9, 0.2, 0.2, 1.0)
PREDICTION_COLOUR = (0.9, 0.2, 0.2, 0.35)
ROUTE_COLOUR = (0.2, 0.8, 0.3, 1.0)
FORCE_COLOUR = (1.0, 0.6, 0.1, 1.0)
COMMAND_COLOUR = (0.2, 0.6, 1.0, 1.0)


def timestamp(t: float) -> Timestamp:
    """A protobuf Timestamp for `t` seconds (rounded to the nanosecond)."""
    ns = round(t * 1e9)
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _colour(rgba: Tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def planar_pose(x: float, y: float, yaw: float, z: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw_quaternion(yaw))


def frame_transform(t: float, pose: Sequence[float]) -> FrameTransform:
    """map -> base_link for the robot's world pose (x, y, theta)."""
    return FrameTransform(
        timestamp=timestamp(t),
        parent_frame_id=MAP_FRAME,
        child_frame_id=BASE_FRAME,
        translation=Vector3(x=float(pose[0]), y=float(pose[1]), z=0.0),
        rotation=_yaw_quaternion(float(pose[2])),
    )


def pose_in_frame(t: float, pose: Sequence[float]) -> PoseInFrame:
    return PoseInFrame(
        timestamp=timestamp(t),
        frame_id=MAP_FRAME,
        pose=planar_pose(float(pose[0]), float(pose[1]), float(pose[2])),
    )


_XYZ_FIELDS = [
    PackedElementField(name=axis, offset=4 * i, type=PackedElementField.FLOAT32)
    for i, axis in enumerate("xyz")
]


def point_cloud(t: float, points: np.ndarray) -> PointCloud:
    """An (n, 3) body-frame cloud (float32 x, y, z per point; no-return rows dropped)."""
    xyz = np.ascontiguousarray(points, dtype=np.float32)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    return PointCloud(
        timestamp=timestamp(t),
        frame_id=BASE_FRAME,
        pose=planar_pose(0.0, 0.0, 0.0),
        point_stride=12,
        fields=_XYZ_FIELDS,
        data=xyz.tobytes(),
    )


_GRID_FIELDS = [
    PackedElementField(name="occupied", offset=0, type=PackedElementField.UINT8),
    PackedElementField(name="elevation", offset=1, type=PackedElementField.FLOAT32),
]
_GRID_CELL = np.dtype([("occupied", np.uint8), ("elevation", "<f4")])


def grid(
    t: float,
    origin: Tuple[float, float],
    resolution: float,
    binary: np.ndarray,
    elevation: Optional[np.ndarray] = None,
) -> Grid:
    """The (n, n) binary grid (row-major [iy, ix], outer corner at `origin`, world frame) as a
    Foxglove Grid with an `occupied` (0 or 100) and an `elevation` (m, NaN unknown) field."""
    rows, cols = binary.shape
    cells = np.empty((rows, cols), dtype=_GRID_CELL)
    cells["occupied"] = np.where(binary, 100, 0)
    cells["elevation"] = np.nan if elevation is None else elevation
    return Grid(
        timestamp=timestamp(t),
        frame_id=MAP_FRAME,
        pose=planar_pose(float(origin[0]), float(origin[1]), 0.0),
        column_count=cols,
        cell_size=Vector2(x=resolution, y=resolution),
        row_stride=cols * _GRID_CELL.itemsize,
        cell_stride=_GRID_CELL.itemsize,
        fields=_GRID_FIELDS,
        data=cells.tobytes(),
    )


def _line(
    points: np.ndarray, kind: int, rgba: Tuple[float, float, float, float], width: float
) -> LinePrimitive:
    return LinePrimitive(
        type=kind,
        pose=planar_pose(0.0, 0.0, 0.0),
        thickness=width,
        scale_invariant=False,
        points=[Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points],
        color=_colour(rgba),
    )


def _ellipse_cylinder(
    ellipse: Sequence[float], height: float, rgba: Tuple[float, float, float, float]
) -> CylinderPrimitive:
    """An ellipse as a flat elliptic cylinder: axes 2a and 2b along its own x and y."""
    cx, cy, a, b, theta = (float(v) for v in ellipse)
    return CylinderPrimitive(
        pose=planar_pose(cx, cy, theta, z=0.5 * height),
        size=Vector3(x=2.0 * a, y=2.0 * b, z=height),
        bottom_scale=1.0,
        top_scale=1.0,
        color=_colour(rgba),
    )


def obstacles(t: float, predicted: np.ndarray, stride: int = 5) -> SceneUpdate:
    """The obstacles given to the planner, (m, Z+1, 5) ellipses over the horizon: each ellipse
    now as a flat elliptic cylinder, every `stride`-th predicted step as a fainter, thinner one,
    and each centre's predicted path as a line. One entity, `obstacles`, which each update
    replaces."""
    cylinders = []
    lines = []
    for track in predicted:
        cylinders.append(_ellipse_cylinder(track[0], 0.3, OBSTACLE_COLOUR))
        for k in range(stride, track.shape[0], stride):
            cylinders.append(_ellipse_cylinder(track[k], 0.05, PREDICTION_COLOUR))
        path = np.column_stack([track[:, :2], np.full(track.shape[0], 0.05)])
        lines.append(_line(path, LinePrimitive.LINE_STRIP, PREDICTION_COLOUR, 0.02))
    return SceneUpdate(
        entities=[
            SceneEntity(
                timestamp=timestamp(t),
                frame_id=MAP_FRAME,
                id="obstacles",
                cylinders=cylinders,
                lines=lines,
            )
        ]
    )


def route(t: float, waypoints: np.ndarray) -> SceneUpdate:
    """The route's (k, 2) waypoints as a line in the map."""
    pts = np.column_stack([waypoints, np.full(waypoints.shape[0], 0.02)])
    return SceneUpdate(
        entities=[
            SceneEntity(
                timestamp=timestamp(t),
                frame_id=MAP_FRAME,
                id="route",
                lines=[_line(pts, LinePrimitive.LINE_STRIP, ROUTE_COLOUR, 0.05)],
            )
        ]
    )


def _arrow(
    vector: Iterable[float], scale: float, rgba: Tuple[float, float, float, float]
) -> ArrowPrimitive:
    vx, vy = (float(v) for v in vector)
    length = math.hypot(vx, vy) * scale
    head = min(0.1, 0.5 * length)
    return ArrowPrimitive(
        pose=planar_pose(0.0, 0.0, math.atan2(vy, vx), z=0.3),
        shaft_length=max(length - head, 0.0),
        shaft_diameter=0.03,
        head_length=head,
        head_diameter=0.08,
        color=_colour(rgba),
    )


def arrows(
    t: float,
    wrench: np.ndarray,
    command: np.ndarray,
    force_scale: float = 0.05,
    velocity_scale: float = 1.0,
) -> SceneUpdate:
    """The user's force (Fx, Fy; `force_scale` m per N) and the command (vx, vy;
    `velocity_scale` m per m/s) as arrows from the robot's centre, in base_link."""
    return SceneUpdate(
        entities=[
            SceneEntity(
                timestamp=timestamp(t),
                frame_id=BASE_FRAME,
                id="force",
                arrows=[_arrow(wrench[:2], force_scale, FORCE_COLOUR)],
            ),
            SceneEntity(
                timestamp=timestamp(t),
                frame_id=BASE_FRAME,
                id="command",
                arrows=[_arrow(command[:2], velocity_scale, COMMAND_COLOUR)],
            ),
        ]
    )
