"""The service's core without the bus: scene loading, a whole run on perceived sensors, refusals."""

from __future__ import annotations

import threading
import time

import pytest

from common.messages import ExecuteRequest, RecordingRequest, SceneRequest
from common.scenes import Scene, SceneObject
from services.robot.core import Refused, RobotCore
from services.robot.executor import true_world_state
from services.robot.tests.test_executor import BINDINGS, one_cube_sort


def _wait(condition, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return False


def _started_core(sensor_timeout: float, recordings=None):
    """A RobotCore on its own thread, with a stand-in for the perception service that answers
    each published frame with a WorldState (computed from the simulator, as perception would
    from the image): the core, its statuses, the (seq, epoch) of its frames, stop, the thread."""
    statuses, frames = [], []
    holder = {}

    def fake_perception(frame):
        frames.append((frame.seq, frame.scene_epoch))
        c = holder["core"]
        c.on_world(true_world_state(c.sim, c.scene, frame_seq=frame.seq,
                                    epoch=frame.scene_epoch))

    c = RobotCore(scene="sorting-01", publish_frame=fake_perception,
                  publish_status=statuses.append, sensor_timeout=sensor_timeout,
                  recordings=recordings)
    holder["core"] = c
    stop = threading.Event()
    thread = threading.Thread(target=c.loop, args=(stop,), daemon=True)
    thread.start()
    assert c.ready.wait(30)
    return c, statuses, frames, stop, thread


@pytest.fixture
def core(tmp_path):
    c, statuses, frames, stop, thread = _started_core(sensor_timeout=2.0,
                                                      recordings=tmp_path / "recordings")
    yield c, statuses, frames
    stop.set()
    thread.join(10)


def test_frames_are_published_while_idle(core):
    _, _, frames = core
    assert _wait(lambda: len(frames) >= 3, 5.0)


def test_a_run_on_perceived_sensors_completes(core, tmp_path):
    c, statuses, _ = core
    reply = c.request_execute(ExecuteRequest(run_id="r1", controller=one_cube_sort(),
                                             bindings=BINDINGS, record=True))
    assert reply.accepted, reply.reason
    assert _wait(lambda: statuses and statuses[-1].state != "running")
    assert statuses[-1].state == "done", statuses[-1].message
    assert statuses[-1].final_world.get("cube_blue_1").in_ == "bin_right"
    run_dir = tmp_path / "recordings" / "r1"
    assert (run_dir / "r1.mp4").stat().st_size > 0 and (run_dir / "r1.png").exists()
    listing = c.request_recording(RecordingRequest(run_id="r1"))
    assert sorted(f.name for f in listing.files) == ["r1.mp4", "r1.png"]
    png = c.request_recording(RecordingRequest(run_id="r1", name="r1.png"))
    assert png.data == (run_dir / "r1.png").read_bytes() and png.size == len(png.data)


def test_bad_requests_are_refused_and_the_core_stays_up(core):
    c, _, frames = core
    reply = c.request_execute(ExecuteRequest(run_id="bad", controller=one_cube_sort(),
                                             bindings=[]))
    assert reply.accepted  # no bindings is allowed: nothing runs, goals are tracked
    assert _wait(lambda: c.executor.finished, 60)
    with pytest.raises(Refused, match="no built-in scene"):
        c.request_scene(SceneRequest(op="load", name="sorting-99"))
    touching = Scene(name="touching", task="stacking", objects=[  # as perception may see it
        SceneObject(id="cube_red_1", type="cube", color="red", position=(0.62, 0.12)),
        SceneObject(id="cube_green_1", type="cube", color="green", position=(0.62, 0.16))])
    with pytest.raises(Refused, match="overlap"):  # a valid world, not one to set up
        c.request_scene(SceneRequest(op="load", scene=touching))
    reply = c.request_scene(SceneRequest(op="load", name="stacking-03"))
    assert reply.scene.name == "stacking-03"
    count = len(frames)
    assert _wait(lambda: len(frames) > count, 5.0)


def test_get_answers_the_loaded_scene_and_every_load_and_reset_counts(core):
    c, _, frames = core
    first = c.request_scene(SceneRequest(op="get"))
    assert first.scene.name == "sorting-01" and first.epoch == 1
    assert _wait(lambda: frames and frames[-1][1] == 1, 5.0)
    assert c.request_scene(SceneRequest(op="get")).epoch == 1       # get changes nothing
    assert c.request_scene(SceneRequest(op="reset")).epoch == 2
    loaded = c.request_scene(SceneRequest(op="load", name="stacking-03"))
    assert loaded.epoch == 3 and loaded.scene.name == "stacking-03"
    got = c.request_scene(SceneRequest(op="get"))
    assert got.epoch == 3 and got.scene == loaded.scene
    count = len(frames)
    assert _wait(lambda: len(frames) > count + 1, 5.0)
    assert all(epoch == 3 for _, epoch in frames[count + 1:])


def test_a_recorded_run_never_waits_for_frames_perception_does_not_get(tmp_path):
    # The video's frames share the camera's numbering but never reach perception: a step
    # waits only for the world of the last frame published on the bus.
    c, statuses, _, stop, thread = _started_core(sensor_timeout=5.0, recordings=tmp_path)
    try:
        started = time.monotonic()
        reply = c.request_execute(ExecuteRequest(run_id="r-fast", controller=one_cube_sort(),
                                                 bindings=BINDINGS, record=True))
        assert reply.accepted, reply.reason
        assert _wait(lambda: statuses and statuses[-1].state != "running", 120.0)
        assert statuses[-1].state == "done", statuses[-1].message
        # Far less than one sensor timeout (5 s) per step.
        steps = sum(1 for s in statuses if s.run_id == "r-fast")
        assert time.monotonic() - started < 5.0 * steps / 2
    finally:
        stop.set()
        thread.join(10)


def test_stopping_ends_a_run_inside_a_primitive_at_once(tmp_path):
    c, statuses, _, stop, thread = _started_core(sensor_timeout=5.0)
    reply = c.request_execute(ExecuteRequest(run_id="r-stop", controller=one_cube_sort(),
                                             bindings=BINDINGS))
    assert reply.accepted, reply.reason
    assert _wait(lambda: any(s.message.startswith("pickup") for s in statuses), 60.0)
    stopped = time.monotonic()
    stop.set()
    thread.join(5)
    assert not thread.is_alive() and time.monotonic() - stopped < 1.0
    assert statuses[-1].state == "failed" and "stopped" in statuses[-1].message
