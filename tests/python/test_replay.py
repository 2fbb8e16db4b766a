"""Replaying recorded runs: a simulated run written as a ROS 2 bag (sqlite3 and MCAP storage,
with the `rosbags` writer) replays through `hexguide replay` with the metrics of the run; the
pose from TF instead of Odometry and other topic names from the YAML configuration; the force
path from JointState and Imu messages."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from hexguide import cli
from hexguide.controller import GuideConfig, GuideController
from hexguide.experiments import guide_loop
from hexguide.planning import Route
from hexguide.recording.rosbag2 import Rosbag2Recorder
from hexguide.replay import ReplayConfig, cloud_points, replay, run_metrics

SECONDS = 5.0
# OSQP's wall-clock limit would make a solve depend on the machine's load, in the run and in the
# replay alike; without it both are the same computation.
CONFIG = GuideConfig(mpc=dataclasses.replace(GuideConfig().mpc, osqp_time_limit=0.0))
TYPES = get_typestore(Stores.ROS2_HUMBLE)
# What a replay cannot know: the simulated world's clearances and the verdict that needs them.
WORLD_ONLY = ("min_robot_clearance", "min_user_clearance", "success")


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """One simulated run recorded in both storages at once."""
    root = tmp_path_factory.mktemp("bags")
    sqlite = Rosbag2Recorder(root / "sqlite", CONFIG.replay, storage="sqlite3")
    mcap = Rosbag2Recorder(root / "mcap", CONFIG.replay, storage="mcap")

    class Both:
        def record(self, *args, **kwargs):
            sqlite.record(*args, **kwargs)
            mcap.record(*args, **kwargs)

    records = guide_loop.simulate(SECONDS, seed=1, config=CONFIG, recorder=Both())
    sqlite.close()
    mcap.close()
    assert sqlite.errors == mcap.errors == 0
    return records, root


def _config_file(tmp_path, extra=None):
    data = {"mpc": {"osqp_time_limit": 0.0}}
    data.update(extra or {})
    path = tmp_path / "config.yaml"
    path.write_text(json.dumps(data))  # JSON is YAML
    return path


def _compare(replayed, simulated_metrics):
    for key, value in simulated_metrics.items():
        if key in WORLD_ONLY:
            assert replayed[key] is None
        elif isinstance(value, float):
            assert replayed[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        elif isinstance(value, list):
            assert replayed[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        else:
            assert replayed[key] == value, key


@pytest.mark.parametrize("storage", ["sqlite", "mcap"])
def test_a_simulated_run_replays_with_its_metrics(simulated, storage, tmp_path, capsys):
    records, root = simulated
    expected = run_metrics(records, Route(guide_loop.ROUTE))
    assert expected["plans"] > 40 and expected["max_obstacles"] > 0
    assert expected["drops"]  # the faults of the run were seen, and must be seen again
    out = tmp_path / "out"
    code = cli.main(
        ["replay", str(root / storage), "--config", str(_config_file(tmp_path)), "--out", str(out)]
    )
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads((out / "metrics.json").read_text())
    assert printed == written
    _compare(written, expected)
    assert (out / "trajectory.png").stat().st_size > 0 and (out / "timeline.png").stat().st_size > 0


def test_tick_by_tick_the_replay_commands_what_the_run_did(simulated):
    records, root = simulated
    result = replay(root / "sqlite", CONFIG)
    assert len(result.records) == len(records)
    np.testing.assert_allclose(
        [r.command for r in result.records], [r.command for r in records], rtol=0, atol=1e-9
    )
    assert [r.status.ran for r in result.records] == [r.status.ran for r in records]
    assert [r.status.drop_counts for r in result.records] == [r.status.drop_counts for r in records]
    # The route came from the bag's nav_msgs/Path.
    np.testing.assert_array_equal(result.route.waypoints, np.array(guide_loop.ROUTE))


def test_a_bare_mcap_file_replays_too(simulated):
    records, root = simulated
    (mcap_file,) = (root / "mcap").glob("*.mcap")
    result = replay(mcap_file, CONFIG)
    np.testing.assert_allclose(
        [r.command for r in result.records], [r.command for r in records], rtol=0, atol=1e-9
    )


def _rewrite_with_tf(source, target, cloud_topic):
    """The same run with the pose as TF (map -> odom -> base_link, as a robot publishes it:
    only map -> base_link is read) and the cloud under another name, written independently
    of the project's recorder."""
    with AnyReader([source]) as reader, Writer(target, version=9) as writer:
        tf_conn = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=TYPES)
        others = {}
        for connection, stamp, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            if connection.topic == "/odom":
                ty = TYPES.types
                p = message.pose.pose
                transform = ty["geometry_msgs/msg/TransformStamped"](
                    header=message.header,
                    child_frame_id="base_link",
                    transform=ty["geometry_msgs/msg/Transform"](
                        translation=ty["geometry_msgs/msg/Vector3"](
                            x=p.position.x, y=p.position.y, z=0.0
                        ),
                        rotation=p.orientation,
                    ),
                )
                decoy = dataclasses.replace(transform, child_frame_id="odom")
                msg = ty["tf2_msgs/msg/TFMessage"](transforms=[decoy, transform])
                writer.write(tf_conn, stamp, TYPES.serialize_cdr(msg, "tf2_msgs/msg/TFMessage"))
                continue
            topic = cloud_topic if connection.topic == "/points" else connection.topic
            if topic not in others:
                others[topic] = writer.add_connection(topic, connection.msgtype, typestore=TYPES)
            writer.write(others[topic], stamp, raw)


