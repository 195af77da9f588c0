"""The adapter: publish on change, the frames a run waits for and as keep-alive, answer queries, survive bad frames, and
start over on the robot's scene whenever the frames show a new scene epoch."""

from __future__ import annotations

import logging

import msgspec
import numpy as np
import pytest

from common import keys
from common.client import NoReply, RemoteError
from common.messages import SceneReply, SceneRequest, WorldQuery, WorldState
from common.runner import Service
from common.scenes import Scene, SceneObject, load_scene
from services.perception.core import Perceiver
from services.perception.frames import frame_arrays_checked
from services.perception.service import KEEPALIVE_S, SCENE_RETRY_S, WorldFeed, build
from tests.conftest import client, router, serve  # noqa: F401  (bus fixtures)
from tests.waiting import wait_for

# Ids that perception, seeing the frames alone, would never choose (it numbers from 1).
ROBOT_SCENE = Scene(name="robot-scene", task="stacking", objects=[
    SceneObject(id="cube_red_7", type="cube", color="red", position=(0.60, 0.15)),
    SceneObject(id="cube_blue_4", type="cube", color="blue", on="cube_red_7"),
    SceneObject(id="cube_green_3", type="cube", color="green", position=(0.66, -0.12))])


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class FakeRobot:
    """Answers scene 'get' with a scene and an epoch, or does not answer."""

    def __init__(self, scene: Scene, epoch: int = 1) -> None:
        self.scene, self.epoch = scene, epoch
        self.asked = 0
        self.silent = False

    def __call__(self) -> SceneReply:
        self.asked += 1
        if self.silent:
            raise NoReply("no reply on specrepair/robot/c1/v2/scene within 5 s")
        return SceneReply(scene=self.scene, epoch=self.epoch)


def _nan_frame(frame):
    _, depth, _ = frame_arrays_checked(frame)
    depth = depth.copy()
    depth[0, 0] = np.nan
    return msgspec.structs.replace(frame, depth=depth.tobytes())


def _query_world(client, timeout: float = 60.0):  # noqa: F811
    """Ask for the world, again while the route to the queryable is not up yet (a query that
    finds no queryable gets no reply at all); RemoteError comes through."""
    outcome = {}

    def ask():
        try:
            outcome["reply"] = client.request(keys.WORLD, WorldQuery(), timeout=5.0)
        except NoReply:
            return False
        except RemoteError as exc:
            outcome["error"] = exc
        return True

    wait_for(ask, timeout=timeout, what="an answer from perception's world queryable")
    if "error" in outcome:
        raise outcome["error"]
    return outcome["reply"]


def _ids(state: WorldState) -> list[str]:
    return sorted(c.id for c in state.world.cubes)


def test_publishes_on_change_the_frames_awaited_and_as_keepalive(synthetic):
    scene = load_scene("sorting-02")
    frame = synthetic(scene)
    published: list[WorldState] = []
    clock = Clock()
    feed = WorldFeed(Perceiver(scene), published.append, clock)
    with pytest.raises(Exception, match="no camera frame yet"):
        feed.latest()
    feed.on_frame(frame)
    feed.on_frame(msgspec.structs.replace(frame, seq=1))      # same world: not published
    assert [s.frame_seq for s in published] == [0]
    assert feed.latest().frame_seq == 1                       # a query gets the latest
    feed.on_frame(msgspec.structs.replace(frame, seq=2, awaited=True))  # a run waits for it
    assert [s.frame_seq for s in published] == [0, 2]
    feed.keepalive()
    assert len(published) == 2
    clock.now += KEEPALIVE_S
    feed.keepalive()
    assert [s.frame_seq for s in published] == [0, 2, 2]
    feed.on_frame(_nan_frame(frame))                          # counted, not published
    assert feed.latest().frames_rejected == 1 and len(published) == 3
    lidded = load_scene("sorting-05")                         # the right lid is closed here
    feed.on_frame(msgspec.structs.replace(synthetic(lidded), seq=4))
    assert published[-1].sensors["right_bin_clear"] is False  # changed: published
    assert published[-1].frames_rejected == 1


def test_a_new_epoch_starts_over_on_the_robot_s_scene(synthetic):
    robot = FakeRobot(ROBOT_SCENE, epoch=1)
    published: list[WorldState] = []
    feed = WorldFeed(Perceiver(), published.append, scene_source=robot)
    frame = msgspec.structs.replace(synthetic(ROBOT_SCENE), scene_epoch=1)
    feed.on_frame(frame)
    assert robot.asked == 1
    assert _ids(published[-1]) == ["cube_blue_4", "cube_green_3", "cube_red_7"]
    assert published[-1].scene_epoch == 1
    assert published[-1].world.get("cube_blue_4").on == "cube_red_7"
    feed.on_frame(msgspec.structs.replace(frame, seq=1))
    assert robot.asked == 1 and len(published) == 1          # same epoch: not asked again
    # A reload of the same scene: the same world, of the new epoch.
    robot.epoch = 2
    feed.on_frame(msgspec.structs.replace(frame, seq=0, scene_epoch=2))
    assert robot.asked == 2 and len(published) == 2 and published[-1].scene_epoch == 2


