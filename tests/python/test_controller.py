"""GuideController: user and cane filtering, the watchdogs, garbage in every input, and the
latency compensation of the obstacle predictions."""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np
import pytest

import hexguide
from hexguide import GuideConfig, GuideController, GuideStatus, TrackStatus, Watchdog
from hexguide.sim.lidar import Lidar
from hexguide.sim.user import CaneUser
from hexguide.sim.world import Box, Cylinder, World

TICK = 0.02


def _open_world() -> World:
    return World(statics=(Box((6.0, 3.0), (1.0, 1.0), 0.0, 1.0),))


def _limits(controller: GuideController):
    r = controller.config.robot
    return np.array([r.v_max, r.v_max, r.w_max]), np.array([r.a_max, r.a_max, r.alpha_max])


def _user_scene(robot_pose, phi, extra=()):
    """The user and the cane behind a robot at `robot_pose`, the cane at angle `phi`."""
    user = CaneUser(robot_pose)
    _x, _y, theta = robot_pose
    hinge = user.hinge(robot_pose)
    length = user.config.cane_length
    user.position = hinge - length * np.array([math.cos(theta + phi), math.sin(theta + phi)])
    return World(statics=tuple(user.shapes(robot_pose)) + tuple(extra)), user


def _perceive(world, pose, cane_angle, filtered=True):
    perception = hexguide.Perception(hexguide.PerceptionConfig(n_scans=1))
    cloud = Lidar(seed=3).scan(world, pose)
    if filtered:
        cloud = hexguide.BodyFilter()(cloud, cane_angle).points
    return perception.process(cloud, pose).ellipses


# ---------------------------------------------------------------------- the user and the cane
@pytest.mark.parametrize("phi", [-0.6, -0.3, 0.0, 0.25, 0.5])
@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (3.0, -2.0, 2.2)])
def test_the_user_behind_the_robot_is_never_an_obstacle(phi, pose):
    world, _ = _user_scene(pose, phi)
    # the scene does show the user and the cane: unfiltered, they are obstacles
    assert len(_perceive(world, pose, phi, filtered=False)) >= 1
    assert len(_perceive(world, pose, phi)) == 0


def test_the_nominal_cane_is_used_when_the_angle_is_not_measured():
    world, _ = _user_scene((0.0, 0.0, 0.0), 0.0)
    assert len(_perceive(world, (0.0, 0.0, 0.0), None)) == 0
    result = hexguide.BodyFilter()(Lidar().scan(world, (0.0, 0.0, 0.0)), None)
    assert not result.measured and result.cane_angle == 0.0 and result.n_user > 0


@pytest.mark.parametrize("phi", [-0.4, 0.0, 0.4])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_post_beside_the_user_is_still_an_obstacle(phi, side):
    pose = (0.0, 0.0, 0.0)
    world, user = _user_scene(pose, phi)
    radius = user.config.radius
    # a post whose surface is 0.3 m from the user's, beside them across the cane
    cane = user.hinge(pose) - user.position
    normal = side * np.array([-cane[1], cane[0]]) / np.hypot(*cane)
    post_radius = 0.06
    centre = user.position + (radius + 0.3 + post_radius) * normal
    post = Cylinder((float(centre[0]), float(centre[1])), post_radius, 1.2)
    world = World(statics=(*world.statics, post))
    ellipses = _perceive(world, pose, phi)
    assert len(ellipses) == 1
    assert np.hypot(*(ellipses[0, :2] - centre)) < 0.1
    # and no ellipse reaches into the user
    assert hexguide.ellipse_boundary_distance(user.position[None], ellipses).min() > 0.0


def test_body_filter_keeps_nan_rows_for_the_crop_to_count():
    cloud = np.full((10, 3), np.nan, dtype=np.float32)
    cloud[0] = (-0.9, 0.0, 1.0)  # on the user
    result = hexguide.BodyFilter()(cloud, 0.0)
    assert result.n_user == 1 and result.points.shape == (9, 3)
    assert np.isnan(result.points).all()


