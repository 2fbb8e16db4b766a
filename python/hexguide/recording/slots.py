"""The recorder's hand-over between the control thread and the writer process: a file of
fixed-size slots mapped into both (in /dev/shm where there is one), each holding one tick.

A tick is pickled with protocol 5, its numpy arrays out of band, so packing it is one pickle
of the small values and one memory copy per array; the writer unpickles it with the arrays as
views of the slot. Slot layout: u32 header length, u32 buffer count, u64 length of each buffer,
the pickled header, then the buffers.
"""

from __future__ import annotations

import mmap
import os
import pickle
import struct
import tempfile
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from ..controller.status import GuideStatus


@dataclass
class Tick:
    """What one tick hands the writer."""

    t: float
    pose: Optional[np.ndarray]
    user: Optional[np.ndarray]
    command: np.ndarray
    status: GuideStatus
    cloud: Optional[Tuple[float, np.ndarray]] = None
    grid: Optional[Tuple[float, Tuple[float, float], float, np.ndarray, np.ndarray]] = None
    obstacles: Optional[np.ndarray] = None
    route: Optional[np.ndarray] = None


_COUNTS = struct.Struct("<II")
_LENGTH = struct.Struct("<Q")


def slot_directory() -> str:
    """/dev/shm when it can be written (memory, not disk), else the temporary directory."""
    shm = "/dev/shm"
    return shm if os.path.isdir(shm) and os.access(shm, os.W_OK) else tempfile.gettempdir()


class SlotFile:
    """`count` slots of `size` bytes in the file at `path`, mapped into this process."""

    def __init__(self, path: str, count: int, size: int, create: bool = False) -> None:
        self.path, self.count, self.size = path, count, size
        mode = "w+b" if create else "r+b"
        with open(path, mode) as f:
            if create:
                f.truncate(count * size)
            self._map = mmap.mmap(f.fileno(), count * size)
        self._view = memoryview(self._map)

    def pack(self, index: int, tick: Tick) -> bool:
        """Write `tick` into slot `index`; False if it does not fit (nothing written)."""
        buffers: List[pickle.PickleBuffer] = []
        header = pickle.dumps(tick, protocol=5, buffer_callback=buffers.append)
        raws = [b.raw() for b in buffers]
        total = _COUNTS.size + _LENGTH.size * len(raws) + len(header) + sum(r.nbytes for r in raws)
        if total > self.size:
            return False
        view = self._view[index * self.size : (index + 1) * self.size]
        _COUNTS.pack_into(view, 0, len(header), len(raws))
        at = _COUNTS.size
        for raw in raws:
            _LENGTH.pack_into(view, at, raw.nbytes)
            at += _LENGTH.size
        view[at : at + len(header)] = header
        at += len(header)
        for raw in raws:
            view[at : at + raw.nbytes] = raw
            at += raw.nbytes
        return True

    def unpack(self, index: int) -> Tick:
        """The tick in slot `index`; its arrays are views of the slot, valid until it is reused."""
        view = self._view[index * self.size : (index + 1) * self.size]
        header_length, count = _COUNTS.unpack_from(view, 0)
        at = _COUNTS.size
        lengths = []
        for _ in range(count):
            lengths.append(_LENGTH.unpack_from(view, at)[0])
            at += _LENGTH.size
        header = view[at : at + header_length]
        at += header_length
        buffers = []
        for length in lengths:
            buffers.append(view[at : at + length])
            at += length
        return pickle.loads(header, buffers=buffers)

    def close(self) -> None:
        self._view.release()
        self._map.close()
