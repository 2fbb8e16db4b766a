"""A recorded guide run read back from its MCAP file with the `mcap` reader and protobuf
decoding: topics, schemas, message counts per topic against what the controller reported, and
the decoded contents against the inputs and outputs of the same ticks."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import time

import numpy as np
import pytest

pytest.importorskip("mcap")
pytest.importorskip("foxglove_schemas_protobuf")
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import hexguide
from hexguide.planning import MPCConfig
from hexguide.recording import TOPICS, GuideRecorder, recording_session
from hexguide.recording.recorder import status_json
from hexguide.sim.closed_loop import ClosedLoop, CloudFaults
from hexguide.sim.world import Box, Cylinder, Pedestrian, World


def _world() -> World:
    return World(
        statics=(Box((3.0, 1.0), (1.0, 0.5), 0.2, 1.0), Cylinder((5.0, -0.7), 0.15, 1.2)),
        pedestrians=(Pedestrian((4.5, -6.0), (0.0, 0.6)),),
    )


class _Tap:
    """Keeps what the controller received and returned, tick by tick, and each perception
    result, for comparison with what the file holds."""

    def __init__(self, controller):
        self.results = []
        process = controller.perception.process

        def tapped(cloud, pose):
            result = process(cloud, pose)
            self.results.append(result.copy())
            return result

        controller.perception.process = tapped


def _run(path, seconds=3.0, recorder_options=None, faults=None, config=None):
    config = config or hexguide.GuideConfig()
    route = hexguide.Route([[0.0, 0.0], [8.0, 0.0]])
    recorder = GuideRecorder(path, **{"wait": True, **(recorder_options or {})})
    controller = hexguide.GuideController(config, route=route, recorder=recorder)
    tap = _Tap(controller)
    loop = ClosedLoop(_world(), controller, faults=faults or CloudFaults(drop=0.2, nan=0.2), seed=4)
    records = loop.run(seconds)
    recorder.close()
    return records, tap, recorder


class _JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def _read(path):
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory(), _JsonDecoderFactory()])
        summary = reader.get_summary()
        messages = [
            (channel.topic, schema.name, message.log_time, decoded)
            for schema, channel, message, decoded in reader.iter_decoded_messages()
        ]
    return summary, messages


def _schema_of(summary):
    return {
        channel.topic: summary.schemas[channel.schema_id].name
        for channel in summary.channels.values()
    }


def test_topics_schemas_and_message_counts(tmp_path):
    path = tmp_path / "run.mcap"
    records, tap, recorder = _run(path)
    summary, messages = _read(path)
    assert _schema_of(summary) == {topic: schema for topic, (schema, _) in TOPICS.items()}
    encodings = {c.topic: c.message_encoding for c in summary.channels.values()}
    assert encodings["/hexguide/status"] == "json"
    assert {e for t, e in encodings.items() if t != "/hexguide/status"} == {"protobuf"}
    counts = {
        summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()
    }
    ticks = len(records)
    # The recorder meets the controller at the end of the first tick: that tick's cloud and
    # grid were made before it could see them.
    perceived = sum("perception" in r.status.ran for r in records[1:])
    planned = sum(r.status.mpc_ran for r in records)
    assert "perception" in records[0].status.ran
    assert perceived == len(tap.results) - 1 > 10
    expected = {
        "/tf": ticks,
        "/hexguide/robot_pose": ticks,
        "/hexguide/user_pose": ticks,
        "/hexguide/arrows": ticks,
        "/hexguide/status": ticks,
        "/hexguide/cloud": perceived,
        "/hexguide/grid": perceived,
        "/hexguide/obstacles": planned,
        "/hexguide/route": 1,
    }
    assert counts == expected
    assert recorder.dropped == recorder.errors == 0
    assert len(messages) == sum(expected.values())
    # Messages are in the file in the robot's time order.
    times = [m[2] for m in messages]
    assert times == sorted(times)


def test_decoded_messages_equal_the_ticks_they_came_from(tmp_path):
    path = tmp_path / "run.mcap"
    records, tap, _ = _run(path)
    _, messages = _read(path)
    by_topic = {}
    for topic, _, log_time, decoded in messages:
        by_topic.setdefault(topic, []).append((log_time, decoded))
    # Poses and transforms: the pose the controller was given at each tick.
    for (log_time, tf), record in zip(by_topic["/tf"], records):
        assert log_time == round(record.t * 1e9)
        assert (tf.parent_frame_id, tf.child_frame_id) == ("map", "base_link")
        assert (tf.translation.x, tf.translation.y) == pytest.approx(tuple(record.pose[:2]))
        yaw = 2.0 * math.atan2(tf.rotation.z, tf.rotation.w)
        assert math.remainder(yaw - record.pose[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    # The user at the cane's end, with the measured angle.
    cfg = hexguide.GuideConfig().user
    for (_, user), record in zip(by_topic["/hexguide/user_pose"], records):
        x, y, theta = record.pose
        phi = record.cane_angle
        hx, hy = x - cfg.hinge_offset * math.cos(theta), y - cfg.hinge_offset * math.sin(theta)
        expected = (
            hx - cfg.cane_length * math.cos(theta + phi),
            hy - cfg.cane_length * math.sin(theta + phi),
        )
        assert (user.pose.position.x, user.pose.position.y) == pytest.approx(expected, abs=1e-12)
    # Status: the JSON of each tick's GuideStatus.
    for (_, status), record in zip(by_topic["/hexguide/status"], records):
        assert status == json.loads(json.dumps(status_json(record.status)))
        assert status["command"] == pytest.approx(list(record.command))
    # Grids: the perception results the controller used, cell by cell.
    assert len(by_topic["/hexguide/grid"]) == len(tap.results) - 1
    for (_, grid), result in zip(by_topic["/hexguide/grid"], tap.results[1:]):
        n = result.binary.shape[1]
        assert grid.column_count == n and grid.cell_size.x == pytest.approx(result.resolution)
        cells = np.frombuffer(grid.data, dtype=[("occupied", "u1"), ("elevation", "<f4")])
        cells = cells.reshape(result.binary.shape)
        np.testing.assert_array_equal(cells["occupied"] == 100, result.binary)
        np.testing.assert_array_equal(cells["elevation"], result.elevation)
        assert (grid.pose.position.x, grid.pose.position.y) == pytest.approx(result.origin)
    # Clouds: finite float32 xyz, as many as the grids.
    for _, cloud in by_topic["/hexguide/cloud"]:
        assert cloud.frame_id == "base_link" and cloud.point_stride == 12
        points = np.frombuffer(cloud.data, dtype="<f4").reshape(-1, 3)
        assert points.shape[0] > 100 and np.isfinite(points).all()
    # Obstacles: one entity of ellipse outlines per plan, as many loops as obstacles and steps.
    for _, update in by_topic["/hexguide/obstacles"]:
        assert [e.id for e in update.entities] == ["obstacles"]
    # The route, once, through its waypoints.
    ((_, route_update),) = by_topic["/hexguide/route"]
    line = route_update.entities[0].lines[0]
    assert [(p.x, p.y) for p in line.points] == [(0.0, 0.0), (8.0, 0.0)]


def test_the_recorded_loop_commands_what_the_unrecorded_one_does(tmp_path):
    # Without OSQP's wall-clock limit: the writer thread takes CPU time, and a solve cut short
    # by the limit would differ for that reason alone.
    config = hexguide.GuideConfig(mpc=dataclasses.replace(MPCConfig(), osqp_time_limit=0.0))
    recorded, _, _ = _run(tmp_path / "a.mcap", seconds=2.0, config=config)
    controller = hexguide.GuideController(config, route=hexguide.Route([[0.0, 0.0], [8.0, 0.0]]))
    plain = ClosedLoop(_world(), controller, faults=CloudFaults(drop=0.2, nan=0.2), seed=4).run(2.0)
    np.testing.assert_array_equal([r.command for r in recorded], [r.command for r in plain])


def test_a_stalled_writer_costs_the_loop_nothing_but_dropped_ticks(tmp_path):
    # The writer process frozen (SIGSTOP) as if the disk had stalled: once its 8 slots are full
    # the ticks are dropped, not waited for; thawed, it writes what it was handed.
    path = tmp_path / "stalled.mcap"
    recorder = GuideRecorder(path, slots=8)
    controller = hexguide.GuideController(
        hexguide.GuideConfig(), route=hexguide.Route([[0.0, 0.0], [8.0, 0.0]]), recorder=recorder
    )
    os.kill(recorder._process.pid, signal.SIGSTOP)
    try:
        loop = ClosedLoop(_world(), controller, seed=4)
        started = time.perf_counter()
        records = loop.run(1.0)
        elapsed = time.perf_counter() - started
    finally:
        os.kill(recorder._process.pid, signal.SIGCONT)
    assert recorder.ticks == 8 and recorder.dropped == len(records) - 8
    recorder.close()
    summary, _ = _read(path)
    counts = {
        summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()
    }
    assert counts["/hexguide/status"] == 8 and recorder.errors == 0
    assert elapsed < 30.0  # a blocked hand-over would never have returned


def test_bad_inputs_are_recorded_as_far_as_they_go(tmp_path):
    path = tmp_path / "bad.mcap"
    with GuideRecorder(path) as recorder:
        controller = hexguide.GuideController(recorder=recorder)
        controller.step(0.0, (0.0, 0.0, 0.0), cloud=np.zeros((10, 3), np.float32))
        controller.step(0.02, (math.nan, 0.0, 0.0), cane_angle="up")
        controller.step(0.04, "nowhere")
    assert recorder.errors == 0
    summary, _ = _read(path)
    counts = {
        summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()
    }
    assert counts["/hexguide/status"] == 3 and counts["/tf"] == 1


def test_a_session_records_every_controller_made_inside_it(tmp_path):
    path = tmp_path / "session.mcap"
    with recording_session(path) as recorder:
        controller = hexguide.GuideController()
        assert controller.recorder is recorder
        controller.step(0.0, (0.0, 0.0, 0.0))
    assert hexguide.GuideController().recorder is None
    summary, _ = _read(path)
    assert summary.statistics.message_count > 0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"path": 3}, TypeError, "path"),
        ({"path": "x.mcap", "slots": 0}, ValueError, "slots"),
        ({"path": "x.mcap", "slot_size": True}, ValueError, "slot_size"),
        ({"path": "x.mcap", "compression": "gzip"}, ValueError, "compression"),
        ({"path": "x.mcap", "prediction_stride": 0}, ValueError, "prediction_stride"),
        ({"path": "x.mcap", "wait": 1}, TypeError, "wait"),
    ],
)
def test_recorder_arguments_are_checked(tmp_path, monkeypatch, kwargs, error, match):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(error, match=match):
        GuideRecorder(**kwargs)


def test_the_command_line_records_a_run(tmp_path, capsys):
    from hexguide import cli

    path = tmp_path / "cli.mcap"
    out = tmp_path / "out"
    assert (
        cli.main(["run", "guide-loop", "--seconds", "1", "--out", str(out), "--record", str(path)])
        == 0
    )
    assert "recorded 50 ticks" in capsys.readouterr().out
    summary, _ = _read(path)
    counts = {
        summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()
    }
    assert counts["/hexguide/status"] == 50 and counts["/hexguide/route"] == 1
    assert (out / "metrics.json").exists()


def test_a_recorder_must_have_a_record_method():
    with pytest.raises(TypeError, match="recorder"):
        hexguide.GuideController(recorder="run.mcap")
