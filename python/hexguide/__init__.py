"""hexguide: on-board local planning for a hexapod guide robot.

The loop: LiDAR cloud -> perception (elevation grid, Sobel, binary grid, grid DBSCAN, minimum
bounding ellipses) -> tracking (Hungarian matching, Kalman prediction) -> FC-MPC with robot-user
control barrier functions; joint torques -> RLS wrench estimate -> force-compliance velocity.
"""

from __future__ import annotations

from ._version import __version__
from .cbf import cbf_robot, cbf_user, ellipse_boundary_distance, user_position
from .mpc import FCMPC, MPCConfig, MPCSolution, rollout
from .route import Route, RouteConfig, astar, plan_route

__all__ = ["__version__"]
__all__ += ["cbf_robot", "cbf_user", "ellipse_boundary_distance", "user_position"]
__all__ += ["FCMPC", "MPCConfig", "MPCSolution", "rollout"]
__all__ += ["Route", "RouteConfig", "astar", "plan_route"]
