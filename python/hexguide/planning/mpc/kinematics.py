"""The robot's kinematics (eq. 12), its input limits (eq. 15) and the planning frame."""

from __future__ import annotations

from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..._core import mpc_rollout

__all__ = ["from_frame", "limit_inputs", "rollout", "rollout_reference", "to_frame", "wrap"]


def rollout(
    state: NDArray[np.float64], inputs: NDArray[np.float64], dt: float
) -> NDArray[np.float64]:
    """States x_0..x_Z of eq. 12 from `state` (3,) under `inputs` (Z, 3); shape (Z+1, 3)."""
    return mpc_rollout(state, inputs, dt)


def rollout_reference(
    state: NDArray[np.float64], inputs: NDArray[np.float64], dt: float
) -> NDArray[np.float64]:
    """`rollout` in numpy: the reference the C++ kernel is tested against.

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


def to_frame(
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


def from_frame(
    points: NDArray[np.float64], origin: NDArray[np.float64], heading: float, c: float, s: float
) -> NDArray[np.float64]:
    """The inverse of `to_frame` for poses (n, 3) or points (n, 2)."""
    out = np.empty_like(points)
    out[:, 0] = origin[0] + c * points[:, 0] - s * points[:, 1]
    out[:, 1] = origin[1] + s * points[:, 0] + c * points[:, 1]
    if points.shape[1] == 3:
        out[:, 2] = points[:, 2] + heading
    return out


def wrap(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def limit_inputs(
    inputs: NDArray[np.float64],
    u_prev: NDArray[np.float64],
    bounds: NDArray[np.float64],
    accel: Optional[NDArray[np.float64]],
    dt: float,
) -> NDArray[np.float64]:
    """Clip to the input bounds and, sequentially, to the acceleration bounds (OSQP's
    tolerance may leave them exceeded by ~eps)."""
    out = np.clip(inputs, -bounds, bounds)
    if accel is not None:
        step = accel * dt
        du = np.diff(out, axis=0, prepend=u_prev[None])
        if np.any(np.abs(du) > step):
            prev = u_prev
            for k in range(out.shape[0]):
                out[k] = np.clip(out[k], prev - step, prev + step)
                prev = out[k]
    return out
