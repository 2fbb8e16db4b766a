"""The perception stage end to end on simulated scenes (the project's LiDAR with terrain): the
kernels it chains, coverage of every shape, terrain that is not an obstacle and steps that are,
the memory of static structure, pedestrians without trails, the reach in metres, the cover by
several ellipses, the robot's footprint, the cap, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import hexguide
from hexguide import Perception, PerceptionConfig
from hexguide.planning.cbf import ellipse_signed_distance
from hexguide.sim.lidar import Lidar, LidarConfig
from hexguide.sim.terrain import Ramp, Rough, Slope, Step, Terrain
from hexguide.sim.world import Box, Cylinder, Pedestrian, World, clustering_scene


def inside_ellipse(ellipse, x, y, tol=1e-9):
    cx, cy, a, b, theta = ellipse
    c, s = math.cos(theta), math.sin(theta)
    u = c * (x - cx) + s * (y - cy)
    v = -s * (x - cx) + c * (y - cy)
    return (u / a) ** 2 + (v / b) ** 2 <= 1.0 + tol


def run_scans(world, perception, n_scans, speed=0.6, seed=0, heading=0.2, lidar=None):
    lidar = lidar if lidar is not None else Lidar(seed=seed)
    result = None
    for i in range(n_scans):
        t = i * lidar.config.period
        pose = (speed * t * math.cos(heading), speed * t * math.sin(heading), heading)
        cloud = lidar.scan(world, pose, t)
        result = perception.process(cloud, pose)
    return result, cloud, pose, t


def world_points(cloud, pose):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    p = cloud[np.isfinite(cloud).all(axis=1)].astype(np.float64)
    return np.stack([c * p[:, 0] - s * p[:, 1] + pose[0], s * p[:, 0] + c * p[:, 1] + pose[1]], 1)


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


def test_the_stage_chains_its_kernels(scene_result):
    result, cloud, _pose, _ = scene_result
    cfg = PerceptionConfig()
    n = cfg.grid_cells
    assert result.elevation.shape == result.height.shape == result.binary.shape == (n, n)
    assert result.binary.dtype == np.bool_ and result.labels.dtype == np.int32
    # The clusters are grid DBSCAN's of the obstacle cells, with the reach in metres.
    assert cfg.k == 2
    np.testing.assert_array_equal(hexguide.grid_dbscan(result.binary, cfg.k, 3), result.labels)
    assert result.n_clusters == result.labels.max() + 1
    assert result.n_non_finite == int((~np.isfinite(cloud).all(axis=1)).sum())
    assert result.n_points == cloud.shape[0]
    # Unknown cells are never obstacles: an obstacle cell has a height (a return, or memory).
    assert not (result.binary & np.isnan(result.height)).any()


def test_every_clustered_cell_is_inside_an_ellipse_of_its_cluster(scene_result):
    result, _, _, _ = scene_result
    x0, y0 = result.origin
    res = result.resolution
    assert set(result.ellipse_clusters.tolist()) == set(range(result.n_clusters))
    for label in range(result.n_clusters):
        mine = result.ellipses[result.ellipse_clusters == label]
        iy, ix = np.nonzero(result.labels == label)
        assert result.ellipse_cells[result.ellipse_clusters == label].sum() == iy.size
        for dx in (0, 1):
            for dy in (0, 1):
                px, py = x0 + (ix + dx) * res, y0 + (iy + dy) * res
                assert np.any([inside_ellipse(e, px, py) for e in mine], axis=0).all()


def test_every_shape_is_covered_and_every_ellipse_is_an_obstacle(scene_result):
    result, cloud, pose, t = scene_result
    shapes = SCENE.shapes_at(t)
    n = result.elevation.shape[0]
    near = SCENE.occupancy(result.origin, result.resolution, (n, n), t=t)
    for ellipse in result.ellipses:
        ix = int((ellipse[0] - result.origin[0]) / result.resolution)
        iy = int((ellipse[1] - result.origin[1]) / result.resolution)
        r = int(0.5 / result.resolution)
        assert near[max(iy - r, 0) : iy + r + 1, max(ix - r, 0) : ix + r + 1].any()
    w = world_points(cloud, pose)
    gap = ellipse_signed_distance(w[:, None, :], result.ellipses[None]).min(axis=1)
    for shape in shapes:
        # the shape's own returns: on or within the range noise of its footprint, above ground
        above = cloud[np.isfinite(cloud).all(axis=1), 2] > 0.03
        hits = above & (
            shape.contains(w[:, 0], w[:, 1])
            | (np.array([shape.distance(px, py) for px, py in w]) < 0.05)
        )
        assert hits.sum() > 10, shape
        # every return of every shape within one cell of an ellipse
        assert (gap[hits] <= result.resolution).all(), shape


@pytest.mark.parametrize(
    "terrain",
    [
        Terrain((Slope((1.0 / 12.0, 0.0)),)),
        Terrain((Slope((0.05, -0.06)),)),
        Terrain((Ramp((2.0, 0.0), 0.3, 1.0 / 12.0, 6.0),)),
        Terrain((Ramp((2.0, 0.0), -0.4, -1.0 / 12.0, 6.0),)),
        Terrain((Rough(0.02, 0.5, seed=3),)),
        Terrain((Rough(0.02, 0.3, seed=4), Slope((0.04, 0.03)))),
    ],
    ids=["tilted-1:12", "tilted-oblique", "ramp-up", "ramp-down", "rough", "rough-tilted"],
)
def test_ramps_gentle_slopes_and_rough_ground_are_not_obstacles(terrain):
    world = World(terrain=terrain)
    lidar = Lidar(LidarConfig(range_noise=0.01), seed=1)
    perception = Perception(PerceptionConfig())
    for i in range(6):
        pose = (0.06 * i, 0.03 * i, 0.4)
        result = perception.process(lidar.scan(world, pose), pose)
    assert result.n_ellipses == 0, result.ellipses


@pytest.mark.parametrize("rise", [0.10, 0.2, 0.3])
def test_curbs_from_ten_centimetres_are_obstacles(rise):
    # A raised strip 3 m ahead, across the robot's way.
    world = World(terrain=Terrain((Step((3.0, 0.0), (0.5, 6.0), 0.0, rise),)))
    lidar = Lidar(LidarConfig(range_noise=0.01), seed=2)
    perception = Perception(PerceptionConfig())
    result, cloud, pose, _ = run_scans(world, perception, 6, heading=0.0, lidar=lidar)
    w = world_points(cloud, pose)
    edge = (np.abs(w[:, 0] - 2.75) < 0.1) & (np.abs(w[:, 1]) < 2.0)
    assert edge.sum() > 10
    gap = ellipse_signed_distance(w[edge][:, None, :], result.ellipses[None]).min(axis=1)
    assert (gap <= result.resolution).all()


@pytest.mark.parametrize("depth", [0.15, 0.3])
def test_a_drop_off_is_an_obstacle_along_its_lip(depth):
    # The robot's level ends 2 m ahead; the ground beyond is lower.
    world = World(terrain=Terrain((Step((12.0, 0.0), (20.0, 40.0), 0.0, -depth),)))
    lidar = Lidar(LidarConfig(range_noise=0.01), seed=3)
    perception = Perception(PerceptionConfig())
    result, _, _, _ = run_scans(world, perception, 4, speed=0.0, heading=0.0, lidar=lidar)
    lip = np.stack([np.full(21, 2.0), np.linspace(-1.0, 1.0, 21)], axis=1)
    gap = ellipse_signed_distance(lip[:, None, :], result.ellipses[None]).min(axis=1)
    assert (gap <= 0.1).all()
    # and the platform before it stays free
    platform = np.stack([np.full(21, 1.2), np.linspace(-1.0, 1.0, 21)], axis=1)
    gap = ellipse_signed_distance(platform[:, None, :], result.ellipses[None]).min(axis=1)
    assert (gap > 0.0).all()


@pytest.mark.parametrize("depth, edge", [(0.2, 3.9), (0.25, 4.3), (0.3, 4.6)])
def test_a_drop_off_beyond_three_metres_is_found_as_the_robot_walks_towards_it(depth, edge):
    # Walking at 0.5 m/s for 1.2 s towards a drop 3.3-4.1 m away at the end: the lower ground
    # the earlier scans saw beyond the lip's shadow sets the reference 4-7 cm below the lip,
    # more than the ground's roughness, less than a step (which left these lips unmarked).
    world = World(terrain=Terrain((Step((edge + 20.0, 0.0), (40.0, 40.0), 0.0, -depth),)))
    lidar = Lidar(LidarConfig(range_noise=0.01), seed=4)
    perception = Perception(PerceptionConfig())
    result, cloud, pose, _ = run_scans(world, perception, 12, speed=0.5, heading=0.0, lidar=lidar)
    w = world_points(cloud, pose)
    # the platform's last ring before the edge (the rings are 0.4 m apart there)
    lip = (w[:, 0] > edge - 0.4) & (w[:, 0] < edge) & (np.abs(w[:, 1]) < 1.0)
    assert lip.sum() > 10
    gap = ellipse_signed_distance(w[lip][:, None, :], result.ellipses[None]).min(axis=1)
    assert (gap <= result.resolution).all()
    # and the platform before the lip's ring stays free
    platform = np.stack([np.full(21, edge - 0.8), np.linspace(-1.0, 1.0, 21)], axis=1)
    gap = ellipse_signed_distance(platform[:, None, :], result.ellipses[None]).min(axis=1)
    assert (gap > 0.0).all()


def _ground_with_a_leg(leg_x: float, leg_y: float) -> np.ndarray:
    """Flat ground returns every 5 cm out to 7.4 m, and four returns stacked 0.05-0.4 m high in
    one cell at (leg_x, leg_y): a bench's leg seen by one column of a scan."""
    g = np.arange(-7.4, 7.4, 0.05) + 0.025
    gx, gy = np.meshgrid(g, g)
    ground = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    leg = np.array([[leg_x, leg_y, z] for z in (0.05, 0.15, 0.3, 0.4)])
    return np.concatenate([ground, leg]).astype(np.float32)


