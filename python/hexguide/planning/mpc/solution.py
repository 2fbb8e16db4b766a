"""What one control cycle of the FC-MPC returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["MPCSolution"]


@dataclass
class MPCSolution:
    """The result of one control cycle.

    Attributes
    ----------
    command : (3,) first input `(vx, vy, wz)` to apply; always finite and within the limits.
    inputs : (Z, 3) planned inputs.
    states : (Z+1, 3) robot states rolled out exactly (eq. 12) from the current state.
    user : (Z+1, 2) user positions along the plan.
    slack : (2, Z) slacks (robot, user): the smallest with which the plan meets the exact
        barrier conditions of eq. 20 (soft mode); zeros where the mode has none.
    h_robot, h_user : (m, Z+1) exact barrier values of every given obstacle along the plan.
    status : "solved", "solved_inaccurate" (a step came from an inexact OSQP iterate accepted on
        its residual), "fallback_shifted" or "fallback_stop".
    solver_status : OSQP's status of the last pass ("" when OSQP did not run).
    fallback : True when the command is not a plan the SQP found and certified.
    fallback_reason : why, or "".
    found_by : how the plan was found: "sqp" (full QP steps), "shrunk_step" (the exact merit
        check shortened a step), "elastic" (a hard QP was infeasible or unsolved and the elastic
        restoration found the plan); for a fallback, its status.
    restoration : why the elastic restoration ran (the plain hard QP's status, or how far the
        starting plan broke an exact barrier), or "".
    violation : the largest violation (m) of the exact barrier conditions of eq. 20 over the
        whole horizon by the returned plan, for every given obstacle (hard mode; 0 in soft mode,
        where the slack absorbs it).
    iterations : OSQP iterations summed over the SQP passes.
    sqp_passes : QPs solved; steps : steps taken (at most sqp_passes).
    solve_time : OSQP solve time summed over passes (s).
    cycle_time : whole solve() call (s).
    kept_obstacles : indices of the obstacles that got QP rows.
    dropped_obstacles : how many were dropped because m > m_max.
    reference_padded : True when the reference was shorter than Z+1 rows and its last row held.
    cost : the eq. 22 cost of the returned plan on the exact problem (exact rollout, the slack
        above).
    """

    command: NDArray[np.float64]
    inputs: NDArray[np.float64]
    states: NDArray[np.float64]
    user: NDArray[np.float64]
    slack: NDArray[np.float64]
    h_robot: NDArray[np.float64]
    h_user: NDArray[np.float64]
    status: str
    solver_status: str
    fallback: bool
    fallback_reason: str
    iterations: int
    sqp_passes: int
    solve_time: float
    cycle_time: float
    kept_obstacles: NDArray[np.int64]
    dropped_obstacles: int
    reference_padded: bool
    cost: float
    found_by: str = "sqp"
    restoration: str = ""
    violation: float = 0.0
    steps: int = 0
