"""GuideController driven tick by tick through simulated runs: commands at 50 Hz, clouds at 10 Hz
(some late, some dropped, some with NaN returns), pedestrians crossing, the user on the cane in
the LiDAR's view. Each run asserts: no NaN command, every command within the robot's velocity and
acceleration limits, every injected fault counted in the status, no contact of robot or user,
and the goal reached."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hexguide
from hexguide.sim.closed_loop import ClosedLoop, CloudFaults
from hexguide.sim.lidar import Lidar, LidarConfig
from hexguide.sim.world import Box, Cylinder, Pedestrian, World

FAULTS = CloudFaults(drop=0.1, delay=0.15, nan=0.1, blank=0.03, very_late=(20, 60))


def _rotated(world: World, angle: float) -> World:
    """The same scene turned about the origin: the controller must not care about the axes."""
    c, s = math.cos(angle), math.sin(angle)

    def turn(p):
        return (c * p[0] - s * p[1], s * p[0] + c * p[1])

    statics = []
    for shape in world.statics:
        if isinstance(shape, Box):
            statics.append(Box(turn(shape.center), shape.size, shape.yaw + angle, shape.height))
        else:
            statics.append(Cylinder(turn(shape.center), shape.radius, shape.height))
    people = [
        Pedestrian(turn(p.start), turn(p.velocity), p.radius, p.height) for p in world.pedestrians
    ]
    return World(tuple(statics), tuple(people))


def _corridor() -> World:
    return World(
        statics=(
            Box((4.0, 1.1), (1.2, 0.6), 0.3, 1.0),
            Cylinder((7.0, -0.8), 0.1, 1.5),
            Box((2.0, -1.6), (3.0, 0.2), 0.0, 1.2),
        ),
        pedestrians=(
            # crossing the route where the robot reaches it, and one walking the other way
            Pedestrian((5.5, -9.0), (0.0, 0.6)),
            Pedestrian((9.0, 6.0), (0.0, -0.5)),
        ),
    )


def _crossing_at_speed() -> World:
    return World(
        statics=(Box((5.0, -1.4), (6.0, 0.2), 0.0, 2.0), Cylinder((3.0, 0.9), 0.2, 0.9)),
        pedestrians=(
            Pedestrian((4.0, 6.0), (0.0, -0.5), 0.3, 1.8),
            Pedestrian((-4.0, 1.0), (0.9, 0.0), 0.22, 1.6),  # overtaking, 1 m to the side
            Pedestrian((7.5, -8.5), (0.1, 0.45)),
        ),
    )


CASES = {
    "corridor": (_corridor, 0.0, None, 1),
    "corridor-rotated": (_corridor, 2.3, None, 2),
    # a sparser sensor with random no-returns, and a different scene
    "crossing-16-beams": (
        _crossing_at_speed,
        -0.7,
        LidarConfig(n_beams=16, min_elevation_deg=-15.0, max_elevation_deg=15.0, dropout=0.05),
        3,
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_guided_run_is_safe_and_counts_every_fault(name):
    make_world, angle, lidar_config, seed = CASES[name]
    world = _rotated(make_world(), angle)
    c, s = math.cos(angle), math.sin(angle)
    goal = np.array([10.0 * c, 10.0 * s])
    controller = hexguide.GuideController(route=hexguide.Route([[0.0, 0.0], goal]))
    loop = ClosedLoop(
        world,
        controller,
        start=(0.0, 0.0, angle),
        faults=FAULTS,
        seed=seed,
        lidar=Lidar(lidar_config, seed=seed) if lidar_config else None,
    )
    # 40 s: the true clearances of the distance barrier and the walkers' predictions grown by
    # their uncertainty make the avoiding manoeuvres a few seconds longer than eq. 19 did.
    records = loop.run(40.0)
    cfg = controller.config.robot
    limit = np.array([cfg.v_max, cfg.v_max, cfg.w_max])
    accel = np.array([cfg.a_max, cfg.a_max, cfg.alpha_max]) * loop.tick
    commands = np.array([r.command for r in records])

    assert np.isfinite(commands).all()
    assert (np.abs(commands) <= limit + 1e-12).all()
    steps = np.abs(np.diff(commands, axis=0, prepend=np.zeros((1, 3))))
    assert (steps <= accel + 1e-12).all()

    counts = records[-1].status.drop_counts
    assert counts.get("cloud/no_returns", 0) == loop.injected["blank"]
    late = counts.get("cloud/late", 0) + counts.get("cloud/out_of_order", 0)
    assert late == loop.injected["late"]
    assert sum(counts.values()) == loop.injected["blank"] + loop.injected["late"]
    assert loop.injected["drop"] > 0 and loop.injected["delay"] > 0 and loop.injected["nan"] > 0
    # the NaN rows of the damaged clouds are counted as no-returns, not lost
    nan_ticks = [r.status.n_points_non_finite for r in records if r.status.n_points_non_finite]
    assert len(nan_ticks) > 0

    assert min(r.robot_clearance for r in records) > 0.0, "the robot touched an obstacle"
    assert min(r.user_clearance for r in records) > 0.0, "the user touched an obstacle"
    assert min(r.user_robot_gap for r in records) > 0.0, "the robot ran into its user"
    # the user on the cane was never planned around as an obstacle: they were filtered out
    assert all(r.status.n_points_removed > 0 for r in records if "perception" in r.status.ran)
    assert np.hypot(*(records[-1].pose[:2] - goal)) < 0.3
    assert all(r.status.mpc_status in ("solved", "solved_inaccurate") for r in records[5:])