@pytest.mark.parametrize(
    "reach, leg, kept", [(0.3, 3.0, True), (0.0, 3.0, False), (0.3, 6.6, False)]
)
def test_an_upright_surface_in_a_single_cell_is_kept_within_the_noise_range(reach, leg, kept):
    # One cell is fewer than min_pts, so grid DBSCAN calls it noise; its returns span 0.35 m, an
    # upright surface, which noise_reach keeps within noise_range (6 m) of the robot.
    cloud = _ground_with_a_leg(leg * math.cos(0.5), leg * math.sin(0.5))
    result = Perception(PerceptionConfig(noise_reach=reach)).process(cloud, (0.0, 0.0, 0.0))
    x, y = leg * math.cos(0.5), leg * math.sin(0.5)
    assert result.binary.sum() == 1  # the leg's cell, and nothing on the ground
    covered = any(inside_ellipse(e, x, y, 1e-6) for e in result.ellipses)
    assert covered == kept
    assert result.n_ellipses == int(kept)


def _cells_off_the_walker(distance: float, scans: int) -> list[int]:
    """Per scan, the obstacle cells more than 0.1 m outside a walker crossing the robot's way
    at 1.5 m/s, `distance` ahead of it."""
    runner = World(pedestrians=(Pedestrian((distance, -2.0), (0.0, 1.5), 0.25, 1.7),))
    perception = Perception(PerceptionConfig())
    lidar = Lidar(seed=4)
    away = []
    for k in range(scans):
        t = k * lidar.config.period
        result = perception.process(lidar.scan(runner, (0.0, 0.0, 0.0), t), (0.0, 0.0, 0.0))
        centre = runner.pedestrians[0].at(t).center
        iy, ix = np.nonzero(result.binary)
        x = result.origin[0] + (ix + 0.5) * result.resolution
        y = result.origin[1] + (iy + 0.5) * result.resolution
        away.append(int((np.hypot(x - centre[0], y - centre[1]) >= 0.25 + 0.1).sum()))
    return away


