"""hexguide: on-board local planning for a hexapod guide robot.

The loop: LiDAR cloud -> perception (elevation grid, Sobel, binary grid, grid DBSCAN, minimum
bounding ellipses) -> tracking (Hungarian matching, Kalman prediction) -> FC-MPC with robot-user
control barrier functions; joint torques -> RLS wrench estimate -> force-compliance velocity.
"""

from __future__ import annotations

from ._version import __version__

# Robot-user control barrier functions and the FC-MPC (Sections III.A(2), III.B(1)).
from .cbf import cbf_robot, cbf_user, ellipse_boundary_distance, user_position

# User-force interaction (Section III.A(1)).
from .force import ForceCompliance, ForceConfig, RlsEstimator
from .force_estimation import EstimatorConfig, ForceEstimator, Measurement
from .mpc import FCMPC, MPCConfig, MPCSolution, rollout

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
    "EstimatorConfig",
    "ForceCompliance",
    "ForceConfig",
    "ForceEstimator",
    "MPCConfig",
    "MPCSolution",
    "Measurement",
    "ObstacleTracker",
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
    "cbf_robot",
    "cbf_user",
    "ellipse_boundary_distance",
    "plan_route",
    "rollout",
    "user_position",
]
