"""Planning: the global route and the FC-MPC with robot-user control barrier functions.

Modules: `route` (A* on the static map and the time-parameterised reference), `cbf` (the
barrier functions of eqs. 18-20), `mpc` (the FC-MPC of eqs. 12-23 on OSQP), `detour` (leading
the user round a static obstacle on the push line when there is no route).
"""

from __future__ import annotations

from .cbf import (
    cbf_robot,
    cbf_user,
    ellipse_boundary_distance,
    ellipse_signed_distance,
    user_position,
)
from .detour import Detour, DetourConfig
from .mpc import FCMPC, MPCConfig, MPCSolution, rollout
from .route import Route, RouteConfig, astar, plan_route

__all__ = [
    "FCMPC",
    "Detour",
    "DetourConfig",
    "MPCConfig",
    "MPCSolution",
    "Route",
    "RouteConfig",
    "astar",
    "cbf_robot",
    "cbf_user",
    "ellipse_boundary_distance",
    "ellipse_signed_distance",
    "plan_route",
    "rollout",
    "user_position",
]
