"""hexguide: on-board local planning for a hexapod guide robot.

The loop: LiDAR cloud -> perception (elevation grid, Sobel, binary grid, grid DBSCAN, minimum
bounding ellipses) -> tracking (Hungarian matching, Kalman prediction) -> FC-MPC with robot-user
control barrier functions; joint torques -> RLS wrench estimate -> force-compliance velocity.
"""

from __future__ import annotations

from ._version import __version__

# Robot-user control barrier functions and the FC-MPC (Sections III.A(2), III.B(1)).
from .cbf import cbf_robot, cbf_user, ellipse_boundary_distance, user_position

# Perception front end: point-cloud input, elevation grid, Sobel and binarisation, clustering,
# obstacle ellipses, and the stage that chains them (Section III.B(2)).
from .clustering import GridDbscan, grid_dbscan
from .elevation import binarize, elevation_grid, sobel_gradient
from .ellipse import cluster_ellipses, min_bounding_ellipse

# User-force interaction (Section III.A(1)).
from .force import ForceCompliance, ForceConfig, RlsEstimator
from .force_estimation import EstimatorConfig, ForceEstimator, Measurement
from .mpc import FCMPC, MPCConfig, MPCSolution, rollout
from .perception import Perception, PerceptionConfig, PerceptionResult
from .point_cloud import CropResult, crop_points, voxel_downsample

# The global route the planner follows.
from .route import Route, RouteConfig, astar, plan_route

# Obstacle tracking and prediction (Section III.B(3)).
from .tracking import (
    ObstacleTracker,
    Prediction,
    TrackerConfig,
    TrackerStatus,
    Tracks,
    TrackStatus,
)

__all__ = [
    "FCMPC",
    "CropResult",
    "EstimatorConfig",
    "ForceCompliance",
    "ForceConfig",
    "ForceEstimator",
    "GridDbscan",
    "MPCConfig",
    "MPCSolution",
    "Measurement",
    "ObstacleTracker",
    "Perception",
    "PerceptionConfig",
    "PerceptionResult",
    "Prediction",
    "RlsEstimator",
    "Route",
    "RouteConfig",
    "TrackStatus",
    "TrackerConfig",
    "TrackerStatus",
    "Tracks",
    "__version__",
    "astar",
    "binarize",
    "cbf_robot",
    "cbf_user",
    "cluster_ellipses",
    "crop_points",
    "elevation_grid",
    "ellipse_boundary_distance",
    "grid_dbscan",
    "min_bounding_ellipse",
    "plan_route",
    "rollout",
    "sobel_gradient",
    "user_position",
    "voxel_downsample",
]
