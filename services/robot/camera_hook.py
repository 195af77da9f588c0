"""The camera as a simulation hook: renders at the rates its consumers ask for.

One renderer serves every consumer (the bus publisher at the camera rate, the video recorder at
its own): a frame is rendered only when some consumer is due, and each consumer gets it when its
own period has passed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from common.messages import RgbdFrame
from services.robot.camera import CameraRenderer, frame_arrays
from services.robot.simulation import Simulation
from services.robot.world_model import World


@dataclass
class _Consumer:
    period: float
    fn: Callable[[RgbdFrame], None]
    next_due: float
    last_seq: int = -1


class CameraHook:
    """Renders the overhead camera for its consumers; install with ``attach``."""

    def __init__(self, sim: Simulation, epoch: int = 0) -> None:
        self.sim = sim
        self.epoch = epoch   # the scene epoch every frame is stamped with
        self.renderer = CameraRenderer(sim.world.model)
        self.seq = 0
        self._consumers: dict[str, _Consumer] = {}
        self._hook = None
        self.last_frame: RgbdFrame | None = None

    def add_consumer(self, name: str, rate_hz: float, fn: Callable[[RgbdFrame], None]) -> None:
        if not rate_hz > 0:
            raise ValueError(f"camera rate must be positive, got {rate_hz}")
        self._consumers[name] = _Consumer(1.0 / rate_hz, fn, self.sim.time)
        self._reinstall()

    def _reinstall(self) -> None:
        if self._hook is not None:
            self.sim.remove_hook(self._hook)
            self._hook = None
        if self._consumers:
            period = min(c.period for c in self._consumers.values())
            self._hook = self.sim.add_hook("camera", period, self._tick)

    def _tick(self, world: World) -> None:
        now = world.time
        due = [c for c in self._consumers.values() if now + 1e-9 >= c.next_due]
        if not due:
            return
        frame = self.renderer.frame(world.data, self.seq, self.epoch)
        self.seq += 1
        self.last_frame = frame
        for consumer in due:
            consumer.next_due = max(consumer.next_due + consumer.period, now)
            consumer.last_seq = frame.seq
            consumer.fn(frame)

    def publish_now(self, name: str) -> None:
        """Render a frame now and hand it to consumer ``name`` alone (its schedule unchanged):
        a frame of the world as it is at this moment, for one who waits for its world."""
        consumer = self._consumers[name]
        frame = self.renderer.frame(self.sim.world.data, self.seq, self.epoch)
        self.seq += 1
        self.last_frame = frame
        consumer.last_seq = frame.seq
        consumer.fn(frame)

    def last_seq(self, name: str) -> int:
        """The seq of the last frame handed to consumer ``name`` (-1: none yet). Frames are
        numbered across consumers, so a consumer at a lower rate does not see every seq."""
        consumer = self._consumers.get(name)
        return consumer.last_seq if consumer is not None else -1

    def close(self) -> None:
        if self._hook is not None:
            self.sim.remove_hook(self._hook)
        self.renderer.close()


def rgb_of(frame: RgbdFrame):
    return frame_arrays(frame)[0]
