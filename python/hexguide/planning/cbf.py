"""Robot-user control barrier functions against elliptical obstacles (paper eqs. 18-19).

Two clearances are implemented, chosen by `barrier`:

- ``"distance"`` (the default): the signed Euclidean distance from the point to the ellipse,
  negative inside, so ``h(p) = dist(p, E) - d_safe``. It never over-estimates the clearance. Its
  gradient is the unit outward normal at the nearest boundary point.
- ``"paper"``: eq. 19. With ``r = p - c`` and ``r_e`` its coordinates in the ellipse frame, the
  centre-to-boundary distance along the ray towards ``p`` is ``d(p) = ||r|| / g(r)`` with the
  ellipse norm ``g(r) = sqrt((r_e,x / a)^2 + (r_e,y / b)^2)``, so
  ``h(p) = ||r|| (1 - 1 / g(r)) - d_safe``. It is exact for circles and on the axes, but the
  boundary point on the ray is not the nearest one: beside a long thin ellipse, off its axes, it
  reads more clearance than there is (docs/perception.md has a worked case). Its gradient is
  ``(1 - 1/g) r / ||r|| + ||r|| M r / g^3`` with ``M = R diag(a^-2, b^-2) R^T``; a point exactly
  at a centre is evaluated along the ellipse's major axis.

The robot sits at `(x, y)` of the state `(x, y, theta)`; the user holds the cane `s` behind it,
at `(x, y) - s (cos(theta + phi), sin(theta + phi))` with `phi` the measured cane joint angle
(0 when it is not measured, which is eq. 18). Gradients are with respect to the robot state.

The planner's default user model is a trailer instead (docs/mpc.md, "Where the user is"): the cane
hinges `o` behind the robot's centre and the user walks `L` behind the hinge, pulled along the
cane. `trailer_headings` predicts the user's heading psi_k (from the user to the hinge) along a
robot trajectory; the user point is then `(x, y) - o (cos theta, sin theta) - L (cos psi_k,
sin psi_k)`, and with psi_k held its gradient in theta comes through the hinge alone.
The planner calls the C++ kernels (cpp/src/mpc_cbf.cpp); these numpy versions are the
references they are tested against.
"""

from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from .._validation import AXIS_RANGE, finite, non_negative, positive, real_array

__all__ = [
    "BARRIERS",
    "cbf_robot",
    "cbf_user",
    "ellipse_boundary_distance",
    "ellipse_signed_distance",
    "trailer_headings",
    "trailer_user_positions",
    "user_position",
]

#: The barrier variants: the Euclidean clearance (default) and eq. 19 (the paper's).
BARRIERS = ("distance", "paper")

_TINY = 1e-12
_NEWTON_ITERATIONS = 200
_CONVERGED = 1e-15


