"""Robot-user CBFs (eq. 19) against analytic cases, root-found boundary distances and finite
differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from hexguide.planning.cbf import cbf_robot, cbf_user, ellipse_boundary_distance, user_position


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


def test_circle_is_distance_minus_radius():
    h, grad = cbf_robot([3.0, 4.0, 0.7], [0.0, 0.0, 1.5, 1.5, 0.3], d_safe=0.5)
    assert h == pytest.approx(5.0 - 1.5 - 0.5)
    np.testing.assert_allclose(grad, [0.6, 0.8, 0.0], atol=1e-12)


def test_axis_aligned_ellipse_on_its_axes():
    ell = [1.0, 2.0, 2.0, 0.5, 0.0]
    h_major, _ = cbf_robot([5.0, 2.0, 0.0], ell, 0.0)
    h_minor, _ = cbf_robot([1.0, -1.0, 0.0], ell, 0.0)
    assert h_major == pytest.approx(4.0 - 2.0)
    assert h_minor == pytest.approx(3.0 - 0.5)
    # rotated by 90 degrees, the major axis points along y
    h_rot, _ = cbf_robot([1.0, 5.0, 0.0], [1.0, 2.0, 2.0, 0.5, math.pi / 2], 0.0)
    assert h_rot == pytest.approx(3.0 - 2.0)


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
def test_boundary_distance_matches_root_finding(ellipse, angle, distance):
    point = (ellipse[0] + distance * math.cos(angle), ellipse[1] + distance * math.sin(angle))
    d = ellipse_boundary_distance(point, ellipse)
    assert d == pytest.approx(_ray_distance(point, ellipse), rel=1e-9, abs=1e-12)
    h, _ = cbf_robot([point[0], point[1], 0.0], ellipse, 0.3)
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
)
def test_gradients_match_finite_differences(ellipse, state, s, phi):
    state = np.array(state)
    user = user_position(state, s, phi)
    # keep away from the centre, where the barrier's direction is undefined
    if min(np.hypot(*(state[:2] - ellipse[:2])), np.hypot(*(user - ellipse[:2]))) < 0.05:
        return
    _, g_r = cbf_robot(state, ellipse, 0.2)
    _, g_u = cbf_user(state, ellipse, 0.2, s, phi)
    fd_r = _fd_grad(lambda x: float(cbf_robot(x, ellipse, 0.2)[0]), state)
    fd_u = _fd_grad(lambda x: float(cbf_user(x, ellipse, 0.2, s, phi)[0]), state)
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
    h, g = cbf_user(states, ell, 0.1, 0.9, 0.2)
    assert h.shape == (4, 6) and g.shape == (4, 6, 3)
    for j in range(4):
        for k in range(6):
            hj, gj = cbf_user(states[k], ell[j, k], 0.1, 0.9, 0.2)
            assert h[j, k] == pytest.approx(float(hj))
            np.testing.assert_allclose(g[j, k], gj)


def test_at_the_centre_is_finite():
    h, g = cbf_robot([1.0, 1.0, 0.0], [1.0, 1.0, 2.0, 1.0, 0.4], 0.3)
    assert h == pytest.approx(-2.0 - 0.3)
    assert np.all(np.isfinite(g))
    assert np.linalg.norm(g) == pytest.approx(1.0)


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


def test_cpp_kernel_matches_numpy():
    core = pytest.importorskip("hexguide._core")
    rng = np.random.default_rng(5)
    states = rng.uniform(-3, 3, (9, 3))
    ell = np.concatenate(
        [
            rng.uniform(-3, 3, (7, 9, 2)),
            rng.uniform(0.2, 1.0, (7, 9, 2)),
            rng.uniform(-1.5, 1.5, (7, 9, 1)),
        ],
        axis=-1,
    )
    ell[0, 0, :2] = states[0, :2]  # one point exactly at a centre
    h, g = core.mpc_cbf(states, ell, 0.3, False, 0.9, 0.2)
    h_ref, g_ref = cbf_robot(states, ell, 0.3)
    np.testing.assert_allclose(h, h_ref, atol=1e-12)
    np.testing.assert_allclose(g, g_ref, atol=1e-12)
    h, g = core.mpc_cbf(states, ell, 0.25, True, 0.9, 0.2)
    h_ref, g_ref = cbf_user(states, ell, 0.25, 0.9, 0.2)
    np.testing.assert_allclose(h, h_ref, atol=1e-12)
    np.testing.assert_allclose(g, g_ref, atol=1e-12)
    with pytest.raises(ValueError, match="ellipses"):
        core.mpc_cbf(states, ell[:, :5], 0.3, False, 0.9, 0.0)
