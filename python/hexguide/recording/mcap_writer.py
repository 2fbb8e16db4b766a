"""The recorder's writer process: ticks from the slot file into Foxglove messages in an MCAP file.

    python -m hexguide.recording.mcap_writer SLOTS COUNT SIZE OUT.mcap COMPRESSION STRIDE STATS

It reads slot numbers (u32) on stdin, writes each slot's tick and gives the slot back by writing
its number on stdout; at the end of stdin it finishes the file and writes its counts as JSON to
STATS. A process of its own, so that building and compressing messages never holds the control
loop's interpreter lock.
"""

from __future__ import annotations

import json
import math
import os
import struct
import sys
from dataclasses import fields
from typing import Any, Dict, List

import numpy as np
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema

from ..controller.status import GuideStatus
from . import foxglove
from .slots import SlotFile, Tick
from .topics import TOPICS

COMPRESSIONS = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
#: Written on stdout once the file is open: the recorder waits for it.
READY = 0xFFFFFFFF
#: Niceness the writer process adds to itself.
WRITER_NICENESS = 10
_INDEX = struct.Struct("<I")
_PROTOBUF_TYPES = {
    "foxglove.FrameTransform": foxglove.FrameTransform,
    "foxglove.PointCloud": foxglove.PointCloud,
    "foxglove.Grid": foxglove.Grid,
    "foxglove.SceneUpdate": foxglove.SceneUpdate,
    "foxglove.PoseInFrame": foxglove.PoseInFrame,
}


def _json_value(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return [_json_value(float(v)) for v in value.ravel()]
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    if hasattr(value, "__dataclass_fields__"):
        return {f.name: _json_value(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, (np.floating, np.integer)):
        return _json_value(value.item())
    return value


def status_json(status: GuideStatus) -> Dict[str, Any]:
    """The status as JSON-ready values (non-finite numbers as null, arrays as lists)."""
    return _json_value(status)


def status_schema() -> bytes:
    """The JSON schema of the status channel."""
    kinds = {"float": ["number", "null"], "int": "integer", "bool": "boolean", "str": "string"}
    properties: Dict[str, Any] = {}
    for f in fields(GuideStatus):
        hint = str(f.type)
        if hint in kinds:
            properties[f.name] = {"type": kinds[hint]}
        elif hint.startswith(("Tuple", "NDArray")):
            properties[f.name] = {"type": "array"}
        else:
            properties[f.name] = {"type": "object"}
    schema = {
        "title": "hexguide.GuideStatus",
        "description": "One GuideController tick's status (docs/controller.md)",
        "type": "object",
        "properties": properties,
    }
    return json.dumps(schema).encode()


class TickWriter:
    """An open MCAP file with every topic of `TOPICS` registered; `write(tick)` adds a tick."""

    def __init__(self, stream: Any, compression: str = "zstd", prediction_stride: int = 5) -> None:
        self.prediction_stride = prediction_stride
        self._writer = Writer(stream, compression=COMPRESSIONS[compression])
        self._writer.start(profile="", library="hexguide")
        self._channels: Dict[str, int] = {}
        schema_ids: Dict[str, int] = {}
        for topic, (schema, _) in TOPICS.items():
            if schema not in schema_ids:
                if schema in _PROTOBUF_TYPES:
                    schema_ids[schema] = register_schema(self._writer, _PROTOBUF_TYPES[schema])
                else:
                    schema_ids[schema] = self._writer.register_schema(
                        name=schema, encoding="jsonschema", data=status_schema()
                    )
            encoding = "protobuf" if schema in _PROTOBUF_TYPES else "json"
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding=encoding, schema_id=schema_ids[schema]
            )
        self.messages: Dict[str, int] = {topic: 0 for topic in TOPICS}

    def _put(self, topic: str, t: float, data: bytes) -> None:
        ns = round(t * 1e9)
        self._writer.add_message(
            channel_id=self._channels[topic], log_time=ns, publish_time=ns, data=data
        )
        self.messages[topic] += 1

    def write(self, tick: Tick) -> None:
        t = tick.t
        if tick.route is not None:
            self._put("/hexguide/route", t, foxglove.route(t, tick.route).SerializeToString())
        if tick.pose is not None:
            self._put("/tf", t, foxglove.frame_transform(t, tick.pose).SerializeToString())
            message = foxglove.pose_in_frame(t, tick.pose)
            self._put("/hexguide/robot_pose", t, message.SerializeToString())
        if tick.user is not None:
            message = foxglove.pose_in_frame(t, tick.user)
            self._put("/hexguide/user_pose", t, message.SerializeToString())
        if tick.cloud is not None:
            stamp, points = tick.cloud
            self._put("/hexguide/cloud", t, foxglove.point_cloud(stamp, points).SerializeToString())
        if tick.grid is not None:
            stamp, origin, resolution, binary, elevation = tick.grid
            message = foxglove.grid(stamp, origin, resolution, binary, elevation)
            self._put("/hexguide/grid", t, message.SerializeToString())
        if tick.obstacles is not None:
            message = foxglove.obstacles(t, tick.obstacles, self.prediction_stride)
            self._put("/hexguide/obstacles", t, message.SerializeToString())
        arrows = foxglove.arrows(t, tick.status.wrench, tick.command)
        self._put("/hexguide/arrows", t, arrows.SerializeToString())
        self._put("/hexguide/status", t, json.dumps(status_json(tick.status)).encode())

    def finish(self) -> None:
        self._writer.finish()


def _yield_to_the_loop() -> None:
    """Below the control loop in the kernel's scheduler (Linux): niceness +10 and SCHED_BATCH,
    which also stops this process from preempting the loop when the loop's hand-over wakes it
    (without it, on a busy computer, the loop's write to the pipe waited for the tick's writing)."""
    try:
        os.nice(WRITER_NICENESS)
    except (AttributeError, OSError):
        pass
    try:
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except (AttributeError, OSError):
        pass


def main(argv: List[str]) -> int:
    slots_path, count, size, out_path, compression, stride, stats_path = argv[1:8]
    _yield_to_the_loop()
    slots = SlotFile(slots_path, int(count), int(size))
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    errors, last_error, written = 0, "", 0
    with open(out_path, "wb") as stream:
        writer = TickWriter(stream, compression, int(stride))
        stdout.write(_INDEX.pack(READY))
        stdout.flush()
        while True:
            raw = stdin.read(_INDEX.size)
            if len(raw) < _INDEX.size:
                break
            (index,) = _INDEX.unpack(raw)
            try:
                tick = slots.unpack(index)
                writer.write(tick)
                written += 1
            except Exception as error:  # a bad tick must not end the recording
                errors += 1
                last_error = f"{type(error).__name__}: {error}"
            tick = None  # the slot's memory is about to be reused
            stdout.write(raw)
            stdout.flush()
        writer.finish()
    slots.close()
    with open(stats_path, "w") as f:
        json.dump(
            {
                "written": written,
                "errors": errors,
                "last_error": last_error,
                "messages": writer.messages,
            },
            f,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
