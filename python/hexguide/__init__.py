"""hexguide: on-board local planning for a hexapod guide robot.

`GuideController` is the loop a robot's main loop calls once per control tick. The stages:
LiDAR cloud -> perception (elevation grid, Sobel, binary grid, grid DBSCAN, minimum
bounding ellipses) -> tracking (Hungarian matching, Kalman prediction) -> FC-MPC with robot-user
control barrier functions; joint torques -> RLS wrench estimate -> force-compliance velocity.
"""

from __future__ import annotations

from ._version import __version__

# The guide loop on top of the stages: configuration tree, controller, status.
from .controller import (
    ConfigError,
    Drop,
    GuideConfig,
    GuideController,
    GuideStatus,
    RobotConfig,
    Watchdog,
    WatchdogConfig,
)

# User-force interaction (Section III.A(1)).
from .force import (
    EstimatorConfig,
    ForceCompliance,
    ForceConfig,
    ForceEstimator,
    Measurement,
    RlsEstimator,
)

# Perception front end: point-cloud input, elevation grid, Sobel and binarisation, clustering,
# obstacle ellipses, and the stage that chains them (Section III.B(2)).
from .perception.body_filter import BodyFilter, BodyFilterConfig, BodyFilterResult
from .perception.clustering import GridDbscan, grid_dbscan
from .perception.elevation import binarize, elevation_grid, sobel_gradient
from .perception.ellipse import cluster_ellipses, min_bounding_ellipse
from .perception.point_cloud import CropResult, crop_points, voxel_downsample
from .perception.stage import Perception, PerceptionConfig, PerceptionResult

# Robot-user control barrier functions and the FC-MPC (Sections III.A(2), III.B(1)), and the
# detour that leads the user round a static obstacle on the push line when there is no route.
from .planning.cbf import (
    cbf_robot,
    cbf_user,
    ellipse_boundary_distance,
    ellipse_signed_distance,
    user_position,
)
from .planning.detour import Detour, DetourConfig
from .planning.mpc import FCMPC, MPCConfig, MPCSolution, rollout

# The global route the planner follows.
from .planning.route import Route, RouteConfig, astar, plan_route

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
    "BodyFilter",
    "BodyFilterConfig",
    "BodyFilterResult",
    "ConfigError",
    "CropResult",
    "Detour",
    "DetourConfig",
    "Drop",
    "EstimatorConfig",
    "ForceCompliance",
    "ForceConfig",
    "ForceEstimator",
    "GridDbscan",
    "GuideConfig",
    "GuideController",
    "GuideStatus",
    "MPCConfig",
    "MPCSolution",
    "Measurement",
    "ObstacleTracker",
    "Perception",
    "PerceptionConfig",
    "PerceptionResult",
    "Prediction",
    "RlsEstimator",
    "RobotConfig",
    "Route",
    "RouteConfig",
    "TrackStatus",
    "TrackerConfig",
    "TrackerStatus",
    "Tracks",
    "Watchdog",
    "WatchdogConfig",
    "__version__",
    "astar",
    "binarize",
    "cbf_robot",
    "cbf_user",
    "cluster_ellipses",
    "crop_points",
    "elevation_grid",
    "ellipse_boundary_distance",
    "ellipse_signed_distance",
    "grid_dbscan",
    "min_bounding_ellipse",
    "plan_route",
    "rollout",
    "sobel_gradient",
    "user_position",
    "voxel_downsample",
]
