"""Each built-in scene's picture from the viewer camera (``services.robot.scene_picture``),
rendered once on first asking, in a worker thread, and kept for the server's life."""

from __future__ import annotations

import asyncio
import threading

from common.scenes import load_scene
from services.robot.scene_picture import scene_png


class Pictures:
    def __init__(self) -> None:
        self._made: dict[str, bytes] = {}
        self._lock = threading.Lock()  # one render at a time: MuJoCo's GL context is costly

    def _render(self, name: str) -> bytes:
        with self._lock:
            if name not in self._made:
                self._made[name] = scene_png(load_scene(name))
            return self._made[name]

    async def png(self, name: str) -> bytes:
        """The PNG of built-in scene ``name``; RuntimeError when it cannot be rendered."""
        made = self._made.get(name)
        return made if made is not None else await asyncio.to_thread(self._render, name)
