"""`GuideRecorder`: the guide loop's ticks into an MCAP file, off the control thread.

The controller calls `record(...)` once per tick. That call, on the control thread, takes what
the next tick would overwrite (the cloud, the perception grids) and the obstacles given to the
planner, and copies the tick into a free slot of a memory-mapped slot file (`slots.py`): one
small pickle and one memory copy per array. A writer process (`mcap_writer.py`) builds the
Foxglove messages, compresses and writes them, and gives the slot back. Being another process it
never holds the control loop's interpreter lock, so the tick waits for nothing; when every slot
is in use the tick is not recorded and counted (`dropped`). `record` never raises: an error is
counted (`errors`, `last_error`) and the tick goes on.
"""

from __future__ import annotations

import json
import math
import os
import select
import struct
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Dict, List

import numpy as np

from ..controller.status import GuideStatus
from .mcap_writer import COMPRESSIONS, READY, status_json
from .slots import SlotFile, Tick, slot_directory
from .topics import TOPICS

__all__ = ["GuideRecorder", "status_json"]

_INDEX = struct.Struct("<I")
#: Seconds the writer process may take to start (it imports numpy, mcap and protobuf).
START_TIMEOUT = 60.0


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be an int >= 1, got {value!r}")
    return value


class GuideRecorder:
    """Records the guide loop into the MCAP file `path` (see `TOPICS` for what).

    Parameters
    ----------
    path : the file to write (created or truncated).
    slots : ticks that may wait for the writer process before ticks are dropped.
    slot_size : bytes per slot; a tick that does not fit (a cloud of more than about 80 000
        points with the default grid) is dropped and counted in `oversized`.
    compression : "zstd" (default), "lz4" or "none" for the MCAP chunks.
    prediction_stride : draw every this many predicted steps of each obstacle.
    wait : when every slot is in use, wait for the writer instead of dropping the tick. For
        simulated and replayed runs, where every tick matters more than the tick's time; never
        on the robot.

    Use as a context manager, or call `close()` to finish the file.
    """

    def __init__(
        self,
        path: Any,
        slots: int = 64,
        slot_size: int = 2 << 20,
        compression: str = "zstd",
        prediction_stride: int = 5,
        wait: bool = False,
    ) -> None:
        if not isinstance(wait, bool):
            raise TypeError(f"wait must be a bool, got {type(wait).__name__}")
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a str or path, got {type(path).__name__}")
        _positive_int(slots, "slots")
        _positive_int(slot_size, "slot_size")
        _positive_int(prediction_stride, "prediction_stride")
        if compression not in COMPRESSIONS:
            raise ValueError(
                f"compression must be one of {tuple(COMPRESSIONS)}, got {compression!r}"
            )
        self.path = os.fspath(path)
        self.prediction_stride = prediction_stride
        self.wait = wait
        self.ticks = 0
        self.dropped = 0
        self.oversized = 0
        self.errors = 0
        self.last_error = ""
        self.messages: Dict[str, int] = {topic: 0 for topic in TOPICS}
        self._watched: List[int] = []
        self._perceived: Any = None
        self._route: Any = None
        self._cane = 0.0
        self._closed = True
        fd, slots_path = tempfile.mkstemp(prefix="hexguide-recorder-", dir=slot_directory())
        os.close(fd)
        self._slots_path = slots_path
        self._slots = SlotFile(slots_path, slots, slot_size, create=True)
        self._free = list(range(slots))
        self._stats_path = slots_path + ".json"
        package_root = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([package_root, *filter(None, [env.get("PYTHONPATH")])])
        self._process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hexguide.recording.mcap_writer",
                slots_path,
                str(slots),
                str(slot_size),
                self.path,
                compression,
                str(prediction_stride),
                self._stats_path,
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
        assert self._process.stdin is not None and self._process.stdout is not None
        self._to_writer = self._process.stdin.fileno()
        self._from_writer = self._process.stdout.fileno()
        ready = self._process.stdout.read(_INDEX.size)
        if len(ready) != _INDEX.size or _INDEX.unpack(ready)[0] != READY:
            self._process.kill()
            self._process.wait()
            self._slots.close()
            os.unlink(slots_path)
            raise RuntimeError(
                f"the recorder's writer process did not start (exit {self._process.returncode})"
            )
        os.set_blocking(self._from_writer, False)
        self._pending = b""
        self._closed = False

    # ------------------------------------------------------------------ the control thread
    def _watch(self, controller: Any) -> None:
        """See each perception result of `controller` as it is made (its grids are the stage's
        buffers, overwritten by the next cloud), without changing what perception returns."""
        perception = controller.perception
        process = perception.process

        def observed(cloud: Any, pose: Any) -> Any:
            result = process(cloud, pose)
            self._perceived = result
            return result

        perception.process = observed
        self._watched.append(id(controller))

    def record(
        self,
        controller: Any,
        command: np.ndarray,
        status: GuideStatus,
        *,
        t: Any = None,
        pose: Any = None,
        pose_stamp: Any = None,
        cloud: Any = None,
        cloud_stamp: Any = None,
        joints: Any = None,
        cane_angle: Any = None,
    ) -> None:
        """One tick, as `GuideController.step` received and answered it (called by the
        controller). Never raises."""
        del t, pose_stamp, joints  # status.t is the tick's time; the force path is in status
        try:
            if self._closed:
                return
            if id(controller) not in self._watched:
                # From the next tick on: this one's perception ran before the recorder saw the
                # controller, so its cloud and grid are not recorded.
                self._watch(controller)
            self._record(controller, pose, cloud, cloud_stamp, cane_angle, command, status)
        except Exception as error:  # a recording fault must never reach the robot's loop
            self.errors += 1
            self.last_error = f"{type(error).__name__}: {error}"

    def _record(
        self,
        controller: Any,
        pose: Any,
        cloud: Any,
        cloud_stamp: Any,
        cane_angle: Any,
        command: np.ndarray,
        status: GuideStatus,
    ) -> None:
        t = float(status.t)
        item = Tick(t=t, pose=None, user=None, command=np.array(command), status=status)
        try:
            p = np.array(pose, dtype=np.float64)
            if p.shape == (3,) and np.isfinite(p).all():
                item.pose = p
        except (TypeError, ValueError):
            pass
        if cane_angle is not None:
            try:
                value = float(cane_angle)
                if math.isfinite(value) and abs(value) <= math.pi:
                    self._cane = value
            except (TypeError, ValueError):
                pass
        if item.pose is not None:
            item.user = self._user_pose(controller, item.pose)
        perceived, self._perceived = self._perceived, None
        if perceived is not None and "perception" in status.ran and cloud is not None:
            stamp = t if cloud_stamp is None else float(cloud_stamp)
            item.cloud = (stamp, np.array(cloud, dtype=np.float32))
            item.grid = (
                stamp,
                perceived.origin,
                float(perceived.resolution),
                np.array(perceived.binary),
                np.array(perceived.elevation),
            )
        if status.mpc_ran:
            item.obstacles = controller.obstacles_at(t)
        if controller.route is not self._route:
            self._route = controller.route
            if controller.route is not None:
                item.route = np.array(controller.route.waypoints, dtype=np.float64)
        self._reclaim()
        while self.wait and not self._free and self._process.poll() is None:
            select.select([self._from_writer], [], [], 1.0)
            self._reclaim()
        if not self._free:
            self.dropped += 1
            return
        index = self._free.pop()
        if not self._slots.pack(index, item):
            self._free.append(index)
            self.oversized += 1
            self.dropped += 1
            return
        os.write(self._to_writer, _INDEX.pack(index))
        self.ticks += 1

    def _reclaim(self) -> None:
        """Take back the slots the writer has finished with."""
        try:
            data = os.read(self._from_writer, 4096)
        except BlockingIOError:
            return
        data = self._pending + data
        whole = len(data) - len(data) % _INDEX.size
        self._free.extend(i for (i,) in _INDEX.iter_unpack(data[:whole]))
        self._pending = data[whole:]

    def _user_pose(self, controller: Any, pose: np.ndarray) -> np.ndarray:
        """The user at the cane's far end: hinge `hinge_offset` behind the centre, the cane at
        the measured angle (the body filter's geometry)."""
        user = controller.config.user
        x, y, theta = pose
        hx = x - user.hinge_offset * math.cos(theta)
        hy = y - user.hinge_offset * math.sin(theta)
        heading = theta + self._cane
        return np.array(
            [
                hx - user.cane_length * math.cos(heading),
                hy - user.cane_length * math.sin(heading),
                heading,
            ]
        )

    # ------------------------------------------------------------------ lifetime
    @property
    def pending(self) -> int:
        """Ticks handed to the writer and not written yet."""
        if not self._closed:
            self._reclaim()
        return self._slots.count - len(self._free)

    def close(self) -> None:
        """Let the writer write what it was handed, finish the file and stop."""
        if self._closed:
            return
        self._closed = True
        assert self._process.stdin is not None and self._process.stdout is not None
        self._process.stdin.close()
        self._process.wait()
        self._process.stdout.close()
        self._slots.close()
        os.unlink(self._slots_path)
        try:
            with open(self._stats_path) as f:
                stats = json.load(f)
            os.unlink(self._stats_path)
        except (OSError, ValueError):
            self.errors += 1
            self.last_error = f"the writer process ended with status {self._process.returncode}"
            return
        self.messages.update(stats["messages"])
        self.errors += int(stats["errors"])
        if stats["last_error"]:
            self.last_error = stats["last_error"]

    def __enter__(self) -> GuideRecorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            self.close()
