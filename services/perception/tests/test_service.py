"""The adapter: publish on change and as keep-alive, answer queries, survive bad frames."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from common import keys
from common.client import RemoteError
from common.messages import WorldQuery, WorldState
from common.scenes import load_scene
from services.perception.core import Perceiver
from services.perception.service import KEEPALIVE_S, WorldFeed, build_service
from services.perception.frames import frame_arrays_checked
from tests.conftest import client, router, serve  # noqa: F401  (bus fixtures)
from tests.waiting import wait_for


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _nan_frame(frame):
    _, depth, _ = frame_arrays_checked(frame)
    depth = depth.copy()
    depth[0, 0] = np.nan
    return msgspec.structs.replace(frame, depth=depth.tobytes())


def test_publishes_on_change_and_as_keepalive(rendered):
    scene = load_scene("sorting-02")
    frame = rendered(scene)
    published: list[WorldState] = []
    clock = Clock()
    feed = WorldFeed(Perceiver(scene), published.append, clock)
    with pytest.raises(Exception, match="no camera frame yet"):
        feed.latest()
    feed.on_frame(frame)
    feed.on_frame(msgspec.structs.replace(frame, seq=1))      # same world: not published
    assert [s.frame_seq for s in published] == [0]
    feed.keepalive()
    assert len(published) == 1
    clock.now += KEEPALIVE_S
    feed.keepalive()
    assert [s.frame_seq for s in published] == [0, 1]
    feed.on_frame(_nan_frame(frame))                          # counted, not published
    assert feed.latest().frames_rejected == 1 and len(published) == 2
    lidded = load_scene("sorting-05")                         # the right lid is closed here
    feed.on_frame(msgspec.structs.replace(rendered(lidded), seq=3))
    assert published[-1].sensors["right_bin_clear"] is False
    assert published[-1].frames_rejected == 1


def test_on_the_bus(serve, client, rendered):  # noqa: F811
    scene = load_scene("stacking-03")
    service, feed = build_service(Perceiver(scene))
    worlds: list[WorldState] = []
    with serve(service):
        with pytest.raises(RemoteError, match="unavailable: no camera frame yet"):
            client.request(keys.WORLD, WorldQuery())
        client.subscribe(keys.WORLD, worlds.append)
        put = client.publisher(keys.RGBD)
        bad = _nan_frame(rendered(scene))
        # Re-sent until the route to the service's subscriber is up (declarations propagate
        # through the router asynchronously).
        wait_for(lambda: put(bad) or feed.perceiver.frames_rejected >= 1, what="the bad frame")
        wait_for(lambda: put(rendered(scene)) or worlds, what="a published world")
        state = worlds[-1]
        assert state.sensors["understack_cube_red"] is True and state.frames_rejected >= 1
        reply = client.request(keys.WORLD, WorldQuery())
        assert reply.world == state.world
