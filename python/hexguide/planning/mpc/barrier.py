"""The barrier values the QP needs each cycle (eqs. 18-20), on the C++ kernels.

`MPCConfig.barrier` chooses the clearance: "distance" (the Euclidean distance to the ellipse,
the default) or "paper" (eq. 19); see hexguide.planning.cbf. Every barrier of a planner follows
it: the QP's rows, the exact evaluation of its plans (hexguide.planning.mpc.exact), the
fallback's check and the obstacle selection, so a plan is certified on the barrier it was
planned on. `barrier()` takes the variant explicitly for that reason.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Tuple

import numpy as np
from numpy.typing import NDArray

from ..cbf import _robot_cbf, _user_cbf
from .solver import OSQP_INF

if TYPE_CHECKING:
    from .config import MPCConfig

from ..._core import mpc_cbf, mpc_cbf_rows

__all__ = ["barrier", "cbf_rows", "cbf_rows_reference"]


def barrier(
    states: NDArray[np.float64],
    obs: NDArray[np.float64],
    d_safe: float,
    user: bool,
    s: float,
    phi: float,
    variant: str,
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """h (m, T) and its gradient (m, T, 3) for states (T, 3) against obstacles (m, T, 5)."""
    return mpc_cbf(states, obs, d_safe, user, s, phi, variant)


def cbf_rows(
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
    mpc_cbf_rows(
        x_bar,
        obs,
        d_safe,
        user,
        cfg.s,
        phi,
        cfg.beta,
        cfg.cbf_margin,
        OSQP_INF,
        slots,
        next_out,
        prev_out,
        lower_out,
        cfg.barrier,
    )


def cbf_rows_reference(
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
    """`cbf_rows` written out in numpy on the numpy barrier of hexguide.planning.cbf: the
    reference the C++ kernel is tested against."""
    z = x_bar.shape[0] - 1
    width = 3 if user else 2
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
        h, g = _user_cbf(x_bar[None], obs, d_safe, cfg.s, phi, cfg.barrier)
    else:
        h, g = _robot_cbf(x_bar[None], obs, d_safe, cfg.barrier)
    g = g[..., :width]
    gx = (g * x_bar[:, :width]).sum(axis=-1)  # G_k . x_bar_k, (m, z+1)
    nxt[:m_act] = g[:, 1:]
    prv[:m_act] = -beta1 * g[:, 1:z]
    bound = gx[:, 1:] - h[:, 1:] + cfg.cbf_margin
    bound[:, 0] += beta1 * h[:, 0]
    bound[:, 1:] += beta1 * (h[:, 1:z] - gx[:, 1:z])
    lo[:m_act] = bound
