"""Metrics of one closed-loop trial, from its tick records.

Success follows the paper's rule and the scenario's goal: no contact of the robot or the user
with any obstacle or agent, no infeasibility (the planner's fallback) longer than 5 s, and the
goal reached within the scenario's duration (a scenario without a goal only has to end safely).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from .closed_loop import TickRecord

__all__ = ["INFEASIBLE_LIMIT", "PERSONAL_SPACE", "TrialMetrics", "trial_metrics"]

#: The longest infeasible stretch a successful trial may have (s), the paper's rule.
INFEASIBLE_LIMIT = 5.0
#: Distance from a pedestrian within which the robot or the user intrudes on them (m).
PERSONAL_SPACE = 0.45
_STAGES = (
    "body_filter",
    "perception",
    "tracking",
    "force",
    "prediction",
    "detour",
    "route",
    "mpc",
    "total",
)


@dataclass(frozen=True)
class TrialMetrics:
    """Everything measured in one trial. Distances in m, times in s, speeds in m/s."""

    success: bool
    cause: str
    duration: float
    time_to_goal: float
    path_length: float
    min_robot_clearance_static: float
    min_robot_clearance_moving: float
    min_user_clearance_static: float
    min_user_clearance_moving: float
    time_infeasible: float
    longest_infeasible: float
    max_slack: float
    fallbacks: int
    compliance_error: float
    wrench_error: float
    user_jerk: float
    personal_space_time: float
    compute_p50: Dict[str, float]
    compute_p99: Dict[str, float]
    missed_deadlines: int

    def to_dict(self) -> Dict[str, Any]:
        return dict(self.__dict__)

    def outcome(self) -> Dict[str, Any]:
        """The metrics that depend only on the trial, not on the machine's speed."""
        out = self.to_dict()
        for key in ("compute_p50", "compute_p99", "missed_deadlines"):
            out.pop(key)
        return out


def _finite_min(values: Sequence[float]) -> float:
    return float(min(values)) if len(values) else math.inf


def trial_metrics(
    records: List[TickRecord],
    cause: str,
    goal: Optional[Sequence[float]],
    tick: float,
) -> TrialMetrics:
    """The metrics of a trial that ended for `cause` ("goal", "timeout", "collision_robot",
    "collision_user", "collision_user_robot" (the robot ran into its own user) or
    "infeasible")."""
    poses = np.array([r.pose for r in records])
    users = np.array([r.user for r in records])
    statuses = [r.status for r in records]
    infeasible = np.array([s.infeasible for s in statuses])
    longest = run = 0
    for flag in infeasible:
        run = run + 1 if flag else 0
        longest = max(longest, run)
    fallbacks = sum(1 for s in statuses if s.mpc_ran and s.infeasible)
    commands = np.array([r.command for r in records])
    v_tgt = np.array([s.v_tgt for s in statuses])
    active = np.linalg.norm(v_tgt, axis=1) > 0
    compliance = (
        float(np.sqrt(np.mean(np.sum((commands[active] - v_tgt[active]) ** 2, axis=1))))
        if active.any()
        else 0.0
    )
    true_w = np.array([r.wrench for r in records])[:, [0, 1, 5]]
    est_w = np.array([s.wrench for s in statuses])[:, [0, 1, 5]]
    pushed = np.abs(true_w).sum(axis=1) > 0
    wrench_error = (
        float(np.sqrt(np.mean(np.sum((est_w[pushed] - true_w[pushed]) ** 2, axis=1))))
        if pushed.any()
        else 0.0
    )
    jerk = 0.0
    if users.shape[0] > 4:
        third = np.diff(users, n=3, axis=0) / tick**3
        jerk = float(np.sqrt(np.mean(np.sum(third**2, axis=1))))
    near = [
        min(r.robot_clearance_moving, r.user_clearance_moving) < PERSONAL_SPACE for r in records
    ]
    p50: Dict[str, float] = {}
    p99: Dict[str, float] = {}
    for stage in _STAGES:
        times = [s.timings[stage] for s in statuses if stage in s.timings]
        if times:
            p50[stage] = float(np.percentile(times, 50))
            p99[stage] = float(np.percentile(times, 99))
    missed = sum(1 for s in statuses if s.timings.get("total", 0.0) > tick)
    reached = cause == "goal"
    success = cause in ("goal", "timeout") and (reached or goal is None)
    success = success and longest * tick <= INFEASIBLE_LIMIT
    return TrialMetrics(
        success=bool(success),
        cause=cause,
        duration=float(records[-1].t + tick),
        time_to_goal=float(records[-1].t + tick) if reached else math.inf,
        path_length=float(np.sum(np.hypot(*np.diff(poses[:, :2], axis=0).T))),
        min_robot_clearance_static=_static_min(records, "robot"),
        min_robot_clearance_moving=_finite_min([r.robot_clearance_moving for r in records]),
        min_user_clearance_static=_static_min(records, "user"),
        min_user_clearance_moving=_finite_min([r.user_clearance_moving for r in records]),
        time_infeasible=float(infeasible.sum() * tick),
        longest_infeasible=float(longest * tick),
        max_slack=float(max(s.max_slack for s in statuses)),
        fallbacks=int(fallbacks),
        compliance_error=compliance,
        wrench_error=wrench_error,
        user_jerk=jerk,
        personal_space_time=float(sum(near) * tick),
        compute_p50=p50,
        compute_p99=p99,
        missed_deadlines=int(missed),
    )


def _static_min(records: List[TickRecord], who: str) -> float:
    values = [getattr(r, f"{who}_clearance_static") for r in records]
    return _finite_min(values)