# ---------------------------------------------------------------------- watchdogs
def _drive(controller, seconds, world, t0=0.0, pose=None, clouds=True, pose_stamp=None):
    """Drive the controller on the kinematic robot; returns (t, pose, commands, statuses)."""
    lidar = Lidar(seed=1)
    pose = np.zeros(3) if pose is None else np.array(pose, dtype=float)
    commands, statuses = [], []
    n = round(seconds / TICK)
    t = t0
    for i in range(n):
        t = t0 + i * TICK
        cloud = None
        if clouds and i % 5 == 0:
            cloud = lidar.scan(world, tuple(pose))
        stamp = pose_stamp(t) if pose_stamp else None
        command, status = controller.step(t, pose, cloud=cloud, pose_stamp=stamp)
        commands.append(command)
        statuses.append(status)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + TICK * np.array(
            [c * command[0] - s * command[1], s * command[0] + c * command[1], command[2]]
        )
    return t + TICK, pose, np.array(commands), statuses


def _assert_within_limits(controller, commands, previous=None):
    previous = np.zeros(3) if previous is None else previous
    v, a = _limits(controller)
    assert np.isfinite(commands).all()
    assert (np.abs(commands) <= v + 1e-12).all()
    steps = np.abs(np.diff(commands, axis=0, prepend=previous[None]))
    assert (steps <= a * TICK + 1e-12).all()


def _cruising_controller():
    controller = GuideController(route=hexguide.Route([[0.0, 0.0], [30.0, 0.0]]))
    t, pose, commands, _ = _drive(controller, 3.0, _open_world())
    assert commands[-1, 0] > 0.25  # cruising
    return controller, t, pose, commands[-1]


def test_stale_clouds_slow_the_robot_then_stop_it():
    controller, t, pose, last = _cruising_controller()
    wd = controller.config.watchdog
    _, _, commands, statuses = _drive(controller, 2.0, _open_world(), t0=t, pose=pose, clouds=False)
    _assert_within_limits(controller, commands, last)
    ages = np.array([s.cloud_age for s in statuses])
    names = [set(s.watchdogs) for s in statuses]
    assert all(
        Watchdog.CLOUD_SLOW in n
        for n, a in zip(names, ages)
        if wd.cloud_slow_after < a < wd.cloud_stop_after
    )
    assert all(Watchdog.CLOUD_STOP in n for n, a in zip(names, ages) if a >= wd.cloud_stop_after)
    speed = np.abs(commands[:, 0])
    scale = np.array([s.speed_scale for s in statuses])
    assert (
        speed <= scale * controller.config.robot.v_max + controller.config.robot.a_max * 0.5
    ).all()
    # decelerating, never speeding up (to OSQP's accuracy: an interior speed a few 1e-8 m/s
    # below the shrinking bound may meet the bound itself in the next cycle), and at rest once
    # the stop has had time to act
    assert (np.diff(speed) <= 1e-6).all()
    stopped_by = wd.cloud_stop_after + last[0] / controller.config.robot.a_max + 0.05
    assert np.all(speed[ages > stopped_by] == 0.0)


def test_a_stale_pose_stops_the_robot_at_once_smoothly():
    controller, t, pose, last = _cruising_controller()
    frozen = t  # the localiser's stamp stops advancing here
    _, _, commands, statuses = _drive(
        controller, 1.5, _open_world(), t0=t, pose=pose, pose_stamp=lambda now: frozen
    )
    _assert_within_limits(controller, commands, last)
    timeout = controller.config.watchdog.pose_timeout
    a = controller.config.robot.a_max
    stale = [i for i, s in enumerate(statuses) if Watchdog.POSE_STALE in s.watchdogs]
    assert stale and abs(stale[0] - timeout / TICK) <= 1
    # from the first stale tick, full deceleration until at rest
    speeds = commands[stale[0] - 1 :, 0]
    expected = np.maximum(speeds[0] - a * TICK * np.arange(len(speeds)), 0.0)
    np.testing.assert_allclose(speeds, expected, atol=1e-12)


def test_a_pose_jump_stops_the_robot_and_clears_the_map():
    controller, t, pose, last = _cruising_controller()
    assert controller.obstacles_at(t).shape[0] > 0
    jumped = pose + np.array([2.0, 1.0, 0.0])
    command, status = controller.step(t, jumped)
    assert Watchdog.POSE_JUMP in status.watchdogs
    assert [d.code for d in status.dropped] == ["jump"]
    assert len(controller.tracker) == 0 and controller.obstacles_at(t).shape[0] == 0
    assert command[0] == pytest.approx(last[0] - controller.config.robot.a_max * TICK)
    # it moves again once the pose has been plausible for pose_settle
    _, _, commands, statuses = _drive(controller, 2.5, _open_world(), t0=t + TICK, pose=jumped)
    settle = controller.config.watchdog.pose_settle
    held = [Watchdog.POSE_JUMP in s.watchdogs for s in statuses]
    assert sum(held) == pytest.approx(settle / TICK, abs=1)
    assert commands[-1, 0] > 0.2


