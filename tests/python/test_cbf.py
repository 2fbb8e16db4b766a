"""Robot-user CBFs: the distance barrier against exact point-to-ellipse distances (points built
on the outward normal, and a bounded scalar minimisation over the boundary), eq. 19 against
root-found boundary distances, both against finite differences and the C++ kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize_scalar

from hexguide.planning.cbf import (
    cbf_robot,
    cbf_user,
    ellipse_boundary_distance,
    ellipse_signed_distance,
    user_position,
)


def _ray_distance(point, ellipse):
    """Centre-to-boundary distance along the ray to `point`, by root finding on the implicit
    ellipse equation (independent of the closed form)."""
    cx, cy, a, b, th = ellipse
    direction = np.array(point) - np.array([cx, cy])
    direction /= np.linalg.norm(direction)

    def implicit(t):
        px, py = t * direction
        xi = math.cos(th) * px + math.sin(th) * py
        eta = -math.sin(th) * px + math.cos(th) * py
        return (xi / a) ** 2 + (eta / b) ** 2 - 1.0

    return brentq(implicit, 0.0, 2 * max(a, b), xtol=1e-14)


def _boundary(ellipse, psi):
    """The boundary point at parameter psi and the unit outward normal there (world frame)."""
    cx, cy, a, b, th = ellipse
    c, s = math.cos(th), math.sin(th)
    x, y = a * math.cos(psi), b * math.sin(psi)
    nx, ny = math.cos(psi) / a, math.sin(psi) / b
    norm = math.hypot(nx, ny)
    nx, ny = nx / norm, ny / norm
    return (cx + c * x - s * y, cy + s * x + c * y), (c * nx - s * ny, s * nx + c * ny)


def _exact_distance(point, ellipse):
    """Unsigned distance from `point` to the ellipse's boundary by a dense sweep of the boundary
    parameter refined with bounded Brent minimisation: shares nothing with the Newton iteration
    of the code under test."""
    cx, cy, a, b, th = ellipse
    c, s = math.cos(th), math.sin(th)
    rx, ry = point[0] - cx, point[1] - cy
    # By symmetry the nearest point lies in the point's quadrant: psi in [0, pi/2] for |u|, |v|.
    u, v = abs(c * rx + s * ry), abs(c * ry - s * rx)

    def squared(psi):
        return (a * math.cos(psi) - u) ** 2 + (b * math.sin(psi) - v) ** 2

    grid = np.linspace(0.0, math.pi / 2, 4097)
    values = (a * np.cos(grid) - u) ** 2 + (b * np.sin(grid) - v) ** 2
    best = int(np.argmin(values))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    result = minimize_scalar(squared, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
    return math.sqrt(min(result.fun, values[best]))


def _inside(point, ellipse):
    cx, cy, a, b, th = ellipse
    c, s = math.cos(th), math.sin(th)
    rx, ry = point[0] - cx, point[1] - cy
    return ((c * rx + s * ry) / a) ** 2 + ((c * ry - s * rx) / b) ** 2 <= 1.0


# Thin (axis ratio down to 1:1000) and round ellipses at every orientation, either labelling.
_thin_and_round = st.tuples(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(0.05, 6.0),
    st.floats(1e-3, 1.0),
    st.floats(-math.pi, math.pi),
    st.booleans(),
).map(
    lambda e: (
        (e[0], e[1], e[2], e[2] * e[3], e[4])
        if e[5]
        else (e[0], e[1], e[2] * e[3], e[2], e[4] + math.pi / 2)
    )
)


@settings(max_examples=300, deadline=None)
@given(_thin_and_round, st.floats(-math.pi, math.pi), st.floats(0.0, 5.0), st.floats(0.0, 0.5))
def test_distance_barrier_is_the_clearance_on_the_outward_normal(ellipse, psi, offset, d_safe):
    # The point `offset` out along the normal at a boundary point is exactly `offset` from a
    # convex set: an analytic reference at every angle of thin and round ellipses.
    q, n = _boundary(ellipse, psi)
    point = (q[0] + offset * n[0], q[1] + offset * n[1])
    h, _ = cbf_robot([point[0], point[1], 0.3], ellipse, d_safe)
    scale = max(ellipse[2], ellipse[3]) + offset
    assert float(h) <= offset - d_safe + 1e-12 * scale
    assert float(h) == pytest.approx(offset - d_safe, abs=1e-9 * scale)


@settings(max_examples=200, deadline=None)
@given(
    _thin_and_round,
    st.floats(-math.pi, math.pi),
    st.floats(1e-3, 8.0),
    st.floats(0.0, 0.5),
)
def test_no_barrier_over_estimates_except_eq19(ellipse, angle, reach, d_safe):
    """Every outside point: h_distance <= dist - d_safe <= h_paper (the ray's boundary point is
    a boundary point, so eq. 19 can only read more clearance than there is)."""
    cx, cy = ellipse[:2]
    point = (cx + reach * math.cos(angle), cy + reach * math.sin(angle))
    if _inside(point, ellipse):
        return
    exact = _exact_distance(point, ellipse)
    state = [point[0], point[1], 0.0]
    h_distance = float(cbf_robot(state, ellipse, d_safe)[0])
    h_paper = float(cbf_robot(state, ellipse, d_safe, barrier="paper")[0])
    tolerance = 1e-9 * (max(ellipse[2], ellipse[3]) + reach)
    assert h_distance <= exact - d_safe + tolerance
    assert h_distance == pytest.approx(exact - d_safe, abs=tolerance)
    assert h_paper >= exact - d_safe - tolerance


@settings(max_examples=100, deadline=None)
@given(_thin_and_round, st.floats(-math.pi, math.pi), st.floats(0.0, 1.0))
def test_inside_the_distance_is_negative_and_exact(ellipse, angle, fraction):
    cx, cy = ellipse[:2]
    reach = fraction * ellipse_boundary_distance(
        (cx + math.cos(angle), cy + math.sin(angle)), ellipse
    )
    point = (cx + reach * math.cos(angle), cy + reach * math.sin(angle))
    signed = float(ellipse_signed_distance(point, ellipse))
    exact = _exact_distance(point, ellipse)
    scale = max(ellipse[2], ellipse[3])
    assert signed <= 1e-12
    # Newton stops just short of the root, which inside puts the point deeper, never shallower.
    assert signed <= -exact + 1e-8 * scale  # the reference is good to ~1e-9 near the boundary
    assert signed == pytest.approx(-exact, abs=1e-8 * scale)


def test_long_thin_ellipse_old_and_new_beside_the_exact_distance():
    """The worked case of docs/perception.md: a wall ellipse a = 6 m, b = 0.2 m and a point
    0.9 m along it, 0.35 m off its face. Eq. 19 reads almost twice the clearance."""
    wall = (0.0, 0.0, 6.0, 0.2, 0.0)
    point = (0.9, 0.55)
    exact = _exact_distance(point, wall)
    h_distance = float(cbf_robot([*point, 0.0], wall, 0.0)[0])
    h_paper = float(cbf_robot([*point, 0.0], wall, 0.0, barrier="paper")[0])
    assert exact == pytest.approx(0.35226, abs=1e-5)
    assert h_distance == pytest.approx(exact, abs=1e-12)
    assert h_paper == pytest.approx(0.67177, abs=1e-5)
    # With the robot's default d_safe of 0.35 m, eq. 19 says 0.32 m of margin where there is
    # none.
    assert h_paper - 0.35 > 0.3 and abs(h_distance - 0.35) < 0.01


def test_circle_is_distance_minus_radius():
    for barrier in ("distance", "paper"):
        h, grad = cbf_robot([3.0, 4.0, 0.7], [0.0, 0.0, 1.5, 1.5, 0.3], 0.5, barrier)
        assert h == pytest.approx(5.0 - 1.5 - 0.5)
        np.testing.assert_allclose(grad, [0.6, 0.8, 0.0], atol=1e-12)


def test_axis_aligned_ellipse_on_its_axes():
    ell = [1.0, 2.0, 2.0, 0.5, 0.0]
    for barrier in ("distance", "paper"):
        h_major, _ = cbf_robot([5.0, 2.0, 0.0], ell, 0.0, barrier)
        h_minor, _ = cbf_robot([1.0, -1.0, 0.0], ell, 0.0, barrier)
        assert h_major == pytest.approx(4.0 - 2.0)
        assert h_minor == pytest.approx(3.0 - 0.5)
        # rotated by 90 degrees, the major axis points along y
        h_rot, _ = cbf_robot([1.0, 5.0, 0.0], [1.0, 2.0, 2.0, 0.5, math.pi / 2], 0.0, barrier)
        assert h_rot == pytest.approx(3.0 - 2.0)


def test_any_labelling_of_an_ellipse_gives_the_same_barrier():
    rng = np.random.default_rng(2)
    points = rng.uniform(-4, 4, (50, 3))
    ell = np.array([0.3, -0.2, 2.0, 0.4, 0.5])
    relabelled = np.array([0.3, -0.2, 0.4, 2.0, 0.5 + math.pi / 2])
    turned = np.array([0.3, -0.2, 2.0, 0.4, 0.5 - math.pi])
    for other in (relabelled, turned):
        h, g = cbf_robot(points, ell, 0.1)
        h2, g2 = cbf_robot(points, other, 0.1)
        np.testing.assert_allclose(h, h2, atol=1e-12)
        np.testing.assert_allclose(g, g2, atol=1e-9)


def test_user_behind_the_robot_and_along_the_cane():
    pos = user_position([1.0, 1.0, math.pi / 2], s=0.8)
    np.testing.assert_allclose(pos, [1.0, 0.2], atol=1e-12)
    pos = user_position([0.0, 0.0, 0.0], s=1.0, cane_angle=math.pi / 2)
    np.testing.assert_allclose(pos, [0.0, -1.0], atol=1e-12)
    # a circle straight behind: h_user = distance from the user minus radius
    h, _ = cbf_user([0.0, 0.0, 0.0], [-3.0, 0.0, 1.0, 1.0, 0.0], 0.2, s=1.0)
    assert h == pytest.approx(2.0 - 1.0 - 0.2)


ellipses = st.tuples(
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(0.1, 2.0),
    st.floats(0.05, 1.0),
    st.floats(-math.pi / 2, math.pi / 2),
).map(lambda e: (e[0], e[1], max(e[2], e[3]), min(e[2], e[3]), e[4]))


@settings(max_examples=60, deadline=None)
@given(ellipses, st.floats(0.0, 2 * math.pi), st.floats(0.01, 5.0))
def test_eq19_boundary_distance_matches_root_finding(ellipse, angle, distance):
    point = (ellipse[0] + distance * math.cos(angle), ellipse[1] + distance * math.sin(angle))
    d = ellipse_boundary_distance(point, ellipse)
    assert d == pytest.approx(_ray_distance(point, ellipse), rel=1e-9, abs=1e-12)
    h, _ = cbf_robot([point[0], point[1], 0.0], ellipse, 0.3, barrier="paper")
    assert h == pytest.approx(distance - _ray_distance(point, ellipse) - 0.3, abs=1e-9)


def _fd_grad(func, state, eps=1e-6):
    grad = np.zeros(3)
    for i in range(3):
        step = np.zeros(3)
        step[i] = eps
        grad[i] = (func(state + step) - func(state - step)) / (2 * eps)
    return grad


@settings(max_examples=60, deadline=None)
@given(
    ellipses,
    st.tuples(st.floats(-4, 4), st.floats(-4, 4), st.floats(-math.pi, math.pi)),
    st.floats(0.3, 1.5),
    st.one_of(st.none(), st.floats(-1.0, 1.0)),
    st.sampled_from(["distance", "paper"]),
)
def test_gradients_match_finite_differences(ellipse, state, s, phi, barrier):
    state = np.array(state)
    user = user_position(state, s, phi)
    # Away from the centre (eq. 19's direction is undefined there) and, for the distance, outside
    # (inside, its gradient jumps across the medial axis).
    for p in (state[:2], user):
        if np.hypot(*(p - ellipse[:2])) < 0.05 or ellipse_signed_distance(p, ellipse) < 1e-3:
            return
    _, g_r = cbf_robot(state, ellipse, 0.2, barrier)
    _, g_u = cbf_user(state, ellipse, 0.2, s, phi, barrier)
    fd_r = _fd_grad(lambda x: float(cbf_robot(x, ellipse, 0.2, barrier)[0]), state)
    fd_u = _fd_grad(lambda x: float(cbf_user(x, ellipse, 0.2, s, phi, barrier)[0]), state)
    np.testing.assert_allclose(g_r, fd_r, atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(g_u, fd_u, atol=1e-5, rtol=1e-5)


def test_vectorised_over_obstacles_and_horizon():
    rng = np.random.default_rng(3)
    states = rng.uniform(-2, 2, (6, 3))
    ell = np.concatenate(
        [
            rng.uniform(-2, 2, (4, 6, 2)),
            rng.uniform(0.3, 0.6, (4, 6, 2)),
            rng.uniform(-1, 1, (4, 6, 1)),
        ],
        axis=-1,
    )
    for barrier in ("distance", "paper"):
        h, g = cbf_user(states, ell, 0.1, 0.9, 0.2, barrier)
        assert h.shape == (4, 6) and g.shape == (4, 6, 3)
        for j in range(4):
            for k in range(6):
                hj, gj = cbf_user(states[k], ell[j, k], 0.1, 0.9, 0.2, barrier)
                assert h[j, k] == pytest.approx(float(hj))
                np.testing.assert_allclose(g[j, k], gj)


def test_at_the_centre_is_finite():
    h, g = cbf_robot([1.0, 1.0, 0.0], [1.0, 1.0, 2.0, 1.0, 0.4], 0.3, barrier="paper")
    assert h == pytest.approx(-2.0 - 0.3)
    assert np.all(np.isfinite(g))
    assert np.linalg.norm(g) == pytest.approx(1.0)
    # The distance barrier's nearest boundary point from the centre is at the minor axis.
    h, g = cbf_robot([1.0, 1.0, 0.0], [1.0, 1.0, 2.0, 1.0, 0.4], 0.3)
    assert h == pytest.approx(-1.0 - 0.3)
    np.testing.assert_allclose(np.abs(g[:2]), [math.sin(0.4), math.cos(0.4)], atol=1e-12)


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="ellipses"):
        cbf_robot([0, 0, 0], [0, 0, 1, 0, 0], 0.1)
    with pytest.raises(ValueError, match="ellipses"):
        cbf_robot([0, 0, 0], [0, 0, 1, 1], 0.1)
    with pytest.raises(ValueError, match="states"):
        cbf_robot([0, np.nan, 0], [0, 0, 1, 1, 0], 0.1)
    with pytest.raises(ValueError, match="d_safe"):
        cbf_robot([0, 0, 0], [0, 0, 1, 1, 0], -1.0)
    with pytest.raises(ValueError, match="s must"):
        cbf_user([0, 0, 0], [0, 0, 1, 1, 0], 0.1, 0.0)
    with pytest.raises(ValueError, match="broadcast"):
        cbf_robot(np.zeros((4, 3)), np.ones((3, 5)), 0.1)
    with pytest.raises(TypeError, match="states"):
        cbf_robot("abc", [0, 0, 1, 1, 0], 0.1)
    with pytest.raises(ValueError, match="barrier"):
        cbf_robot([0, 0, 0], [0, 0, 1, 1, 0], 0.1, barrier="ray")
    with pytest.raises(ValueError, match="points"):
        ellipse_signed_distance([0.0, 0.0, 1.0], [0, 0, 1, 1, 0])


@pytest.mark.parametrize("barrier", ["distance", "paper"])
def test_cpp_kernel_matches_numpy(barrier):
    core = pytest.importorskip("hexguide._core")
    rng = np.random.default_rng(5)
    states = rng.uniform(-3, 3, (9, 3))
    ell = np.concatenate(
        [
            rng.uniform(-3, 3, (7, 9, 2)),
            rng.uniform(0.02, 2.0, (7, 9, 2)),
            rng.uniform(-1.5, 1.5, (7, 9, 1)),
        ],
        axis=-1,
    )
    ell[0, 0, :2] = states[0, :2]  # one point exactly at a centre
    ell[1, 1, 2] = ell[1, 1, 3]  # a circle
    h, g = core.mpc_cbf(states, ell, 0.3, False, 0.9, 0.2, barrier=barrier)
    h_ref, g_ref = cbf_robot(states, ell, 0.3, barrier)
    np.testing.assert_allclose(h, h_ref, atol=1e-12)
    np.testing.assert_allclose(g, g_ref, atol=1e-12)
    h, g = core.mpc_cbf(states, ell, 0.25, True, 0.9, 0.2, barrier=barrier)
    h_ref, g_ref = cbf_user(states, ell, 0.25, 0.9, 0.2, barrier)
    np.testing.assert_allclose(h, h_ref, atol=1e-12)
    np.testing.assert_allclose(g, g_ref, atol=1e-12)
    with pytest.raises(ValueError, match="ellipses"):
        core.mpc_cbf(states, ell[:, :5], 0.3, False, 0.9, 0.0, barrier=barrier)
    with pytest.raises(ValueError, match="barrier"):
        core.mpc_cbf(states, ell, 0.3, False, 0.9, 0.0, barrier="ray")
