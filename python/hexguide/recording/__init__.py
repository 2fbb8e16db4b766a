"""Recording a guide run as MCAP with Foxglove's standard schemas, for Foxglove (or any MCAP
tool) to open.

`GuideRecorder(path)` is handed to `GuideController(..., recorder=)`; the controller gives it each
tick's inputs, command and status; the tick copies what it records into shared memory and a
writer process turns it into messages, so the control tick never waits on the disk or on the
writer. `recording_session(path)` records
every controller made inside it (what `hexguide run/demo --record FILE.mcap` does). Topics and
schemas: `TOPICS`; see docs/deployment.md.
"""

from __future__ import annotations

from .session import RecorderTee, active_recorder, recording_session
from .topics import TOPICS

__all__ = ["TOPICS", "GuideRecorder", "RecorderTee", "active_recorder", "recording_session"]


def __getattr__(name: str) -> object:
    # The recorder pulls in mcap and protobuf: loaded on first use, not with the controller.
    if name == "GuideRecorder":
        from .recorder import GuideRecorder

        return GuideRecorder
    raise AttributeError(name)