GARBAGE = {
    "t": [math.nan, math.inf, "now", None],
    "pose": [(math.nan, 0.0, 0.0), (0.0, 0.0), "here", None, np.zeros((3, 3))],
    "pose_stamp": [math.nan, "then", 1e9],
    "cloud": [np.zeros((5, 2)), "points", np.zeros((5, 3), dtype=np.int32), 12, [[None] * 3]],
    "cloud_stamp": [math.nan, "then", 1e9, -1e9],
    "joints": ["torques", 3.0, [1, 2]],
    "cane_angle": [math.nan, "left", 10.0],
}


@pytest.mark.parametrize(
    ("field", "value"), [(f, v) for f, values in GARBAGE.items() for v in values]
)
def test_garbage_in_any_input_is_named_and_the_command_stays_safe(field, value):
    controller, t, pose, last = _cruising_controller()
    kwargs = {"t": t, "pose": pose, "cloud": Lidar().scan(_open_world(), tuple(pose))}
    kwargs[field] = value
    t_arg, pose_arg = kwargs.pop("t"), kwargs.pop("pose")
    command, status = controller.step(t_arg, pose_arg, **kwargs)
    v, a = _limits(controller)
    assert np.isfinite(command).all()
    assert (np.abs(command) <= v).all() and (np.abs(command - last) <= a * 0.1 + 1e-12).all()
    named = {"pose_stamp": "pose", "cloud_stamp": "cloud"}.get(field, field)
    assert named in status.dropped_inputs(), status.dropped
    key = status.dropped[0].key
    assert status.drop_counts[key] == sum(d.key == key for d in status.dropped)
    # and the next good tick is served normally
    command, status = controller.step(t + 0.2, pose)
    assert np.isfinite(command).all() and not status.dropped


def test_rejected_or_missing_force_samples_zero_the_compliance_term():
    pytest.importorskip("mujoco")
    from hexguide.sim.force_sensing import RobotSensors
    from hexguide.sim.hexapod import HexapodSim

    sim = HexapodSim()
    sensors = RobotSensors(sim, seed=0)
    controller = GuideController()
    good = sensors.read()
    _, status = controller.step(0.0, (0.0, 0.0, 0.0), joints=[good, good])
    assert "force" in status.ran and not status.dropped
    assert np.isfinite(status.wrench).all()
    assert Watchdog.FORCE not in status.watchdogs
    bad = hexguide.Measurement(**{**good.__dict__, "motor_torque": np.full(18, np.nan)})
    _, status = controller.step(0.02, (0.0, 0.0, 0.0), joints=bad)
    assert [d.key for d in status.dropped] == ["joints/rejected"]
    assert Watchdog.FORCE in status.watchdogs and not status.v_tgt.any()
    controller.step(0.04, (0.0, 0.0, 0.0), joints=good)
    timeout = controller.config.watchdog.force_timeout
    _command, status = controller.step(0.04 + timeout + 0.01, (0.0, 0.0, 0.0))
    assert Watchdog.FORCE in status.watchdogs and not status.v_tgt.any()