def test_the_robot_s_prior_only_names_what_the_frames_show(synthetic):
    """The robot's scene names a cube the frame does not show: it is not reported."""
    shown = Scene(name="shown", task="stacking", objects=[ROBOT_SCENE.get("cube_green_3")])
    published: list[WorldState] = []
    feed = WorldFeed(Perceiver(), published.append, scene_source=FakeRobot(ROBOT_SCENE))
    feed.on_frame(msgspec.structs.replace(synthetic(shown), scene_epoch=1))
    assert _ids(published[-1]) == ["cube_green_3"]


def test_a_silent_robot_leaves_the_previous_prior_and_is_logged_once(synthetic, caplog):
    robot = FakeRobot(ROBOT_SCENE)
    published: list[WorldState] = []
    feed = WorldFeed(Perceiver(), published.append, scene_source=robot)
    frame = synthetic(ROBOT_SCENE)
    feed.on_frame(msgspec.structs.replace(frame, scene_epoch=1))
    robot.silent = True
    with caplog.at_level(logging.WARNING, logger="services.perception.service"):
        for epoch in (2, 3):
            feed.on_frame(msgspec.structs.replace(frame, scene_epoch=epoch))
    warnings = [r for r in caplog.records if "did not say" in r.getMessage()]
    assert len(warnings) == 1 and "robot-scene" in warnings[0].getMessage()
    assert robot.asked == 3
    assert published[-1].scene_epoch == 3
    assert _ids(published[-1]) == ["cube_blue_4", "cube_green_3", "cube_red_7"]


def test_a_robot_silent_about_a_new_scene_is_asked_again_until_it_says(synthetic, caplog):
    """The robot, busy loading a scene, does not answer in time: the prior of the scene before
    rejects every frame of the new one, so perception asks again (at most every SCENE_RETRY_S)
    and starts over on the scene the robot then names."""
    robot, clock = FakeRobot(ROBOT_SCENE), Clock()
    published: list[WorldState] = []
    feed = WorldFeed(Perceiver(), published.append, clock, scene_source=robot)
    feed.on_frame(msgspec.structs.replace(synthetic(ROBOT_SCENE), scene_epoch=1))
    sorting = load_scene("sorting-02")
    frame = msgspec.structs.replace(synthetic(sorting), scene_epoch=2)
    robot.silent = True
    with caplog.at_level(logging.WARNING, logger="services.perception.service"):
        feed.on_frame(frame)
        clock.now += SCENE_RETRY_S / 2
        feed.on_frame(msgspec.structs.replace(frame, seq=1))
        assert robot.asked == 2                        # not again within SCENE_RETRY_S
        clock.now += SCENE_RETRY_S
        feed.on_frame(msgspec.structs.replace(frame, seq=2))
    assert robot.asked == 3
    assert feed.latest().scene_epoch == 1 and feed.latest().frames_rejected == 3
    assert len([r for r in caplog.records if "did not say" in r.getMessage()]) == 1
    robot.silent, robot.scene, robot.epoch = False, sorting, 2
    clock.now += SCENE_RETRY_S
    feed.on_frame(msgspec.structs.replace(frame, seq=3))
    assert robot.asked == 4
    assert published[-1].scene_epoch == 2 and published[-1].frame_seq == 3
    assert _ids(published[-1]) == sorted(o.id for o in sorting.objects if o.type == "cube")
    clock.now += SCENE_RETRY_S
    feed.on_frame(msgspec.structs.replace(frame, seq=4))
    assert robot.asked == 4                            # said: not asked again


def test_on_the_bus(serve, client, synthetic):  # noqa: F811
    scene = load_scene("stacking-03")
    service = build(Perceiver(scene))
    feed = service.core
    worlds: list[WorldState] = []
    with serve(service):
        with pytest.raises(RemoteError, match="unavailable: no camera frame yet"):
            _query_world(client)
        with client.subscribe(keys.WORLD, worlds.append):
            put = client.publisher(keys.RGBD)
            bad = _nan_frame(synthetic(scene))
            # Re-sent until the route to the service's subscriber is up (declarations propagate
            # through the router asynchronously); the feed's own count never resets.
            wait_for(lambda: put(bad) or feed.bad_frames.total >= 1, timeout=60,
                     what="the bad frame")
            wait_for(lambda: put(synthetic(scene)) or worlds, timeout=60,
                     what="a published world")
            state = worlds[-1]
            assert state.sensors["understack_cube_red"] is True and state.frames_rejected >= 1
            reply = _query_world(client)
            assert reply.world == state.world


def test_on_the_bus_it_asks_the_robot_for_its_scene(serve, client, synthetic):  # noqa: F811
    robot = Service("robot")
    asked: list[SceneRequest] = []

    @robot.queryable(keys.SCENE)
    def on_scene(request: SceneRequest) -> SceneReply:
        asked.append(request)
        return SceneReply(scene=ROBOT_SCENE, epoch=4)

    service = build(Perceiver())
    feed = service.core
    worlds: list[WorldState] = []
    with serve(robot), serve(service), client.subscribe(keys.WORLD, worlds.append):
        put = client.publisher(keys.RGBD)
        frame = msgspec.structs.replace(synthetic(ROBOT_SCENE), scene_epoch=4)
        wait_for(lambda: put(frame) or any(w.scene_epoch == 4 for w in worlds), timeout=60,
                 what="a world of epoch 4")
        state = next(w for w in worlds if w.scene_epoch == 4)
        assert _ids(state) == ["cube_blue_4", "cube_green_3", "cube_red_7"]
        assert asked and all(r.op == "get" for r in asked)
