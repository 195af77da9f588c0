"""The robot service's logic without the bus: one simulation thread, commands, runs.

``RobotCore.loop`` owns the simulation (and the camera's GL context) in one thread. Requests
from the bus (load, reset or get the scene, execute a controller) are handed to it through a
queue and answered through futures; WorldStates from perception are kept as the latest, for
the controller's sensors and the primitives' targets.

Scene epochs: every load and reset counts one up (``epoch``, in ``SceneReply``); every camera
frame carries the epoch it shows, perception copies it into its WorldStates, and a run only uses
WorldStates of the epoch it runs in, so that a world seen before a reload never drives the arm. While no run is active the simulation advances in real time, with the camera publishing
and the scene's events firing; during a run the executor drives it as fast as it goes.
"""

from __future__ import annotations

import faulthandler
import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, TimeoutError as FutureTimeout
from pathlib import Path

import msgspec

from common.messages import ExecuteReply, ExecuteRequest, RecordingReply, RecordingRequest, \
    RgbdFrame, RobotStatus, SceneReply, SceneRequest, StopReply, StopRequest, ViewFrame, \
    WorldState
from common.scenes import Scene, SceneError, check_layout, load_scene
from services.robot import recording
from services.robot.camera_hook import CameraHook
from services.robot.events import Environment
from services.robot.executor import ExecutionRefused, Executor, SensorsUnavailable
from services.robot.live_view import LiveView
from services.robot.recording import RecordingError
from services.robot.simulation import RunInterrupted, Simulation, SimulationStopped
from services.robot.video import VIDEO_HEIGHT, VIDEO_WIDTH, RunVideo
from services.robot.world_model import World, settle

log = logging.getLogger(__name__)

DEFAULT_SCENE = "sorting-01"
DEFAULT_CAMERA_HZ = 5.0
DEFAULT_SENSOR_TIMEOUT = 10.0   # wall seconds to wait for perception to see the latest frame
IDLE_TICK = 0.05                # sim seconds per idle iteration, paced to real time
REQUEST_TIMEOUT = 60.0
STOP_POLL = 0.1                 # wall seconds between looks at the stop event while waiting


class Refused(Exception):
    """A request the core refuses; the message is the reason."""


