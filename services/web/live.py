"""The live view's frames, from the robot to each tab: a subscriber per watching tab on its
session's own cell's key (``specrepair/robot/<cell>/v2/view``, the cell the dialog names in
what it says: ``Session.cell``), and a bounded queue per tab.

A tab subscribes only its own cell's frames, so no other cell's run comes through it (and a
cell's robot makes no frames while nobody watches it); of those, only the frames of its own
session's runs reach it (the dialog names a run ``<session id>-<n>``). Zenoh calls back on its
own threads; the callback only hands the frame to the event loop (``loop.call_soon_threadsafe``).
A tab that falls behind loses its oldest frame, never a line of the conversation (those do not
come this way).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import Callable
from typing import Any

from common import keys
from common.messages import ViewFrame

log = logging.getLogger(__name__)

QUEUED_FRAMES = 2   # a tab's frames waiting to be sent; beyond that the oldest is dropped
Subscribe = Callable[[str, Callable[[ViewFrame], None]], Any]  # BusClient.subscribe


class Viewers:
    """Which tab watches which session's runs on which cell, and the queue of frames for each."""

    def __init__(self, loop: asyncio.AbstractEventLoop, subscribe: Subscribe) -> None:
        self.loop, self.subscribe = loop, subscribe
        self._watching: dict[str, asyncio.Queue[ViewFrame]] = {}
        self._following: dict[str, tuple[str, Any]] = {}  # session id -> (cell, subscriber)
        self.dropped = 0

    def watch(self, session_id: str) -> asyncio.Queue[ViewFrame]:
        """The queue of the frames of ``session_id``'s runs, from now until ``forget``; none
        come until ``follow`` names its cell."""
        frames: asyncio.Queue[ViewFrame] = asyncio.Queue(QUEUED_FRAMES)
        self._watching[session_id] = frames
        return frames

    def follow(self, session_id: str, cell: str) -> None:
        """Subscribe the view of ``cell``, the one the session holds (again when it changed)."""
        if session_id not in self._watching or self.cell_of(session_id) == cell:
            return
        self._unfollow(session_id)
        subscriber = self.subscribe(keys.at(keys.VIEW, cell), self.on_frame)
        self._following[session_id] = (cell, subscriber)
        log.info("session %s: watching the view of cell %s", session_id, cell)

    def cell_of(self, session_id: str) -> str | None:
        """The cell whose view the session's tab subscribes now (None: none)."""
        following = self._following.get(session_id)
        return following[0] if following is not None else None

    def forget(self, session_id: str) -> None:
        self._watching.pop(session_id, None)
        self._unfollow(session_id)

    def _unfollow(self, session_id: str) -> None:
        _, subscriber = self._following.pop(session_id, (None, None))
        if subscriber is not None:
            with contextlib.suppress(Exception):  # (the bus already gone)
                subscriber.undeclare()

    def on_frame(self, frame: ViewFrame) -> None:
        """A subscriber's callback, on a Zenoh thread: hand over to the loop, nothing more."""
        with contextlib.suppress(RuntimeError):  # the loop closed: the server is going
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
