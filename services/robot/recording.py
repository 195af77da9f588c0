"""Recording an execution: an MP4 video (OpenCV's ``mp4v``) and a PNG of the last frame."""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

log = logging.getLogger(__name__)

VIDEO_FPS = 10.0


class Recorder:
    """Writes RGB frames to ``<out_dir>/<name>.mp4``; ``close()`` writes ``<name>.png`` too."""

    def __init__(self, out_dir: str | Path, name: str, width: int, height: int,
                 fps: float = VIDEO_FPS) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.video_path = self.out_dir / f"{name}.mp4"
        self.png_path = self.out_dir / f"{name}.png"
        self.fps = fps
        self._writer = cv2.VideoWriter(str(self.video_path), cv2.VideoWriter_fourcc(*"mp4v"),
                                       fps, (width, height))
        if not self._writer.isOpened():
            raise OSError(f"OpenCV cannot write an mp4v video to {self.video_path}")
        self._last: np.ndarray | None = None
        self.frames = 0

    def add(self, rgb: np.ndarray) -> None:
        self._last = rgb
        self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        self._writer.release()
        if self._last is not None:
            cv2.imwrite(str(self.png_path), cv2.cvtColor(self._last, cv2.COLOR_RGB2BGR))
        log.info("recorded %d frames to %s", self.frames, self.video_path)
