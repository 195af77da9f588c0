"""The service's core without the bus: scene loading, a whole run on perceived sensors, refusals."""

from __future__ import annotations

import threading
import time

import pytest

from common.messages import ExecuteRequest, RecordingRequest, SceneRequest, StopRequest
from common.scenes import Scene, SceneObject
from services.robot.core import Refused, RobotCore
from services.robot.executor import true_world_state
from services.robot.simulation import CONTROL_PERIOD
from services.robot.tests.test_executor import BINDINGS, one_cube_sort
from services.robot.tests.test_video import DIALOG, check_recorded_video


def _wait(condition, timeout=600.0):  # a bound on a hang, not a timing
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return False


def _started_core(sensor_timeout: float, recordings=None, sees=lambda frame: True,
                  on_frame=lambda core, frame: None, publish_view=None):
    """A RobotCore on its own thread, with a stand-in for the perception service that answers
    each published frame that it ``sees`` with a WorldState (computed from the simulator, as
    perception would from the image), and calls ``on_frame`` (in the simulation thread) with
    each: the core, its statuses, the (seq, epoch) of its frames, stop, the thread."""
    statuses, frames = [], []
    holder = {}

    def fake_perception(frame):
        frames.append((frame.seq, frame.scene_epoch))
        c = holder["core"]
        if sees(frame):
            c.on_world(true_world_state(c.sim, c.scene, frame_seq=frame.seq,
                                        epoch=frame.scene_epoch))
        on_frame(c, frame)

    c = RobotCore(scene="sorting-01", publish_frame=fake_perception,
                  publish_status=statuses.append, sensor_timeout=sensor_timeout,
                  recordings=recordings, publish_view=publish_view)
    holder["core"] = c
    stop = threading.Event()
    thread = threading.Thread(target=c.loop, args=(stop,), daemon=True)
    thread.start()
    assert c.ready.wait(30)
    return c, statuses, frames, stop, thread


@pytest.fixture
def views():
    return []


@pytest.fixture
def core(tmp_path, views):
    c, statuses, frames, stop, thread = _started_core(sensor_timeout=2.0,
                                                      recordings=tmp_path / "recordings",
                                                      publish_view=views.append)
    yield c, statuses, frames
    stop.set()
    thread.join(10)


def test_frames_are_published_while_idle(core):
    _, _, frames = core
    assert _wait(lambda: len(frames) >= 3)


