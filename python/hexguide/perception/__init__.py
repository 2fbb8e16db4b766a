"""Perception (paper Sec. III.B(2)): LiDAR cloud + pose -> obstacle ellipses in the world frame.

Modules in data-flow order: `point_cloud` (crop, voxel filter), `elevation` (elevation grid,
Sobel slope, the binary grid of eq. 24), `clustering` (grid DBSCAN), `ellipse` (minimum bounding
ellipses), `body_filter` (the user's and the cane's returns removed), `stage` (the chained stage,
`Perception`).
"""

from __future__ import annotations

from .body_filter import BodyFilter, BodyFilterConfig, BodyFilterResult
from .clustering import GridDbscan, grid_dbscan
from .elevation import binarize, elevation_grid, sobel_gradient
from .ellipse import cluster_ellipses, min_bounding_ellipse
from .point_cloud import CropResult, crop_points, voxel_downsample
from .stage import Perception, PerceptionConfig, PerceptionResult

__all__ = [
    "BodyFilter",
    "BodyFilterConfig",
    "BodyFilterResult",
    "CropResult",
    "GridDbscan",
    "Perception",
    "PerceptionConfig",
    "PerceptionResult",
    "binarize",
    "cluster_ellipses",
    "crop_points",
    "elevation_grid",
    "grid_dbscan",
    "min_bounding_ellipse",
    "sobel_gradient",
    "voxel_downsample",
]
