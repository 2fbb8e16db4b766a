"""hexguide: on-board local planning for a hexapod guide robot.

The loop: LiDAR cloud -> perception (elevation grid, Sobel, binary grid, grid DBSCAN, minimum
bounding ellipses) -> tracking (Hungarian matching, Kalman prediction) -> FC-MPC with robot-user
control barrier functions; joint torques -> RLS wrench estimate -> force-compliance velocity.
"""

from __future__ import annotations

from ._version import __version__

__all__ = ["__version__"]

# User-force interaction (Section III.A(1)).
from .force import ForceCompliance, ForceConfig, RlsEstimator
from .force_estimation import EstimatorConfig, ForceEstimator, Measurement

__all__ += [
    "EstimatorConfig",
    "ForceCompliance",
    "ForceConfig",
    "ForceEstimator",
    "Measurement",
    "RlsEstimator",
]

# Obstacle tracking and prediction (Section III.B(3)).
from .tracking import (
    ObstacleTracker,
    Prediction,
    TrackerConfig,
    TrackerStatus,
    Tracks,
    TrackStatus,
)

__all__ += [
    "ObstacleTracker",
    "Prediction",
    "TrackStatus",
    "TrackerConfig",
    "TrackerStatus",
    "Tracks",
]
