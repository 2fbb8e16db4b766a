"""What one control tick reports: what ran, what was dropped and why, the planner's outcome, the
watchdogs in force, the timings and the force path's state."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Mapping, Tuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["Drop", "GuideStatus", "Watchdog"]

#: Planner outcomes that are not an accepted plan.
_NOT_A_PLAN = ("fallback_shifted", "fallback_stop", "error")


class Watchdog:
    """Names of the watchdogs a status can report (plain strings, so a log reads them)."""

    CLOUD_SLOW = "cloud_slow"
    """The newest cloud is older than `watchdog.cloud_slow_after`: the speed limit is reduced."""
    CLOUD_STOP = "cloud_stop"
    """No cloud newer than `watchdog.cloud_stop_after` (or none yet): stopping."""
    POSE_INVALID = "pose_invalid"
    """This tick's pose was rejected: stopping."""
    POSE_STALE = "pose_stale"
    """The pose's stamp is older than `watchdog.pose_timeout`: stopping."""
    POSE_JUMP = "pose_jump"
    """The pose jumped; stopping until it has been plausible for `watchdog.pose_settle`."""
    CLOCK = "clock"
    """This tick's time was rejected: stopping, timed by the nominal tick."""
    FORCE = "force"
    """Force samples were rejected or stopped arriving: the compliance term is zero."""
    SOLVER_FALLBACK = "solver_fallback"
    """The planner gave no accepted solution: its shifted plan or its smooth stop is used."""
    SOLVER_ERROR = "solver_error"
    """The planner raised: stopping."""


@dataclass(frozen=True)
class Drop:
    """One input sample not used: which input, a short code and the detail."""

    input: str
    code: str
    detail: str = ""

    @property
    def key(self) -> str:
        """`input/code`, the key of `GuideStatus.drop_counts`."""
        return f"{self.input}/{self.code}"


@dataclass(frozen=True)
class GuideStatus:
    """The report of one `GuideController.step`.

    t : the tick's time (s); command : (3,) the body-frame command returned (vx, vy, wz).
    ran : the stages that ran this tick, in order ("body_filter", "perception", "tracking",
        "force", "prediction", "detour", "route", "mpc"; "detour" only with no route).
    dropped : inputs not used this tick, with the reason; drop_counts : every drop since the
        controller was made, by `input/code`.
    watchdogs : those in force this tick (see `Watchdog`); speed_scale : the fraction of the
        robot's speed limits allowed now (1 normally, lower while the cloud is stale).
    cloud_age : s since the stamp of the newest cloud used (inf before the first);
        pose_age : s since the stamp of the pose used.
    mpc_ran : whether the planner solved this tick; plan_age : s since the plan in use was
        made (inf without one); mpc_status : the planner's status of that plan ("solved",
        "solved_inaccurate", "fallback_shifted", "fallback_stop", or "error"/"" );
        solver_status : OSQP's status; iterations : OSQP iterations of that solve;
        fallback_reason : why the planner fell back, or "".
    h_robot_min, h_user_min : the smallest barrier value of the robot and of the user over the
        obstacles now (k = 0) in the plan in use; inf without obstacles.
    n_obstacles : predicted obstacles given to the planner; n_obstacles_dropped : of those, how
        many had no QP rows (more than m_max).
    n_points_removed : this tick's returns of the user and the cane removed;
        n_points_non_finite : this tick's NaN/inf returns (no-returns), dropped by perception.
    wrench : (6,) the estimated user wrench (base frame); v_tgt : (3,) the compliance velocity
        (zero while the force watchdog is in force); detour_turn : how far (rad, + left) the
        planner's target was turned from it to lead the user round a static obstacle
        (planning/detour.py), 0 when it was not.
    n_structure : ellipses of the newest cloud's static structure, given to the planner as they
        stand (docs/perception.md); n_tracks : confirmed and coasting tracks of what moves, the
        tracker's part of the planner's obstacles (tentative tracks are not given to it).
    timings : wall time of each stage this tick and of the whole tick ("total"), s.
    """

    t: float
    command: NDArray[np.float64]
    ran: Tuple[str, ...]
    dropped: Tuple[Drop, ...]
    drop_counts: Mapping[str, int]
    watchdogs: Tuple[str, ...]
    speed_scale: float
    cloud_age: float
    pose_age: float
    mpc_ran: bool
    plan_age: float
    mpc_status: str
    solver_status: str
    iterations: int
    fallback_reason: str
    max_slack: float
    h_robot_min: float
    h_user_min: float
    n_obstacles: int
    n_obstacles_dropped: int
    n_points_removed: int
    n_points_non_finite: int
    wrench: NDArray[np.float64]
    v_tgt: NDArray[np.float64]
    detour_turn: float = 0.0
    n_structure: int = 0
    n_tracks: int = 0
    timings: Dict[str, float] = field(default_factory=dict)

    @property
    def infeasible(self) -> bool:
        """The command is not an accepted plan: the planner fell back (its shifted plan or its
        smooth stop) or raised. The paper's success rule bounds how long this may last."""
        return self.mpc_status in _NOT_A_PLAN

    def dropped_inputs(self) -> Tuple[str, ...]:
        """The names of the inputs dropped this tick."""
        return tuple(drop.input for drop in self.dropped)