# ---------------------------------------------------------------------- structure and tracks
def test_static_structure_reaches_the_planner_as_it_stands_and_only_what_moves_is_tracked():
    # A robot standing still before a wall and a post, a walker crossing at 1 m/s.
    from hexguide.sim.world import Pedestrian

    world = World(
        statics=(Box((3.0, 2.0), (4.0, 0.2), 0.0, 1.5), Cylinder((2.5, -1.0), 0.15, 1.0)),
        pedestrians=(Pedestrian((4.0, -3.0), (0.0, 1.0), 0.25, 1.7),),
    )

    def standing(controller: GuideController, scans: int = 25) -> Tuple[float, GuideStatus]:
        lidar = Lidar(seed=8)
        for k in range(scans):
            t = 0.1 * k
            _, status = controller.step(
                t, (0.0, 0.0, 0.0), cloud=lidar.scan(world, (0.0, 0.0, 0.0), t)
            )
        return t, status

    # Structure from the tenth scan on; the tracks the wall and the post had before coast for a
    # second more.
    controller = GuideController()
    t, status = standing(controller)
    obstacles = controller.obstacles_at(t)
    z = controller.config.mpc.horizon
    assert obstacles.shape[1:] == (z + 1, 5)
    still = (obstacles == obstacles[:, :1]).all(axis=(1, 2))
    centres = obstacles[:, 0, :2]
    on_wall = (np.abs(centres[:, 0] - 3.0) < 2.1) & (np.abs(centres[:, 1] - 2.0) < 0.3)
    on_post = np.hypot(centres[:, 0] - 2.5, centres[:, 1] + 1.0) < 0.3
    assert on_wall.any() and on_post.any()
    assert still[on_wall | on_post].all()
    # the tracker holds the walker and no piece of the wall or the post
    _ids, tracked = controller.tracker.predict(z, controller.config.mpc.dt, include_tentative=True)
    walker = world.pedestrians[0].at(t).center
    assert tracked.shape[0] >= 1
    gaps = np.hypot(tracked[:, 0, 0] - walker[0], tracked[:, 0, 1] - walker[1])
    assert gaps.min() < 0.3
    t_wall = (np.abs(tracked[:, 0, 0] - 3.0) < 2.1) & (np.abs(tracked[:, 0, 1] - 2.0) < 0.3)
    t_post = np.hypot(tracked[:, 0, 0] - 2.5, tracked[:, 0, 1] + 1.0) < 0.3
    assert not (t_wall | t_post).any()
    # the status counts the planner's obstacles by where they come from
    confirmed = np.count_nonzero(controller.tracker.tracks().status != TrackStatus.TENTATIVE)
    assert status.n_tracks == confirmed >= 1
    assert status.n_structure >= 2  # the wall's and the post's ellipses
    assert status.n_structure + status.n_tracks == obstacles.shape[0]
    # the walker is predicted to move on; with the split off, the wall and post are tracked
    mover = np.argmin(np.hypot(centres[:, 0] - walker[0], centres[:, 1] - walker[1]))
    assert obstacles[mover, -1, 1] - obstacles[mover, 0, 1] > 0.3 * z * controller.config.mpc.dt
    plain = GuideController(GuideConfig.from_mapping({"perception": {"split_structure": False}}))
    _, plain_status = standing(plain)
    assert plain_status.n_structure == 0 and plain_status.n_tracks >= 3
    _ids, everything = plain.tracker.predict(z, plain.config.mpc.dt, include_tentative=True)
    assert everything.shape[0] > tracked.shape[0]


# ---------------------------------------------------------------------- latency
def test_obstacle_predictions_are_advanced_from_the_cloud_stamp_to_the_command_time():
    controller = GuideController()
    dt = controller.config.mpc.dt
    z = controller.config.mpc.horizon
    for k in range(8):  # an obstacle walking at 1 m/s along x
        controller.tracker.update(0.1 * k, [[3.0 + 0.1 * k, 1.0, 0.3, 0.2, 0.0]])
    stamp = 0.7
    _, from_stamp = controller.tracker.predict(z + 3, dt)
    exact = controller.obstacles_at(stamp + dt)  # one whole step late: exactly shifted
    np.testing.assert_allclose(exact, from_stamp[:, 1 : z + 2], atol=1e-12)
    half = controller.obstacles_at(stamp + 0.5 * dt)
    np.testing.assert_allclose(
        half[..., :2], 0.5 * (from_stamp[:, : z + 1, :2] + from_stamp[:, 1 : z + 2, :2]), atol=1e-12
    )
    assert half[0, 0, 0] == pytest.approx(3.7 + 0.05, abs=0.02)


def test_route_is_followed_from_the_pose_at_command_time():
    controller = GuideController(GuideConfig(), route=hexguide.Route([[0.0, 0.0], [10.0, 0.0]]))
    # a robot that starts 1.5 m beside the route joins it and walks along it
    _, pose, commands, statuses = _drive(controller, 8.0, _open_world(), pose=(2.0, 1.5, 0.0))
    _assert_within_limits(controller, commands)
    assert abs(pose[1]) < 0.3 and pose[0] > 3.0
    assert all(s.mpc_status == "solved" for s in statuses[5:])


def test_config_type_is_checked():
    with pytest.raises(TypeError, match="config"):
        GuideController(config={"robot": {}})
    with pytest.raises(TypeError, match="route"):
        GuideController(route=[[0, 0], [1, 0]])
