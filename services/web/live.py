"""The live view's frames, from the robot to each tab: one subscriber on
``specrepair/robot/*/v2/view`` for the whole server, and a bounded queue per watching tab.

Zenoh calls back on its own threads; the callback only hands the frame to the event loop
(``loop.call_soon_threadsafe``). There each frame goes to the tab whose session's run it is
(the dialog names a run ``<session id>-<n>``), never to another. A tab that falls behind loses
its oldest frame, never a line of the conversation (those do not come this way).
"""

from __future__ import annotations

import asyncio
import json

from common.messages import ViewFrame

QUEUED_FRAMES = 2   # a tab's frames waiting to be sent; beyond that the oldest is dropped


class Viewers:
    """Which tab watches which session's runs, and the queue of frames for each."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self._watching: dict[str, asyncio.Queue[ViewFrame]] = {}
        self.dropped = 0

    def watch(self, session_id: str) -> asyncio.Queue[ViewFrame]:
        """The queue of the frames of ``session_id``'s runs, from now until ``forget``."""
        frames: asyncio.Queue[ViewFrame] = asyncio.Queue(QUEUED_FRAMES)
        self._watching[session_id] = frames
        return frames

    def forget(self, session_id: str) -> None:
        self._watching.pop(session_id, None)

    def on_frame(self, frame: ViewFrame) -> None:
        """The subscriber's callback, on a Zenoh thread: hand over to the loop, nothing more."""
        self.loop.call_soon_threadsafe(self._deliver, frame)

    def _deliver(self, frame: ViewFrame) -> None:
        session_id, dash, run = frame.run_id.rpartition("-")
        frames = self._watching.get(session_id) if dash and run.isdigit() else None
        if frames is None:
            return
        if frames.full():
            frames.get_nowait()
            self.dropped += 1
        frames.put_nowait(frame)


def frame_message(frame: ViewFrame) -> bytes:
    """A frame as one binary WebSocket message: a line of JSON (what the robot does, its
    progress), a newline, then the JPEG."""
    head = {"type": "frame", "seq": frame.seq, "elapsed": round(frame.elapsed_s, 2),
            "action": frame.action, "step": frame.step, "goals_met": frame.goals_met,
            "goals": frame.goals}
    return json.dumps(head).encode() + b"\n" + frame.jpeg
