"""Point-cloud input: body-frame LiDAR returns -> world-frame points of the local map.

NaN/inf rows are no-returns: they are dropped and counted, never an error. The crop window is a
square aligned with the world axes (so that successive frames share cells while the robot
turns), plus a band of heights above the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validation import MAX_COORDINATE, as_numeric_array, finite_tuple, positive, real

Pose = Tuple[float, float, float]


@dataclass(frozen=True)
class CropResult:
    """World-frame points inside the window, in input order, and what happened to the rest."""

    points: NDArray[np.float32]  # (n_kept, 3)
    n_input: int
    n_non_finite: int  # NaN/inf rows (no-returns)
    n_outside: int  # finite rows outside the window or the height band

    @property
    def n_kept(self) -> int:
        return int(self.points.shape[0])


def as_cloud(points: Any, name: str = "points") -> NDArray[Any]:
    """`points` as a C-contiguous (n, 3) float32 or float64 array, without copying when it is one.

    Raises TypeError for anything but a float32/float64 array (or a nested sequence of floats)
    and ValueError for another shape.
    """
    if isinstance(points, (str, bytes)) or points is None:
        raise TypeError(f"{name} must be an (n, 3) float array, got {type(points).__name__}")
    array = points if isinstance(points, np.ndarray) else as_numeric_array(points, name)
    if array.dtype not in (np.float32, np.float64):
        raise TypeError(f"{name} must have dtype float32 or float64, got {array.dtype}")
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {array.shape}")
    return np.ascontiguousarray(array)


def as_pose(pose: Any, name: str = "pose") -> Pose:
    """A finite (x, y, theta) triple with |x|, |y| <= MAX_COORDINATE."""
    x, y, theta = finite_tuple(pose, name, ("x", "y", "theta"))
    if max(abs(x), abs(y)) > MAX_COORDINATE:
        raise ValueError(
            f"{name} x and y must be within {MAX_COORDINATE:g} m of the world origin, "
            f"got ({x}, {y})"
        )
    return x, y, theta


def height_band(z_min: Any, z_max: Any) -> tuple[float, float]:
    """A (z_min, z_max) pair with z_min <= z_max; infinities allowed (no limit), NaN not."""
    lo, hi = real(z_min, "z_min"), real(z_max, "z_max")
    if lo > hi:
        raise ValueError(f"z_min must be <= z_max, got {lo} and {hi}")
    return lo, hi


def crop_points(
    points: Any,
    pose: Sequence[float] = (0.0, 0.0, 0.0),
    window_size: float = 15.0,
    z_min: float = -math.inf,
    z_max: float = math.inf,
    center: Sequence[float] | None = None,
) -> CropResult:
    """Move body-frame `points` (n, 3) into the world frame by `pose` = (x, y, theta) and keep
    those in the square window of side `window_size` centred on `center` (default: the robot)
    with z_min <= z <= z_max. The window is half-open: [cx - w/2, cx + w/2) on each axis.
    """
    cloud = as_cloud(points, "points")
    x, y, theta = as_pose(pose, "pose")
    size = positive(window_size, "window_size")
    lo, hi = height_band(z_min, z_max)
    cx, cy = (x, y) if center is None else finite_tuple(center, "center", ("x", "y"))
    kept, (n_input, n_non_finite, n_outside, _) = _core.crop_to_world(
        cloud, (x, y, theta), (cx, cy), size, lo, hi
    )
    return CropResult(np.array(kept), int(n_input), int(n_non_finite), int(n_outside))


def voxel_downsample(points: Any, leaf_size: float) -> NDArray[np.float32]:
    """pcl::VoxelGrid with a cubic `leaf_size`: the centroid of the points of every occupied
    voxel, as an (m, 3) float32 array; NaN/inf rows are dropped. The order is PCL's."""
    cloud = as_cloud(points, "points")
    leaf = positive(leaf_size, "leaf_size")
    if not _core.with_pcl:
        raise NotImplementedError("voxel_downsample needs hexguide built with PCL")
    return _core.voxel_downsample(cloud, leaf)
