"""Terrain of the project's simulator: the height field against its definitions, and the LiDAR's
ray caster against analytic ranges on slopes, ramps, steps and drop-offs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexguide.sim.lidar import Lidar, LidarConfig
from hexguide.sim.terrain import Ramp, Rough, Slope, Step, Terrain
from hexguide.sim.world import World

EXACT = LidarConfig(range_noise=0.0)


def test_heights_follow_the_definitions():
    ramp = Ramp((1.0, 0.0), 0.0, 0.1, 3.0, width=2.0)
    x = np.array([0.0, 1.0, 2.5, 4.0, 9.0, 2.5])
    y = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.5])
    np.testing.assert_allclose(ramp.height(x, y), [0.0, 0.0, 0.15, 0.3, 0.3, 0.0])
    step = Step((0.0, 0.0), (2.0, 1.0), math.pi / 2, -0.2)  # 2 m along y, 1 m along x
    np.testing.assert_allclose(
        step.height(np.array([0.4, 0.6, 0.0]), np.array([0.9, 0.0, 1.1])), [-0.2, 0.0, 0.0]
    )
    np.testing.assert_allclose(
        step.edge_distance(np.array([0.0, 0.0]), np.array([0.0, 1.5])), [0.5, 0.5]
    )
    slope = Slope((0.05, -0.02), origin=(1.0, 1.0))
    assert float(slope.height(np.array(3.0), np.array(0.0))) == pytest.approx(0.12)
    rough = Rough(0.02, 0.4, seed=7)
    gx, gy = np.meshgrid(np.linspace(-5, 5, 301), np.linspace(-5, 5, 301))
    z = rough.height(gx, gy)
    assert np.abs(z).max() <= 0.02 + 1e-12
    assert np.abs(z).max() > 0.01  # not flat
    terrain = Terrain((slope, ramp, step, rough))
    np.testing.assert_allclose(
        terrain.height(gx, gy),
        slope.height(gx, gy) + ramp.height(gx, gy) + step.height(gx, gy) + z,
    )


@pytest.mark.parametrize("gradient", [(1.0 / 12.0, 0.0), (-0.05, 0.07)])
def test_returns_lie_on_a_tilted_plane_and_z_is_measured_from_the_ground_below(gradient):
    terrain = Terrain((Slope(gradient),))
    world = World(terrain=terrain)
    pose = (2.0, -1.0, 0.4)
    lidar = Lidar(EXACT)
    body = lidar.scan(world, pose)
    wpts = lidar.scan(world, pose, frame="world")
    ok = np.isfinite(body).all(axis=1)
    np.testing.assert_allclose(wpts[ok, 2], terrain.height(wpts[ok, 0], wpts[ok, 1]), atol=1e-5)
    below = world.ground_height(2.0, -1.0)
    np.testing.assert_allclose(body[ok, 2], wpts[ok, 2] - below, atol=1e-5)
    # The analytic range of the ray to a plane z = g . p: (h0 - g . o) / (g . d - dz).
    d = lidar.directions
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy, dz = c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]
    h0 = below + EXACT.mount_height
    plane0 = gradient[0] * pose[0] + gradient[1] * pose[1]
    with np.errstate(divide="ignore"):
        t = (h0 - plane0) / (gradient[0] * dx + gradient[1] * dy - dz)
    expect = (t > 0) & (t >= EXACT.min_range) & (t <= EXACT.max_range)
    np.testing.assert_array_equal(ok, expect)
    np.testing.assert_allclose(
        np.linalg.norm(body[ok] - [0, 0, EXACT.mount_height], axis=1), t[ok], rtol=1e-5
    )


def test_a_curb_is_hit_on_its_vertical_face():
    # A 0.2 m step up along x = 3 (a sidewalk beyond it).
    world = World(terrain=Terrain((Step((53.0, 0.0), (100.0, 100.0), 0.0, 0.2),)))
    lidar = Lidar(EXACT)
    cloud = lidar.scan(world, (0.0, 0.0, 0.0))
    ok = np.isfinite(cloud).all(axis=1)
    p = cloud[ok]
    ahead = (np.abs(p[:, 1]) < 0.3) & (p[:, 0] > 0)
    face = ahead & (p[:, 2] > 0.001) & (p[:, 2] < 0.199)
    assert face.any()
    np.testing.assert_allclose(p[face, 0], 3.0, atol=1e-5)  # on the face, at x = 3
    top = ahead & (p[:, 0] > 3.0 + 1e-3)
    np.testing.assert_allclose(p[top, 2], 0.2, atol=1e-5)


def test_beyond_a_drop_off_the_lower_ground_starts_after_its_shadow():
    depth, edge, h = 0.3, 2.0, EXACT.mount_height
    world = World(terrain=Terrain((Step((edge + 50.0, 0.0), (100.0, 100.0), 0.0, -depth),)))
    cloud = Lidar(EXACT).scan(world, (0.0, 0.0, 0.0))
    p = cloud[np.isfinite(cloud).all(axis=1)]
    ahead = (np.abs(p[:, 1]) < 0.2) & (p[:, 0] > 0)
    lower = ahead & (p[:, 2] < -0.1)
    upper = ahead & (np.abs(p[:, 2]) < 1e-5)
    np.testing.assert_allclose(p[lower, 2], -depth, atol=1e-5)
    assert p[upper, 0].max() < edge
    # The ray grazing the lip reaches the lower ground at edge (h + depth) / h: nothing before.
    assert p[lower, 0].min() >= edge * (h + depth) / h - 1e-3


def test_bad_terrain_is_refused():
    with pytest.raises(TypeError, match="features"):
        Terrain(("hill",))
    with pytest.raises(ValueError, match="height_offset"):
        Step((0, 0), (1, 1), 0.0, 0.0)
    with pytest.raises(ValueError, match="length"):
        Ramp((0, 0), 0.0, 0.1, 0.0)
    with pytest.raises(ValueError, match="amplitude"):
        Rough(-0.01)
    with pytest.raises(TypeError, match="terrain"):
        World(terrain="flat")
