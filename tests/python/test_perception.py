"""The perception stage end to end on simulated scenes, its sliding window, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hexguide
from hexguide import Perception, PerceptionConfig
from hexguide.sim.lidar import Lidar
from hexguide.sim.world import Box, Cylinder, Pedestrian, World, clustering_scene


def inside_ellipse(ellipse, x, y, tol=1e-9):
    cx, cy, a, b, theta = ellipse
    c, s = math.cos(theta), math.sin(theta)
    u = c * (x - cx) + s * (y - cy)
    v = -s * (x - cx) + c * (y - cy)
    return (u / a) ** 2 + (v / b) ** 2 <= 1.0 + tol


def run_scans(world, perception, n_scans, speed=0.6, seed=0):
    lidar = Lidar(seed=seed)
    result = None
    for i in range(n_scans):
        t = i * lidar.config.period
        pose = (speed * t, 0.0, 0.2)
        cloud = lidar.scan(world, pose, t)
        result = perception.process(cloud, pose)
    return result, cloud, pose, t


SCENE = World(
    statics=(
        Box((4.0, 0.5), (0.6, 0.5), 0.3, 0.8),  # a cardboard box
        Box((-1.0, 5.0), (6.0, 0.2), 0.0, 2.0),  # a wall
        Cylinder((2.0, -3.0), 0.1, 1.5),  # a pole
        Cylinder((-4.0, -2.0), 0.3, 0.9),  # a bin
    ),
    pedestrians=(Pedestrian((1.5, 2.5), (1.0, 0.0), 0.25, 1.7),),
)


@pytest.fixture(scope="module")
def scene_result():
    perception = Perception(PerceptionConfig())
    result, cloud, pose, t = run_scans(SCENE, perception, 4)
    return result.copy(), cloud, pose, t


def test_grids_are_consistent_with_the_kernels(scene_result):
    result, cloud, _pose, _ = scene_result
    n = PerceptionConfig().grid_cells
    assert result.elevation.shape == result.gradient.shape == (n, n)
    assert result.binary.dtype == np.bool_ and result.labels.dtype == np.int32
    s = hexguide.sobel_gradient(result.elevation, result.resolution)
    np.testing.assert_array_equal(s, result.gradient)
    g = hexguide.binarize(result.elevation, result.gradient, 0.15, 1.0)
    np.testing.assert_array_equal(g, result.binary)
    np.testing.assert_array_equal(hexguide.grid_dbscan(result.binary, 1, 3), result.labels)
    assert result.n_non_finite == int((~np.isfinite(cloud).all(axis=1)).sum())
    assert result.n_points == cloud.shape[0]


def test_float64_and_strided_clouds_give_the_same_frame():
    lidar = Lidar(seed=5)
    cloud = lidar.scan(SCENE, (0.0, 0.0, 0.3))
    results = []
    for variant in (cloud, cloud.astype(np.float64), np.hstack([cloud, cloud])[:, :3]):
        perception = Perception(PerceptionConfig(n_scans=1))
        results.append(perception.process(variant, (0.0, 0.0, 0.3)).copy())
    for other in results[1:]:
        np.testing.assert_array_equal(other.elevation, results[0].elevation)
        np.testing.assert_array_equal(other.ellipses, results[0].ellipses)


def test_every_clustered_cell_is_inside_its_ellipse(scene_result):
    result, _, _, _ = scene_result
    x0, y0 = result.origin
    res = result.resolution
    assert result.n_clusters == result.labels.max() + 1
    for label, ellipse in enumerate(result.ellipses):
        assert ellipse[2] >= ellipse[3] > 0
        iy, ix = np.nonzero(result.labels == label)
        for dx in (0, 1):
            for dy in (0, 1):
                assert inside_ellipse(ellipse, x0 + (ix + dx) * res, y0 + (iy + dy) * res).all()


def test_obstacles_are_found_where_they_are(scene_result):
    result, cloud, pose, t = scene_result
    shapes = SCENE.shapes_at(t)
    # Every ellipse belongs to a real obstacle: its centre is within 0.5 m of a footprint.
    n = result.elevation.shape[0]
    near = SCENE.occupancy(result.origin, result.resolution, (n, n), t=t)
    for ellipse in result.ellipses:
        ix = int((ellipse[0] - result.origin[0]) / result.resolution)
        iy = int((ellipse[1] - result.origin[1]) / result.resolution)
        r = int(0.5 / result.resolution)
        assert near[max(iy - r, 0) : iy + r + 1, max(ix - r, 0) : ix + r + 1].any()
    # Every shape is covered: the LiDAR's hits on it (above q_th) lie inside the ellipses.
    c, s = math.cos(pose[2]), math.sin(pose[2])
    p = cloud[np.isfinite(cloud).all(axis=1)].astype(np.float64)
    wx, wy = c * p[:, 0] - s * p[:, 1] + pose[0], s * p[:, 0] + c * p[:, 1] + pose[1]
    high = p[:, 2] > 0.15
    covered = np.zeros(wx.shape, dtype=bool)
    for ellipse in result.ellipses:
        covered |= inside_ellipse(ellipse, wx, wy)
    for shape in shapes:
        grown = shape.contains(wx, wy) | _within(shape, wx, wy, 0.03)
        hits = high & grown
        assert hits.sum() > 10, shape
        assert covered[hits].mean() >= 0.99, shape
    # and small obstacles' whole footprints are enclosed (seen from the robot, a pole and a
    # box are covered by their front faces plus the one-cell gradient rim).
    pole = shapes[2]
    angle = np.linspace(0, 2 * np.pi, 16)
    px = pole.center[0] + 0.5 * pole.radius * np.cos(angle)
    py = pole.center[1] + 0.5 * pole.radius * np.sin(angle)
    assert any(inside_ellipse(e, px, py).all() for e in result.ellipses)


def _within(shape, x, y, margin):
    xmin, ymin, xmax, ymax = shape.footprint_bounds()
    return (x >= xmin - margin) & (x <= xmax + margin) & (y >= ymin - margin) & (y <= ymax + margin)


def test_moving_pedestrian_does_not_smear_but_plain_accumulation_does():
    runner = World(pedestrians=(Pedestrian((2.0, -2.0), (0.0, 1.5), 0.25, 1.7),))
    kept = Perception(PerceptionConfig(n_scans=5))
    smeared = Perception(PerceptionConfig(n_scans=5, history_max_height=math.inf))
    result, _, _, t = run_scans(runner, kept, 5, speed=0.0)
    plain, _, _, _ = run_scans(runner, smeared, 5, speed=0.0)
    centre = runner.pedestrians[0].at(t).center

    def extent_along_y(r):
        iy, _ix = np.nonzero(r.binary)
        y = r.origin[1] + (iy + 0.5) * r.resolution
        return y.min() - centre[1], y.max() - centre[1]

    lo, hi = extent_along_y(result)
    assert lo > -0.25 - 0.15 and hi < 0.25 + 0.15  # the body plus the gradient rim
    lo_plain, _ = extent_along_y(plain)
    assert lo_plain < -0.25 - 0.4  # 0.4 s of walking at 1.5 m/s left behind


def test_sliding_window_densifies_the_ground():
    world = clustering_scene(1)
    one = Perception(PerceptionConfig(n_scans=1))
    five = Perception(PerceptionConfig(n_scans=5))
    r1, _, _, _ = run_scans(world, one, 5)
    r5, _, _, _ = run_scans(world, five, 5)
    known1 = np.isfinite(r1.elevation).sum()
    known5 = np.isfinite(r5.elevation).sum()
    assert known5 > 1.3 * known1
    assert r5.n_history > 0 and r1.n_history == 0
    # History adds ground, never height evidence: obstacle-by-height cells are the newest scan's.
    assert ((r5.elevation > 0.15) == (np.nan_to_num(r1.elevation, nan=-1) > 0.15)).all()
    one.reset()
    assert len(one._history) == 0


def test_results_are_read_only_views_until_copied():
    perception = Perception(PerceptionConfig(resolution=0.1))
    lidar = Lidar(seed=2)
    world = clustering_scene(2)
    first = perception.process(lidar.scan(world, (0, 0, 0)), (0, 0, 0))
    kept = first.copy()
    with pytest.raises(ValueError):
        first.elevation[0, 0] = 1.0
    perception.process(lidar.scan(world, (1.0, 0.0, 0.5)), (1.0, 0.0, 0.5))
    assert not np.array_equal(first.elevation, kept.elevation, equal_nan=True)
    assert set(first.stage_seconds) == {
        "crop",
        "elevation",
        "gradient_binary",
        "clustering",
        "ellipses",
    }


@pytest.mark.skipif(not hexguide._core.with_pcl, reason="built without PCL")
def test_voxel_option_runs_and_keeps_obstacles():
    perception = Perception(PerceptionConfig(voxel_size=0.05, n_scans=1))
    result, _, _, _ = run_scans(SCENE, perception, 1)
    assert result.n_clusters >= 4


@pytest.mark.parametrize(
    ("cloud", "error", "match"),
    [
        (np.zeros((0, 3), np.float32), ValueError, "cloud must contain at least one point"),
        (np.full((10, 3), np.nan, np.float32), ValueError, "cloud has no finite point"),
        (np.full((10, 3), np.inf), ValueError, "cloud has no finite point"),
        (np.zeros((10, 4), np.float32), ValueError, r"cloud must have shape \(n, 3\)"),
        (np.zeros(30, np.float32), ValueError, r"cloud must have shape \(n, 3\)"),
        (np.zeros((10, 3), np.int32), TypeError, "cloud must have dtype"),
        (np.zeros((10, 3), object), TypeError, "cloud must have dtype"),
        ("points", TypeError, "cloud"),
    ],
)
def test_bad_clouds(cloud, error, match):
    perception = Perception(PerceptionConfig(resolution=0.1))
    with pytest.raises(error, match=match):
        perception.process(cloud, (0.0, 0.0, 0.0))


def test_bad_poses():
    perception = Perception(PerceptionConfig(resolution=0.1))
    cloud = np.zeros((5, 3), np.float32)
    with pytest.raises(ValueError, match="pose"):
        perception.process(cloud, (0.0, 0.0))
    with pytest.raises(ValueError, match=r"pose\[1\]"):
        perception.process(cloud, (0.0, math.inf, 0.0))
    with pytest.raises(TypeError, match="pose"):
        perception.process(cloud, 3.0)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"resolution": 0.0}, ValueError, "resolution"),
        ({"resolution": -0.05}, ValueError, "resolution"),
        ({"window_size": 0.0}, ValueError, "window_size"),
        ({"resolution": 1e-4}, ValueError, "cells a side"),
        ({"z_min": 1.0, "z_max": 0.5}, ValueError, "z_min"),
        ({"k": 0}, ValueError, "k"),
        ({"min_pts": 0}, ValueError, "min_pts"),
        ({"k": 1.5}, TypeError, "k"),
        ({"n_scans": 0}, ValueError, "n_scans"),
        ({"voxel_size": 0.0}, ValueError, "voxel_size"),
        ({"s_th": -1.0}, ValueError, "s_th"),
        ({"q_th": math.nan}, ValueError, "q_th"),
        ({"history_max_height": math.nan}, ValueError, "history_max_height"),
    ],
)
def test_bad_configs(kwargs, error, match):
    with pytest.raises(error, match=match):
        PerceptionConfig(**kwargs)


def test_config_grid_sizes_of_the_paper():
    for n in (150, 300, 450, 600, 750, 900):
        assert PerceptionConfig(resolution=15.0 / n).grid_cells == n
    with pytest.raises(TypeError, match="config"):
        Perception({"resolution": 0.05})


def test_window_spans_n_scans_even_through_empty_scans():
    perception = Perception(PerceptionConfig(n_scans=3, resolution=0.1))
    lidar = Lidar(seed=1)
    world = World()
    ground = lidar.scan(world, (0.0, 0.0, 0.0))
    far = np.array([[100.0, 0.0, 0.0]], dtype=np.float32)  # finite, but outside the window
    assert perception.process(ground, (0, 0, 0)).n_history == 0
    assert perception.process(far, (0, 0, 0)).n_history > 0
    assert perception.process(far, (0, 0, 0)).n_history > 0  # the ground scan is 2 scans old
    assert perception.process(far, (0, 0, 0)).n_history == 0  # and now it has left the window


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_shapes=st.integers(0, 8),
    cells=st.sampled_from([150, 300, 450]),
    theta=st.floats(-math.pi, math.pi),
)
def test_random_scenes_give_valid_frames(seed, n_shapes, cells, theta):
    rng = np.random.default_rng(seed)
    shapes = []
    for _ in range(n_shapes):
        centre = tuple(rng.uniform(-7, 7, 2))
        if np.hypot(*centre) < 1.0:
            continue
        if rng.random() < 0.5:
            shapes.append(
                Box(
                    centre,
                    tuple(rng.uniform(0.1, 2.0, 2)),
                    rng.uniform(-1.5, 1.5),
                    rng.uniform(0.05, 2.5),
                )
            )
        else:
            shapes.append(Cylinder(centre, rng.uniform(0.05, 0.5), rng.uniform(0.05, 2.5)))
    world = World(statics=tuple(shapes))
    perception = Perception(PerceptionConfig(resolution=15.0 / cells, n_scans=2))
    lidar = Lidar(seed=seed % 1000)
    pose = (0.0, 0.0, theta)
    for _ in range(2):
        result = perception.process(lidar.scan(world, pose), pose)
    assert np.isfinite(result.ellipses).all()
    assert result.ellipses.shape == (result.labels.max() + 1, 5)
    assert np.all(result.ellipses[:, 2] >= result.ellipses[:, 3])
    assert np.all(result.ellipses[:, 3] > 0)
    assert not (result.binary & np.isnan(result.elevation)).any()
    assert not ((result.labels >= 0) & ~result.binary).any()  # labels only obstacle cells
    x0, y0 = result.origin
    res = result.resolution
    for label, ellipse in enumerate(result.ellipses):
        iy, ix = np.nonzero(result.labels == label)
        for dx in (0, 1):
            for dy in (0, 1):
                assert inside_ellipse(ellipse, x0 + (ix + dx) * res, y0 + (iy + dy) * res).all()
