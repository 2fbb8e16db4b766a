"""Settings of the FC-MPC (paper eqs. 13, 15, 20, 22), validated once when created."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ... import _validation as v
from ..cbf import BARRIERS

__all__ = [
    "CBF_CONSTRAINTS",
    "CBF_MODES",
    "CONTACT_FLOORS",
    "SLACK_CLASSES",
    "USER_HEADINGS",
    "USER_MODELS",
    "MPCConfig",
]

_INF = np.inf
CBF_MODES = ("none", "robot", "robot_user")
CBF_CONSTRAINTS = ("soft", "hard")
USER_MODELS = ("trailer", "rigid")
USER_HEADINGS = ("held", "coupled")
SLACK_CLASSES = ("static_moving", "shared")
CONTACT_FLOORS = ("static_receding", "static", "all", "none")
# how much nearer (m) than now an obstacle's predicted centre may come and still count as
# receding (a track's jitter)
RECEDING_TOLERANCE = 0.05


def _weight(value: Any, name: str) -> Tuple[Tuple[float, ...], ...]:
    """A 3x3 symmetric positive semi-definite weight from a scalar, a diagonal or a matrix."""
    array = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    if array is None or array.dtype.kind not in "fiu":
        raise TypeError(f"{name} must be a scalar, a 3-vector or a 3x3 matrix of reals")
    if array.ndim == 0:
        matrix = float(array) * np.eye(3)
    elif array.shape == (3,):
        matrix = np.diag(array)
    elif array.shape == (3, 3):
        matrix = array.copy()
    else:
        raise ValueError(f"{name} must be a scalar, a 3-vector or a 3x3 matrix, got {array.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"{name} must be finite")
    if not np.allclose(matrix, matrix.T, atol=1e-12):
        raise ValueError(f"{name} must be symmetric")
    if np.linalg.eigvalsh(matrix).min() < -1e-12:
        raise ValueError(f"{name} must be positive semi-definite")
    return tuple(tuple(float(x) for x in row) for row in matrix)


@dataclass(frozen=True)
class MPCConfig:
    """Settings of the FC-MPC (eqs. 13, 20, 22). Weights take a scalar, a diagonal or a 3x3 matrix.

    Attributes
    ----------
    horizon : Z, number of steps.
    dt : step (s).
    Q, Q_terminal : stage and terminal route-tracking weights on `(x, y, theta)` (GN).
    R : force-compliance weight on `u_k - mu^k v_tgt` (FC).
    S : smoothness weight on `u_k - u_{k-1}`.
    mu : virtual damping in (0, 1).
    v_max, w_max : input bounds of eq. 15 (m/s, rad/s).
    a_max, alpha_max : optional acceleration bounds (m/s^2 on vx, vy; rad/s^2 on wz); None = off.
    beta : CBF decay rate in (0, 1].
    d_safe_robot, d_safe_user : safety distances (m).
    s : distance from the robot's centre to the user along a straight cane (m): the rigid
        model's cane length, and hinge_offset + cane_length of the trailer.
    user_model : where the barrier places the user (docs/mpc.md, "Where the user is"):
        "trailer" (default) pulls the user along the cane from a hinge `hinge_offset` behind the
        robot's centre, `cane_length = s - hinge_offset` behind it, from the measured cane
        angle; "rigid" is eq. 18 with the cane angle, the cane pivoting at the centre and the
        angle held over the horizon.
    hinge_offset : robot centre to the cane's hinge (m), below s (trailer only).
    cane_angle_max : trailer only, with the user's barrier on: the largest |cane angle| (rad)
        a plan may reach, so that the cane never jackknifes.
    d_user_robot : trailer only, with the user's barrier on: the smallest distance (m) between
        the robot's centre and its user's (the two footprints' radii and a margin). The
        trailer's user is at a distance from the centre that depends on the cane angle alone,
        so this is a further bound on the angle (`cane_bound`); at or beyond s (the distance
        on a straight cane) no angle meets it and the bound is 0.
    user_heading : trailer only, with the user's barrier on: how a QP sees the user's headings
        psi_k. "coupled" (default): QP variables tied to the robot's states by the linearised
        trailer equation, so that each step's user follows every earlier move of the hinge;
        "held": evaluated on the plan the pass linearises about and held, so the user moves
        with the robot through the hinge only (docs/mpc.md, "Where the user is").
    heading_step_max : with `user_heading="coupled"`: how far (rad) one QP may move each user
        heading from the plan it was linearised about (a trust region on the trailer, the most
        nonlinear part of the model; the SQP's next pass re-linearises).
    kappa_robot, kappa_user : slack weights kappa_1, kappa_2 of eq. 22 (soft mode); the user's
        is ten times the robot's, so the robot gives way first but not at any price
        (docs/mpc.md, "The slack prices").
    slack_classes : soft mode: "shared" (default) is the paper's one slack per agent and step
        for every obstacle; "static_moving" gives each agent two slacks per step, one shared by
        the obstacles that stand still over the horizon, one by those that move. With one
        shared slack, the slack that lets the robot yield inside a pedestrian's safety distance
        relaxes a wall's barrier by as much, for free (docs/mpc.md has why the split is not the
        default yet).
    static_slack_factor : the static obstacles' slack is priced `static_slack_factor` times the
        agent's kappa (walls give way only at a far higher price than people's margins).
    static_motion : an obstacle whose predicted centre moves at most this far (m) over the
        horizon (an elongated one: across its long axis) counts as static.
    contact_floor : soft mode: a floor under the soft barriers at contact, `h_{k+1} >= -(d_safe -
        radius - floor_margin)` for each agent, k = 0..Z-1, so that no slack can buy a contact
        (docs/mpc.md, "Contact floor"): under the barriers of "static" obstacles only, of the
        static ones and those that never come nearer the robot's position than now over the
        horizon ("static_receding": a post's fragments whose tracks drift away as the robot
        closes in, never a walker coming at the pair, whose barrier the slack is for), of "all"
        obstacles, or "none" (the default until the closed-loop regressions in docs/mpc.md are
        resolved).
        The rows have no slack; where the plan a pass starts from is already below the floor,
        they ask only that the step go no deeper, so the QP stays feasible.
    robot_radius, user_radius : the footprints' radii (m) the floor keeps off static obstacles.
    floor_margin : the floor's clearance (m) beyond the footprint.
    floor_weight : the SQP's merit price per metre below the floor (summed over the steps), so
        that a step check prefers the plan that climbs back to it.
    cbf : "none" (OA off), "robot" or "robot_user".
    cbf_constraint : "soft" (slack) or "hard" (no slack).
    barrier : the clearance the barrier rows measure: "distance" (the Euclidean distance to the
        ellipse, never more than the true clearance) or "paper" (eq. 19, for the ablation).
    m_max : obstacles the QP has rows for; the nearest are kept when more are given.
    cbf_margin : a constant back-off (m) added to every linearised CBF row on top of the margin
        the planner sizes itself from the solver's residual and the linearisation error
        (docs/mpc.md); 0 by default.
    cbf_tolerance : the largest violation (m) of an exact barrier condition, anywhere on the
        horizon, that a hard-mode plan may have and still be accepted.
    sqp_passes : maximum linearise-and-solve passes per cycle (>= 1).
    sqp_tol : a pass whose accepted step moves no input by more than this ends the cycle.
    sqp_merit_tol : so does a pass whose step lowers the exact merit by at most this fraction.
    sqp_iteration_budget : OSQP iterations a cycle may spend over all its passes; with the
        pass count it is the cycle's deadline, the same on an idle and on a loaded machine.
    sqp_cold_passes, sqp_cold_iteration_budget : the same for a cold cycle, the first after
        construction or `reset()`, which has no previous plan to start from (the larger of the
        two values applies).
    elastic_weight : price per metre of violation in the elastic QP of the feasibility
        restoration and in the hard-mode merit (an exact l1 penalty).
    stop_accel : decelerations (vx, vy, wz) of the fallback stop when no acceleration bounds are
        set; otherwise the bounds are used.
    osqp_* : OSQP settings (see docs/mpc.md); time limit in seconds, 0 = none (the default: a
        wall-clock limit makes the plan depend on the machine's load).
    osqp_accept_residual : an iterate stopped by the iteration cap or the time limit is still
        used (status "solved_inaccurate") when its primal residual is at most this; 0 = never.
    """

    horizon: int = 20
    dt: float = 0.1
    Q: Any = (1.0, 1.0, 0.2)
    Q_terminal: Any = (5.0, 5.0, 1.0)
    R: Any = (1.0, 1.0, 1.0)
    # The yaw rate's smoothness weight is ten times the others': it was raised for the rigid
    # cane, on which a quick turn swings the predicted user aside at once while the real user,
    # trailing on the hinge, does not follow; kept with the trailer model, whose tables were
    # measured with it (docs/results.md, "What limits q3", has the even weight's figures).
    S: Any = (0.2, 0.2, 2.0)
    mu: float = 0.9
    v_max: float = 0.6
    w_max: float = 1.0
    a_max: Optional[float] = None
    alpha_max: Optional[float] = None
    beta: float = 0.3
    d_safe_robot: float = 0.35
    d_safe_user: float = 0.3
    s: float = 0.9
    user_model: str = "trailer"
    hinge_offset: float = 0.3
    cane_angle_max: float = 1.2
    d_user_robot: float = 0.7
    user_heading: str = "coupled"
    heading_step_max: float = 0.2
    kappa_robot: float = 1.0e4
    kappa_user: float = 1.0e5
    slack_classes: str = "shared"
    static_slack_factor: float = 100.0
    static_motion: float = 0.3
    contact_floor: str = "none"
    robot_radius: float = 0.3
    user_radius: float = 0.25
    floor_margin: float = 0.03
    floor_weight: float = 1.0e5
    cbf: str = "robot_user"
    cbf_constraint: str = "soft"
    barrier: str = "distance"
    m_max: int = 10
    cbf_margin: float = 0.0
    cbf_tolerance: float = 5e-4
    sqp_passes: int = 10
    sqp_tol: float = 1e-4
    sqp_merit_tol: float = 1e-3
    sqp_iteration_budget: int = 2000
    sqp_cold_passes: int = 20
    sqp_cold_iteration_budget: int = 5000
    elastic_weight: float = 100.0
    stop_accel: Tuple[float, float, float] = (1.0, 1.0, 2.0)
    osqp_eps_abs: float = 1e-4
    osqp_eps_rel: float = 1e-3
    osqp_max_iter: int = 1000
    osqp_time_limit: float = 0.0
    osqp_polish: bool = False
    osqp_rho: float = 0.1
    osqp_alpha: float = 1.8
    osqp_accept_residual: float = 1e-3
    osqp_scaling: int = 0

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "horizon", v.integer_at_least(self.horizon, "horizon", 1))
        put(self, "dt", v.positive(self.dt, "dt"))
        for name in ("Q", "Q_terminal", "R", "S"):
            put(self, name, _weight(getattr(self, name), name))
        put(self, "mu", v.in_interval(self.mu, "mu", 0.0, 1.0, True, True))
        put(self, "v_max", v.positive(self.v_max, "v_max"))
        put(self, "w_max", v.positive(self.w_max, "w_max"))
        if self.a_max is not None:
            put(self, "a_max", v.positive(self.a_max, "a_max"))
        if self.alpha_max is not None:
            put(self, "alpha_max", v.positive(self.alpha_max, "alpha_max"))
        put(self, "beta", v.in_interval(self.beta, "beta", 0.0, 1.0, True, False))
        put(self, "d_safe_robot", v.non_negative(self.d_safe_robot, "d_safe_robot"))
        put(self, "d_safe_user", v.non_negative(self.d_safe_user, "d_safe_user"))
        put(self, "s", v.positive(self.s, "s"))
        if self.user_model not in USER_MODELS:
            raise ValueError(f"user_model must be one of {USER_MODELS}, got {self.user_model!r}")
        put(self, "hinge_offset", v.non_negative(self.hinge_offset, "hinge_offset"))
        if self.hinge_offset >= self.s:
            raise ValueError(
                f"hinge_offset must be below s (the cane is s - hinge_offset), "
                f"got {self.hinge_offset} >= {self.s}"
            )
        put(
            self,
            "cane_angle_max",
            v.in_interval(self.cane_angle_max, "cane_angle_max", 0.0, np.pi, True, False),
        )
        put(self, "d_user_robot", v.non_negative(self.d_user_robot, "d_user_robot"))
        if self.user_heading not in USER_HEADINGS:
            raise ValueError(
                f"user_heading must be one of {USER_HEADINGS}, got {self.user_heading!r}"
            )
        put(self, "heading_step_max", v.positive(self.heading_step_max, "heading_step_max"))
        put(self, "kappa_robot", v.positive(self.kappa_robot, "kappa_robot"))
        put(self, "kappa_user", v.positive(self.kappa_user, "kappa_user"))
        if self.slack_classes not in SLACK_CLASSES:
            raise ValueError(
                f"slack_classes must be one of {SLACK_CLASSES}, got {self.slack_classes!r}"
            )
        put(
            self,
            "static_slack_factor",
            v.positive(self.static_slack_factor, "static_slack_factor"),
        )
        put(self, "static_motion", v.non_negative(self.static_motion, "static_motion"))
        if self.contact_floor not in CONTACT_FLOORS:
            raise ValueError(
                f"contact_floor must be one of {CONTACT_FLOORS}, got {self.contact_floor!r}"
            )
        put(self, "robot_radius", v.non_negative(self.robot_radius, "robot_radius"))
        put(self, "user_radius", v.non_negative(self.user_radius, "user_radius"))
        put(self, "floor_margin", v.non_negative(self.floor_margin, "floor_margin"))
        put(self, "floor_weight", v.positive(self.floor_weight, "floor_weight"))
        if self.cbf not in CBF_MODES:
            raise ValueError(f"cbf must be one of {CBF_MODES}, got {self.cbf!r}")
        if self.barrier not in BARRIERS:
            raise ValueError(f"barrier must be one of {BARRIERS}, got {self.barrier!r}")
        if self.cbf_constraint not in CBF_CONSTRAINTS:
            raise ValueError(
                f"cbf_constraint must be one of {CBF_CONSTRAINTS}, got {self.cbf_constraint!r}"
            )
        put(self, "m_max", v.integer_at_least(self.m_max, "m_max", 0))
        put(self, "cbf_margin", v.non_negative(self.cbf_margin, "cbf_margin"))
        put(self, "cbf_tolerance", v.positive(self.cbf_tolerance, "cbf_tolerance"))
        put(self, "sqp_passes", v.integer_at_least(self.sqp_passes, "sqp_passes", 1))
        put(self, "sqp_tol", v.non_negative(self.sqp_tol, "sqp_tol"))
        put(self, "sqp_merit_tol", v.non_negative(self.sqp_merit_tol, "sqp_merit_tol"))
        put(
            self,
            "sqp_iteration_budget",
            v.integer_at_least(self.sqp_iteration_budget, "sqp_iteration_budget", 1),
        )
        put(self, "sqp_cold_passes", v.integer_at_least(self.sqp_cold_passes, "sqp_cold_passes", 1))
        put(
            self,
            "sqp_cold_iteration_budget",
            v.integer_at_least(self.sqp_cold_iteration_budget, "sqp_cold_iteration_budget", 1),
        )
        put(self, "elastic_weight", v.positive(self.elastic_weight, "elastic_weight"))
        stop = v.real_array(self.stop_accel, "stop_accel", shape=(3,), allow_nonfinite=False)
        if np.any(stop <= 0):
            raise ValueError("stop_accel entries must be > 0")
        put(self, "stop_accel", tuple(float(x) for x in stop))
        put(self, "osqp_eps_abs", v.positive(self.osqp_eps_abs, "osqp_eps_abs"))
        put(self, "osqp_eps_rel", v.non_negative(self.osqp_eps_rel, "osqp_eps_rel"))
        put(self, "osqp_max_iter", v.integer_at_least(self.osqp_max_iter, "osqp_max_iter", 1))
        put(self, "osqp_time_limit", v.non_negative(self.osqp_time_limit, "osqp_time_limit"))
        if not isinstance(self.osqp_polish, bool):
            raise TypeError("osqp_polish must be a bool")
        put(self, "osqp_rho", v.positive(self.osqp_rho, "osqp_rho"))
        put(self, "osqp_alpha", v.in_interval(self.osqp_alpha, "osqp_alpha", 0.0, 2.0, True, True))
        put(self, "osqp_scaling", v.integer_at_least(self.osqp_scaling, "osqp_scaling", 0))
        put(
            self,
            "osqp_accept_residual",
            v.non_negative(self.osqp_accept_residual, "osqp_accept_residual"),
        )

    @classmethod
    def for_functions(cls, fc: bool, gn: bool, oa: bool, **overrides: Any) -> MPCConfig:
        """The Table II switches: FC off zeroes R, GN off zeroes Q and Q', OA off drops the CBFs."""
        config = cls(**overrides)
        changes: Dict[str, Any] = {}
        if not fc:
            changes["R"] = 0.0
        if not gn:
            changes["Q"] = 0.0
            changes["Q_terminal"] = 0.0
        if not oa:
            changes["cbf"] = "none"
        return replace(config, **changes)

    @property
    def agents(self) -> int:
        """How many barrier families the QP holds: 0, 1 (robot) or 2 (robot and user)."""
        return {"none": 0, "robot": 1, "robot_user": 2}[self.cbf]

    @property
    def cane_length(self) -> float:
        """The trailer's hinge-to-user length `s - hinge_offset` (m)."""
        return self.s - self.hinge_offset

    @property
    def trailer(self) -> bool:
        return self.user_model == "trailer"

    @property
    def cane_bound(self) -> float:
        """The trailer's |cane angle| limit (rad): `cane_angle_max`, or less where the user
        would come closer than `d_user_robot` to the robot's centre. That distance is
        `sqrt(o^2 + L^2 + 2 o L cos phi)` (hinge offset o, cane length L), falling with |phi|."""
        o, length = self.hinge_offset, self.cane_length
        if o == 0.0:
            # the distance is L = s at every angle
            return self.cane_angle_max if self.d_user_robot < self.s else 0.0
        cos_min = (self.d_user_robot**2 - o * o - length * length) / (2.0 * o * length)
        contact = float(np.arccos(np.clip(cos_min, -1.0, 1.0)))
        return min(self.cane_angle_max, contact)

    @property
    def cane_rows(self) -> bool:
        """The QP holds the cane angle rows: the trailer with the user's barrier on."""
        return self.trailer and self.agents == 2

    @property
    def heading_variables(self) -> bool:
        """The QP holds the user's headings as variables (the coupled trailer)."""
        return self.cane_rows and self.user_heading == "coupled"

    @property
    def soft(self) -> bool:
        return self.cbf_constraint == "soft" and self.agents > 0

    @property
    def floor_rows(self) -> bool:
        """The soft QP holds the contact floor's rows under the static obstacles' barriers."""
        return self.soft and self.contact_floor != "none"

    def floor_obstacles(
        self, obs: NDArray[np.float64], position: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Which of the obstacles (m, Z+1, 5) have contact floor rows, the robot at `position`
        (x, y) now."""
        if self.contact_floor == "all":
            return np.ones(obs.shape[0], dtype=bool)
        static = self.static_obstacles(obs)
        if self.contact_floor == "static_receding" and obs.shape[0]:
            reach = np.hypot(obs[:, :, 0] - position[0], obs[:, :, 1] - position[1])
            static |= reach.min(axis=1) >= reach[:, 0] - RECEDING_TOLERANCE
        return static

    def floor_depths(self) -> NDArray[np.float64]:
        """Per agent, how far below zero the floor lets h go on a static obstacle (m):
        `d_safe - radius - floor_margin` (negative: the floor is above the barrier's zero)."""
        depths = np.array(
            [
                self.d_safe_robot - self.robot_radius - self.floor_margin,
                self.d_safe_user - self.user_radius - self.floor_margin,
            ]
        )
        return depths[: self.agents]

    @property
    def slack_kinds(self) -> int:
        """Slack variables per agent and step in soft mode: 2 (static, moving) or 1."""
        return 2 if self.slack_classes == "static_moving" else 1

    def slack_weights(self) -> NDArray[np.float64]:
        """The price of each slack block of the soft QP, in its order: the agents' moving (or
        only) slacks, then with two kinds the agents' static slacks."""
        kappa = np.array([self.kappa_robot, self.kappa_user][: self.agents])
        if self.slack_kinds == 2:
            kappa = np.concatenate([kappa, self.static_slack_factor * kappa])
        return kappa

    def static_obstacles(self, obs: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Which of the obstacles (m, Z+1, 5) stand still over the horizon: their predicted
        centres move at most `static_motion`, and an elongated one (axes 2:1 or more) only
        across its long axis. A wall's centre slides along the wall as more or less of it comes
        into view, and its track takes that for motion; across itself a wall does not move."""
        if obs.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        moved = obs[:, :, :2] - obs[:, :1, :2]
        a, b, theta = obs[:, 0, 2], obs[:, 0, 3], obs[:, 0, 4]
        # the direction across the long axis
        across = np.where(a >= b, theta + 0.5 * np.pi, theta)
        normal = np.stack([np.cos(across), np.sin(across)], axis=-1)[:, None, :]
        sideways = np.abs((moved * normal).sum(axis=-1))
        whole = np.hypot(moved[..., 0], moved[..., 1])
        elongated = (np.maximum(a, b) >= 2.0 * np.minimum(a, b))[:, None]
        return np.max(np.where(elongated, sideways, whole), axis=1) <= self.static_motion

    @property
    def fc_on(self) -> bool:
        return bool(np.any(np.asarray(self.R)))

    @property
    def gn_on(self) -> bool:
        return bool(np.any(np.asarray(self.Q)) or np.any(np.asarray(self.Q_terminal)))

    def input_bounds(self) -> NDArray[np.float64]:
        return np.array([self.v_max, self.v_max, self.w_max])

    def accel_bounds(self) -> Optional[NDArray[np.float64]]:
        """Per-axis |u_k - u_{k-1}| / dt limit, inf on an axis without a bound; None if none."""
        if self.a_max is None and self.alpha_max is None:
            return None
        lin = _INF if self.a_max is None else self.a_max
        ang = _INF if self.alpha_max is None else self.alpha_max
        return np.array([lin, lin, ang])
