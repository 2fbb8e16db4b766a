"""Point-cloud input: crop to the local map (against a numpy reference) and voxel downsampling
(against a numpy centroid-per-voxel reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hexguide


def reference_crop(points, pose, size, z_min, z_max):
    x, y, theta = pose
    p = points.astype(np.float64)
    finite = np.isfinite(p).all(axis=1)
    c, s = math.cos(theta), math.sin(theta)
    half = size / 2
    with np.errstate(invalid="ignore"):
        dx = c * p[:, 0] - s * p[:, 1]
        dy = s * p[:, 0] + c * p[:, 1]
        inside = (
            finite
            & (dx >= -half)
            & (dx < half)
            & (dy >= -half)
            & (dy < half)
            & (p[:, 2] >= z_min)
            & (p[:, 2] <= z_max)
        )
    world = np.stack([dx + x, dy + y, p[:, 2]], axis=1)[inside]
    return world, int((~finite).sum()), int((finite & ~inside).sum())


def random_cloud(rng, n, dtype, nan_fraction=0.1):
    points = rng.uniform(-10, 10, size=(n, 3))
    points[:, 2] = rng.uniform(-1.0, 3.0, size=n)
    bad = rng.random(n) < nan_fraction
    points[bad, rng.integers(0, 3, size=int(bad.sum()))] = rng.choice(
        [np.nan, np.inf, -np.inf], size=int(bad.sum())
    )
    return points.astype(dtype)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    x=st.floats(-50, 50),
    y=st.floats(-50, 50),
    theta=st.floats(-math.pi, math.pi),
    size=st.floats(0.5, 20),
    dtype=st.sampled_from([np.float32, np.float64]),
)
def test_crop_matches_reference(seed, x, y, theta, size, dtype):
    rng = np.random.default_rng(seed)
    cloud = random_cloud(rng, 500, dtype)
    result = hexguide.crop_points(cloud, (x, y, theta), size, -0.2, 2.0)
    expected, n_non_finite, n_outside = reference_crop(cloud, (x, y, theta), size, -0.2, 2.0)
    assert result.points.dtype == np.float32
    assert result.n_input == 500
    assert result.n_non_finite == n_non_finite
    assert result.n_outside == n_outside
    assert result.n_kept == expected.shape[0]
    assert result.n_input == result.n_non_finite + result.n_outside + result.n_kept
    np.testing.assert_allclose(result.points, expected, atol=1e-4 * (1 + abs(x) + abs(y)))


def test_crop_window_follows_the_robot_heading_and_position():
    # One point 2 m ahead of a robot at (10, 5) facing +y lands at (10, 7).
    result = hexguide.crop_points(np.array([[2.0, 0.0, 0.3]]), (10.0, 5.0, math.pi / 2))
    np.testing.assert_allclose(result.points, [[10.0, 7.0, 0.3]], atol=1e-6)
    # An explicit centre moves the window, not the points.
    far = hexguide.crop_points(np.array([[2.0, 0.0, 0.3]]), (10.0, 5.0, 0.0), 1.0, center=(0, 0))
    assert far.n_kept == 0 and far.n_outside == 1


def test_all_nan_cloud_is_counted_not_fatal():
    cloud = np.full((100, 3), np.nan, dtype=np.float32)
    result = hexguide.crop_points(cloud)
    assert result.n_non_finite == 100 and result.n_kept == 0


@pytest.mark.parametrize(
    ("points", "error", "match"),
    [
        (np.zeros((5, 2)), ValueError, "points must have shape"),
        (np.zeros((5, 3, 1)), ValueError, "points must have shape"),
        (np.zeros((5, 3), dtype=np.int64), TypeError, "points must have dtype"),
        (np.zeros((5, 3), dtype=bool), TypeError, "points must have dtype"),
        ("cloud", TypeError, "points"),
        (None, TypeError, "points"),
    ],
)
def test_crop_rejects_bad_points(points, error, match):
    with pytest.raises(error, match=match):
        hexguide.crop_points(points)


def test_crop_rejects_bad_parameters():
    cloud = np.zeros((3, 3))
    with pytest.raises(ValueError, match="window_size"):
        hexguide.crop_points(cloud, window_size=0.0)
    with pytest.raises(ValueError, match="z_min"):
        hexguide.crop_points(cloud, z_min=1.0, z_max=0.0)
    with pytest.raises(ValueError, match="pose"):
        hexguide.crop_points(cloud, pose=(0.0, 0.0))
    with pytest.raises(ValueError, match=r"pose\[2\]"):
        hexguide.crop_points(cloud, pose=(0.0, 0.0, math.nan))


def test_crop_accepts_non_contiguous_views():
    rng = np.random.default_rng(1)
    base = rng.uniform(-3, 3, size=(200, 6)).astype(np.float32)
    view = base[:, ::2]
    result = hexguide.crop_points(view)
    expected, _, _ = reference_crop(np.ascontiguousarray(view), (0, 0, 0), 15.0, -np.inf, np.inf)
    np.testing.assert_allclose(result.points, expected, atol=1e-6)


def reference_voxel(points, leaf):
    keys = np.floor(points / leaf).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    sums = np.zeros((inverse.max() + 1, 3))
    np.add.at(sums, inverse, points)
    counts = np.bincount(inverse)
    return sums / counts[:, None]


def sort_rows(a):
    return a[np.lexsort(a.T[::-1])]


@pytest.mark.skipif(not hexguide._core.with_pcl, reason="built without PCL")
@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), leaf=st.sampled_from([0.05, 0.1, 0.25]))
def test_voxel_downsample_matches_centroids(seed, leaf):
    rng = np.random.default_rng(seed)
    # Points clustered around voxel centres, clear of voxel faces, so float rounding inside PCL
    # cannot move a point across one.
    voxels = rng.integers(-40, 40, size=(60, 3))
    centres = (voxels + 0.5) * leaf
    points = centres[rng.integers(0, 60, size=400)] + rng.uniform(-0.4, 0.4, (400, 3)) * leaf
    cloud = points.astype(np.float32)
    with_nan = np.vstack([cloud, [[np.nan, 0, 0]]]).astype(np.float32)
    got = hexguide.voxel_downsample(with_nan, leaf)
    expected = reference_voxel(cloud.astype(np.float64), leaf)
    assert got.shape == expected.shape
    np.testing.assert_allclose(sort_rows(got), sort_rows(expected), atol=1e-5)


@pytest.mark.skipif(not hexguide._core.with_pcl, reason="built without PCL")
def test_voxel_downsample_rejects_bad_leaf():
    cloud = np.array([[0, 0, 0], [50, 50, 5]], dtype=np.float32)
    with pytest.raises(ValueError, match="leaf_size"):
        hexguide.voxel_downsample(cloud, 0.0)
    with pytest.raises(ValueError, match="leaf_size"):
        hexguide.voxel_downsample(cloud, 1e-4)  # PCL's voxel indices would overflow
    assert hexguide.voxel_downsample(np.full((4, 3), np.nan, np.float32), 0.1).shape == (0, 3)


def test_crop_rejects_bad_center():
    cloud = np.zeros((3, 3))
    with pytest.raises(TypeError, match="center"):
        hexguide.crop_points(cloud, center=1.0)
    with pytest.raises(ValueError, match=r"center\[0\]"):
        hexguide.crop_points(cloud, center=(math.nan, 0.0))


@pytest.mark.parametrize("pose", [(1e39, 0.0, 0.0), (0.0, -1.0000001e9, 0.0)])
def test_crop_points_refuses_a_pose_beyond_the_map(pose):
    """A pose beyond 1e9 m is refused by name: at x = 1e39 the float32 points were inf."""
    cloud = np.ones((5, 3), dtype=np.float32)
    with pytest.raises(ValueError, match="pose"):
        hexguide.crop_points(cloud, pose)
    # The limit itself is a position like any other.
    kept = hexguide.crop_points(cloud, (1e9, 0.0, 0.0), window_size=1e3).points
    assert kept.shape == (5, 3) and np.isfinite(kept).all()
