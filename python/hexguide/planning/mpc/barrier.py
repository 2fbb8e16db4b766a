"""The barrier values the QP needs each cycle (eqs. 18-20), on the C++ kernels.

`MPCConfig.barrier` chooses the clearance: "distance" (the Euclidean distance to the ellipse,
the default) or "paper" (eq. 19); see hexguide.planning.cbf. Every barrier of a planner follows
it: the QP's rows, the exact evaluation of its plans (hexguide.planning.mpc.exact), the
fallback's check and the obstacle selection, so a plan is certified on the barrier it was
planned on; every function here takes the planner's configuration for that reason.

Where the user is (the user model: the rigid cane of eq. 18 or the trailer, docs/mpc.md) is kept
apart from the barrier of a point: `user_point` gives the point's parameters for the kernels, which
compose the point's location (and its derivative in the robot state) with the point barrier."""

from __future__ import annotations

from typing import TYPE_CHECKING, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..cbf import _robot_cbf, _trailer_headings, _user_cbf
from .solver import OSQP_INF

if TYPE_CHECKING:
    from .config import MPCConfig

from ..._core import mpc_cbf, mpc_cbf_rows, mpc_trailer_rows, mpc_user_headings

__all__ = [
    "barrier",
    "cane_rows",
    "cbf_rows",
    "cbf_rows_reference",
    "trailer_rows",
    "trailer_rows_reference",
    "user_headings",
    "user_headings_reference",
    "user_point",
    "user_positions",
]

UserPoint = Tuple[float, float, float, Optional[NDArray[np.float64]]]


def user_headings(cfg: MPCConfig, states: NDArray[np.float64], phi: float) -> NDArray[np.float64]:
    """The user's heading psi_k along states (T, 3), from the cane angle phi at states[0]: the
    trailer's prediction, or `theta_k + phi` on the rigid cane (the cane angle held)."""
    if cfg.trailer:
        return mpc_user_headings(
            states, float(states[0, 2]) + phi, cfg.hinge_offset, cfg.cane_length
        )
    return states[:, 2] + phi


def user_headings_reference(
    cfg: MPCConfig, states: NDArray[np.float64], phi: float
) -> NDArray[np.float64]:
    """`user_headings` in numpy (the kernel's reference)."""
    if cfg.trailer:
        return _trailer_headings(
            states, float(states[0, 2]) + phi, cfg.hinge_offset, cfg.cane_length
        )
    return states[:, 2] + phi


def user_point(cfg: MPCConfig, phi: float, headings: NDArray[np.float64]) -> UserPoint:
    """(s, cane angle, length, headings) of the kernels' user point `(x, y) - s e(theta + cane
    angle) - length e(psi_k)`: the rigid cane swings with the heading, the trailer's user hangs
    from the hinge at the held headings psi_k."""
    if cfg.trailer:
        return cfg.hinge_offset, 0.0, cfg.cane_length, headings
    return cfg.s, phi, 0.0, None


