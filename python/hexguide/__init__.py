"""hexguide: on-board local planning for a hexapod guide robot.

The loop: LiDAR cloud -> perception (elevation grid, Sobel, binary grid, grid DBSCAN, minimum
bounding ellipses) -> tracking (Hungarian matching, Kalman prediction) -> FC-MPC with robot-user
control barrier functions; joint torques -> RLS wrench estimate -> force-compliance velocity.
"""

from __future__ import annotations

from ._version import __version__

# Perception front end: point-cloud input, elevation grid, Sobel and binarisation, clustering,
# obstacle ellipses, and the stage that chains them.
from .clustering import GridDbscan, grid_dbscan
from .elevation import binarize, elevation_grid, sobel_gradient
from .ellipse import cluster_ellipses, min_bounding_ellipse
from .perception import Perception, PerceptionConfig, PerceptionResult
from .point_cloud import CropResult, crop_points, voxel_downsample

__all__ = ["__version__"]
__all__ += ["GridDbscan", "cluster_ellipses", "grid_dbscan", "min_bounding_ellipse"]
__all__ += [
    "CropResult",
    "Perception",
    "PerceptionConfig",
    "PerceptionResult",
    "binarize",
    "crop_points",
    "elevation_grid",
    "sobel_gradient",
    "voxel_downsample",
]
