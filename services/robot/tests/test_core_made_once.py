"""The robot's core is made once however many threads ask for it first (before: the
simulation thread and the first scene query each made one, and every query then waited on the
core whose simulation never ran: a cell of `up --cells 2` that timed out every scene query);
a request the simulation thread does not take in time is refused, the threads' stacks logged,
and it is not carried out late."""

from __future__ import annotations

import threading
import time

import pytest

from common.messages import SceneRequest
from services.robot import core as core_module, service as robot_service
from services.robot.core import Refused, RobotCore


def test_the_core_is_made_once_when_two_threads_ask_at_once(monkeypatch):
    made = []

    class SlowCore:
        def __init__(self, **options):
            time.sleep(0.2)   # (a real core takes a while to make)
            made.append(self)
    monkeypatch.setattr(robot_service, "RobotCore", SlowCore)
    robot = robot_service.Robot(print, print, None)
    got = []
    threads = [threading.Thread(target=lambda: got.append(robot.core())) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(10)
    assert len(made) == 1 and all(c is made[0] for c in got) and len(got) == 4


def test_a_request_the_simulation_does_not_take_is_refused_and_not_done_late(monkeypatch,
                                                                             capfd):
    monkeypatch.setattr(core_module, "REQUEST_TIMEOUT", 0.2)
    core = RobotCore(scene="sorting-01", publish_frame=lambda frame: None,
                     publish_status=lambda status: None)
    with pytest.raises(Refused, match="not responding"):
        core.request_scene(SceneRequest(op="load", name="sorting-02"))
    assert "thread" in capfd.readouterr().err   # every thread's stack, for the log
    core._drain_commands()   # the simulation comes back: the request it gave up is not done
    assert core.scene is None
