"""Robot and perception as the system runs them: two processes on a real Zenoh router.

The cell takes a load or a run only with the lease the dialog last told it (none: nobody's;
another conversation's, or none named: refused in one line), and reading its scene needs none.
Load a scene, see perception publish a WorldState of the new scene epoch whose ids are the
scene's, execute a one-cube sort whose sensors and targets come from that perception, and see
the run end "done" with the cube in the bin (the simulator's final_world).
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest

from common import keys
from common.client import BusClient, NoReply, RemoteError
from common.config import client_config
from common.messages import ExecuteRequest, LeaseRequest, RobotStatus, SceneRequest, WorldState
from common.scenes import load_scene
from services.robot.tests.test_executor import BINDINGS, single_goal_sort
from tests.conftest import router  # noqa: F401  (fixture)
from tests.waiting import wait_for


@pytest.fixture
def robot_and_perception(router, tmp_path):  # noqa: F811
    env = dict(os.environ, SPECREPAIR_ROBOT_SCENE="stacking-03")
    env.pop("SPECREPAIR_PERCEPTION_SCENE", None)
    processes = []
    for name in ("robot", "perception"):
        log = open(tmp_path / f"{name}.log", "w")
        processes.append((name, log, subprocess.Popen(
            [sys.executable, "-m", f"services.{name}", "--connect", router],
            env=env, stdout=log, stderr=subprocess.STDOUT)))
    try:
        yield router
    finally:
        for name, log, process in processes:
            process.terminate()
        for name, log, process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            log.close()
        if any(p.returncode not in (0, -15) for _, _, p in processes):
            for name, _, _ in processes:
                sys.stderr.write(f"--- {name} log ---\n{(tmp_path / f'{name}.log').read_text()}")


def _request(client, key, message, *, timeout: float, patience: float = 120.0):
    """A request, again while the route to the queryable is not up yet."""
    answer = {}

    def ask():
        try:
            answer["reply"] = client.request(key, message, timeout=timeout)
        except NoReply:
            return False
        return True

    wait_for(ask, timeout=patience, what=f"an answer on {key}")
    return answer["reply"]


def _refusal(client, request) -> str:
    """The one-line reason the robot refuses a scene request with."""
    with pytest.raises(RemoteError) as refused:
        client.request(keys.SCENE, request, timeout=60)
    assert refused.value.error.code == "refused"
    return refused.value.error.message


def test_a_one_cube_sort_on_perceived_sensors_over_the_bus(robot_and_perception):
    endpoint = robot_and_perception
    worlds: list[WorldState] = []
    statuses: list[RobotStatus] = []
    lock = threading.Lock()

    def keep(into):
        def add(message):
            with lock:
                into.append(message)
        return add

    with BusClient(client_config([endpoint])) as client, \
            client.subscribe(keys.WORLD, keep(worlds)), \
            client.subscribe(keys.STATUS, keep(statuses)):
        wait_for(lambda: {"robot", "perception"} <= set(client.alive()), timeout=120,
                 what="robot and perception to be alive")
        scene = load_scene("sorting-01")
        # the cell takes a load or a run only for the conversation the dialog leased it to
        lease_key = keys.at(keys.LEASE, "c1")
        assert _request(client, lease_key, LeaseRequest(lease=None), timeout=30).lease is None
        load = SceneRequest(op="load", name="sorting-01", lease="conversation-a-1")
        assert _refusal(client, load) == ("cell c1 is not leased to any conversation, so it "
                                          "takes no load: the dialog leases it first")
        assert client.request(lease_key, LeaseRequest(lease="conversation-b-2"),
                              timeout=30).lease == "conversation-b-2"
        assert _refusal(client, load) == ("cell c1 is leased to another conversation, not to "
                                          "the one this load is for")
        assert _refusal(client, SceneRequest(op="reset")) == (
            "this reset names no lease, and cell c1 is leased to a conversation")
        stray = client.request(keys.EXECUTE, ExecuteRequest(
            run_id="stray", controller=single_goal_sort(), bindings=BINDINGS,
            lease="conversation-a-1"), timeout=60)
        assert not stray.accepted and stray.reason == (
            "cell c1 is leased to another conversation, not to the one this run is for")
        assert client.request(keys.SCENE, SceneRequest(op="get"), timeout=30).epoch == 1
        loaded = _request(client, keys.SCENE, SceneRequest(op="load", name="sorting-01",
                                                           lease="conversation-b-2"),
                          timeout=60)
        assert loaded.scene == scene and loaded.epoch >= 2   # the start-up load was the first
        got = _request(client, keys.SCENE, SceneRequest(op="get"), timeout=30)
        assert got.epoch == loaded.epoch and got.scene == scene

        def of_this_epoch():
            with lock:
                return next((w for w in reversed(worlds) if w.scene_epoch == loaded.epoch), None)

        state = wait_for(of_this_epoch, timeout=120, what=f"a world of epoch {loaded.epoch}")
        assert sorted(c.id for c in state.world.cubes) == ["cube_blue_1"]
        assert state.world.name == "sorting-01"   # named by the robot's scene, not guessed
        assert state.sensors["observed_cube_blue"] is True
        assert state.sensors["right_bin_clear"] is True

        reply = _request(client, keys.EXECUTE, ExecuteRequest(
            run_id="bus-sort", controller=single_goal_sort(), bindings=BINDINGS,
            time_limit_s=120.0, lease="conversation-b-2"), timeout=60)
        assert reply.accepted, reply.reason

        def ended():
            with lock:
                return next((s for s in statuses
                             if s.run_id == "bus-sort" and s.state != "running"), None)

        final = wait_for(ended, timeout=300, what="the run to end")
        assert final.state == "done", final.message
        assert final.goals_met == 1
        assert final.final_world.get("cube_blue_1").in_ == "bin_right"
        with lock:
            ran = [s.message for s in statuses if s.run_id == "bus-sort"]
        assert any(m.startswith("pickup_right:") for m in ran)
        assert any(m.startswith("drop_right:") for m in ran)
        # Perception saw it too, in the same epoch.
        seen = wait_for(lambda: (w := of_this_epoch()) and w.world.get("cube_blue_1").in_
                        == "bin_right" and w, timeout=60, what="perception to see it in the bin")
        assert seen.sensors["observed_cube_blue"] is False
        # Idle, the camera goes on at 5 Hz, but the world is published only when it changes
        # (and once a second as a keep-alive): docs/keys.md.
        with lock:
            before = len(worlds)
        started = time.monotonic()
        time.sleep(3.0)
        with lock:
            idle = worlds[before:]
        elapsed = time.monotonic() - started
        assert len(idle) <= elapsed * 1.0 + 2, [w.frame_seq for w in idle]