def test_a_moving_pedestrian_leaves_no_trail():
    assert _cells_off_the_walker(2.5, 10) == [0] * 10


@pytest.mark.parametrize("distance", [6.5, 7.0])
def test_a_walker_near_the_windows_edge_leaves_no_trail(distance):
    # Few rays below the sensor's height cross a cell 6.5-7 m away, and those that do come down
    # beyond the window: only the returns kept for free-space evidence (CLEARING_REACH) clear
    # the cells the walker left. Within the first scans a cell or two may still be a candidate
    # (seen fewer than three times); from the sixth scan on nothing but the walker is an obstacle.
    away = _cells_off_the_walker(distance, 15)
    assert max(away[:5]) <= 2 and away[5:] == [0] * 10, away


def test_static_structure_is_remembered_when_it_drops_out_of_view():
    # A low box seen, then hidden from the newest scan: the memory keeps it; the same stage
    # without memory loses it.
    box = World(statics=(Box((3.0, 0.0), (0.4, 0.4), 0.0, 0.25),))
    lidar = Lidar(seed=5)
    with_memory = Perception(PerceptionConfig())
    without = Perception(PerceptionConfig(memory_scans=0))
    for _ in range(3):
        cloud = lidar.scan(box, (0.0, 0.0, 0.0))
        kept = with_memory.process(cloud, (0.0, 0.0, 0.0))
        lost = without.process(cloud, (0.0, 0.0, 0.0))
    assert kept.n_ellipses == lost.n_ellipses == 1
    hidden = cloud.copy()
    near = np.hypot(hidden[:, 0] - 3.0, hidden[:, 1]) < 0.6
    face = cloud[near & (cloud[:, 2] > 0.05)][:, :2].astype(np.float64)
    hidden[near] = np.nan  # no returns there
    remembered = with_memory.process(hidden, (0.0, 0.0, 0.0))
    gap = ellipse_signed_distance(face[:, None, :], remembered.ellipses[None]).min(axis=1)
    assert (gap <= 2 * remembered.resolution).mean() > 0.95
    assert without.process(hidden, (0.0, 0.0, 0.0)).n_ellipses == 0
    with_memory.reset()
    assert with_memory.process(hidden, (0.0, 0.0, 0.0)).n_ellipses == 0