def test_a_run_on_perceived_sensors_completes(core, tmp_path, views):
    c, statuses, _ = core
    reply = c.request_execute(ExecuteRequest(run_id="r1", controller=one_cube_sort(),
                                             bindings=BINDINGS, record=True, captions=DIALOG))
    assert reply.accepted, reply.reason
    assert _wait(lambda: statuses and statuses[-1].state != "running")
    assert statuses[-1].state == "done", statuses[-1].message
    assert statuses[-1].final_world.get("cube_blue_1").in_ == "bin_right"
    run_dir = tmp_path / "recordings" / "r1"
    assert (run_dir / "r1.webm").stat().st_size > 0 and (run_dir / "r1.png").exists()
    listing = c.request_recording(RecordingRequest(run_id="r1"))
    assert sorted(f.name for f in listing.files) == ["r1.png", "r1.webm"]
    png = c.request_recording(RecordingRequest(run_id="r1", name="r1.png"))
    assert png.data == (run_dir / "r1.png").read_bytes() and png.size == len(png.data)
    check_recorded_video(run_dir / "r1.webm", run_dir / "r1.png", c.scene)
    # The live view saw the run as it went: its frames in order, JPEGs of the video's picture,
    # the progress growing to the goal met.
    import cv2
    import numpy as np
    assert len(views) >= 10 and {v.run_id for v in views} == {"r1"}
    assert [v.seq for v in views] == sorted({v.seq for v in views})
    assert views[-1].goals == 2 and views[-1].goals_met == 2 and views[-1].step > 1
    assert views[-1].elapsed_s > views[0].elapsed_s
    assert any(v.action.startswith("Now: picking up") for v in views)
    picture = cv2.imdecode(np.frombuffer(views[-1].jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert picture.shape == (480, 640, 3)


def test_bad_requests_are_refused_and_the_core_stays_up(core):
    c, _, frames = core
    reply = c.request_execute(ExecuteRequest(run_id="bad", controller=one_cube_sort(),
                                             bindings=[]))
    assert reply.accepted  # no bindings is allowed: nothing runs, goals are tracked
    assert _wait(lambda: c.executor.finished)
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
    assert _wait(lambda: len(frames) > count)


def test_get_answers_the_loaded_scene_and_every_load_and_reset_counts(core):
    c, _, frames = core
    first = c.request_scene(SceneRequest(op="get"))
    assert first.scene.name == "sorting-01" and first.epoch == 1
    assert _wait(lambda: frames and frames[-1][1] == 1)
    assert c.request_scene(SceneRequest(op="get")).epoch == 1       # get changes nothing
    assert c.request_scene(SceneRequest(op="reset")).epoch == 2
    loaded = c.request_scene(SceneRequest(op="load", name="stacking-03"))
    assert loaded.epoch == 3 and loaded.scene.name == "stacking-03"
    got = c.request_scene(SceneRequest(op="get"))
    assert got.epoch == 3 and got.scene == loaded.scene
    count = len(frames)
    assert _wait(lambda: len(frames) > count + 1)
    assert all(epoch == 3 for _, epoch in frames[count + 1:])


def test_a_recorded_run_never_waits_for_frames_perception_does_not_get(tmp_path):
    # The video renders its own frames (the viewer) and never reaches perception: a step
    # waits only for the world of the last frame published on the bus, which perception
    # here always answers, so no step ever waits out the sensor timeout.
    c, statuses, _, stop, thread = _started_core(sensor_timeout=5.0, recordings=tmp_path)
    try:
        reply = c.request_execute(ExecuteRequest(run_id="r-fast", controller=one_cube_sort(),
                                                 bindings=BINDINGS, record=True))
        assert reply.accepted, reply.reason
        assert _wait(lambda: statuses and statuses[-1].state != "running")
        assert statuses[-1].state == "done", statuses[-1].message
        assert (tmp_path / "r-fast" / "r-fast.webm").stat().st_size > 0
        assert c.sensor_timeouts == 0
    finally:
        stop.set()
        thread.join(10)


def test_a_step_goes_on_with_the_latest_world_when_perception_misses_a_frame(tmp_path, caplog):
    # Perception that answers only even frames: a step that needs an odd one waits out the
    # sensor timeout, says so, and goes on with the world of the frame before it.
    c, statuses, _, stop, thread = _started_core(sensor_timeout=0.3,
                                                 sees=lambda frame: frame.seq % 2 == 0)
    try:
        with caplog.at_level("WARNING", logger="services.robot.core"):
            reply = c.request_execute(ExecuteRequest(run_id="r-slow", controller=one_cube_sort(),
                                                     bindings=BINDINGS))
            assert reply.accepted, reply.reason
            assert _wait(lambda: statuses and statuses[-1].state != "running")
        assert c.sensor_timeouts > 0
        assert any("perception did not show frame" in r.getMessage() for r in caplog.records)
        assert statuses[-1].state == "done", statuses[-1].message
    finally:
        stop.set()
        thread.join(10)


def _inside_the_pickup(core) -> bool:
    """Half a simulated second into the run's pickup (its status said it began)."""
    history = core.executor.history if core.executor is not None else []
    return bool(history) and history[-1].message.startswith("pickup") \
        and core.sim.time > history[-1].sim_time + 0.5


def test_stopping_ends_a_run_inside_a_primitive_at_once(tmp_path):
    # Stop is set from the simulation thread half a simulated second into the pickup; not a
    # single control tick of simulated time may pass after it.
    stopped_at = []

    def stop_in_the_pickup(core, frame):
        if not stopped_at and _inside_the_pickup(core):
            stopped_at.append(core.sim.time)
            stop.set()   # the event the simulation loop was started with

    c, statuses, _, stop, thread = _started_core(sensor_timeout=5.0, on_frame=stop_in_the_pickup)
    reply = c.request_execute(ExecuteRequest(run_id="r-stop", controller=one_cube_sort(),
                                             bindings=BINDINGS))
    assert reply.accepted, reply.reason
    assert _wait(lambda: stopped_at)
    thread.join(30)
    assert not thread.is_alive()
    assert statuses[-1].state == "failed" and "stopped" in statuses[-1].message
    assert statuses[-1].sim_time - stopped_at[0] <= CONTROL_PERIOD + 1e-9
    assert "pickup" not in " ".join(c.executor.actions_run)  # the pickup never finished


def test_perception_gone_mid_run_fails_the_run_for_want_of_sensors_not_as_a_failed_move():
    gone = []

    def perception_dies_in_the_pickup(core, frame):
        running = core.executor is not None and core.executor.history
        if running and not gone and core.executor.history[-1].message.startswith("pickup"):
            gone.append(frame.seq)
            core.on_perception(False)  # its liveliness token went away

    c, statuses, _, stop, thread = _started_core(
        sensor_timeout=600.0, sees=lambda frame: not gone,
        on_frame=perception_dies_in_the_pickup)
    try:
        reply = c.request_execute(ExecuteRequest(run_id="r-blind", controller=one_cube_sort(),
                                                 bindings=BINDINGS))
        assert reply.accepted, reply.reason
        assert _wait(lambda: statuses and statuses[-1].state != "running")
        last = statuses[-1]
        assert last.state == "failed"
        assert "perception stopped responding" in last.message, last.message
        assert "drop" not in last.message
        assert c.sensor_timeouts == 0  # it never waited the (long) sensor timeout out
    finally:
        stop.set()
        thread.join(10)


def test_a_person_stops_a_run_inside_a_primitive_and_the_robot_goes_on(tmp_path):
    # The dialog's StopRequest (from a bus thread) half a simulated second into the pickup:
    # that run ends "stopped" at the next control tick, the arm held where it was; the robot
    # itself goes on (frames, a stale stop refused, the next run accepted and done).
    asked = []

    def stop_in_the_pickup(core, frame):
        if not asked and _inside_the_pickup(core):
            asked.append((core.sim.time, core.request_stop(StopRequest(run_id="r-1"))))

    c, statuses, frames, stop, thread = _started_core(sensor_timeout=5.0,
                                                      on_frame=stop_in_the_pickup)
    try:
        refused = c.request_stop(StopRequest(run_id="r-1"))
        assert not refused.accepted and "no run is going" in refused.reason
        reply = c.request_execute(ExecuteRequest(run_id="r-1", controller=one_cube_sort(),
                                                 bindings=BINDINGS))
        assert reply.accepted, reply.reason
        assert _wait(lambda: statuses and statuses[-1].state != "running")
        (asked_at, answer), = asked
        assert answer.accepted, answer.reason
        final = statuses[-1]
        assert final.state == "stopped" and final.message == "stopped by the person"
        assert final.sim_time - asked_at <= CONTROL_PERIOD + 1e-9
        assert "pickup_right" not in c.executor.actions_run   # the pickup never finished
        assert final.final_world.get("cube_blue_1").position is not None  # on the table
        held = {side: c.sim.world.arm_qpos(side).copy() for side in ("left", "right")}
        count = len(frames)
        assert _wait(lambda: len(frames) > count + 3) and thread.is_alive()
        for side, q in held.items():  # no trajectory goes on after the stop
            assert abs(c.sim.world.arm_qpos(side) - q).max() < 0.02, side
        stale = c.request_stop(StopRequest(run_id="r-1"))
        assert not stale.accepted and "not running" in stale.reason
        reply = c.request_execute(ExecuteRequest(run_id="r-2", controller=one_cube_sort(),
                                                 bindings=BINDINGS))
        assert reply.accepted, reply.reason
        assert _wait(lambda: statuses[-1].run_id == "r-2" and statuses[-1].state != "running")
        assert statuses[-1].state == "done", statuses[-1].message
    finally:
        stop.set()
        thread.join(10)