def test_pose_from_tf_and_topic_names_from_the_configuration(simulated, tmp_path, capsys):
    records, root = simulated
    _rewrite_with_tf(root / "sqlite", tmp_path / "tf", "/lidar/points")
    config = _config_file(tmp_path, {"replay": {"pose": "/tf", "cloud": "/lidar/points"}})
    out = tmp_path / "out"
    assert (
        cli.main(["replay", str(tmp_path / "tf"), "--config", str(config), "--out", str(out)]) == 0
    )
    capsys.readouterr()
    _compare(
        json.loads((out / "metrics.json").read_text()),
        run_metrics(records, Route(guide_loop.ROUTE)),
    )


def test_point_cloud2_layouts_are_read_by_their_fields():
    # float64 fields in another order with padding, big-endian: the same points.
    ty = TYPES.types
    points = np.array([[1.0, 2.0, 3.0], [-4.5, 0.25, np.nan]])
    field = ty["sensor_msgs/msg/PointField"]
    dtype = np.dtype(
        {"names": ["z", "x", "y"], "formats": [">f8"] * 3, "offsets": [0, 8, 16], "itemsize": 32}
    )
    rows = np.zeros(2, dtype=dtype)
    rows["x"], rows["y"], rows["z"] = points.T
    message = ty["sensor_msgs/msg/PointCloud2"](
        header=ty["std_msgs/msg/Header"](
            stamp=ty["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="b"
        ),
        height=1,
        width=2,
        fields=[
            field(name=n, offset=o, datatype=8, count=1) for n, o in (("z", 0), ("x", 8), ("y", 16))
        ],
        is_bigendian=True,
        point_step=32,
        row_step=64,
        data=np.frombuffer(rows.tobytes(), dtype=np.uint8),
        is_dense=False,
    )
    np.testing.assert_array_equal(cloud_points(message), points.astype(np.float32))
    bad = dataclasses.replace(message, fields=message.fields[:2])
    with pytest.raises(ValueError, match="x, y and z"):
        cloud_points(bad)


def test_the_force_path_replays_from_joint_states_and_imu(tmp_path):
    pytest.importorskip("mujoco")
    from hexguide.sim.force_sensing import RobotSensors
    from hexguide.sim.hexapod import HexapodSim

    sim = HexapodSim()
    sensors = RobotSensors(sim, seed=2)
    for _ in range(300):
        sim.step()
    sim.set_user_wrench([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    bag = tmp_path / "force"
    recorder = Rosbag2Recorder(bag, CONFIG.replay)
    controller = GuideController(CONFIG, recorder=recorder)
    original = []
    for tick in range(60):  # 50 Hz ticks, ten joint samples each (500 Hz)
        samples = []
        for _ in range(10):
            sim.step()
            sim.step()
            samples.append(sensors.read())
        _, status = controller.step(0.02 * tick, (0.0, 0.0, 0.0), joints=samples, cane_angle=0.0)
        original.append(status.wrench)
    recorder.close()
    replayed = replay(bag, CONFIG)
    wrenches = np.array([r.status.wrench for r in replayed.records])
    assert np.abs(np.array(original)[-1, 0]) > 5.0  # the push is seen
    # The replay gives each sample the base velocity of its tick's Odometry (the recorder writes
    # the last sample's): a small difference through the Coriolis terms, nothing else.
    np.testing.assert_allclose(wrenches, np.array(original), atol=0.05)


@pytest.mark.parametrize("offset", [0.0, 0.3])
def test_the_cane_angle_from_a_joint_state(simulated, tmp_path, offset):
    # A robot whose cane encoder is a joint of /joint_states: the angle is that joint's position
    # (turned by `offset`, so that a replay that ignored it would show).
    records, root = simulated
    with AnyReader([root / "sqlite"]) as reader, Writer(tmp_path / "js", version=9) as writer:
        connections = {}
        for connection, stamp, raw in reader.messages():
            topic, msgtype = connection.topic, connection.msgtype
            if topic == "/cane_angle":
                value = reader.deserialize(raw, msgtype).data
                ty = TYPES.types
                topic, msgtype = "/joint_states", "sensor_msgs/msg/JointState"
                message = ty[msgtype](
                    header=ty["std_msgs/msg/Header"](
                        stamp=ty["builtin_interfaces/msg/Time"](
                            sec=stamp // 10**9, nanosec=stamp % 10**9
                        ),
                        frame_id="base_link",
                    ),
                    name=["cane_yaw"],
                    position=np.array([value + offset]),
                    velocity=np.zeros(0),
                    effort=np.zeros(0),
                )
                raw = TYPES.serialize_cdr(message, msgtype)
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=TYPES)
            writer.write(connections[topic], stamp, raw)
    config = dataclasses.replace(CONFIG, replay=ReplayConfig(cane_angle="/joint_states"))
    result = replay(tmp_path / "js", config)
    np.testing.assert_allclose(
        [r.cane_angle for r in result.records],
        [r.cane_angle + offset for r in records],
        rtol=0,
        atol=1e-15,
    )
    if offset == 0.0:
        np.testing.assert_allclose(
            [r.command for r in result.records], [r.command for r in records], rtol=0, atol=1e-9
        )


def test_bad_arguments_are_named(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        replay(tmp_path / "absent")
    with pytest.raises(TypeError, match="config"):
        replay(tmp_path, config={"mpc": {}})
    with pytest.raises(ValueError, match="pose"):
        ReplayConfig(pose="")
    with pytest.raises(TypeError, match="cloud"):
        ReplayConfig(cloud=3)


def test_a_bag_without_poses_is_refused_by_the_command_line(tmp_path, capsys):
    bag = tmp_path / "empty"
    with Rosbag2Recorder(bag, CONFIG.replay) as recorder:
        controller = GuideController(CONFIG, recorder=recorder)
        controller.step(0.0, "nowhere", cane_angle=0.1)
    assert recorder.counts == {"/cane_angle": 1}
    assert cli.main(["replay", str(bag), "--out", str(tmp_path / "out")]) == 2
    assert "no message on the pose topic '/odom'" in capsys.readouterr().err
