"""The robot service on the bus: a thin adapter over ``RobotCore``.

Interface
  queryable  specrepair/robot/<cell>/v2/scene     SceneRequest -> SceneReply (load or reset a scene, or
                                           get the one loaded now; with its epoch)
  queryable  specrepair/robot/<cell>/v2/execute   ExecuteRequest -> ExecuteReply (accepted or refused
                                           with the reason; the run goes on in the background;
                                           ``record`` writes <state dir>/recordings/<run id>/)
  queryable  specrepair/robot/<cell>/v2/stop      StopRequest -> StopReply (the run named, if it is
                                           the one going, ends at its next tick: "stopped")
  queryable  specrepair/robot/<cell>/v2/recording RecordingRequest -> RecordingReply (a recorded run's
                                           files, listed or read in chunks of 4 MiB)
  queryable  specrepair/robot/<cell>/v2/lease     LeaseRequest -> LeaseReply (the dialog says which
                                           conversation holds the cell: a load, reset or run is
                                           taken only with that lease, ``cell_lease.py``)
  subscribes specrepair/perception/<cell>/v2/world  WorldState (latest only): the controller's sensors
                                           and the primitives' targets (current epoch only)
  publishes  specrepair/robot/<cell>/v2/rgbd      RgbdFrame at the camera rate (of simulated time),
                                           stamped with the scene epoch
  publishes  specrepair/robot/<cell>/v2/status    RobotStatus at every controller step and at the end
  publishes  specrepair/robot/<cell>/v2/view      ViewFrame: a recorded run's frames as JPEGs as it
                                           runs, only while somebody subscribes
  watches    specrepair/alive/perception/<cell>  its cell's perception gone mid-run fails the run at once, for
                                           want of sensors (never as a failed move)
Settings (environment variables)
  SPECREPAIR_CELL                  the cell it serves (default c1): its keys and its token
                                   specrepair/alive/robot/<cell>
  SPECREPAIR_ROBOT_SCENE           scene at start (default sorting-01)
  SPECREPAIR_ROBOT_CAMERA_HZ       camera frames per simulated second (default 5)
  SPECREPAIR_ROBOT_SENSOR_TIMEOUT  wall seconds to wait for perception per step (default 10)
  MUJOCO_GL                        egl (default) or osmesa
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Callable

from common import keys
from common.messages import ExecuteReply, ExecuteRequest, LeaseReply, LeaseRequest, \
    RecordingReply, RecordingRequest, SceneReply, SceneRequest, StopReply, StopRequest, \
    WorldState
from common.runner import Publisher, Service, ServiceError, service_main
from services.robot.cell_lease import CellLease
from services.robot.core import DEFAULT_CAMERA_HZ, DEFAULT_SCENE, DEFAULT_SENSOR_TIMEOUT, \
    Refused, RobotCore

log = logging.getLogger(__name__)

class Robot:
    """The RobotCore behind the handlers, made on first use (the simulation starts in the
    service's background loop, not when the Service is built)."""

    def __init__(self, publish_frame: Callable, publish_status: Callable,
                 publish_view: Publisher):
        self.publish_frame, self.publish_status = publish_frame, publish_status
        self.publish_view = publish_view
        self.made: RobotCore | None = None
        self.lease: CellLease | None = None  # which conversation holds the cell
        # One core, however many threads ask first: the simulation thread and a query's (the
        # cell's perception asks the scene at once) both made one, and the handlers then
        # waited on the one whose simulation never ran (a cell that timed out every scene
        # query, seen on `up --cells 2`).
        self._making = threading.Lock()

    def core(self) -> RobotCore:
        with self._making:
            return self._core()

    def _core(self) -> RobotCore:
        if self.made is None:
            self.made = RobotCore(
                scene=os.environ.get("SPECREPAIR_ROBOT_SCENE", DEFAULT_SCENE),
                camera_hz=float(os.environ.get("SPECREPAIR_ROBOT_CAMERA_HZ", DEFAULT_CAMERA_HZ)),
                sensor_timeout=float(os.environ.get("SPECREPAIR_ROBOT_SENSOR_TIMEOUT",
                                                    DEFAULT_SENSOR_TIMEOUT)),
                publish_frame=self.publish_frame, publish_status=self.publish_status,
                publish_view=self.publish_view,
                view_wanted=lambda: self.publish_view.has_subscribers)
        return self.made

    def ready(self) -> RobotCore:
        core = self.core()
        if not core.ready.wait(timeout=30.0):
            raise ServiceError("unavailable", "the simulation is still starting")
        return core


def build() -> Service:
    """The robot's Service, a ``Robot`` its ``core``."""
    service = Service("robot", description="specrepair robot: MuJoCo Baxter, primitives, "
                                           "execution")
    robot = Robot(service.publisher(keys.RGBD), service.publisher(keys.STATUS),
                  service.publisher(keys.VIEW))
    service.core = robot
    lease = robot.lease = CellLease(service.instance)

    @service.queryable(keys.LEASE)
    def on_lease(request: LeaseRequest) -> LeaseReply:
        return LeaseReply(lease=lease.grant(request.lease))

    @service.queryable(keys.SCENE)
    def on_scene(request: SceneRequest) -> SceneReply:
        why = None if request.op == "get" else lease.refusal(request.lease, request.op)
        if why is not None:
            raise ServiceError("refused", why)
        try:
            return robot.ready().request_scene(request)
        except Refused as exc:
            raise ServiceError("refused", str(exc)) from None

    def leased(what: str, refused: type[ExecuteReply] | type[StopReply], serve: Callable):
        """A run's or a stop's handler: refused, with the reason, without the cell's lease."""
        def handler(request: ExecuteRequest | StopRequest) -> ExecuteReply | StopReply:
            why = lease.refusal(request.lease, what)
            if why is not None:
                return refused(accepted=False, run_id=request.run_id, reason=why)
            return serve(robot.ready(), request)
        return handler

    service.queryable(keys.EXECUTE)(leased("run", ExecuteReply, RobotCore.request_execute))
    service.queryable(keys.STOP)(leased("stop", StopReply, RobotCore.request_stop))

    @service.queryable(keys.RECORDING)
    def on_recording(request: RecordingRequest) -> RecordingReply:
        try:
            return robot.core().request_recording(request)
        except Refused as exc:
            raise ServiceError("refused", str(exc)) from None

    @service.subscriber(keys.WORLD, latest_only=True)
    def on_world(state: WorldState) -> None:
        robot.core().on_world(state)

    @service.instance_presence
    def on_presence(name: str, cell: str | None, alive: bool) -> None:
        # its own cell's perception (none made yet: no run to end)
        if (name, cell) == ("perception", service.instance) and robot.made is not None:
            robot.made.on_perception(alive)

    @service.background
    def simulate(stop) -> None:
        robot.core().loop(stop)

    return service


main = service_main(build)
