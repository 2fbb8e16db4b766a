"""A process-wide recording: every `GuideController` made inside `recording_session(path)`
without a recorder of its own records into that file. Kept free of the MCAP libraries so the
controller can ask for the active recorder without loading them."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Iterator, List, Optional

_active: List[Any] = []


def active_recorder() -> Optional[Any]:
    """The recorder of the innermost open `recording_session`, or None."""
    return _active[-1] if _active else None


@contextmanager
def recording_session(path: Any, **options: Any) -> Iterator[Any]:
    """Open a `GuideRecorder` on `path` (options as its constructor's; `wait` defaults to True:
    the commands that record are simulations and replays) for the duration of the block, as the
    default recorder of controllers made inside it; closed (and the file finished) on exit."""
    from .recorder import GuideRecorder

    options.setdefault("wait", True)  # off the robot: every tick, however long it takes
    recorder = GuideRecorder(path, **options)
    _active.append(recorder)
    try:
        yield recorder
    finally:
        _active.remove(recorder)
        recorder.close()


class RecorderTee:
    """Hands each tick to several recorders, in order (e.g. a ROS 2 bag and an MCAP file)."""

    def __init__(self, *recorders: Any) -> None:
        self.recorders = tuple(r for r in recorders if r is not None)

    def record(self, controller: Any, command: Any, status: Any, **inputs: Any) -> None:
        for recorder in self.recorders:
            recorder.record(controller, command, status, **inputs)