def user_positions(
    cfg: MPCConfig, states: NDArray[np.float64], phi: float, headings: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The user's positions (T, 2) along states at the headings psi_k."""
    s, angle, length, _ = user_point(cfg, phi, headings)
    theta = states[:, 2] + angle
    out = states[:, :2] - s * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    if length:
        out -= length * np.stack([np.cos(headings), np.sin(headings)], axis=1)
    return out


def barrier(
    cfg: MPCConfig,
    states: NDArray[np.float64],
    obs: NDArray[np.float64],
    user: bool,
    phi: float,
    headings: Optional[NDArray[np.float64]] = None,
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """h (m, T) and its gradient (m, T, 3) of the robot's or the user's barrier for states
    (T, 3) against obstacles (m, T, 5), on the configuration's barrier; the user's headings are
    predicted along the states unless given (held: the gradient then reaches the user through
    the hinge only)."""
    if not user:
        return mpc_cbf(states, obs, cfg.d_safe_robot, False, 0.0, 0.0, barrier=cfg.barrier)
    if headings is None:
        headings = user_headings(cfg, states, phi)
    s, angle, length, held = user_point(cfg, phi, headings)
    return mpc_cbf(states, obs, cfg.d_safe_user, True, s, angle, length, held, cfg.barrier)


def cbf_rows(
    x_bar: NDArray[np.float64],
    obs: NDArray[np.float64],
    user: bool,
    cfg: MPCConfig,
    phi: float,
    headings: NDArray[np.float64],
    slots: int,
    next_out: NDArray[np.float64],
    prev_out: NDArray[np.float64],
    lower_out: NDArray[np.float64],
) -> None:
    """Write one agent's linearised eq. 20 rows (coefficients of x_{k+1} and x_k, lower bounds)
    for the first obstacles into flat views of the QP data; unused slots get zeros and -inf.
    The coupled trailer user's rows also carry coefficients of the headings psi_{k+1} and psi_k
    (QP variables, nominal `headings` along x_bar); otherwise the headings are held."""
    s, angle, length, held = user_point(cfg, phi, headings) if user else (0.0, 0.0, 0.0, None)
    mpc_cbf_rows(
        x_bar,
        obs,
        cfg.d_safe_user if user else cfg.d_safe_robot,
        user,
        s,
        angle,
        cfg.beta,
        cfg.cbf_margin,
        OSQP_INF,
        slots,
        next_out,
        prev_out,
        lower_out,
        length,
        held,
        cfg.barrier,
        user and cfg.heading_variables,
    )


def cbf_rows_reference(
    x_bar: NDArray[np.float64],
    obs: NDArray[np.float64],
    user: bool,
    cfg: MPCConfig,
    phi: float,
    headings: NDArray[np.float64],
    slots: int,
    next_out: NDArray[np.float64],
    prev_out: NDArray[np.float64],
    lower_out: NDArray[np.float64],
) -> None:
    """`cbf_rows` written out in numpy on the numpy barrier of hexguide.planning.cbf: the
    reference the C++ kernel is tested against."""
    z = x_bar.shape[0] - 1
    variable = user and cfg.heading_variables
    width = 4 if variable else (3 if user else 2)
    m_act = obs.shape[0]
    beta1 = 1.0 - cfg.beta
    nxt = next_out.reshape(slots, z, width)
    prv = prev_out.reshape(slots, z - 1, width)
    lo = lower_out.reshape(slots, z)
    nxt[m_act:] = 0.0
    prv[m_act:] = 0.0
    lo[m_act:] = -OSQP_INF
    if not m_act:
        return
    if user:
        s, angle, length, held = user_point(cfg, phi, headings)
        h, g = _user_cbf(
            x_bar[None], obs, cfg.d_safe_user, s, angle, length, held, barrier=cfg.barrier
        )
    else:
        h, g = _robot_cbf(x_bar[None], obs, cfg.d_safe_robot, cfg.barrier)
    nominal = x_bar[:, :width]
    if variable:
        # the user's position moves with psi_k by length (sin, -cos) of psi_k
        length = cfg.cane_length
        g_psi = length * (g[..., 0] * np.sin(headings) - g[..., 1] * np.cos(headings))
        g = np.concatenate([g, g_psi[..., None]], axis=-1)
        nominal = np.concatenate([x_bar, headings[:, None]], axis=1)
    g = g[..., :width]
    gx = (g * nominal).sum(axis=-1)  # G_k . x_bar_k, (m, z+1)
    nxt[:m_act] = g[:, 1:]
    prv[:m_act] = -beta1 * g[:, 1:z]
    bound = gx[:, 1:] - h[:, 1:] + cfg.cbf_margin
    bound[:, 0] += beta1 * h[:, 0]
    bound[:, 1:] += beta1 * (h[:, 1:z] - gx[:, 1:z])
    lo[:m_act] = bound


def cane_rows(
    cfg: MPCConfig,
    x_bar: NDArray[np.float64],
    headings: NDArray[np.float64],
    lower_out: NDArray[np.float64],
) -> None:
    """Bounds of the cane angle rows `theta_k - psi_k >= 2 pi n_k - bound` and `psi_k - theta_k
    >= -2 pi n_k - bound`, k = 1..Z, with n_k the whole turns between the nominal theta_k and
    psi_k (so that the linear rows mean |wrap(psi_k - theta_k)| <= bound near the
    linearisation, whichever branch the continuous headings are on). With the headings held
    the rows are on theta_k alone and the held psi_k moves to the right-hand side.
    lower_out (2, Z)."""
    turns = 2.0 * np.pi * np.round((x_bar[1:, 2] - headings[1:]) / (2.0 * np.pi))
    if not cfg.heading_variables:
        turns = turns + headings[1:]
    bound = cfg.cane_bound
    lower_out[0] = turns - bound
    lower_out[1] = -turns - bound


def trailer_rows(
    cfg: MPCConfig,
    x_bar: NDArray[np.float64],
    headings: NDArray[np.float64],
    next_out: NDArray[np.float64],
    prev_out: NDArray[np.float64],
    rhs_out: NDArray[np.float64],
) -> None:
    """The trailer equation linearised about x_bar and its headings, as the QP's rows
    `psi_{k+1} + N_k x_{k+1} + P_k (x_k, psi_k) = rhs_k` written into flat views: N (Z * 3),
    P ((Z-1) * 4), rhs (Z)."""
    mpc_trailer_rows(
        x_bar, headings, cfg.hinge_offset, cfg.cane_length, next_out, prev_out, rhs_out
    )


def trailer_rows_reference(
    cfg: MPCConfig, x_bar: NDArray[np.float64], headings: NDArray[np.float64]
) -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """`trailer_rows` in numpy by central differences of the trailer's step (the reference the
    kernel's analytic derivatives are tested against): N (Z, 3), P (Z-1, 4), rhs (Z,)."""
    o, length = cfg.hinge_offset, cfg.cane_length
    z = x_bar.shape[0] - 1
    eps = 1e-6

    def step(a: NDArray[np.float64], b: NDArray[np.float64], psi: float) -> float:
        pair = np.stack([a, b])
        return float(_trailer_headings(pair, psi, o, length)[1])

    nxt = np.zeros((z, 3))
    prv = np.zeros((max(z - 1, 0), 4))
    rhs = np.zeros(z)
    for k in range(z):
        a, b, psi = x_bar[k], x_bar[k + 1], float(headings[k])
        for c in range(3):
            d = np.zeros(3)
            d[c] = eps
            nxt[k, c] = -(step(a, b + d, psi) - step(a, b - d, psi)) / (2 * eps)
        rhs[k] = headings[k + 1] + nxt[k] @ b
        if k:
            for c in range(3):
                d = np.zeros(3)
                d[c] = eps
                prv[k - 1, c] = -(step(a + d, b, psi) - step(a - d, b, psi)) / (2 * eps)
            prv[k - 1, 3] = -(step(a, b, psi + eps) - step(a, b, psi - eps)) / (2 * eps)
            rhs[k] += prv[k - 1, :3] @ a + prv[k - 1, 3] * psi
    return nxt, prv, rhs
