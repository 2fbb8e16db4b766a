"""Force-compliance MPC with robot-user control barrier functions on OSQP (paper eqs. 12-23).

One QP per SQP pass over `z = (u_0..u_{Z-1}, x_1..x_Z, delta)`: the kinematics of eq. 12 and the
CBF rows of eq. 20 are linearised about the shifted previous solution (rolled out exactly from the
current state), the cost of eq. 22 is quadratic and constant. OSQP is set up once per
configuration with the sparsity pattern sized for `m_max` obstacles; each cycle writes new values
into `Ax`, `q`, `l`, `u` through index maps built at set-up, and warm-starts from the shifted
previous primal and dual solution. See docs/mpc.md for the formulation as implemented.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from . import _validation as v
from .cbf import _robot_cbf, _user_cbf

try:  # the C++ kernels of the barrier evaluation; numpy gives the same numbers, slower
    from ._core import mpc_cbf as _core_cbf
    from ._core import mpc_cbf_rows as _core_cbf_rows
except ImportError:  # pragma: no cover - only without the built extension
    _core_cbf = None
    _core_cbf_rows = None

__all__ = ["FCMPC", "MPCConfig", "MPCSolution", "rollout"]

CBF_MODES = ("none", "robot", "robot_user")
CBF_CONSTRAINTS = ("soft", "hard")
_INF = np.inf
# OSQP's infinity: bounds are stored clamped to it so that each cycle's update skips the clamp
_OSQP_INF = float(osqp.constant("OSQP_INFTY"))
_SOLVED = osqp.SolverStatus.OSQP_SOLVED
_INEXACT = (
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED,
    osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED,
)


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
    s : cane length from the robot's centre to the user's grasp (m).
    kappa_robot, kappa_user : slack weights kappa_1, kappa_2 of eq. 22 (soft mode).
    cbf : "none" (OA off), "robot" or "robot_user".
    cbf_constraint : "soft" (slack) or "hard" (no slack).
    m_max : obstacles the QP has rows for; the nearest are kept when more are given.
    cbf_margin : every linearised CBF row is tightened by this (m), a back-off that absorbs the
        solver tolerance and the linearisation error of one step.
    sqp_passes : maximum linearise-and-solve passes per cycle (>= 1).
    sqp_tol : a pass that moves no input by more than this ends the cycle early.
    stop_accel : decelerations (vx, vy, wz) of the fallback stop when no acceleration bounds are
        set; otherwise the bounds are used.
    osqp_* : OSQP settings (see docs/mpc.md); time limit in seconds, 0 = none.
    osqp_accept_residual : an iterate stopped by the iteration cap or the time limit is still
        used (status "solved_inaccurate") when its primal residual is at most this; 0 = never.
    """

    horizon: int = 20
    dt: float = 0.1
    Q: Any = (1.0, 1.0, 0.2)
    Q_terminal: Any = (5.0, 5.0, 1.0)
    R: Any = (1.0, 1.0, 1.0)
    S: Any = (0.2, 0.2, 0.2)
    mu: float = 0.9
    v_max: float = 0.6
    w_max: float = 1.0
    a_max: Optional[float] = None
    alpha_max: Optional[float] = None
    beta: float = 0.3
    d_safe_robot: float = 0.35
    d_safe_user: float = 0.3
    s: float = 0.9
    kappa_robot: float = 1.0e3
    kappa_user: float = 1.0e5
    cbf: str = "robot_user"
    cbf_constraint: str = "soft"
    m_max: int = 10
    cbf_margin: float = 2e-3
    sqp_passes: int = 1
    sqp_tol: float = 1e-4
    stop_accel: Tuple[float, float, float] = (1.0, 1.0, 2.0)
    osqp_eps_abs: float = 1e-4
    osqp_eps_rel: float = 1e-3
    osqp_max_iter: int = 2000
    osqp_time_limit: float = 0.01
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
        put(self, "kappa_robot", v.positive(self.kappa_robot, "kappa_robot"))
        put(self, "kappa_user", v.positive(self.kappa_user, "kappa_user"))
        if self.cbf not in CBF_MODES:
            raise ValueError(f"cbf must be one of {CBF_MODES}, got {self.cbf!r}")
        if self.cbf_constraint not in CBF_CONSTRAINTS:
            raise ValueError(
                f"cbf_constraint must be one of {CBF_CONSTRAINTS}, got {self.cbf_constraint!r}"
            )
        put(self, "m_max", v.integer_at_least(self.m_max, "m_max", 0))
        put(self, "cbf_margin", v.non_negative(self.cbf_margin, "cbf_margin"))
        put(self, "sqp_passes", v.integer_at_least(self.sqp_passes, "sqp_passes", 1))
        put(self, "sqp_tol", v.non_negative(self.sqp_tol, "sqp_tol"))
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
    def soft(self) -> bool:
        return self.cbf_constraint == "soft" and self.agents > 0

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