def test_structure_is_flagged_once_seen_long_enough_and_a_walker_never_is():
    # A wall, a post and a walker crossing at 1.2 m/s, seen by a robot standing still, by a
    # LiDAR of another seed and a rotated mounting of the scene: the flag follows the map's
    # memory, which refuses what moved in and takes structure_scans scans to call a cell
    # structure.
    yaw = 0.7
    c, s = math.cos(yaw), math.sin(yaw)

    def turned(x, y):
        return (c * x - s * y, s * x + c * y)

    wall, post = np.array(turned(3.0, 1.5)), np.array(turned(2.0, -1.0))
    along, across = np.array([c, s]), np.array([-s, c])
    scene = World(
        statics=(Box(tuple(wall), (3.0, 0.2), yaw, 1.5), Cylinder(tuple(post), 0.15, 1.0)),
        pedestrians=(Pedestrian(turned(4.0, -2.5), (-1.2 * s, 1.2 * c), 0.25, 1.7),),
    )
    perception = Perception(PerceptionConfig())
    split_off = Perception(PerceptionConfig(split_structure=False))
    lidar = Lidar(seed=11)
    pose = (0.0, 0.0, 0.3)
    first = PerceptionConfig().structure_scans - 1
    for k in range(first + 4):
        t = k * lidar.config.period
        cloud = lidar.scan(scene, pose, t)
        result = perception.process(cloud, pose)
        plain = split_off.process(cloud, pose)
        # the flag changes no ellipse
        np.testing.assert_array_equal(result.ellipses, plain.ellipses)
        assert not plain.ellipse_structure.any()
        walker = scene.pedestrians[0].at(t).center
        near_walker = (
            np.hypot(result.ellipses[:, 0] - walker[0], result.ellipses[:, 1] - walker[1]) < 0.5
        )
        assert near_walker.any(), k
        assert not result.ellipse_structure[near_walker].any(), k
        # what stands: the ellipses whose centres lie within 0.3 m of the wall or the post
        centres = result.ellipses[:, :2]
        to_wall = np.abs((centres - wall).dot(along)) - 1.5, np.abs((centres - wall).dot(across))
        on_wall = (to_wall[0] < 0.3) & (to_wall[1] < 0.4)
        on_post = np.hypot(*(centres - post).T) < 0.45
        stands = on_wall | on_post
        assert stands.sum() >= 2, k
        if k < first:
            assert not result.ellipse_structure.any(), k
        else:
            assert result.ellipse_structure[stands].all(), (k, result.ellipses[stands])


