"""The perception service on the bus: camera frames in, the world out.

Interface (docs/keys.md):

- subscribes ``specrepair/robot/<cell>/v2/rgbd`` (``RgbdFrame``), newest frame only;
- publishes ``specrepair/perception/<cell>/v2/world`` (``WorldState``) when the world changed (its
  objects, sensors, scene epoch or count of rejected frames), for every frame the robot marks
  ``awaited`` (during a run it waits for the world of the last frame it published), and again
  every ``KEEPALIVE_S`` seconds while nothing was published;
- answers ``specrepair/perception/<cell>/v2/world`` queries (``WorldQuery``) with the latest
  ``WorldState``, or ``unavailable`` before the first usable frame;
- asks ``specrepair/robot/<cell>/v2/scene`` (``SceneRequest`` op ``get``, ``SCENE_TIMEOUT_S``) for the
  robot's scene whenever a frame shows a scene epoch it has not seen, and starts over with that
  scene as its prior (names and bin places only; the frames still decide), so that its ids are
  the robot's. Every WorldState carries the epoch of its frame. If the robot does not answer,
  perception starts over with the prior it had, says so once, and asks again with a frame at
  most every ``SCENE_RETRY_S`` until the robot says: a prior of another scene would have every
  frame of this one rejected (a robot busy for 5 s while a scene loads must not leave it so).

Settings: ``SPECREPAIR_PERCEPTION_SCENE`` (default unset) names a scene (built-in or a path)
known beforehand: its bins' places and its cubes' ids (see ``services.perception.tracking``),
used until the robot names its own.
Bad frames are counted in ``WorldState.frames_rejected``, logged at most once a second, and the
service goes on with the next frame.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable

import msgspec

from common import keys
from common.client import request_on
from common.messages import RgbdFrame, SceneReply, SceneRequest, WorldQuery, WorldState
from common.runner import BadInputCounter, Service, ServiceError, service_main
from common.scenes import Scene, load_scene
from services.perception.core import FrameError, Perceiver

log = logging.getLogger(__name__)

KEEPALIVE_S = 1.0
SCENE_TIMEOUT_S = 5.0
SCENE_RETRY_S = 1.0
SCENE_ENV = "SPECREPAIR_PERCEPTION_SCENE"

SceneSource = Callable[[], SceneReply]


class WorldFeed:
    """What the service does with frames, without the bus: perceive, decide what to publish,
    keep the latest state for queries. Thread-safe (frames, queries and the keep-alive loop
    come from different threads)."""

    def __init__(self, perceiver: Perceiver, publish: Callable[[WorldState], None],
                 clock: Callable[[], float] = time.monotonic, *,
                 scene_source: SceneSource | None = None) -> None:
        """``scene_source()`` asks the robot for its scene (raises when it does not answer);
        without one, a new scene epoch starts over with the prior the feed has."""
        self.perceiver, self.publish, self.clock = perceiver, publish, clock
        self.scene_source = scene_source
        self.bad_frames = BadInputCounter(keys.RGBD)
        self._lock = threading.Lock()
        self._latest: WorldState | None = None
        self._published: WorldState | None = None
        self._published_at = float("-inf")
        self.epoch: int | None = None         # the scene epoch of the frames seen last
        self._robot_silent = False            # said once that the robot did not answer
        # When the robot was last asked about this epoch in vain (None: it said, or no robot).
        self._unsaid_at: float | None = None

    def on_frame(self, frame: RgbdFrame) -> None:
        """Perceive one frame and publish its world; a frame of a new scene epoch first
        starts perception over on the robot's scene."""
        if frame.scene_epoch != self.epoch or (
                self._unsaid_at is not None and self.clock() - self._unsaid_at >= SCENE_RETRY_S):
            self._new_epoch(frame.scene_epoch)
        with self._lock:
            try:
                state = self.perceiver.perceive(frame)
            except FrameError as exc:
                self.bad_frames.add(str(exc))
                if self._latest is not None:
                    self._latest = msgspec.structs.replace(
                        self._latest, frames_rejected=self.perceiver.frames_rejected)
                return
            self._latest = state
            if frame.awaited or changed(self._published, state):
                self._publish(state)

    def _new_epoch(self, epoch: int) -> None:
        """Start over with the robot's scene (or the prior so far) for frames of ``epoch``;
        asked again about the epoch it has (the robot silent before), go on as before unless
        the robot says now."""
        prior = self.perceiver.prior
        if self.scene_source is not None:
            try:
                reply = self.scene_source()
            except Exception as exc:  # noqa: BLE001 - any failure to ask means: no answer
                self._unsaid_at = self.clock()
                if not self._robot_silent:
                    log.warning("the robot did not say which scene epoch %d is (%s); going on "
                                "with the prior %s and asking again", epoch, exc,
                                prior.name if prior is not None else "none")
                    self._robot_silent = True
                if epoch == self.epoch:
                    return
            else:
                self._unsaid_at = None
                if self._robot_silent:
                    log.info("the robot answers again")
                    self._robot_silent = False
                prior = reply.scene
                if reply.epoch != epoch:
                    log.info("frames show scene epoch %d, the robot is at %d now", epoch,
                             reply.epoch)
        elif self.epoch is None:
            self.epoch = epoch        # the first frames: the prior given is all there is
            return
        rejected = self.perceiver.frames_rejected
        perceiver = Perceiver(prior)
        perceiver.frames_rejected = rejected
        with self._lock:
            self.perceiver, self.epoch = perceiver, epoch
        log.info("scene epoch %d: perceiving with the prior %s", epoch,
                 prior.name if prior is not None else "none")

    def keepalive(self) -> None:
        """Publish the latest world again if nothing was published for ``KEEPALIVE_S``."""
        with self._lock:
            if self._latest is not None and self.clock() - self._published_at >= KEEPALIVE_S:
                self._publish(self._latest)

    def latest(self) -> WorldState:
        """The latest world; ServiceError ``unavailable`` before the first usable frame."""
        with self._lock:
            if self._latest is None:
                rejected = self.perceiver.frames_rejected
                raise ServiceError("unavailable", "no camera frame yet" if not rejected else
                                   f"no usable camera frame yet ({rejected} rejected; last: "
                                   f"{self.perceiver.last_rejection})")
            return self._latest

    def _publish(self, state: WorldState) -> None:
        self.publish(state)
        self._published, self._published_at = state, self.clock()


