"""Controller execution: the synthesized Mealy machine driving the primitives, one step at a time.

Each ``step``: read the sensor valuation (in the service, the latest WorldState from perception;
never the simulator), move the controller to the successor whose inputs match it (none: the
environment broke the controller's assumptions, and the run ends "violated"), run the
primitives of the action propositions that turn on (false before, true now), and report a
``RobotStatus``. A run is done after one full cycle of the goal counter, or at its time limit.

The goal counter: a state's ``goal`` is the system goal the controller is working towards; when
the controller leaves a state of goal ``g`` for one of another goal, goal ``g`` was met. The run
is done when every goal index was met once. With a single goal the counter never moves, so
there the goal counts as met once every bound action has run.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import msgspec

from common.messages import ActionBinding, ExecuteRequest, RobotStatus
from common.propositions import object_token, sensor_names
from common.scenes import Scene, SceneError
from common.strategy import Controller, StrategyState
from services.robot import primitives
from services.robot.simulation import Simulation

log = logging.getLogger(__name__)

IDLE_STEP = 0.25   # s of sim time a step waits when no action turns on


class ExecutionRefused(ValueError):
    """A request that cannot be run; the message is the reason."""


class SensorsUnavailable(RuntimeError):
    """``read_sensors`` could not get a valuation (perception silent); the run fails with it."""


def known_sensors(scene: Scene) -> set[str]:
    """Every sensor proposition the scene can have, counting cubes that its events add."""
    names = set(sensor_names(scene))
    for event in scene.events:
        if event.do == "add_cube":
            names |= {f"observed_{event.target}", f"understack_{event.target}"}
            if event.cube is not None:
                names |= {f"observed_cube_{event.cube.color}", f"understack_cube_{event.cube.color}"}
    if scene.task == "stacking":
        names |= {f"understack_{object_token(scene, c.id)}" for c in scene.cubes}
    return names


def validate_request(request: ExecuteRequest, scene: Scene, sim: Simulation) -> None:
    """ExecutionRefused with the reason if the request cannot be run in this scene."""
    controller = request.controller
    if not controller.states:
        raise ExecutionRefused("the controller has no states")
    ids = [s.id for s in controller.states]
    if len(set(ids)) != len(ids):
        raise ExecutionRefused("the controller has duplicate state ids")
    id_set = set(ids)
    if not controller.initial:
        raise ExecutionRefused("the controller has no initial state")
    for sid in controller.initial:
        if sid not in id_set:
            raise ExecutionRefused(f"initial state {sid} is not a state of the controller")
    for state in controller.states:
        for succ in state.successors:
            if succ not in id_set:
                raise ExecutionRefused(f"state {state.id} has unknown successor {succ}")
        unknown = (set(state.inputs) - set(controller.inputs)) | (
            set(state.outputs) - set(controller.outputs))
        if unknown:
            raise ExecutionRefused(f"state {state.id} names undeclared propositions "
                                   f"{', '.join(sorted(unknown))}")
    sensors = known_sensors(scene)
    unknown_inputs = sorted(set(controller.inputs) - sensors)
    if unknown_inputs:
        raise ExecutionRefused(f"the controller reads sensors this scene does not have: "
                               f"{', '.join(unknown_inputs)} (scene {scene.name!r} has "
                               f"{', '.join(sorted(sensors))})")
    seen: set[str] = set()
    for binding in request.bindings:
        _validate_binding(binding, controller, scene, sim, seen)
    for promise in request.promises:
        unknown = sorted(set(promise.literals) - sensors)
        if unknown:
            raise ExecutionRefused(f"promise {promise.formula!r} names unknown sensors "
                                   f"{', '.join(unknown)}")


def _validate_binding(binding: ActionBinding, controller: Controller, scene: Scene,
                      sim: Simulation, seen: set[str]) -> None:
    where = f"binding of {binding.proposition!r}"
    if binding.proposition not in controller.outputs:
        raise ExecutionRefused(f"{where}: the controller has no action {binding.proposition!r} "
                               f"(its outputs: {', '.join(controller.outputs)})")
    if binding.proposition in seen:
        raise ExecutionRefused(f"{where}: bound twice")
    seen.add(binding.proposition)
    known = {o.id for o in scene.objects} | set(sim.world.cube_ids)
    if binding.object not in known:
        raise ExecutionRefused(f"{where}: unknown object {binding.object!r} "
                               f"(scene objects: {', '.join(sorted(known))})")
    reason = primitives.check_reachable(sim, binding.gripper, binding.primitive, binding.object)
    if reason is not None:
        raise ExecutionRefused(f"{where}: {binding.primitive} {binding.object} with the "
                               f"{binding.gripper} arm: {reason}")


def _matches(state: StrategyState, sensors: dict[str, bool], inputs: list[str]) -> list[str]:
    """The inputs on which ``state`` disagrees with ``sensors``."""
    return [n for n in inputs if state.inputs.get(n, False) != sensors[n]]


class Executor:
    """Runs one ExecuteRequest on a Simulation; ``step()`` until ``finished``."""

    def __init__(self, sim: Simulation, scene: Scene, request: ExecuteRequest,
                 read_sensors: Callable[[], dict[str, bool]],
                 on_status: Callable[[RobotStatus], None] | None = None) -> None:
        validate_request(request, scene, sim)
        self.on_status = on_status
        self.sim = sim
        self.scene = scene
        self.request = request
        self.read_sensors = read_sensors
        self.controller = request.controller
        self._states = {s.id: s for s in self.controller.states}
        self._bindings: dict[str, ActionBinding] = {b.proposition: b for b in request.bindings}
        self.state: StrategyState | None = None
        self.started = sim.time
        self.goals_met: set[int] = set()
        self.actions_run: set[str] = set()
        self.finished = False
        self.outcome: RobotStatus | None = None
        self.history: list[RobotStatus] = []

    # --- helpers --------------------------------------------------------------------------

    def _sensors(self) -> dict[str, bool]:
        values = self.read_sensors()
        missing = [n for n in self.controller.inputs if n not in values]
        if missing:
            raise _Stop("failed", f"perception gives no value for {', '.join(missing)}")
        return {n: bool(values[n]) for n in self.controller.inputs}

    def _status(self, state: str, message: str = "", actions: list[str] | None = None,
                final: bool = False) -> RobotStatus:
        world = None
        if final:
            try:
                world = self.sim.world.final_world()
            except SceneError as exc:
                message = f"{message}; {exc}" if message else str(exc)
        status = RobotStatus(
            run_id=self.request.run_id, state=state, sim_time=self.sim.time,
            controller_state=self.state.id if self.state is not None else -1,
            actions_on=actions if actions is not None else self._actions_on(),
            goals_met=len(self.goals_met), message=message[:2000], final_world=world)
        self.history.append(status)
        if self.on_status is not None:
            self.on_status(status)
        return status

    def _actions_on(self) -> list[str]:
        if self.state is None:
            return []
        return [n for n in self.controller.outputs if self.state.outputs.get(n, False)]

    def _violation(self, sensors: dict[str, bool], candidates: list[StrategyState],
                   where: str) -> str:
        if not candidates:
            return f"assumption violated: {where} has no successor"
        closest = min(candidates, key=lambda s: len(_matches(s, sensors, self.controller.inputs)))
        bad = _matches(closest, sensors, self.controller.inputs)
        values = ", ".join(f"{n}={'true' if sensors[n] else 'false'}" for n in bad)
        return f"assumption violated: {where} allows no move with {values}"

    def _finish(self, state: str, message: str) -> RobotStatus:
        self.finished = True
        self.outcome = self._status(state, message, final=True)
        return self.outcome

    # --- running --------------------------------------------------------------------------

    def step(self) -> RobotStatus:
        """One controller step (the first one picks the initial state)."""
        if self.finished:
            return self.outcome
        try:
            return self._step()
        except _Stop as stop:
            return self._finish(stop.state, stop.message)
        except SensorsUnavailable as exc:
            return self._finish("failed", str(exc))

    def _step(self) -> RobotStatus:
        if self.sim.time - self.started >= self.request.time_limit_s:
            raise _Stop("timeout", f"time limit of {self.request.time_limit_s:g} s reached with "
                                   f"{len(self.goals_met)} of {self.controller.goals} goals met")
        sensors = self._sensors()
        previous = self.state
        if previous is None:
            candidates = [self._states[i] for i in self.controller.initial]
            where = "no initial state"
        else:
            candidates = [self._states[i] for i in previous.successors]
            where = f"controller state {previous.id}"
        matching = [s for s in candidates if not _matches(s, sensors, self.controller.inputs)]
        if not matching:
            raise _Stop("violated", self._violation(sensors, candidates, where))
        nxt = matching[0]
        if previous is not None and nxt.goal != previous.goal:
            self.goals_met.add(previous.goal)
        self.state = nxt
        turned_on = [n for n in self.controller.outputs
                     if nxt.outputs.get(n, False)
                     and (previous is None or not previous.outputs.get(n, False))]
        ran_any = False
        for name in turned_on:
            binding = self._bindings.get(name)
            if binding is None:
                continue  # a memory proposition, or an action with no primitive
            self._status("running", f"{name}: {binding.primitive} {binding.object}",
                         actions=self._actions_on())
            result = primitives.PRIMITIVES[binding.primitive](self.sim, binding.gripper,
                                                              binding.object)
            ran_any = True
            if not result.ok:
                raise _Stop("failed", f"{name} ({binding.primitive} {binding.object} with the "
                                      f"{binding.gripper} arm) failed: {result.reason}")
            self.actions_run.add(name)
        if not ran_any:
            self.sim.advance(IDLE_STEP)
        if self._all_goals_met():
            return self._finish("done", f"every goal met ({self.controller.goals})")
        return self._status("running")

    def _all_goals_met(self) -> bool:
        goals = self.controller.goals
        if goals == 0:
            return True
        if goals == 1:
            bound = set(self._bindings)
            return bool(bound) and bound <= self.actions_run
        return len(self.goals_met) >= goals

    def run(self):
        """Step until finished, yielding each step's status."""
        while not self.finished:
            yield self.step()


class _Stop(Exception):
    def __init__(self, state: str, message: str) -> None:
        super().__init__(message)
        self.state, self.message = state, message


def true_sensors(sim: Simulation, scene: Scene) -> dict[str, bool]:
    """The sensor valuation computed from the simulator's ground truth.

    For tests and for running without a perception service only; the service's controller
    reads perception's WorldState.
    """
    world = sim.world
    final = world.final_world()
    held = {world.held_cube(s) for s in ("left", "right")} - {None}
    values: dict[str, bool] = {}
    for cube_id in world.cube_ids:
        try:
            token = object_token(scene, cube_id)
        except SceneError:
            token = cube_id
        on_table = any(o.id == cube_id for o in final.cubes) and final.table_position(cube_id) \
            is not None and cube_id not in held
        values[f"observed_{token}"] = bool(on_table)
        if scene.task == "stacking":
            values[f"understack_{token}"] = world.cube_under(cube_id) is not None
    if scene.task == "sorting":
        for side in ("left", "right"):
            bin_id = world.bin_on_side(side)
            values[f"{side}_bin_clear"] = bin_id is not None and not world.lid_closed(bin_id)
    return values


def decode_controller(data: bytes) -> Controller:
    return msgspec.json.decode(data, type=Controller)