def test_the_reach_is_in_metres_so_every_resolution_finds_the_same_obstacles():
    world = clustering_scene(0)
    counts = {}
    plain = {}
    for cells in (300, 900):
        res = 15.0 / cells
        result, _, _, _ = run_scans(world, Perception(PerceptionConfig(resolution=res)), 3)
        counts[cells] = result.n_clusters
        plain[cells] = hexguide.grid_dbscan(result.binary, 1, 3).max() + 1
    # With a one-cell reach the fine grid breaks thin faces apart; a 0.1 m reach does not.
    assert abs(counts[900] - counts[300]) <= 0.2 * counts[300]
    assert plain[900] > 1.5 * plain[300]


def test_an_l_shaped_corner_keeps_its_inside_free_and_the_footprint_is_never_covered():
    corner = World(
        statics=(
            Box((2.5, 1.0), (3.0, 0.15), 0.0, 2.0),
            Box((1.0, 2.5), (0.15, 3.0), 0.0, 2.0),
        )
    )
    result, _, _, _ = run_scans(corner, Perception(PerceptionConfig()), 3, speed=0.0)
    # The free square inside the corner, beside the robot.
    gx, gy = np.meshgrid(np.linspace(1.4, 3.8, 25), np.linspace(1.4, 3.8, 25))
    inside = np.any([inside_ellipse(e, gx, gy) for e in result.ellipses], axis=0)
    assert inside.mean() < 0.05
    one = hexguide.cluster_ellipses(result.labels, result.origin, result.resolution)
    inside_one = np.any([inside_ellipse(e, gx, gy) for e in one], axis=0)
    assert inside_one.mean() > 0.5  # one ellipse per cluster would fill it
    # A robot standing in the corner: no ellipse reaches its footprint.
    perception = Perception(PerceptionConfig())
    for _ in range(3):
        result = perception.process(
            Lidar(seed=6).scan(corner, (1.45, 1.45, 0.8)), (1.45, 1.45, 0.8)
        )
    d = ellipse_signed_distance(np.array([[1.45, 1.45]]), result.ellipses)
    assert (d >= PerceptionConfig().footprint_radius).all()


def test_each_ellipse_is_within_the_area_factor_and_the_cap_is_reported(scene_result):
    result, _, _, _ = scene_result
    cfg = PerceptionConfig()
    area = math.pi * result.ellipses[:, 2] * result.ellipses[:, 3]
    cells = result.ellipse_cells * max(result.resolution, cfg.min_cell) ** 2
    assert not result.cap_reached and result.n_over_ratio == 0
    # a cluster no longer than min_split_length is one ellipse, exempt from the area rule
    pieces = np.bincount(result.ellipse_clusters)[result.ellipse_clusters]
    length = 2.0 * result.ellipses[:, 2:4].max(axis=1)
    exempt = (pieces == 1) & (length <= cfg.min_split_length)
    assert (area[~exempt] <= cfg.max_area_ratio * cells[~exempt] * (1 + 1e-9)).all()
    assert ((area > cfg.max_area_ratio * cells) & exempt).any()  # the rule is exercised
    assert result.max_ellipses == cfg.max_ellipses
    capped = Perception(PerceptionConfig(max_ellipses=3))
    small, _, pose, _ = run_scans(clustering_scene(0), capped, 2)
    assert small.n_ellipses == 3 and small.cap_reached and small.n_dropped > 0
    # the nearest are kept
    full, _, _, _ = run_scans(clustering_scene(0), Perception(PerceptionConfig()), 2)
    d_small = ellipse_signed_distance(np.array([pose[:2]]), small.ellipses)
    d_full = np.sort(ellipse_signed_distance(np.array([pose[:2]]), full.ellipses))
    assert d_small.max() <= d_full[2] + 0.2