def _distance_cbf(
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
) -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Signed distance - d_safe and its gradient (the outward normal), broadcasting points (...)
    against ellipses (..., 5); the numpy form of cpp/src/ellipse_distance.cpp."""
    cx, cy, a0, b0, th = (ellipses[..., i] for i in range(5))
    c = np.cos(th)
    s = np.sin(th)
    rx = px - cx
    ry = py - cy
    xi0 = c * rx + s * ry
    eta0 = c * ry - s * rx
    # Work with a >= b: swap the axes (and the coordinates) of ellipses labelled the other way.
    swapped = a0 < b0
    a = np.where(swapped, b0, a0)
    b = np.where(swapped, a0, b0)
    xi = np.where(swapped, eta0, xi0)
    eta = np.where(swapped, xi0, eta0)
    # Coordinates within 1e-12 of an axis are put on it (as the C++ kernel does).
    u = np.abs(xi)
    v = np.abs(eta)
    u = np.where(u <= 1e-12 * a, 0.0, u)
    v = np.where(v <= 1e-12 * b, 0.0, v)
    a2 = a * a
    b2 = b * b
    au = a * u
    bv = b * v
    gap2 = a2 - b2
    # Newton on F(s) = (au / (s + a^2 - b^2))^2 + (bv / s)^2 - 1, s = t + b^2, from below its
    # root: F is convex and decreasing, so the iterates rise to the root without passing it (in
    # s rather than t, so that a tiny offset from the pole is not lost to cancellation).
    sv = np.maximum(bv, au - gap2)
    active = (u > 0.0) & (v > 0.0) & (a != b)
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(_NEWTON_ITERATIONS):
            if not active.any():
                break
            p = au / (sv + gap2)
            q = bv / sv
            f = p * p + q * q - 1.0
            active = active & (f > _CONVERGED)
            df = -2.0 * (p * p / (sv + gap2) + q * q / sv)
            step = np.where(active, -f / df, 0.0)
            active = active & (step > 0.0)
            sv = np.where(active, sv + step, sv)
        t = sv - b2
        x = a2 * u / (sv + gap2)
        y = b2 * v / sv
    gap = np.hypot(u - x, v - y)
    dist = np.where(t >= 0.0, gap, -gap)
    nx = x / a2
    ny = y / b2
    # The special cases of the C++ kernel: circles, the axes and, inside, the major axis near
    # the centre, where the nearest points leave the axis.
    r = np.hypot(u, v)
    circle = a == b
    on_minor = ~circle & (u == 0.0)
    on_major = ~circle & (v == 0.0) & (u > 0.0)
    cusp = a - b2 / a
    with np.errstate(divide="ignore", invalid="ignore"):
        xm = a2 * u / (a2 - b2)
        ym = b * np.sqrt(np.maximum(0.0, 1.0 - (xm / a) ** 2))
    near_centre = on_major & (u < cusp)
    dist = np.where(circle, r - a, dist)
    dist = np.where(on_minor, v - b, dist)
    dist = np.where(on_major & ~near_centre, u - a, dist)
    dist = np.where(near_centre, -np.hypot(u - xm, ym), dist)
    nx = np.where(circle, np.where(r > 0.0, u, 0.0), nx)
    ny = np.where(circle, np.where(r > 0.0, v, 1.0), ny)
    nx = np.where(on_minor, 0.0, nx)
    ny = np.where(on_minor, 1.0, ny)
    nx = np.where(on_major & ~near_centre, 1.0, nx)
    ny = np.where(on_major & ~near_centre, 0.0, ny)
    nx = np.where(near_centre, xm / a2, nx)
    ny = np.where(near_centre, ym / b2, ny)
    norm = np.hypot(nx, ny)
    with np.errstate(divide="ignore", invalid="ignore"):
        nx = np.copysign(nx / norm, xi)
        ny = np.where(eta < 0.0, -ny / norm, ny / norm)
    nxi = np.where(swapped, ny, nx)
    neta = np.where(swapped, nx, ny)
    return dist - d_safe, c * nxi - s * neta, s * nxi + c * neta


def _point_cbf(
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
    barrier: str = "distance",
) -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """h and its gradient w.r.t. the point, broadcasting points (...) against ellipses (..., 5)."""
    if barrier == "distance":
        return _distance_cbf(px, py, ellipses, d_safe)
    return _paper_cbf(px, py, ellipses, d_safe)


def _paper_cbf(
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
) -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Eq. 19 and its gradient w.r.t. the point."""
    cx, cy, a, b, th = (ellipses[..., i] for i in range(5))
    c = np.cos(th)
    s = np.sin(th)
    rx = px - cx
    ry = py - cy
    rn = np.hypot(rx, ry)
    at_centre = rn < _TINY
    if np.any(at_centre):
        rx = np.where(at_centre, _TINY * c, rx)
        ry = np.where(at_centre, _TINY * s, ry)
        rn = np.where(at_centre, _TINY, rn)
    xi = c * rx + s * ry
    eta = c * ry - s * rx
    ia2 = 1.0 / (a * a)
    ib2 = 1.0 / (b * b)
    g = np.sqrt(xi * xi * ia2 + eta * eta * ib2)
    inv_g = 1.0 / g
    h = rn * (1.0 - inv_g) - d_safe
    mx = xi * ia2
    my = eta * ib2
    k = rn * inv_g * inv_g * inv_g
    radial = (1.0 - inv_g) / rn
    gx = radial * rx + k * (c * mx - s * my)
    gy = radial * ry + k * (s * mx + c * my)
    if np.any(at_centre):
        # the limits along the major axis, free of the cancellation in the general formula
        h = np.where(at_centre, -a - d_safe, h)
        gx = np.where(at_centre, c, gx)
        gy = np.where(at_centre, s, gy)
    return h, gx, gy


