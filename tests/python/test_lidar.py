"""The simulated LiDAR against analytic ranges: ground plane, a wall, cylinders, a box top."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexguide.sim.lidar import Lidar, LidarConfig, _box_hits, _cylinder_hits
from hexguide.sim.world import Box, Cylinder, Pedestrian, World, clustering_scene

EXACT = LidarConfig(range_noise=0.0)


def beams_and_azimuths(lidar):
    cfg = lidar.config
    el = np.repeat(cfg.elevations(), cfg.n_azimuth)
    az = np.tile(cfg.azimuths(), cfg.n_beams)
    return el, az


def test_layout_is_32_beams_by_1800_firings():
    lidar = Lidar()
    assert lidar.n_rays == 32 * 1800
    el = np.degrees(lidar.config.elevations())
    assert el[0] == pytest.approx(-16.0) and el[-1] == pytest.approx(15.0)
    np.testing.assert_allclose(np.diff(el), 1.0)
    np.testing.assert_allclose(np.linalg.norm(lidar.directions, axis=1), 1.0)


def test_ground_plane_ranges():
    lidar = Lidar(EXACT)
    cloud = lidar.scan(World(), (3.0, -2.0, 0.7))
    el, _ = beams_and_azimuths(lidar)
    h = EXACT.mount_height
    expected_range = np.where(el < 0, h / np.sin(-np.minimum(el, -1e-12)), np.inf)
    returned = (expected_range >= EXACT.min_range) & (expected_range <= EXACT.max_range)
    finite = np.isfinite(cloud).all(axis=1)
    np.testing.assert_array_equal(finite, returned)
    # Returns lie on the ground at the beam's horizontal reach, in the body frame.
    np.testing.assert_allclose(cloud[finite, 2], 0.0, atol=1e-5)
    reach = np.hypot(cloud[finite, 0], cloud[finite, 1])
    np.testing.assert_allclose(reach, h / np.tan(-el[finite]), rtol=1e-5)
    # The lowest beam meets the ground ~1.74 m out, as docs/perception.md says.
    assert reach.min() == pytest.approx(0.5 / math.tan(math.radians(16)), rel=1e-5)


def test_wall_ranges_and_world_frame():
    wall = Box(center=(5.1, 0.0), size=(0.2, 40.0), yaw=0.0, height=3.0)  # face at x = 5
    lidar = Lidar(EXACT)
    pose = (0.0, 0.0, 0.0)
    cloud = lidar.scan(World(statics=(wall,)), pose)
    el, az = beams_and_azimuths(lidar)
    forward = np.cos(az) > 0.5
    with np.errstate(divide="ignore"):
        to_wall = 5.0 / (np.cos(el) * np.cos(az))
        to_ground = np.where(el < 0, 0.5 / np.sin(-el), np.inf)
    z_at_wall = 0.5 + to_wall * np.sin(el)
    hits_wall = forward & (to_wall < to_ground) & (z_at_wall <= 3.0) & (to_wall <= EXACT.max_range)
    assert hits_wall.sum() > 5000
    np.testing.assert_allclose(cloud[hits_wall, 0], 5.0, atol=1e-5)
    np.testing.assert_allclose(
        np.linalg.norm(cloud[hits_wall] - [0, 0, 0.5], axis=1), to_wall[hits_wall], rtol=1e-5
    )
    # Nothing is seen through the wall (rays past its ends at y = +-20 may reach beyond).
    seen = np.isfinite(cloud).all(axis=1) & (np.abs(cloud[:, 1]) < 15.0)
    assert cloud[seen, 0].max() <= 5.0 + 1e-5
    # The world frame is the body frame moved by the pose.
    moved = lidar.scan(
        World(statics=(Box((5.1 + 2.0, 1.0), (0.2, 40.0), 0.0, 3.0),)),
        (2.0, 1.0, 0.0),
        frame="world",
    )
    np.testing.assert_allclose(moved[hits_wall] - [2.0, 1.0, 0.0], cloud[hits_wall], atol=1e-4)


def test_cylinder_side_and_top():
    pole = Cylinder(center=(3.0, 0.0), radius=0.2, height=2.0)
    stool = Cylinder(center=(0.0, 2.0), radius=0.3, height=0.3)  # below the sensor: top visible
    lidar = Lidar(EXACT)
    cloud = lidar.scan(World(statics=(pole, stool)), (0.0, 0.0, 0.0))
    finite = np.isfinite(cloud).all(axis=1)
    p = cloud[finite].astype(np.float64)
    on_pole = np.abs(np.hypot(p[:, 0] - 3.0, p[:, 1]) - 0.2) < 1e-4
    assert on_pole.sum() > 100
    assert p[on_pole, 2].max() <= 2.0 + 1e-5
    on_top = (np.abs(p[:, 2] - 0.3) < 1e-5) & (np.hypot(p[:, 0], p[:, 1] - 2.0) <= 0.3 + 1e-5)
    assert on_top.sum() > 20
    # Every non-ground return is on one of the two surfaces.
    ground = np.abs(p[:, 2]) < 1e-5
    stool_side = np.abs(np.hypot(p[:, 0], p[:, 1] - 2.0) - 0.3) < 1e-4
    assert np.all(ground | on_pole | on_top | stool_side)


def test_rotated_box_returns_lie_on_its_surface():
    box = Box(center=(-2.0, 3.0), size=(1.2, 0.6), yaw=0.6, height=0.8)
    lidar = Lidar(EXACT)
    cloud = lidar.scan(World(statics=(box,)), (0.5, -0.5, 2.0), frame="world")
    p = cloud[np.isfinite(cloud).all(axis=1)].astype(np.float64)
    hits = p[p[:, 2] > 1e-4]
    assert hits.shape[0] > 100
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    u = c * (hits[:, 0] - box.center[0]) + s * (hits[:, 1] - box.center[1])
    v = -s * (hits[:, 0] - box.center[0]) + c * (hits[:, 1] - box.center[1])
    on_face = (np.abs(np.abs(u) - 0.6) < 1e-4) | (np.abs(np.abs(v) - 0.3) < 1e-4)
    on_top = np.abs(hits[:, 2] - 0.8) < 1e-4
    assert np.all((on_face | on_top) & (np.abs(u) <= 0.6 + 1e-4) & (np.abs(v) <= 0.3 + 1e-4))


def test_azimuth_culling_matches_testing_every_ray():
    world = clustering_scene(3)
    lidar = Lidar(EXACT)
    pose = (0.4, -0.3, 1.1)
    culled = lidar.ranges(world, pose, t=0.5)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = lidar.directions
    dx, dy, dz = c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]
    full = np.where(dz < 0, -0.5 / np.minimum(dz, -1e-300), np.inf)
    for shape in world.shapes_at(0.5):
        hit = (_box_hits if isinstance(shape, Box) else _cylinder_hits)(
            shape, pose[0], pose[1], 0.5, dx, dy, dz
        )
        full = np.minimum(full, hit)
    np.testing.assert_array_equal(culled, full)


def test_pedestrians_move_with_time():
    walker = Pedestrian(start=(3.0, -1.0), velocity=(0.0, 1.0))
    lidar = Lidar(EXACT)
    for t in (0.0, 1.0):
        cloud = lidar.scan(World(pedestrians=(walker,)), (0.0, 0.0, 0.0), t=t)
        p = cloud[np.isfinite(cloud).all(axis=1) & (cloud[:, 2] > 0.01)]
        centre = walker.at(t).center
        np.testing.assert_allclose(
            np.hypot(p[:, 0] - centre[0], p[:, 1] - centre[1]), 0.25, atol=1e-4
        )


def test_noise_and_dropout_statistics():
    cfg = LidarConfig(range_noise=0.03, dropout=0.1)
    lidar = Lidar(cfg, seed=4)
    exact = Lidar(EXACT).scan(World(), (0, 0, 0))
    noisy = lidar.scan(World(), (0, 0, 0))
    both = np.isfinite(exact).all(axis=1) & np.isfinite(noisy).all(axis=1)
    sensor = np.array([0, 0, 0.5])
    error = np.linalg.norm(noisy[both] - sensor, axis=1) - np.linalg.norm(
        exact[both] - sensor, axis=1
    )
    assert abs(error.std() - 0.03) < 0.002
    assert abs(error.mean()) < 0.002
    lost = np.isfinite(exact).all(axis=1) & ~np.isfinite(noisy).all(axis=1)
    assert abs(lost.sum() / np.isfinite(exact).all(axis=1).sum() - 0.1) < 0.02


def test_bad_configuration_and_arguments():
    with pytest.raises(ValueError, match="max_elevation_deg"):
        LidarConfig(min_elevation_deg=10, max_elevation_deg=-10)
    with pytest.raises(ValueError, match="max_range"):
        LidarConfig(min_range=5.0, max_range=1.0)
    with pytest.raises(ValueError, match="dropout"):
        LidarConfig(dropout=1.0)
    lidar = Lidar(LidarConfig(n_azimuth=36))
    with pytest.raises(TypeError, match="world"):
        lidar.scan("world", (0, 0, 0))
    with pytest.raises(ValueError, match="pose"):
        lidar.scan(World(), (0, 0))
    with pytest.raises(ValueError, match="frame"):
        lidar.scan(World(), (0, 0, 0), frame="sensor")
