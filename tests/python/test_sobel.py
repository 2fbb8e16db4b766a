"""Sobel slope and eq. 24 binarisation against scipy.ndimage.sobel and numpy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

import hexguide


def scipy_slope(q, resolution):
    q64 = q.astype(np.float64)
    return np.hypot(ndimage.sobel(q64, axis=0), ndimage.sobel(q64, axis=1)) / (8.0 * resolution)


def stencil_touches_nan(q):
    return ndimage.maximum_filter(np.isnan(q), size=3, mode="nearest")


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    ny=st.integers(1, 50),
    nx=st.integers(1, 50),
    nan_fraction=st.sampled_from([0.0, 0.02, 0.2]),
    resolution=st.floats(0.01, 0.5),
)
def test_sobel_matches_scipy_away_from_nan(seed, ny, nx, nan_fraction, resolution):
    rng = np.random.default_rng(seed)
    # Ground with obstacles: a mix of flat, noisy and step-shaped heights.
    q = rng.normal(0.0, 0.02, (ny, nx))
    q += (rng.random((ny, nx)) < 0.1) * rng.uniform(0.2, 1.5, (ny, nx))
    q = q.astype(np.float32)
    q[rng.random((ny, nx)) < nan_fraction] = np.nan
    s = hexguide.sobel_gradient(q, resolution)
    assert s.dtype == np.float32 and s.shape == q.shape
    touched = stencil_touches_nan(q)
    np.testing.assert_array_equal(np.isnan(s), touched)
    expected = scipy_slope(np.where(np.isnan(q), 0, q), resolution)
    np.testing.assert_allclose(s[~touched], expected[~touched], rtol=1e-5, atol=1e-5 / resolution)


def test_plane_slope_is_its_gradient():
    res = 0.05
    iy, ix = np.mgrid[0:20, 0:30]
    q = (0.3 * (ix + 0.5) * res - 0.4 * (iy + 0.5) * res).astype(np.float32)
    s = hexguide.sobel_gradient(q, res)
    np.testing.assert_allclose(s[1:-1, 1:-1], 0.5, rtol=1e-4)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    q_th=st.floats(-0.5, 1.0),
    s_th=st.floats(0.0, 5.0),
)
def test_binarize_is_height_or_slope_and_unknown_is_free(seed, q_th, s_th):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.2, 1.0, (30, 40)).astype(np.float32)
    q[rng.random(q.shape) < 0.2] = np.nan
    s = hexguide.sobel_gradient(q, 0.05)
    g = hexguide.binarize(q, s, q_th, s_th)
    with np.errstate(invalid="ignore"):
        expected = ~np.isnan(q) & ((q > np.float32(q_th)) | (s > np.float32(s_th)))
    np.testing.assert_array_equal(g, expected)
    assert g.dtype == np.bool_


def test_binarize_never_marks_unknown_even_with_given_gradient():
    q = np.array([[np.nan, 0.0, 0.5]], dtype=np.float32)
    s = np.array([[9.0, 9.0, 0.0]], dtype=np.float32)
    np.testing.assert_array_equal(hexguide.binarize(q, s, 0.15, 1.0), [[False, True, True]])


def test_sobel_and_binarize_reject_bad_input():
    q = np.zeros((4, 4), dtype=np.float32)
    with pytest.raises(ValueError, match="resolution"):
        hexguide.sobel_gradient(q, 0.0)
    with pytest.raises(ValueError, match="elevation"):
        hexguide.sobel_gradient(np.zeros((2, 2, 2)), 0.1)
    with pytest.raises(ValueError, match="elevation"):
        hexguide.sobel_gradient(np.array([[0.0, np.inf]]), 0.1)
    with pytest.raises(TypeError, match="elevation"):
        hexguide.sobel_gradient(np.zeros((3, 3), dtype=bool), 0.1)
    with pytest.raises(ValueError, match="gradient"):
        hexguide.binarize(q, np.zeros((3, 4)), 0.1, 1.0)
    with pytest.raises(ValueError, match="q_th"):
        hexguide.binarize(q, q, np.nan, 1.0)
    # So small that the float scale 1 / (8 res) overflows: refused rather than NaN slopes on
    # flat, known cells.
    with pytest.raises(ValueError, match="resolution is too small"):
        hexguide.sobel_gradient(np.zeros((3, 3), dtype=np.float32), 1e-300)
    assert np.all(hexguide.sobel_gradient(np.zeros((3, 3), dtype=np.float32), 1e-39) == 0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sobel_matches_scipy_on_wide_sparse_grids(seed):
    # Wide rows exercise whole 64-cell blocks, skipped unknown blocks and partial last blocks;
    # the known cells form rings like a LiDAR's ground returns.
    rng = np.random.default_rng(seed)
    ny, nx = 90, 333
    iy, ix = np.mgrid[0:ny, 0:nx]
    radius = np.hypot(iy - ny / 2, ix - nx / 3)
    rings = (radius % 17) < rng.uniform(2, 6)
    q = np.where(rings, rng.normal(0, 0.02, (ny, nx)), np.nan).astype(np.float32)
    q[rng.random((ny, nx)) < 0.01] = 1.2
    res = 15.0 / 900
    s = hexguide.sobel_gradient(q, res)
    touched = stencil_touches_nan(q)
    assert (~touched).sum() > 1000 and touched.sum() > 1000
    np.testing.assert_array_equal(np.isnan(s), touched)
    expected = scipy_slope(np.where(np.isnan(q), 0, q), res)
    np.testing.assert_allclose(s[~touched], expected[~touched], rtol=1e-5, atol=1e-5 / res)
    g = hexguide.binarize(q, s, 0.15, 1.0)
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(g, ~np.isnan(q) & ((q > 0.15) | (s > 1.0)))
