"""Elevation grid (max z per cell) against a numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hexguide


def reference_elevation(points, origin, resolution, shape):
    p = points.astype(np.float64)
    grid = np.full(shape, -np.inf)
    finite = np.isfinite(p).all(axis=1)
    p = p[finite]
    ix = np.floor((p[:, 0] - origin[0]) * (1.0 / resolution))
    iy = np.floor((p[:, 1] - origin[1]) * (1.0 / resolution))
    inside = (ix >= 0) & (ix < shape[1]) & (iy >= 0) & (iy < shape[0])
    np.maximum.at(grid, (iy[inside].astype(int), ix[inside].astype(int)), p[inside, 2])
    grid[np.isneginf(grid)] = np.nan
    return grid.astype(np.float32)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    x0=st.floats(-10, 10),
    y0=st.floats(-10, 10),
    resolution=st.floats(0.02, 1.0),
    ny=st.integers(1, 60),
    nx=st.integers(1, 60),
    n=st.integers(0, 3000),
    dtype=st.sampled_from([np.float32, np.float64]),
)
def test_elevation_matches_reference(seed, x0, y0, resolution, ny, nx, n, dtype):
    rng = np.random.default_rng(seed)
    points = np.empty((n, 3))
    points[:, 0] = rng.uniform(x0 - 1, x0 + nx * resolution + 1, n)
    points[:, 1] = rng.uniform(y0 - 1, y0 + ny * resolution + 1, n)
    points[:, 2] = rng.uniform(-0.5, 2.0, n)
    points[rng.random(n) < 0.05, 0] = np.nan
    points = points.astype(dtype)
    grid = hexguide.elevation_grid(points, (x0, y0), resolution, (ny, nx))
    assert grid.dtype == np.float32 and grid.shape == (ny, nx)
    expected = reference_elevation(points, (x0, y0), resolution, (ny, nx))
    np.testing.assert_array_equal(grid, expected)  # NaN positions included


def test_cell_centre_convention():
    # The centre of cell [iy=2, ix=5] of a grid at origin (-1, 3) with 0.5 m cells.
    x = -1 + (5 + 0.5) * 0.5
    y = 3 + (2 + 0.5) * 0.5
    grid = hexguide.elevation_grid(np.array([[x, y, 0.8]]), (-1.0, 3.0), 0.5, (4, 8))
    assert grid[2, 5] == np.float32(0.8)
    assert np.isnan(grid).sum() == 4 * 8 - 1


def test_max_wins_and_empty_is_nan():
    points = np.array([[0.1, 0.1, 0.2], [0.2, 0.3, 1.5], [0.4, 0.4, 0.7], [1.5, 0.5, -0.1]])
    grid = hexguide.elevation_grid(points, (0.0, 0.0), 1.0, (2, 2))
    assert grid[0, 0] == np.float32(1.5)
    assert grid[0, 1] == np.float32(-0.1)
    assert np.isnan(grid[1]).all()


def test_elevation_rejects_bad_input():
    points = np.zeros((3, 3))
    with pytest.raises(ValueError, match="resolution"):
        hexguide.elevation_grid(points, (0, 0), 0.0, (3, 3))
    with pytest.raises(ValueError, match="resolution"):
        hexguide.elevation_grid(points, (0, 0), -0.1, (3, 3))
    with pytest.raises(ValueError, match="shape"):
        hexguide.elevation_grid(points, (0, 0), 0.1, (3,))
    with pytest.raises(ValueError, match=r"shape\[0\]"):
        hexguide.elevation_grid(points, (0, 0), 0.1, (0, 3))
    with pytest.raises(ValueError, match="origin"):
        hexguide.elevation_grid(points, (0, np.nan), 0.1, (3, 3))
    with pytest.raises(TypeError, match="points"):
        hexguide.elevation_grid(points.astype(int), (0, 0), 0.1, (3, 3))
    with pytest.raises(ValueError, match="points"):
        hexguide.elevation_grid(np.zeros((3, 4)), (0, 0), 0.1, (3, 3))