def test_results_are_read_only_views_until_copied():
    perception = Perception(PerceptionConfig(resolution=0.1))
    lidar = Lidar(seed=2)
    world = clustering_scene(2)
    first = perception.process(lidar.scan(world, (0, 0, 0)), (0, 0, 0))
    kept = first.copy()
    with pytest.raises(ValueError):
        first.elevation[0, 0] = 1.0
    with pytest.raises(ValueError):
        first.binary[0, 0] = True
    perception.process(lidar.scan(world, (1.0, 0.0, 0.5)), (1.0, 0.0, 0.5))
    assert not np.array_equal(first.elevation, kept.elevation, equal_nan=True)
    assert set(first.stage_seconds) == {"crop", "local_map", "clustering", "ellipses"}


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
        ({"resolution": 1e-4}, ValueError, "resolution"),
        ({"window_size": 500.0}, ValueError, "cells a side"),
        ({"z_min": 1.0, "z_max": 0.5}, ValueError, "z_min"),
        ({"cluster_reach": 0.0}, ValueError, "cluster_reach"),
        ({"min_pts": 0}, ValueError, "min_pts"),
        ({"min_pts": 1.5}, TypeError, "min_pts"),
        ({"n_scans": 0}, ValueError, "n_scans"),
        ({"voxel_size": 0.0}, ValueError, "voxel_size"),
        ({"step_height": -1.0}, ValueError, "step_height"),
        ({"tall_height": 0.01}, ValueError, "tall_height"),
        ({"max_slope": math.nan}, ValueError, "max_slope"),
        ({"sensor_height": 0.0}, ValueError, "sensor_height"),
        ({"memory_scans": -1}, ValueError, "memory_scans"),
        ({"max_area_ratio": 0.0}, ValueError, "max_area_ratio"),
        ({"min_split_length": -1.0}, ValueError, "min_split_length"),
        ({"max_ellipses": 0}, ValueError, "max_ellipses"),
        ({"footprint_radius": -0.1}, ValueError, "footprint_radius"),
        ({"noise_reach": -0.1}, ValueError, "noise_reach"),
        ({"noise_range": math.inf}, ValueError, "noise_range"),
        ({"split_structure": 1}, TypeError, "split_structure"),
        ({"structure_scans": 0}, ValueError, "structure_scans"),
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


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_shapes=st.integers(0, 8),
    cells=st.sampled_from([150, 300, 450]),
    theta=st.floats(-math.pi, math.pi),
)
@example(seed=994748992, n_shapes=2, cells=300, theta=0.0)  # an ellipse 0.29 m from the robot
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
    assert result.n_ellipses <= result.max_ellipses
    assert np.all(result.ellipses[:, 2] >= result.ellipses[:, 3])
    assert np.all(result.ellipses[:, 3] > 0)
    assert not ((result.labels >= 0) & ~result.binary).any()  # labels only obstacle cells
    x0, y0 = result.origin
    res = result.resolution
    # the map keeps no obstacle cell whose circumcircle reaches the footprint, and the cover
    # lets an ellipse come nearer the robot than its own cells by at most a cell
    # (docs/clustering.md): so no ellipse reaches more than a cell into the footprint
    d = ellipse_signed_distance(np.array([pose[:2]]), result.ellipses)
    assert (d >= PerceptionConfig().footprint_radius - res - 1e-9).all()
    for label in range(result.n_clusters):
        mine = result.ellipses[result.ellipse_clusters == label]
        iy, ix = np.nonzero(result.labels == label)
        for dx in (0, 1):
            for dy in (0, 1):
                px, py = x0 + (ix + dx) * res, y0 + (iy + dy) * res
                assert np.any([inside_ellipse(e, px, py) for e in mine], axis=0).all()


def test_perception_config_tiny_resolution_is_a_value_error():
    with pytest.raises(ValueError, match="resolution"):
        PerceptionConfig(resolution=5e-324)
    with pytest.raises(ValueError, match="resolution"):
        PerceptionConfig(resolution=20.0)
    with pytest.raises(ValueError, match="window_size"):
        PerceptionConfig(window_size=1e308)


