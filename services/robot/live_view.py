"""A recorded run's frames as they are made, for a live view (``specrepair/robot/*/v2/view``).

The video's frames (``video.RunVideo``) are handed here on the simulation's thread; a thread of
the view's own shrinks each one, encodes it as a JPEG and publishes it as a ``ViewFrame`` with
what the robot does now and its progress. Only one frame waits at a time: a newer one replaces
it (a live view wants the latest picture, never a backlog), and nothing is encoded while
nobody listens (``wanted``).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

import cv2
import numpy as np

from common.messages import MAX_VIEW_JPEG_BYTES, ViewFrame

log = logging.getLogger(__name__)

VIEW_WIDTH = 640            # the video's 960x720 shrunk to 640x480: ~40 kB a JPEG
JPEG_QUALITY = 75


def jpeg_of(rgb: np.ndarray, width: int = VIEW_WIDTH, quality: int = JPEG_QUALITY) -> bytes:
    """``rgb`` (H, W, 3) shrunk to ``width`` pixels across (kept as it is when narrower) as
    JPEG bytes; ValueError if the encoder fails or the picture is too large for a ViewFrame."""
    height, across = rgb.shape[:2]
    if across > width:
        rgb = cv2.resize(rgb, (width, round(height * width / across)),
                         interpolation=cv2.INTER_AREA)
    ok, encoded = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok or encoded.size > MAX_VIEW_JPEG_BYTES:
        raise ValueError(f"cannot encode a {across}x{height} frame as a JPEG for the live view")
    return encoded.tobytes()


class LiveView:
    """Publishes a run's frames with ``publish`` while ``wanted()`` says somebody listens."""

    def __init__(self, run_id: str, goals: int, publish: Callable[[ViewFrame], None],
                 wanted: Callable[[], bool] = lambda: True) -> None:
        self.run_id, self.goals, self.publish, self.wanted = run_id, goals, publish, wanted
        self.published = 0
        self._waiting: tuple | None = None
        self._seq = 0
        self._ready = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._send, name=f"live view {run_id}",
                                        daemon=True)
        self._thread.start()

    def add(self, rgb: np.ndarray, elapsed_s: float, action: str, step: int,
            goals_met: int) -> None:
        """Offer one frame (kept, not copied: the caller does not change it); it replaces
        a frame not sent yet."""
        if not self.wanted():
            return
        with self._ready:
            self._waiting = (self._seq, rgb, elapsed_s, action, step, goals_met)
            self._seq += 1
            self._ready.notify()

    def _send(self) -> None:
        while True:
            with self._ready:
                while self._waiting is None and not self._closed:
                    self._ready.wait()
                if self._waiting is None:
                    return
                (seq, rgb, elapsed, action, step, met), self._waiting = self._waiting, None
            try:
                self.publish(ViewFrame(run_id=self.run_id, seq=seq, elapsed_s=max(0.0, elapsed),
                                       jpeg=jpeg_of(rgb), action=action, step=step,
                                       goals_met=met, goals=self.goals))
                self.published += 1
            except Exception as exc:  # noqa: BLE001 - a live view never ends a run
                log.warning("live view of %s: %s", self.run_id, exc)

    def close(self) -> None:
        """Send the frame still waiting, then stop."""
        with self._ready:
            self._closed = True
            self._ready.notify()
        self._thread.join(timeout=5.0)
