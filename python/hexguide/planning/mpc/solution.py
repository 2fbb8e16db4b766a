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
    slack : (2, Z) slacks (robot, user); zeros where the mode has none.
    h_robot, h_user : (m, Z+1) exact barrier values of every given obstacle along the plan.
    status : "solved", "solved_inaccurate", "fallback_shifted" or "fallback_stop".
    solver_status : OSQP's status of the last pass ("" when OSQP did not run).
    fallback : True when the command is not an accepted QP solution.
    fallback_reason : why, or "".
    iterations : OSQP iterations summed over the SQP passes.
    sqp_passes : passes run.
    solve_time : OSQP solve time summed over passes (s).
    cycle_time : whole solve() call (s).
    kept_obstacles : indices of the obstacles that got QP rows.
    dropped_obstacles : how many were dropped because m > m_max.
    reference_padded : True when the reference was shorter than Z+1 rows and its last row held.
    cost : the eq. 22 cost of the returned plan (exact dynamics).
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