def test_perception_shared_by_threads_gives_the_sequential_results(run_in_threads):
    """Four threads on one stage: every frame's ellipses are those a stage of its own gives. The
    stage keeps no memory here (memory_scans = 0, n_scans = 1), so a frame's result is that
    frame's alone whatever came before it."""
    world = clustering_scene()
    lidar = Lidar(seed=0)
    clouds = [lidar.scan(world, (0.0, 0.0, 0.0)) for _ in range(4)]
    config = PerceptionConfig(memory_scans=0, n_scans=1)
    shared = Perception(config)
    expected = [Perception(config).process(c, (0.0, 0.0, 0.0)).ellipses for c in clouds]
    wrong: list = []

    def f() -> None:
        for _ in range(30):
            for cloud, ellipses in zip(clouds, expected):
                got = shared.process(cloud, (0.0, 0.0, 0.0)).ellipses
                if got.shape != ellipses.shape or not np.allclose(got, ellipses, atol=1e-9):
                    wrong.append(1)

    assert run_in_threads(f, 4) == []
    assert wrong == []


def _relative(ellipses: np.ndarray, x0: float, y0: float) -> np.ndarray:
    """The ellipses with their centres relative to (x0, y0)."""
    local = ellipses.copy()
    local[:, 0] -= x0
    local[:, 1] -= y0
    return local


# 5e6 + 0.0137 m: a position off the grid's lattice in world coordinates.
@pytest.mark.parametrize("offset", [1e5, 1e6, 5e6, 5e6 + 0.0137])
def test_perception_results_do_not_depend_on_the_map_origin(offset):
    """The same scans walked at the world origin and at (offset, offset), a UTM-like position at
    5e6 m, give the same ellipses relative to the robot: the map works relative to an anchor near
    the robot, in float64 until the crop. Before, 1e5 m put the centres 5.5 cm off, 1e6 m found
    222 obstacles and (5e6, 5e6) none. Three frames, so that the remembered map moves too."""
    world = clustering_scene()
    lidar = Lidar(seed=0)
    poses = [(0.0, 0.0, 0.0), (0.2, 0.05, 0.1), (0.4, 0.1, 0.2)]
    clouds = [lidar.scan(world, pose) for pose in poses]
    near, far = Perception(), Perception()
    for cloud, (x, y, theta) in zip(clouds, poses):
        a = near.process(cloud, (x, y, theta))
        b = far.process(cloud, (x + offset, y + offset, theta))
    assert len(a.ellipses) > 5
    assert b.ellipses.shape == a.ellipses.shape
    np.testing.assert_allclose(_relative(b.ellipses, offset, offset), a.ellipses, atol=1e-6)
    assert b.origin[0] - offset == pytest.approx(a.origin[0], abs=1e-6)
    assert b.origin[1] - offset == pytest.approx(a.origin[1], abs=1e-6)
    np.testing.assert_array_equal(b.binary, a.binary)


def test_perception_moves_its_anchor_and_starts_a_new_map_beyond_the_anchor_reach():
    """A robot moved farther than ANCHOR_REACH from the first pose gets the ellipses a new stage
    gives there: the old map is forgotten rather than kept in coordinates that lose precision."""
    from hexguide.perception.stage import ANCHOR_REACH

    world = clustering_scene()
    lidar = Lidar(seed=0)
    first, second = lidar.scan(world, (0.0, 0.0, 0.0)), lidar.scan(world, (0.0, 0.0, 0.0))
    jump = 1.5 * ANCHOR_REACH
    moved = Perception()
    moved.process(first, (0.0, 0.0, 0.0))
    got = moved.process(second, (jump, 0.0, 0.0)).ellipses
    fresh = Perception().process(second, (jump, 0.0, 0.0)).ellipses
    assert got.shape == fresh.shape
    np.testing.assert_allclose(got, fresh)


def test_perception_refuses_a_pose_beyond_the_map():
    cloud = np.ones((5, 3), dtype=np.float32)
    with pytest.raises(ValueError, match="pose"):
        Perception().process(cloud, (0.0, -2e9, 0.0))
