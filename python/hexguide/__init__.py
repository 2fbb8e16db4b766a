"""hexguide: on-board local planning for a hexapod guide robot.

The loop: LiDAR cloud -> perception (elevation grid, Sobel, binary grid, grid DBSCAN, minimum
bounding ellipses) -> tracking (Hungarian matching, Kalman prediction) -> FC-MPC with robot-user
control barrier functions; joint torques -> RLS wrench estimate -> force-compliance velocity.
"""

from __future__ import annotations

from ._version import __version__

# Clustering and obstacle ellipses.
from .clustering import GridDbscan, grid_dbscan
from .ellipse import cluster_ellipses, min_bounding_ellipse

__all__ = ["__version__"]
__all__ += ["GridDbscan", "cluster_ellipses", "grid_dbscan", "min_bounding_ellipse"]
