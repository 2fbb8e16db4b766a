"""The safe fallback when OSQP gives no usable solution: the previous plan shifted by one step if
it is still valid, else a smooth stop within the input and acceleration limits."""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from .barrier import barrier, user_headings
from .config import MPCConfig
from .kinematics import limit_inputs, rollout, wrap

__all__ = ["fallback_plan", "plan_valid"]


def fallback_plan(
    cfg: MPCConfig,
    plan: Optional[NDArray[np.float64]],
    x0: NDArray[np.float64],
    obs: NDArray[np.float64],
    phi: float,
    up: NDArray[np.float64],
) -> Tuple[NDArray[np.float64], str]:
    """(inputs (Z, 3), status): "fallback_shifted" or "fallback_stop"."""
    z = cfg.horizon
    accel = cfg.accel_bounds()
    bounds = cfg.input_bounds()
    decel = accel if accel is not None else np.asarray(cfg.stop_accel)
    decel = np.where(np.isfinite(decel), decel, np.asarray(cfg.stop_accel))
    if plan is not None:
        tail = plan[-1]
        tail = np.sign(tail) * np.maximum(np.abs(tail) - decel * cfg.dt, 0.0)
        shifted = limit_inputs(np.concatenate([plan[1:], tail[None]]), up, bounds, accel, cfg.dt)
        if plan_valid(cfg, x0, shifted, obs, phi):
            return shifted, "fallback_shifted"
    stop = np.empty((z, 3))
    prev = np.clip(up, -bounds, bounds)
    for k in range(z):
        prev = np.sign(prev) * np.maximum(np.abs(prev) - decel * cfg.dt, 0.0)
        stop[k] = prev
    return stop, "fallback_stop"


def plan_valid(
    cfg: MPCConfig,
    x0: NDArray[np.float64],
    inputs: NDArray[np.float64],
    obs: NDArray[np.float64],
    phi: float,
) -> bool:
    """A shifted plan is kept if no active barrier along it drops below min(0, its value now),
    and (the trailer's cane rows) its cane angle stays within the bound or, when the measured
    angle is beyond it already, within that."""
    if cfg.agents == 0:
        return True
    states = rollout(x0, inputs, cfg.dt)
    if cfg.cane_rows:
        angles = np.abs(wrap(user_headings(cfg, states, phi) - states[:, 2]))
        if np.any(angles[1:] > max(cfg.cane_bound, float(angles[0])) + 1e-9):
            return False
    if obs.shape[0] == 0:
        return True
    checks = [barrier(cfg, states, obs, False, phi)[0]]
    if cfg.agents == 2:
        checks.append(barrier(cfg, states, obs, True, phi)[0])
    for h in checks:
        floor = np.minimum(h[:, :1], 0.0) - 1e-9
        if np.any(h[:, 1:] < floor):
            return False
    return True