class RobotCore:
    """The simulation and its runs; bus-free, driven by ``loop`` in one thread."""

    def __init__(self, *, scene: str = DEFAULT_SCENE, camera_hz: float = DEFAULT_CAMERA_HZ,
                 sensor_timeout: float = DEFAULT_SENSOR_TIMEOUT,
                 publish_frame: Callable[[RgbdFrame], None] = lambda f: None,
                 publish_status: Callable[[RobotStatus], None] = lambda s: None,
                 publish_view: Callable[[ViewFrame], None] | None = None,
                 view_wanted: Callable[[], bool] = lambda: True,
                 pace: bool = True, recordings: Path | None = None) -> None:
        """``recordings`` is the robot's own directory of recorded runs (default
        ``<state dir>/recordings``); nothing is ever written anywhere else."""
        if not camera_hz > 0:
            raise ValueError(f"camera rate must be positive, got {camera_hz}")
        self.initial_scene = load_scene(scene)
        self.camera_hz = camera_hz
        self.sensor_timeout = sensor_timeout
        self.publish_frame = publish_frame
        self.publish_status = publish_status
        # A recorded run's frames as it runs (``live_view``), while ``view_wanted()``.
        self.publish_view, self.view_wanted = publish_view, view_wanted
        self.pace = pace
        self.recordings = recording.default_root() if recordings is None else Path(recordings)
        self._commands: queue.Queue = queue.Queue()
        self._world_lock = threading.Condition()
        self._latest_world: WorldState | None = None
        self.perception_lost = False  # its liveliness token went away and is not back
        self._scene_lock = threading.Lock()   # scene, sim and epoch change together
        self.epoch = 0
        self.scene: Scene | None = None
        self.sim: Simulation | None = None
        self.env: Environment | None = None
        self.camera: CameraHook | None = None
        self.executor: Executor | None = None
        self._video: RunVideo | None = None
        self.ready = threading.Event()
        self._stop = threading.Event()   # the loop's stop event, also the simulation's
        # Steps that went on with an older world because perception did not show the last
        # frame within ``sensor_timeout`` (each one is logged as a warning).
        self.sensor_timeouts = 0

    # --- called from bus threads ----------------------------------------------------------

    def on_world(self, state: WorldState) -> None:
        with self._world_lock:
            self._latest_world = state
            self._world_lock.notify_all()

    def on_perception(self, alive: bool) -> None:
        """Perception's liveliness token appeared or went away: a run waiting for its world
        ends at once, as failed for want of sensors (not as a failed move)."""
        with self._world_lock:
            self.perception_lost = not alive
            self._world_lock.notify_all()

    def request_scene(self, request: SceneRequest) -> SceneReply:
        if request.op == "get":
            # Answered here, not by the simulation thread, which may be inside a run step
            # waiting for perception, which may be asking exactly this.
            with self._scene_lock:
                if self.scene is None:
                    raise Refused("no scene is loaded yet")
                return SceneReply(scene=self.scene, sim_time=self.sim.time, epoch=self.epoch)
        return self._submit("scene", request)

    def request_execute(self, request: ExecuteRequest) -> ExecuteReply:
        return self._submit("execute", request)

    def request_stop(self, request: StopRequest) -> StopReply:
        """Stop the run in progress if it is ``request.run_id`` (answered here, not by the
        simulation thread, which is inside the run): it ends at its next control tick."""
        executor = self.executor
        going = executor is not None and not executor.finished
        if not going or executor.request.run_id != request.run_id:
            now = f"run {executor.request.run_id!r} is" if going else "no run is"
            return StopReply(accepted=False, run_id=request.run_id,
                             reason=f"run {request.run_id!r} is not running ({now} going)")
        executor.stop()
        log.info("run %s: stop asked", request.run_id)
        return StopReply(accepted=True, run_id=request.run_id)

    def request_recording(self, request: RecordingRequest) -> RecordingReply:
        """The files of a recorded run (answered here: it only reads finished files)."""
        try:
            return recording.answer(self.recordings, request)
        except RecordingError as exc:
            raise Refused(str(exc)) from None

    def _submit(self, kind: str, payload):
        future: Future = Future()
        self._commands.put((kind, payload, future))
        try:
            return future.result(timeout=REQUEST_TIMEOUT)
        except FutureTimeout:
            if not future.cancel():   # (taken just now: its answer is on its way)
                return future.result()
            # (seen once: a cell's scene queries all timed out, its simulation thread stuck)
            log.error("the simulation thread took no %s request in %.0f s; every thread's "
                      "stack follows", kind, REQUEST_TIMEOUT)
            faulthandler.dump_traceback(all_threads=True)   # (stderr: the service's log)
            raise Refused(f"the robot's simulation is not responding (a {kind} request "
                          f"waited {REQUEST_TIMEOUT:.0f} s)") from None

    # --- the simulation thread ------------------------------------------------------------

    def loop(self, stop: threading.Event) -> None:
        """Run the simulation until ``stop`` is set; a run step in progress (a primitive, a
        wait for perception) ends within a control tick of it."""
        self._stop = stop
        self._load(self.initial_scene)
        self.ready.set()
        try:
            while not stop.is_set():
                self._drain_commands()
                if self.executor is not None and not self.executor.finished:
                    try:
                        self.executor.step()
                    except SimulationStopped:
                        break
                    if self.executor.finished:
                        self._end_run()
                    continue
                started = time.monotonic()
                self.sim.advance(IDLE_TICK)
                if self.pace:
                    stop.wait(max(0.0, IDLE_TICK - (time.monotonic() - started)))
        except SimulationStopped:
            pass   # stop was set inside an advance; the run (if any) is ended below
        finally:
            if self.executor is not None and not self.executor.finished:
                self.executor._finish("failed", "the robot service stopped")
                self._end_run()
            if self.camera is not None:
                self.camera.close()

    def _drain_commands(self) -> None:
        while True:
            try:
                kind, payload, future = self._commands.get_nowait()
            except queue.Empty:
                return
            if not future.set_running_or_notify_cancel():
                continue   # its requester gave up waiting: not carried out late
            try:
                if kind == "scene":
                    future.set_result(self._on_scene(payload))
                else:
                    future.set_result(self._on_execute(payload))
            except Exception as exc:  # noqa: BLE001 - handed to the requester
                future.set_exception(exc)

    def _load(self, scene: Scene) -> None:
        if self.camera is not None:
            self.camera.close()
        sim = Simulation(World(scene), stop=self._stop)
        settle(sim.world)
        with self._scene_lock:
            self.scene, self.sim = scene, sim
            self.epoch += 1
        self.env = Environment(scene, self.sim.world)
        self.sim.add_hook("environment", 0.01, self.env)
        self.camera = CameraHook(self.sim, epoch=self.epoch)
        self.camera.add_consumer("bus", self.camera_hz, self._publish_frame)
        log.info("scene %s loaded (epoch %d)", scene.name, self.epoch)

    def _busy(self) -> bool:
        return self.executor is not None and not self.executor.finished

    def _publish_frame(self, frame: RgbdFrame) -> None:
        """A camera frame to the bus, marked ``awaited`` during a run: the run waits for the
        world of each frame, which perception otherwise publishes only when it changed."""
        self.publish_frame(msgspec.structs.replace(frame, awaited=True) if self._busy()
                           else frame)

    def _on_scene(self, request: SceneRequest) -> SceneReply:
        if self._busy():
            raise Refused(f"run {self.executor.request.run_id!r} is executing")
        if request.op == "reset":
            scene = self.scene
        elif request.scene is not None:
            scene = request.scene
            try:
                check_layout(scene)  # a scene to set up has its objects apart
            except SceneError as exc:
                raise Refused(str(exc)) from None
        elif request.name is not None:
            try:
                scene = load_scene(request.name)
            except SceneError as exc:
                raise Refused(str(exc)) from None
        else:
            raise Refused("op 'load' needs 'name' or 'scene'")
        self._load(scene)
        return SceneReply(scene=scene, sim_time=self.sim.time, epoch=self.epoch)

    def _on_execute(self, request: ExecuteRequest) -> ExecuteReply:
        if self._busy():
            return ExecuteReply(accepted=False, run_id=request.run_id,
                                reason=f"run {self.executor.request.run_id!r} is executing")
        try:
            seen = self._current_world()
            executor = Executor(self.sim, self.scene, request, self._perceived_world,
                                on_status=self._on_run_status, epoch=self.epoch,
                                plan_world=seen.world if seen is not None else None)
        except ExecutionRefused as exc:
            return ExecuteReply(accepted=False, run_id=request.run_id, reason=str(exc))
        if request.record:
            try:
                recorder = recording.start_recording(self.recordings, request.run_id,
                                                     VIDEO_WIDTH, VIDEO_HEIGHT,
                                                     token_hash=request.token_hash)
            except RecordingError as exc:
                return ExecuteReply(accepted=False, run_id=request.run_id, reason=str(exc))
            try:
                live = None if self.publish_view is None else LiveView(
                    request.run_id, request.controller.goals, self.publish_view,
                    self.view_wanted)
                self._video = RunVideo(self.sim, self.camera, recorder, request, self.scene,
                                       live)
            except RuntimeError as exc:   # no GL context for the viewer
                recorder.close()
                if live is not None:
                    live.close()
                return ExecuteReply(accepted=False, run_id=request.run_id,
                                    reason=f"cannot record run {request.run_id!r}: {exc}")
        self.env.set_promises(list(request.promises), robot_picks={
            b.object for b in request.bindings if b.primitive == "pickup"})
        self.executor = executor
        # the run's first step waits for the world of the last frame: one of the world now
        self.camera.publish_now("bus")
        log.info("run %s accepted", request.run_id)
        return ExecuteReply(accepted=True, run_id=request.run_id)

    def _on_run_status(self, status: RobotStatus) -> None:
        if self._video is not None:
            self._video.on_status(status)
        # The recording is complete before anyone hears that the run ended.
        if status.state != "running":
            self._close_recording()
        self.publish_status(status)

    def _close_recording(self) -> None:
        if self._video is not None:
            video, self._video = self._video, None
            video.close()

    def _end_run(self) -> None:
        self._close_recording()
        log.info("run %s ended: %s %s", self.executor.request.run_id,
                 self.executor.outcome.state, self.executor.outcome.message)

    def _current_world(self) -> WorldState | None:
        """Perception's latest WorldState if it shows the scene epoch loaded now."""
        with self._world_lock:
            state = self._latest_world
        return state if state is not None and state.scene_epoch == self.epoch else None

    def _perceived_world(self) -> WorldState:
        """Perception's latest WorldState of this scene epoch, once it shows the last frame
        published on the bus (perception publishes the world of every frame it processes).

        Only frames handed to the bus count: the video recorder's frames share the numbering
        but perception never sees them. After ``sensor_timeout`` (perception slow or dropping
        frames) the latest state of this epoch is used as it is; with none (perception silent,
        or still on an earlier scene load) the run cannot go on.
        """
        needed = max(0, self.camera.last_seq("bus"))
        epoch = self.epoch
        deadline = time.monotonic() + self.sensor_timeout

        def current(state: WorldState | None) -> bool:
            return state is not None and state.scene_epoch == epoch

        with self._world_lock:
            while not (current(self._latest_world) and self._latest_world.frame_seq >= needed):
                if self.perception_lost:
                    raise SensorsUnavailable("perception stopped responding (it went off the "
                                             "bus), so I can't see the table")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                self._world_lock.wait(min(remaining, STOP_POLL))
                if self._stop.is_set():
                    raise SimulationStopped("stopped while waiting for perception")
                if self.executor is not None and self.executor.stop_requested.is_set():
                    raise RunInterrupted("stopped while waiting for perception")
            state = self._latest_world
        if current(state) and state.frame_seq < needed:
            self.sensor_timeouts += 1
            log.warning("perception did not show frame %d within %g s; going on with the "
                        "world of frame %d", needed, self.sensor_timeout, state.frame_seq)
        if not current(state):
            seen = "none" if state is None else f"only of epoch {state.scene_epoch}"
            raise SensorsUnavailable(f"no WorldState of scene epoch {epoch} from perception "
                                     f"within {self.sensor_timeout:g} s ({seen}; is perception "
                                     f"running?)")
        return state