def changed(before: WorldState | None, after: WorldState) -> bool:
    """Whether ``after`` says something about the world that ``before`` did not (the frame's
    number and time aside)."""
    return before is None or (before.world, before.sensors, before.scene_epoch,
                              before.frames_rejected) != (after.world, after.sensors,
                                                          after.scene_epoch,
                                                          after.frames_rejected)


def _prior_from_settings(environ: dict[str, str] | None = None) -> Scene | None:
    name = (environ if environ is not None else os.environ).get(SCENE_ENV)
    return load_scene(name) if name else None


def build(perceiver: Perceiver | None = None) -> Service:
    """The perception Service, the feed behind it its ``core``."""
    service = Service("perception", description="specrepair perception: RGB-D frames to the "
                                                "world and its sensor propositions")
    publish_world = service.publisher(keys.WORLD)

    def robot_scene() -> SceneReply:
        if service.session is None:
            raise RuntimeError("the service is not running")
        return request_on(service.session, service.key(keys.SCENE), SceneRequest(op="get"),
                          timeout=SCENE_TIMEOUT_S)

    feed = WorldFeed(perceiver or Perceiver(_prior_from_settings()), publish_world,
                     scene_source=robot_scene)

    @service.subscriber(keys.RGBD, latest_only=True)
    def on_frame(frame: RgbdFrame) -> None:
        feed.on_frame(frame)

    @service.queryable(keys.WORLD)
    def on_query(request: WorldQuery) -> WorldState:
        return feed.latest()

    @service.background
    def keepalive(stopping: threading.Event) -> None:
        while not stopping.wait(KEEPALIVE_S / 4):
            feed.keepalive()

    service.core = feed
    return service


main = service_main(build)