def rollout(
    state: NDArray[np.float64], inputs: NDArray[np.float64], dt: float
) -> NDArray[np.float64]:
    """States x_0..x_Z of eq. 12 from `state` (3,) under `inputs` (Z, 3); shape (Z+1, 3).

    The heading does not depend on the position, so the recursion unrolls into cumulative sums:
    theta_k = theta_0 + dt sum(w), p_{k+1} = p_k + dt R(theta_k) (vx, vy)."""
    z = inputs.shape[0]
    out = np.empty((z + 1, 3))
    out[0] = state
    theta = np.empty(z + 1)
    theta[0] = state[2]
    np.cumsum(inputs[:, 2] * dt, out=theta[1:])
    theta[1:] += state[2]
    c = np.cos(theta[:z])
    s = np.sin(theta[:z])
    vx = inputs[:, 0]
    vy = inputs[:, 1]
    np.cumsum(dt * (c * vx - s * vy), out=out[1:, 0])
    np.cumsum(dt * (s * vx + c * vy), out=out[1:, 1])
    out[1:, 0] += state[0]
    out[1:, 1] += state[1]
    out[:, 2] = theta
    return out


def _barrier(
    states: NDArray[np.float64],
    obs: NDArray[np.float64],
    d_safe: float,
    user: bool,
    s: float,
    phi: float,
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """h (m, T) and its gradient (m, T, 3) for states (T, 3) against obstacles (m, T, 5)."""
    if _core_cbf is not None:
        return _core_cbf(states, obs, d_safe, user, s, phi)
    if user:
        return _user_cbf(states[None], obs, d_safe, s, phi)
    return _robot_cbf(states[None], obs, d_safe)


def _cbf_rows(
    x_bar: NDArray[np.float64],
    obs: NDArray[np.float64],
    d_safe: float,
    user: bool,
    cfg: MPCConfig,
    phi: float,
    slots: int,
    next_out: NDArray[np.float64],
    prev_out: NDArray[np.float64],
    lower_out: NDArray[np.float64],
) -> None:
    """Write one agent's linearised eq. 20 rows (coefficients of x_{k+1} and x_k, lower bounds)
    for the first obstacles into flat views of the QP data; unused slots get zeros and -inf."""
    if _core_cbf_rows is not None:
        _core_cbf_rows(
            x_bar,
            obs,
            d_safe,
            user,
            cfg.s,
            phi,
            cfg.beta,
            cfg.cbf_margin,
            _OSQP_INF,
            slots,
            next_out,
            prev_out,
            lower_out,
        )
        return
    z = x_bar.shape[0] - 1
    width = 3 if user else 2
    m_act = obs.shape[0]
    beta1 = 1.0 - cfg.beta
    nxt = next_out.reshape(slots, z, width)
    prv = prev_out.reshape(slots, z - 1, width)
    lo = lower_out.reshape(slots, z)
    nxt[m_act:] = 0.0
    prv[m_act:] = 0.0
    lo[m_act:] = -_OSQP_INF
    if not m_act:
        return
    h, g = _barrier(x_bar, obs, d_safe, user, cfg.s, phi)
    g = g[..., :width]
    gx = (g * x_bar[:, :width]).sum(axis=-1)  # G_k . x_bar_k, (m, z+1)
    nxt[:m_act] = g[:, 1:]
    prv[:m_act] = -beta1 * g[:, 1:z]
    bound = gx[:, 1:] - h[:, 1:] + cfg.cbf_margin
    bound[:, 0] += beta1 * h[:, 0]
    bound[:, 1:] += beta1 * (h[:, 1:z] - gx[:, 1:z])
    lo[:m_act] = bound


def _to_frame(
    poses: NDArray[np.float64], origin: NDArray[np.float64], heading: float, c: float, s: float
) -> NDArray[np.float64]:
    """World poses (n, 3) in the frame at `origin` rotated by `heading`."""
    out = np.empty_like(poses)
    rx = poses[:, 0] - origin[0]
    ry = poses[:, 1] - origin[1]
    out[:, 0] = c * rx + s * ry
    out[:, 1] = c * ry - s * rx
    out[:, 2] = poses[:, 2] - heading
    return out


def _from_frame(
    points: NDArray[np.float64], origin: NDArray[np.float64], heading: float, c: float, s: float
) -> NDArray[np.float64]:
    """The inverse of `_to_frame` for poses (n, 3) or points (n, 2)."""
    out = np.empty_like(points)
    out[:, 0] = origin[0] + c * points[:, 0] - s * points[:, 1]
    out[:, 1] = origin[1] + s * points[:, 0] + c * points[:, 1]
    if points.shape[1] == 3:
        out[:, 2] = points[:, 2] + heading
    return out


def _wrap(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _as_slice(slots: NDArray[np.int64]) -> slice:
    """The slice equal to a block of consecutive slots (as `_Pattern.add` hands them out)."""
    flat = slots.ravel()
    if flat.size == 0:
        return slice(0, 0)
    start = int(flat[0])
    if not np.array_equal(flat, np.arange(start, start + flat.size)):
        raise RuntimeError("pattern block is not contiguous")
    return slice(start, start + flat.size)


class _Pattern:
    """COO slots of a sparse matrix collected block by block, and the map into CSC order."""

    def __init__(self, shape: Tuple[int, int]) -> None:
        self.shape = shape
        self.rows: List[NDArray[np.int64]] = []
        self.cols: List[NDArray[np.int64]] = []
        self.count = 0

    def add(self, rows: Any, cols: Any) -> NDArray[np.int64]:
        rows, cols = np.broadcast_arrays(np.asarray(rows, dtype=np.int64), np.asarray(cols))
        slots = self.count + np.arange(rows.size, dtype=np.int64).reshape(rows.shape)
        self.rows.append(rows.ravel())
        self.cols.append(np.asarray(cols, dtype=np.int64).ravel())
        self.count += rows.size
        return slots

    def finish(self) -> Tuple[sp.csc_matrix, NDArray[np.int64]]:
        rows = np.concatenate(self.rows) if self.rows else np.zeros(0, dtype=np.int64)
        cols = np.concatenate(self.cols) if self.cols else np.zeros(0, dtype=np.int64)
        ids = np.arange(1, self.count + 1, dtype=np.float64)
        matrix = sp.csc_matrix((ids, (rows, cols)), shape=self.shape)
        matrix.sort_indices()
        if matrix.nnz != self.count:
            raise RuntimeError("duplicate entries in the constraint pattern")
        order = (matrix.data - 1).astype(np.int64)  # CSC position -> COO slot
        matrix.data = np.ones(self.count)
        return matrix, order


class FCMPC:
    """The FC-MPC local planner. One instance per configuration; `solve()` once per cycle.

    Parameters
    ----------
    config : MPCConfig (defaults if None).
    """

    def __init__(self, config: Optional[MPCConfig] = None) -> None:
        if config is None:
            config = MPCConfig()
        if not isinstance(config, MPCConfig):
            raise TypeError(f"config must be an MPCConfig, got {type(config).__name__}")
        self.config = config
        self._build()
        self.reset()

    # ---------------------------------------------------------------- set-up
    def _build(self) -> None:
        cfg = self.config
        z = cfg.horizon
        n_agents = cfg.agents
        m = cfg.m_max if n_agents else 0
        nd = n_agents * z if cfg.soft else 0
        self._nu, self._nx, self._nd = 3 * z, 3 * z, nd
        n = 6 * z + nd
        self._n = n
        ox = 3 * z  # offset of x_1
        od = 6 * z
        accel = cfg.accel_bounds()
        self._accel = accel
        self._ubound = cfg.input_bounds()
        ks = np.arange(z)

        # rows
        r_dyn = 0
        r_ub = r_dyn + 3 * z
        r_acc = r_ub + 3 * z
        n_acc = 3 * z if accel is not None else 0
        r_slk = r_acc + n_acc
        r_cbf = r_slk + nd
        n_cbf = n_agents * m * z
        n_rows = r_cbf + n_cbf
        self._rows = dict(dyn=r_dyn, ub=r_ub, acc=r_acc, slk=r_slk, cbf=r_cbf, n=n_rows)
        self._m = m
        pat = _Pattern((n_rows, n))

        # dynamics: x_{k+1} - A_k x_k - B_k u_k = c_k (x_0 is data)
        dyn_row = r_dyn + 3 * ks[:, None] + np.arange(3)[None, :]  # (z, 3)
        self._s_xnext = pat.add(dyn_row, ox + 3 * ks[:, None] + np.arange(3)[None, :])
        k1 = ks[1:]
        self._s_xprev = pat.add(
            r_dyn + 3 * k1[:, None] + np.arange(3)[None, :],
            ox + 3 * (k1[:, None] - 1) + np.arange(3)[None, :],
        )
        self._s_xth = pat.add(
            r_dyn + 3 * k1[:, None] + np.arange(2)[None, :], ox + 3 * (k1[:, None] - 1) + 2
        )  # (z-1, 2)
        b_rows = np.array([0, 0, 1, 1, 2])
        b_cols = np.array([0, 1, 0, 1, 2])
        self._s_b = pat.add(
            r_dyn + 3 * ks[:, None] + b_rows[None, :], 3 * ks[:, None] + b_cols[None, :]
        )  # (z, 5)

        # input bounds
        self._s_ub = pat.add(r_ub + np.arange(3 * z), np.arange(3 * z))
        # acceleration bounds: u_k - u_{k-1}
        if accel is not None:
            self._s_acc_cur = pat.add(r_acc + np.arange(3 * z), np.arange(3 * z))
            self._s_acc_prev = pat.add(r_acc + np.arange(3, 3 * z), np.arange(3 * z - 3))
        # slack >= 0
        if nd:
            self._s_slk = pat.add(r_slk + np.arange(nd), od + np.arange(nd))

        # CBF rows, ordered (agent, obstacle, k)
        self._cbf_slots: List[Dict[str, NDArray[np.int64]]] = []
        for agent in range(n_agents):
            ncol = 2 if agent == 0 else 3
            base = r_cbf + agent * m * z
            rows = base + np.arange(m)[:, None] * z + ks[None, :]  # (m, z)
            cols_next = ox + 3 * ks[None, :, None] + np.arange(ncol)[None, None, :]
            slots = {
                "next": pat.add(rows[:, :, None], np.broadcast_to(cols_next, (m, z, ncol))),
                "prev": pat.add(
                    rows[:, 1:, None],
                    np.broadcast_to(
                        ox + 3 * (ks[None, 1:, None] - 1) + np.arange(ncol)[None, None, :],
                        (m, z - 1, ncol),
                    ),
                ),
            }
            if nd:
                slots["slack"] = pat.add(
                    rows, np.broadcast_to(od + agent * z + ks[None, :], (m, z))
                )
            self._cbf_slots.append(slots)

        # every block got consecutive slots: per-cycle writes are slice copies, not scatters
        self._sl_b = _as_slice(self._s_b)
        self._sl_xth = _as_slice(self._s_xth)
        self._sl_cbf = [(_as_slice(c["next"]), _as_slice(c["prev"])) for c in self._cbf_slots]
        a_pattern, self._a_order = pat.finish()
        self._a_values = np.zeros(pat.count)
        # constant entries
        self._a_values[self._s_xnext] = 1.0
        self._a_values[self._s_xprev] = -1.0
        self._a_values[self._s_ub] = 1.0
        if accel is not None:
            self._a_values[self._s_acc_cur] = 1.0
            self._a_values[self._s_acc_prev] = -1.0
        if nd:
            self._a_values[self._s_slk] = 1.0
            for slots in self._cbf_slots:
                self._a_values[slots["slack"]] = 1.0
        self._b_const = np.array([0.0, 0.0, 0.0, 0.0, -cfg.dt])

        # bounds (constant parts)
        self._l = np.zeros(n_rows)
        self._u = np.zeros(n_rows)
        ub = np.tile(cfg.input_bounds(), z)
        self._l[r_ub : r_ub + 3 * z] = -ub
        self._u[r_ub : r_ub + 3 * z] = ub
        if accel is not None:
            step = np.tile(accel * cfg.dt, z)
            self._l[r_acc : r_acc + 3 * z] = -step
            self._u[r_acc : r_acc + 3 * z] = step
        if nd:
            self._l[r_slk : r_slk + nd] = 0.0
            self._u[r_slk : r_slk + nd] = _OSQP_INF
        self._l[r_cbf:] = -_OSQP_INF
        self._u[r_cbf:] = _OSQP_INF
        np.clip(self._l, -_OSQP_INF, _OSQP_INF, out=self._l)
        np.clip(self._u, -_OSQP_INF, _OSQP_INF, out=self._u)
        # per-cycle work buffers (the cycle allocates as little as it can)
        self._x_warm = np.zeros(n)
        self._b_buf = np.empty((z, 5))
        self._b_buf[:, 4] = -cfg.dt
        self._acc_step = None if accel is None else np.minimum(accel * cfg.dt, _OSQP_INF)

        # cost: 0.5 z'Pz + q'z with P = 2 W
        qm = np.asarray(cfg.Q)
        qt = np.asarray(cfg.Q_terminal)
        rm = np.asarray(cfg.R)
        sm = np.asarray(cfg.S)
        x_blocks = [qm] * (z - 1) + [qt]
        p_x = sp.block_diag(x_blocks, format="csc")
        tri = sp.diags([np.full(z, 2.0), np.full(z - 1, -1.0), np.full(z - 1, -1.0)], [0, 1, -1])
        tri = sp.lil_matrix(tri)
        tri[z - 1, z - 1] = 1.0  # u_{Z-1} appears in one difference only
        p_u = sp.kron(sp.eye(z), rm) + sp.kron(tri, sm)
        blocks = [p_u, p_x]
        if nd:
            kappa = [cfg.kappa_robot] * z + ([cfg.kappa_user] * z if n_agents == 2 else [])
            blocks.append(sp.diags(kappa))
        p_full = 2.0 * sp.block_diag(blocks, format="csc")
        self._p = sp.triu(p_full, format="csc")
        self._q = np.zeros(n)
        self._rm, self._sm, self._qm, self._qt = rm, sm, qm, qt
        self._mu_pow = cfg.mu ** np.arange(z)
        self._xw = np.stack(x_blocks)  # (z, 3, 3) weights of x_1..x_Z

        self._solver = osqp.OSQP()
        settings = dict(
            verbose=False,
            eps_abs=cfg.osqp_eps_abs,
            eps_rel=cfg.osqp_eps_rel,
            max_iter=cfg.osqp_max_iter,
            polishing=cfg.osqp_polish,
            warm_starting=True,
            rho=cfg.osqp_rho,
            alpha=cfg.osqp_alpha,
            adaptive_rho=True,
            check_termination=5,
            scaling=cfg.osqp_scaling,
            time_limit=cfg.osqp_time_limit if cfg.osqp_time_limit > 0 else 1e10,
        )
        self._settings = settings
        self._a_pattern = a_pattern
        a_setup = a_pattern.copy()
        a_setup.data = self._a_values[self._a_order] + (self._a_values[self._a_order] == 0.0)
        self._solver.setup(self._p, self._q, a_setup, self._l, self._u, **settings)
        # the compiled solver behind osqp.OSQP: calling it directly skips the wrapper's per-call
        # copies, clamps and result namespaces (osqp-python 1.x); the wrapper is the fallback
        ext = getattr(self._solver, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "warm_start", "solve", "info", "solution")
        self._ext = ext if ext is not None and all(hasattr(ext, a) for a in needed) else None
        self._row_shift = self._dual_shift_map()

    def _dual_shift_map(self) -> NDArray[np.int64]:
        """For each constraint row, the row of the same constraint one step later (itself at
        the last step)."""
        z = self.config.horizon
        r = self._rows
        shift = np.arange(r["n"])

        def per_k(start: int, count: int, width: int) -> None:
            idx = start + np.arange(count * width).reshape(count, width)
            shift[idx[:-1].ravel()] = idx[1:].ravel()

        per_k(r["dyn"], z, 3)
        per_k(r["ub"], z, 3)
        if self._accel is not None:
            per_k(r["acc"], z, 3)
        if self._nd:
            for agent in range(self._nd // z):
                per_k(r["slk"] + agent * z, z, 1)
        if self._m:
            for block in range(self.config.agents * self._m):
                per_k(r["cbf"] + block * z, z, 1)
        return shift

    def reset(self) -> None:
        """Forget the previous plan (the next cycle starts from rest, cold)."""
        self._plan: Optional[NDArray[np.float64]] = None
        self._plan_slack = np.zeros(max(self._nd, 0))
        self._last_y: Optional[NDArray[np.float64]] = None
        self._last_command = np.zeros(3)

    @property
    def last_command(self) -> NDArray[np.float64]:
        """The command returned by the previous cycle (assumed applied); zeros after reset."""
        return self._last_command.copy()

    # ---------------------------------------------------------------- input checks
    def _inputs(
        self,
        state: Any,
        v_tgt: Any,
        reference: Any,
        obstacles: Any,
        cane_angle: Any,
        u_prev: Any,
    ) -> Tuple[Any, ...]:
        cfg = self.config
        z = cfg.horizon
        x0 = v.real_array(state, "state", shape=(3,), allow_nonfinite=False)
        vt = v.real_array(v_tgt, "v_tgt", shape=(3,), allow_nonfinite=False)
        padded = False
        if reference is None:
            if cfg.gn_on:
                raise ValueError("reference is required when Q or Q_terminal is non-zero (GN on)")
            ref = np.zeros((z + 1, 3))
        else:
            ref = v.real_array(reference, "reference", shape=(None, 3), allow_nonfinite=False)
            if ref.shape[0] == 0:
                raise ValueError("reference must have at least one row")
            if ref.shape[0] < z + 1:
                ref = np.concatenate([ref, np.repeat(ref[-1:], z + 1 - ref.shape[0], axis=0)])
                padded = True
            ref = ref[: z + 1]
        if obstacles is None:
            obs = np.zeros((0, z + 1, 5))
        else:
            obs = v.real_array(obstacles, "obstacles", allow_nonfinite=False)
            if obs.ndim == 2 and obs.shape[1] == 5:
                obs = np.repeat(obs[:, None, :], z + 1, axis=1)
            if obs.ndim != 3 or obs.shape[1:] != (z + 1, 5):
                raise ValueError(
                    f"obstacles must have shape (m, {z + 1}, 5) (or (m, 5) for static ones), "
                    f"got {obs.shape}"
                )
            if np.any(obs[..., 2] <= 0) or np.any(obs[..., 3] <= 0):
                raise ValueError("obstacles semi-axes a and b must be > 0")
        phi = 0.0 if cane_angle is None else v.finite(cane_angle, "cane_angle")
        if u_prev is None:
            up = self._last_command.copy()
        else:
            up = v.real_array(u_prev, "u_prev", shape=(3,), allow_nonfinite=False)
        up = np.clip(up, -self._ubound, self._ubound)
        return x0, vt, ref, padded, obs, phi, up

    # ---------------------------------------------------------------- the cycle
    def solve(
        self,
        state: Any,
        v_tgt: Any,
        reference: Any = None,
        obstacles: Any = None,
        cane_angle: Optional[float] = None,
        u_prev: Any = None,
    ) -> MPCSolution:
        """Plan one cycle.

        Parameters
        ----------
        state : (3,) robot pose `(x, y, theta)`.
        v_tgt : (3,) force-compliance velocity `(vx, vy, wz)` (zeros when the user applies none).
        reference : (n, 3) route reference `x^d_k` for k = 0..Z (row 0 is now); fewer than Z+1
            rows hold the last one, more are ignored; None only when GN is off.
        obstacles : (m, Z+1, 5) predicted ellipses `(cx, cy, a, b, theta)` for k = 0..Z, or (m, 5)
            static ones; None or m = 0 for none.
        cane_angle : measured cane joint angle phi (rad), held over the horizon; None = 0.
        u_prev : (3,) the command applied last; None = the one this planner returned last.

        Returns
        -------
        MPCSolution
        """
        t_start = time.perf_counter()
        cfg = self.config
        z = cfg.horizon
        x0, vt, ref, padded, obs_all, phi, up = self._inputs(
            state, v_tgt, reference, obstacles, cane_angle, u_prev
        )
        # plan in the robot's frame (origin at the robot, x along its heading): the problem is
        # invariant under rigid motions, and OSQP's relative tolerances would otherwise loosen
        # with the distance from the world origin and with the accumulated heading
        origin = x0[:2].copy()
        heading = float(x0[2])
        ch, sh = np.cos(heading), np.sin(heading)
        x0 = np.zeros(3)
        ref = _to_frame(ref, origin, heading, ch, sh)
        obs_all = obs_all.copy()
        rel = obs_all[..., :2] - origin
        obs_all[..., 0] = ch * rel[..., 0] + sh * rel[..., 1]
        obs_all[..., 1] = ch * rel[..., 1] - sh * rel[..., 0]
        obs_all[..., 4] -= heading

        # nominal: shifted previous plan rolled out from the current state
        if self._plan is None:
            u_bar = np.zeros((z, 3))
            d_bar = np.zeros(self._nd)
        else:
            u_bar = np.concatenate([self._plan[1:], self._plan[-1:]])
            d_bar = self._shift_slack(self._plan_slack)
        x_bar = rollout(x0, u_bar, cfg.dt)

        # obstacle selection
        kept, dropped = self._select(obs_all, x_bar, phi)
        obs = obs_all[kept]

        iterations = 0
        solve_time = 0.0
        passes = 0
        result_u: Optional[NDArray[np.float64]] = None
        result_d = d_bar
        solver_status = ""
        reason = ""
        y_warm = self._last_y[self._row_shift] if self._last_y is not None else None
        for _ in range(cfg.sqp_passes):
            passes += 1
            self._assemble(x0, x_bar, u_bar, vt, ref, obs, phi, up)
            x_warm = self._x_warm
            x_warm[: 3 * z] = u_bar.ravel()
            x_warm[3 * z : 6 * z] = x_bar[1:].ravel()
            x_warm[6 * z :] = d_bar
            info, x_sol, y_sol = self._run_osqp(x_warm, y_warm)
            iterations += int(info.iter)
            solve_time += float(info.solve_time)
            solver_status = str(info.status)
            ok = info.status_val == _SOLVED
            if not ok and info.status_val in _INEXACT:
                # an inexact or capped ADMM iterate is used only when it meets every row to
                # within the residual (it is then clipped and rolled out exactly below)
                ok = info.prim_res <= cfg.osqp_accept_residual
                verdict = "accepted" if ok else "rejected"
                solver_status = f"{solver_status} ({verdict}, residual {info.prim_res:.1e})"
            if ok and x_sol is not None and np.isfinite(x_sol).all():
                u_new = x_sol[: 3 * z].reshape(z, 3)
                step = float(np.abs(u_new - u_bar).max()) if z else 0.0
                u_bar = self._limit(u_new, up)
                x_bar = rollout(x0, u_bar, cfg.dt)
                d_bar = np.maximum(x_sol[6 * z :], 0.0)
                y_warm = y_sol
                result_u, result_d = u_bar, d_bar
                if step <= cfg.sqp_tol:
                    break
            else:
                reason = "OSQP returned a non-finite solution" if ok else f"OSQP: {solver_status}"
                if passes > 1 and result_u is not None:
                    reason = ""  # keep the previous pass's accepted solution
                break

        if result_u is not None:
            status = "solved" if solver_status == "solved" else "solved_inaccurate"
            inputs = result_u
            slack = result_d
            self._last_y = y_warm
            fallback = False
        else:
            inputs, status = self._fallback(x0, obs_all, phi, up)
            slack = np.zeros(self._nd)
            self._last_y = None
            fallback = True

        states = (
            x_bar if (result_u is not None and inputs is u_bar) else rollout(x0, inputs, cfg.dt)
        )
        self._plan = inputs.copy()
        self._plan_slack = slack.copy()
        self._last_command = inputs[0].copy()
        h_r, _ = _barrier(states, obs_all, cfg.d_safe_robot, False, cfg.s, phi)
        h_u, _ = _barrier(states, obs_all, cfg.d_safe_user, True, cfg.s, phi)
        users = states[:, :2] - cfg.s * np.stack(
            [np.cos(states[:, 2] + phi), np.sin(states[:, 2] + phi)], axis=1
        )
        slack_out = np.zeros((2, z))
        if self._nd:
            slack_out[: self._nd // z] = slack.reshape(-1, z)
        cost = self.cost(states, inputs, slack_out, vt, ref, up)
        states = _from_frame(states, origin, heading, ch, sh)
        users = _from_frame(users, origin, heading, ch, sh)
        return MPCSolution(
            command=inputs[0].copy(),
            inputs=inputs,
            states=states,
            user=users,
            slack=slack_out,
            h_robot=h_r.reshape(obs_all.shape[0], z + 1),
            h_user=h_u.reshape(obs_all.shape[0], z + 1),
            status=status,
            solver_status=solver_status,
            fallback=fallback,
            fallback_reason=reason,
            iterations=iterations,
            sqp_passes=passes,
            solve_time=solve_time,
            cycle_time=time.perf_counter() - t_start,
            kept_obstacles=kept,
            dropped_obstacles=dropped,
            reference_padded=padded,
            cost=cost,
        )

    def cost(
        self,
        states: NDArray[np.float64],
        inputs: NDArray[np.float64],
        slack: NDArray[np.float64],
        v_tgt: NDArray[np.float64],
        reference: NDArray[np.float64],
        u_prev: NDArray[np.float64],
    ) -> float:
        """The eq. 22 cost of a plan: states (Z+1, 3), inputs (Z, 3), slack (2, Z)."""
        cfg = self.config
        err = states[1:] - reference[1:]
        err[:, 2] = _wrap(err[:, 2])
        fc = inputs - self._mu_pow[:, None] * v_tgt[None, :]
        du = np.empty_like(inputs)
        du[0] = inputs[0] - u_prev
        np.subtract(inputs[1:], inputs[:-1], out=du[1:])
        total = float(((err[:-1] @ self._qm) * err[:-1]).sum()) + float(
            err[-1] @ self._qt @ err[-1]
        )
        total += float(((fc @ self._rm) * fc).sum()) + float(((du @ self._sm) * du).sum())
        if self.config.soft:
            total += cfg.kappa_robot * float(slack[0] @ slack[0])
            if cfg.agents == 2:
                total += cfg.kappa_user * float(slack[1] @ slack[1])
        return total

    # ---------------------------------------------------------------- pieces
    def _shift_slack(self, slack: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self._nd:
            return slack
        z = self.config.horizon
        d = slack.reshape(-1, z)
        return np.concatenate([d[:, 1:], d[:, -1:]], axis=1).ravel()

    def _select(
        self, obs: NDArray[np.float64], x_bar: NDArray[np.float64], phi: float
    ) -> Tuple[NDArray[np.int64], int]:
        """At most m_max obstacles: the nearest to the robot and the nearest to the user along
        the nominal plan, taken in turn. Ranking by the smaller of the two barriers instead lets
        one agent's neighbours take every row (a wall of posts beside the robot) and leaves the
        other unprotected, and the kept set then flips between the two from cycle to cycle."""
        count = obs.shape[0]
        if self.config.agents == 0 or count == 0:
            return np.zeros(0, dtype=np.int64), 0
        if count <= self._m:
            return np.arange(count), 0
        if not self._m:
            return np.zeros(0, dtype=np.int64), count
        cfg = self.config
        h_r, _ = _barrier(x_bar, obs, cfg.d_safe_robot, False, cfg.s, phi)
        ranks = [np.argsort(h_r.min(axis=1), kind="stable")]
        if cfg.agents == 2:
            h_u, _ = _barrier(x_bar, obs, cfg.d_safe_user, True, cfg.s, phi)
            ranks.append(np.argsort(h_u.min(axis=1), kind="stable"))
        turns = np.stack(ranks, axis=1).ravel()  # robot's 1st, user's 1st, robot's 2nd, ...
        _, first = np.unique(turns, return_index=True)
        kept = turns[np.sort(first)][: self._m]
        return np.sort(kept).astype(np.int64), count - self._m

    def _limit(
        self, inputs: NDArray[np.float64], u_prev: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Clip to the input bounds and, sequentially, to the acceleration bounds (OSQP's
        tolerance may leave them exceeded by ~eps)."""
        out = np.clip(inputs, -self._ubound, self._ubound)
        if self._accel is not None:
            step = self._accel * self.config.dt
            du = np.diff(out, axis=0, prepend=u_prev[None])
            if np.any(np.abs(du) > step):
                prev = u_prev
                for k in range(out.shape[0]):
                    out[k] = np.clip(out[k], prev - step, prev + step)
                    prev = out[k]
        return out

    def _assemble(
        self,
        x0: NDArray[np.float64],
        x_bar: NDArray[np.float64],
        u_bar: NDArray[np.float64],
        vt: NDArray[np.float64],
        ref: NDArray[np.float64],
        obs: NDArray[np.float64],
        phi: float,
        up: NDArray[np.float64],
    ) -> None:
        cfg = self.config
        z = cfg.horizon
        dt = cfg.dt
        vals = self._a_values
        lower, upper, q = self._l, self._u, self._q
        r = self._rows

        # dynamics
        th = x_bar[:z, 2]
        c = np.cos(th)
        s = np.sin(th)
        ux, uy = u_bar[:, 0], u_bar[:, 1]
        a02 = dt * (-s * ux - c * uy)
        a12 = dt * (c * ux - s * uy)
        bvals = self._b_buf
        bvals[:, 0] = -dt * c
        bvals[:, 1] = dt * s
        bvals[:, 2] = -bvals[:, 1]
        bvals[:, 3] = bvals[:, 0]
        vals[self._sl_b] = bvals.ravel()
        dyn = slice(r["dyn"], r["dyn"] + 3 * z)
        rhs = lower[dyn].reshape(z, 3)
        rhs[0] = x0
        if z > 1:
            xth = vals[self._sl_xth].reshape(z - 1, 2)
            np.negative(a02[1:], out=xth[:, 0])
            np.negative(a12[1:], out=xth[:, 1])
            rhs[1:, 0] = -a02[1:] * th[1:]
            rhs[1:, 1] = -a12[1:] * th[1:]
            rhs[1:, 2] = 0.0
        upper[dyn] = lower[dyn]

        # acceleration: first row is relative to the applied command
        if self._acc_step is not None:
            lower[r["acc"] : r["acc"] + 3] = up - self._acc_step
            upper[r["acc"] : r["acc"] + 3] = up + self._acc_step

        # CBF rows
        if self._m:
            for agent, (sl_next, sl_prev) in enumerate(self._sl_cbf):
                rows0 = r["cbf"] + agent * self._m * z
                _cbf_rows(
                    x_bar,
                    obs,
                    cfg.d_safe_user if agent else cfg.d_safe_robot,
                    agent == 1,
                    cfg,
                    phi,
                    self._m,
                    vals[sl_next],
                    vals[sl_prev],
                    lower[rows0 : rows0 + self._m * z],
                )

        # linear cost (the weights are symmetric)
        qu = q[: 3 * z].reshape(z, 3)
        np.multiply(self._mu_pow[:, None], (-2.0 * vt) @ self._rm, out=qu)
        qu[0] -= 2.0 * self._sm @ up
        xd = ref[1:].copy()
        xd[:, 2] = x_bar[1:, 2] + _wrap(xd[:, 2] - x_bar[1:, 2])
        qx = q[3 * z : 6 * z].reshape(z, 3)
        np.matmul(xd, -2.0 * self._qm, out=qx)
        qx[-1] = -2.0 * self._qt @ xd[-1]

        ax = vals[self._a_order]
        if self._ext is not None:
            self._ext.update_data_vec(q=q, l=lower, u=upper)
            self._ext.update_data_mat(P_x=None, P_i=None, A_x=ax, A_i=None)
        else:
            self._solver.update(q=q, l=lower, u=upper, Ax=ax)

    def _run_osqp(
        self, x_warm: NDArray[np.float64], y_warm: Optional[NDArray[np.float64]]
    ) -> Tuple[Any, Optional[NDArray[np.float64]], Optional[NDArray[np.float64]]]:
        """Warm-start and solve; (info, x, y) with x, y copies owned by the caller."""
        if self._ext is not None:
            self._ext.warm_start(x_warm, y_warm)
            self._ext.solve()
            solution = self._ext.solution
            return self._ext.info, solution.x, solution.y
        if y_warm is not None:
            self._solver.warm_start(x=x_warm, y=y_warm)
        else:
            self._solver.warm_start(x=x_warm)
        res = self._solver.solve(raise_error=False)
        return res.info, res.x, res.y

    def _fallback(
        self,
        x0: NDArray[np.float64],
        obs: NDArray[np.float64],
        phi: float,
        up: NDArray[np.float64],
    ) -> Tuple[NDArray[np.float64], str]:
        cfg = self.config
        z = cfg.horizon
        decel = self._accel if self._accel is not None else np.asarray(cfg.stop_accel)
        decel = np.where(np.isfinite(decel), decel, np.asarray(cfg.stop_accel))
        if self._plan is not None:
            tail = self._plan[-1]
            tail = np.sign(tail) * np.maximum(np.abs(tail) - decel * cfg.dt, 0.0)
            shifted = self._limit(np.concatenate([self._plan[1:], tail[None]]), up)
            if self._plan_valid(x0, shifted, obs, phi):
                return shifted, "fallback_shifted"
        stop = np.empty((z, 3))
        prev = np.clip(up, -cfg.input_bounds(), cfg.input_bounds())
        for k in range(z):
            prev = np.sign(prev) * np.maximum(np.abs(prev) - decel * cfg.dt, 0.0)
            stop[k] = prev
        return stop, "fallback_stop"

    def _plan_valid(
        self,
        x0: NDArray[np.float64],
        inputs: NDArray[np.float64],
        obs: NDArray[np.float64],
        phi: float,
    ) -> bool:
        """A shifted plan is kept if no active barrier along it drops below min(0, its value
        now)."""
        cfg = self.config
        if cfg.agents == 0 or obs.shape[0] == 0:
            return True
        states = rollout(x0, inputs, cfg.dt)
        checks = [_barrier(states, obs, cfg.d_safe_robot, False, cfg.s, phi)[0]]
        if cfg.agents == 2:
            checks.append(_barrier(states, obs, cfg.d_safe_user, True, cfg.s, phi)[0])
        for h in checks:
            floor = np.minimum(h[:, :1], 0.0) - 1e-9
            if np.any(h[:, 1:] < floor):
                return False
        return True
