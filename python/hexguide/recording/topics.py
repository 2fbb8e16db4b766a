"""The recording's topics, their Foxglove schemas and what each carries (frames: `map` is the
world of the poses, `base_link` the robot's body frame)."""

from __future__ import annotations

from typing import Dict, Tuple

MAP_FRAME = "map"
BASE_FRAME = "base_link"

#: topic -> (schema name, what it carries)
TOPICS: Dict[str, Tuple[str, str]] = {
    "/tf": ("foxglove.FrameTransform", "map -> base_link, every tick"),
    "/hexguide/cloud": (
        "foxglove.PointCloud",
        "each cloud perception used, base_link, at its stamp",
    ),
    "/hexguide/grid": (
        "foxglove.Grid",
        "the occupancy grid of that cloud (fields occupied uint8 0/100, elevation float32)",
    ),
    "/hexguide/obstacles": (
        "foxglove.SceneUpdate",
        "the tracked obstacles' ellipses and their predictions over the horizon, per plan",
    ),
    "/hexguide/route": ("foxglove.SceneUpdate", "the route being followed, when it changes"),
    "/hexguide/robot_pose": ("foxglove.PoseInFrame", "the robot's pose, map, every tick"),
    "/hexguide/user_pose": (
        "foxglove.PoseInFrame",
        "the user at the cane's far end (hinge model, measured cane angle), every tick",
    ),
    "/hexguide/arrows": (
        "foxglove.SceneUpdate",
        "the user's force (Fx, Fy) and the command (vx, vy) as arrows in base_link, every tick",
    ),
    "/hexguide/status": ("hexguide.GuideStatus", "the tick's GuideStatus as JSON, every tick"),
}
