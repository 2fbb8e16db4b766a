"""The independent evaluation tools (MuJoCo's ray caster, the random scenes with ground truth)
against analytic cases, and a short run of `hexguide run perception-scenes`; the full run and
its table are in docs/perception.md."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from hexguide import cli
from hexguide.experiments import perception_scenes as ps
from hexguide.sim.mujoco_lidar import BEAM_LAYOUTS, Geom, MujocoLidar, SensorModel
from hexguide.sim.scene_suite import GROUNDS, make_scene

EXACT = dict(range_noise=0.0, range_noise_per_m=0.0, dropout=0.0)


@pytest.mark.parametrize("layout", sorted(BEAM_LAYOUTS))
def test_ground_and_a_wall_at_their_analytic_ranges(layout):
    sensor = SensorModel(layout=layout, azimuth_step_deg=0.5, mount_height=0.55, **EXACT)
    wall = Geom("box", (0.1, 20.0, 1.5), (4.1, 0.0, 1.5), label=0)
    lidar = MujocoLidar([Geom("plane", (50.0, 50.0, 1.0), (0.0, 0.0, 0.0)), wall], sensor)
    scan = lidar.scan((0.0, 0.0, 0.0), 0.0)
    d = sensor.directions()
    # firing-major: all beams of one azimuth, then the next
    assert np.allclose(d[: len(BEAM_LAYOUTS[layout]), :2] @ [0.0, 1.0], 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        to_ground = np.where(d[:, 2] < 0, 0.55 / -d[:, 2], np.inf)
        to_wall = np.where(d[:, 0] > 0, 4.0 / d[:, 0], np.inf)
        wall_z = 0.55 + to_wall * d[:, 2]
        wall_y = to_wall * d[:, 1]
    hits_wall = (to_wall < to_ground) & (wall_z <= 3.0) & (np.abs(wall_y) <= 20.0)
    expect = np.where(hits_wall, to_wall, to_ground)
    ok = np.isfinite(scan.points).all(axis=1)
    np.testing.assert_array_equal(ok, expect <= sensor.max_range)
    got = np.linalg.norm(scan.points[ok] - [0.0, 0.0, 0.55], axis=1)
    np.testing.assert_allclose(got, expect[ok], rtol=1e-5)
    np.testing.assert_array_equal(scan.labels[ok], np.where(hits_wall[ok], 0, -1))
    assert (scan.labels[~ok] == -2).all()


def test_noise_and_dropout_follow_the_sensor_model():
    sensor = SensorModel(
        layout="uniform-16",
        azimuth_step_deg=0.2,
        range_noise=0.02,
        range_noise_per_m=0.0,
        dropout=0.1,
    )
    lidar = MujocoLidar([Geom("plane", (50.0, 50.0, 1.0), (0.0, 0.0, 0.0))], sensor, seed=3)
    scan = lidar.scan((0.0, 0.0, 0.0), 0.0)
    d = sensor.directions()
    down = d[:, 2] < -0.02
    ok = np.isfinite(scan.points).all(axis=1)
    assert abs((~ok[down]).mean() - 0.1) < 0.01
    error = np.linalg.norm(scan.points[ok & down] - [0, 0, sensor.mount_height], axis=1) - (
        sensor.mount_height / -d[ok & down, 2]
    )
    assert abs(error.std() - 0.02) < 0.002 and abs(error.mean()) < 0.002


@pytest.mark.parametrize("seed", [0, 1, 2, 6])
def test_scenes_returns_agree_with_their_ground_truth(seed):
    scene = make_scene(seed)
    assert scene.ground == GROUNDS[seed % 3]
    again = make_scene(seed)
    assert [o.kind for o in again.obstacles] == [o.kind for o in scene.obstacles]
    sensor = SensorModel(
        layout=scene.sensor.layout,
        azimuth_step_deg=0.4,
        mount_height=scene.sensor.mount_height,
        **EXACT,
    )
    lidar = MujocoLidar(scene.geoms, sensor)
    walkers = {index: start for index, start, _ in scene.walkers}
    for body, geom in enumerate(g for g in scene.geoms if g.mocap):
        lidar.move(body, walkers[geom.label])
    pose = scene.pose(0.0)
    below = scene.ground_height(pose[0], pose[1])
    result = lidar.scan(pose, below)
    ok = np.isfinite(result.points).all(axis=1)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    p = result.points[ok].astype(np.float64)
    x, y = pose[0] + c * p[:, 0] - s * p[:, 1], pose[1] + s * p[:, 0] + c * p[:, 1]
    z = p[:, 2] + below
    labels = result.labels[ok]
    # Every ground return lies on the scene's height field (which covers 12 m around the start).
    ground = (labels == -1) & (np.hypot(x, y) < 11.0)
    np.testing.assert_allclose(z[ground], scene.height(x[ground], y[ground]), atol=2e-3)
    # Every obstacle's returns lie on or in its footprint.
    for j, obstacle in enumerate(scene.obstacles):
        mine = labels == j
        if not mine.any() or obstacle.kind == "drop-off":
            continue
        gx = x[mine][:, None] + np.array([0.0, 0.03, -0.03, 0.0, 0.0])
        gy = y[mine][:, None] + np.array([0.0, 0.0, 0.0, 0.03, -0.03])
        assert obstacle.occupies(gx, gy, 0.0).any(axis=1).all(), obstacle.kind


def test_a_short_run_beats_the_paper_front_end_and_meets_the_area_and_footprint_rules():
    runs = [ps.run_scene(seed, scans=8) for seed in (3, 4, 7, 9, 10, 14)]
    ours = ps.summarize([r.ours for r in runs])
    paper = ps.summarize([r.paper for r in runs])
    assert ours["footprint_ellipses"] == 0
    assert ours["worst_area_ratio"] <= 4.0 + 1e-9
    assert ours["recall_within_7m"] >= 0.95
    assert ours["free_lost_median"] <= 0.03
    assert sum(ours["false_per_scene"].values()) <= 3 * 0.5
    # The paper's eq. 24 reads the rising ground of a slope as obstacles.
    assert ours["false_per_scene"]["sloped"] < paper["false_per_scene"]["sloped"]
    assert sum(ours["uncovered_by_range"].values()) <= sum(paper["uncovered_by_range"].values())


def test_the_command_prints_its_table_and_json(capsys):
    assert cli.main(["run", "perception-scenes", "--scenes", "1", "--scans", "3", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["scenes"] == 1 and "recall_within_7m" in document["ours"]
    assert cli.main(["run", "perception-scenes", "--scenes", "0"]) == 2