def _robot_cbf(
    states: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
    barrier: str = "distance",
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    h, gx, gy = _point_cbf(states[..., 0], states[..., 1], ellipses, d_safe, barrier)
    grad = np.stack([gx, gy, np.zeros_like(gx)], axis=-1)
    return h, grad


def _trailer_headings(
    states: NDArray[np.float64], psi0: float, hinge_offset: float, cane_length: float
) -> NDArray[np.float64]:
    """psi_k along states (T, 3): the hinge moves on the straight segment between consecutive
    positions, over which `d psi / d sigma = -sin(psi - alpha) / L` (sigma the hinge's path,
    alpha its direction) integrates to `tan((psi - alpha) / 2) = tan((psi_0 - alpha) / 2)
    exp(-sigma / L)`, written in half angles so that it holds through psi - alpha = pi."""
    hinge = states[:, :2] - hinge_offset * np.stack(
        [np.cos(states[:, 2]), np.sin(states[:, 2])], axis=-1
    )
    out = np.empty(states.shape[0])
    if not out.size:
        return out
    out[0] = psi0
    for k in range(1, out.size):
        dx, dy = hinge[k] - hinge[k - 1]
        travel = float(np.hypot(dx, dy))
        psi = out[k - 1]
        if travel > 0.0:
            alpha = float(np.arctan2(dy, dx))
            half = 0.5 * (psi - alpha)
            psi = alpha + 2.0 * np.arctan2(
                np.exp(-travel / cane_length) * np.sin(half), np.cos(half)
            )
        out[k] = psi
    return out


def _user_cbf(
    states: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
    s: float,
    cane_angle: float,
    length: float = 0.0,
    headings: Optional[NDArray[np.float64]] = None,
    barrier: str = "distance",
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The user at `(x, y) - s e(theta + cane_angle) - length e(psi)` with psi = `headings`
    held (broadcast against the states' leading axes)."""
    heading = states[..., 2] + cane_angle
    ch = np.cos(heading)
    sh = np.sin(heading)
    px = states[..., 0] - s * ch
    py = states[..., 1] - s * sh
    if length:
        assert headings is not None
        px = px - length * np.cos(headings)
        py = py - length * np.sin(headings)
    h, gx, gy = _point_cbf(px, py, ellipses, d_safe, barrier)
    # d p_user / d theta = s (sin, -cos)
    gth = s * (gx * sh - gy * ch)
    grad = np.stack([gx, gy, gth], axis=-1)
    return h, grad


def _check_ellipses(ellipses: Any, name: str) -> NDArray[np.float64]:
    array = real_array(ellipses, name, allow_nonfinite=False)
    if array.ndim < 1 or array.shape[-1] != 5:
        raise ValueError(
            f"{name} must have shape (..., 5) = (cx, cy, a, b, theta), got {array.shape}"
        )
    axes = array[..., 2:4]
    if np.any(axes < AXIS_RANGE[0]) or np.any(axes > AXIS_RANGE[1]):
        # 1/a^2 overflows below ~1e-154 and the barrier would be NaN
        raise ValueError(
            f"{name} semi-axes a and b must be within [{AXIS_RANGE[0]:g}, {AXIS_RANGE[1]:g}] m"
        )
    return array


def _check_states(states: Any, name: str) -> NDArray[np.float64]:
    array = real_array(states, name, allow_nonfinite=False)
    if array.ndim < 1 or array.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3) = (x, y, theta), got {array.shape}")
    return array


def check_barrier(barrier: Any) -> str:
    """One of BARRIERS."""
    if not isinstance(barrier, str) or barrier not in BARRIERS:
        raise ValueError(f"barrier must be one of {BARRIERS}, got {barrier!r}")
    return barrier


def _broadcastable(states: NDArray[np.float64], ellipses: NDArray[np.float64]) -> None:
    try:
        np.broadcast_shapes(states.shape[:-1], ellipses.shape[:-1])
    except ValueError:
        raise ValueError(
            f"states {states.shape} and ellipses {ellipses.shape} do not broadcast"
        ) from None


def ellipse_boundary_distance(points: Any, ellipses: Any) -> NDArray[np.float64]:
    """Distance from each ellipse's centre to its boundary along the ray towards each point.

    Parameters
    ----------
    points : (..., 2) array
    ellipses : (..., 5) array of `(cx, cy, a, b, theta)`, broadcast against `points`.

    Returns
    -------
    (...) array, between b and a; along the major axis for a point at the centre.
    """
    pts = real_array(points, "points", allow_nonfinite=False)
    if pts.ndim < 1 or pts.shape[-1] != 2:
        raise ValueError(f"points must have shape (..., 2), got {pts.shape}")
    ell = _check_ellipses(ellipses, "ellipses")
    h, _, _ = _paper_cbf(pts[..., 0], pts[..., 1], ell, 0.0)
    dist = np.hypot(pts[..., 0] - ell[..., 0], pts[..., 1] - ell[..., 1])
    centre = dist < _TINY
    return np.where(centre, ell[..., 2] + 0.0 * dist, dist - h)


def ellipse_signed_distance(points: Any, ellipses: Any) -> NDArray[np.float64]:
    """Signed Euclidean distance from each point to each ellipse: > 0 outside, < 0 inside.

    Parameters
    ----------
    points : (..., 2) array
    ellipses : (..., 5) array of `(cx, cy, a, b, theta)` (any labelling, a, b > 0), broadcast
        against `points`.

    Returns
    -------
    (...) array of distances (m).
    """
    pts = real_array(points, "points", allow_nonfinite=False)
    if pts.ndim < 1 or pts.shape[-1] != 2:
        raise ValueError(f"points must have shape (..., 2), got {pts.shape}")
    ell = _check_ellipses(ellipses, "ellipses")
    try:
        np.broadcast_shapes(pts.shape[:-1], ell.shape[:-1])
    except ValueError:
        raise ValueError(f"points {pts.shape} and ellipses {ell.shape} do not broadcast") from None
    h, _, _ = _distance_cbf(pts[..., 0], pts[..., 1], ell, 0.0)
    return h


def user_position(states: Any, s: float, cane_angle: Optional[float] = None) -> NDArray[np.float64]:
    """The user's position `(x, y) - s (cos(theta + phi), sin(theta + phi))`, shape (..., 2)."""
    st = _check_states(states, "states")
    s = non_negative(s, "s")
    phi = 0.0 if cane_angle is None else finite(cane_angle, "cane_angle")
    heading = st[..., 2] + phi
    return np.stack([st[..., 0] - s * np.cos(heading), st[..., 1] - s * np.sin(heading)], axis=-1)


def trailer_headings(
    states: Any, hinge_offset: float, cane_length: float, cane_angle: Optional[float] = None
) -> NDArray[np.float64]:
    """The trailer user's heading psi_k (the direction from the user to the cane's hinge) along
    robot states, starting from `theta_0 + cane_angle`.

    Parameters
    ----------
    states : (T, 3) robot states `(x, y, theta)`, T >= 1.
    hinge_offset : robot centre to the hinge (m), >= 0.
    cane_length : hinge to the user (m), > 0.
    cane_angle : the cane angle phi at states[0] (rad); None means 0.

    Returns
    -------
    (T,) headings, continuous (not wrapped).
    """
    st = _check_states(states, "states")
    if st.ndim != 2 or st.shape[0] < 1:
        raise ValueError(f"states must have shape (T, 3) with T >= 1, got {st.shape}")
    o = non_negative(hinge_offset, "hinge_offset")
    length = positive(cane_length, "cane_length")
    phi = 0.0 if cane_angle is None else finite(cane_angle, "cane_angle")
    return _trailer_headings(st, float(st[0, 2]) + phi, o, length)


def trailer_user_positions(
    states: Any, hinge_offset: float, cane_length: float, cane_angle: Optional[float] = None
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The trailer user's positions along robot states and the cane angles there.

    Parameters are those of `trailer_headings`.

    Returns
    -------
    users : (T, 2) `hinge - cane_length (cos psi, sin psi)`; angles : (T,) the cane angles
    `wrap(psi - theta)` in [-pi, pi).
    """
    st = _check_states(states, "states")
    psi = trailer_headings(st, hinge_offset, cane_length, cane_angle)
    theta = st[:, 2]
    hinge = st[:, :2] - hinge_offset * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    users = hinge - cane_length * np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    return users, np.remainder(psi - theta + np.pi, 2.0 * np.pi) - np.pi


def cbf_robot(
    states: Any, ellipses: Any, d_safe: float, barrier: str = "distance"
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The robot's barrier `h_1` and its gradient w.r.t. the state `(x, y, theta)`.

    Parameters
    ----------
    states : (..., 3) robot states, broadcast against `ellipses`, e.g. (Z+1, 3) against
        (m, Z+1, 5) gives every obstacle at every horizon step.
    ellipses : (..., 5) `(cx, cy, a, b, theta)` with a, b > 0.
    d_safe : safety distance >= 0.
    barrier : "distance" (the Euclidean clearance, default) or "paper" (eq. 19).

    Returns
    -------
    h : (...) array; grad : (..., 3) array (the theta component is 0).
    """
    st = _check_states(states, "states")
    ell = _check_ellipses(ellipses, "ellipses")
    _broadcastable(st, ell)
    return _robot_cbf(st, ell, non_negative(d_safe, "d_safe"), check_barrier(barrier))


def cbf_user(
    states: Any,
    ellipses: Any,
    d_safe: float,
    s: float,
    cane_angle: Optional[float] = None,
    barrier: str = "distance",
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The user's barrier `h_2` (user from eq. 18) and its gradient w.r.t. the robot state.

    Parameters
    ----------
    states : (..., 3) robot states `(x, y, theta)`, broadcast against `ellipses`.
    ellipses : (..., 5) `(cx, cy, a, b, theta)` with a, b > 0.
    d_safe : the user's safety distance >= 0.
    s : distance from the robot's centre to the user's grasp along the cane, > 0.
    cane_angle : measured cane joint angle phi (rad); None means 0 (user straight behind).
    barrier : "distance" (the Euclidean clearance, default) or "paper" (eq. 19).

    Returns
    -------
    h : (...) array; grad : (..., 3) array.
    """
    st = _check_states(states, "states")
    ell = _check_ellipses(ellipses, "ellipses")
    _broadcastable(st, ell)
    phi = 0.0 if cane_angle is None else finite(cane_angle, "cane_angle")
    return _user_cbf(
        st,
        ell,
        non_negative(d_safe, "d_safe"),
        positive(s, "s"),
        phi,
        barrier=check_barrier(barrier),
    )
