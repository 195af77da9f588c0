"""Controller execution: the synthesized Mealy machine driving the primitives, one step at a time.

Each ``step``: read perception's latest WorldState of the current scene epoch (``read_world``;
never the simulator), move the controller to the successor whose inputs match its sensor
valuation (none: the environment broke the controller's assumptions, and the run ends
"violated"), run the primitives of the action propositions that turn on (false before, true
now) and report a ``RobotStatus``. A primitive aims at the object's pose in that same perceived
world (``perceived_target``): an object perception does not see fails the primitive with the
reason, and what a release achieved (the cube in the bin, on the cube below) is confirmed on
the next WorldState. A run is done when every system goal was met once, or ends at its time
limit; the step whose move meets the last goal ends it, without running the actions that the
state it moves into turns on (they start the controller's next round).

A run starts in an initial state that matches the sensors. When none does, the run waits up to
``START_SETTLE_S`` for the world to settle (a cube an event just moved), and then ends
"stale_plan" without moving: the world is not the one the plan starts from, which asks for a new
plan, not a report of broken assumptions.

When a goal is met: a controller state's ``meets_goal`` names the system goal that the move into
it meets, so goal g is met when the controller moves into a state with ``meets_goal == g`` (the
initial state is entered by no move and meets nothing).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from common import tasks
from common.grounding import Scope
from common.messages import ActionBinding, ExecuteRequest, RobotStatus, WorldState
from common.propositions import object_token, sensor_names
from common.scenes import Scene, SceneError
from common.strategy import Controller, StrategyState
from services.robot import primitives
from services.robot.primitives import Target, cube_centre
from services.robot.simulation import RunInterrupted, Simulation
from services.robot.world_model import TABLE_TOP_Z

log = logging.getLogger(__name__)

IDLE_STEP = 0.25   # s of sim time a step waits when no action turns on
# How long a run waits, at its start, for the world its plan starts from (a cube that an event
# has just moved settles, and perception catches up, within about 2 s).
START_SETTLE_S = 3.0
# How long a primitive waits for its object to be seen where it can act on it, and a release
# for its cube to be seen where it was put.
TARGET_SETTLE_S = 2.0
CONFIRM_SETTLE_S = 1.5
STOPPED = "stopped by the person"


class ExecutionRefused(ValueError):
    """A request that cannot be run; the message is the reason."""


class SensorsUnavailable(RuntimeError):
    """``read_world`` could not get a WorldState of the current scene epoch (perception silent
    or still on an earlier scene); the run fails with it."""


class TargetUnavailable(ValueError):
    """The perceived world gives no pose to aim a primitive at; the message says why."""


def event_cube_ids(scene: Scene) -> set[str]:
    """The ids of the cubes that the scene's events add later."""
    return {e.target for e in scene.events if e.do == "add_cube"}


def perceived_target(world: Scene, unobserved: list[str], primitive: str,
                     object_id: str) -> Target:
    """The pose to aim ``primitive`` at ``object_id``, from a perceived world; TargetUnavailable
    with the reason when the world does not place it where the primitive can act on it."""
    if primitive == "drop":
        bin_ = next((b for b in world.bins if b.id == object_id), None)
        if bin_ is None:
            raise TargetUnavailable(f"perception sees no bin {object_id!r}")
        if bin_.lid:
            raise TargetUnavailable(f"perception sees the lid of {object_id} closed")
        return Target(object_id, (bin_.position[0], bin_.position[1], TABLE_TOP_Z))
    cube = next((c for c in world.cubes if c.id == object_id), None)
    if cube is None:
        raise TargetUnavailable(f"perception does not see {object_id} on the table")
    if object_id in unobserved:
        raise TargetUnavailable(f"{object_id} is not observed now (perception keeps it at "
                                f"its last pose, hidden or held)")
    if world.base_of(object_id).in_ is not None:
        raise TargetUnavailable(f"perception sees {object_id} in {world.base_of(object_id).in_}")
    above = world.resting_on(object_id)
    if above is not None:
        raise TargetUnavailable(f"perception sees {above.id} resting on {object_id}")
    x, y = world.table_position(object_id)
    return Target(object_id, cube_centre(x, y, world.stack_height(object_id)))


def known_sensors(scene: Scene) -> set[str]:
    """Every sensor proposition the scene can have, counting cubes that its events add."""
    names = set(sensor_names(scene))
    for event in scene.events:
        if event.do == "add_cube":
            names |= {f"observed_{event.target}", f"understack_{event.target}"}
            if event.cube is not None:
                names |= {f"observed_cube_{event.cube.color}", f"understack_cube_{event.cube.color}"}
    if "understack" in tasks.get(scene.task).sensors:
        names |= {f"understack_{object_token(scene, c.id)}" for c in scene.cubes}
    return names


def validate_request(request: ExecuteRequest, scene: Scene, sim: Simulation,
                     world: Scene | None = None) -> None:
    """ExecutionRefused with the reason if the request cannot be run in this scene; reach is
    judged on ``world`` (the latest perceived world; by default the scene as loaded)."""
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
        _validate_binding(binding, controller, scene, sim, world or scene, seen)
    for promise in request.promises:
        unknown = sorted(set(promise.literals) - sensors)
        if unknown:
            raise ExecutionRefused(f"promise {promise.formula!r} names unknown sensors "
                                   f"{', '.join(unknown)}")


def _validate_binding(binding: ActionBinding, controller: Controller, scene: Scene,
                      sim: Simulation, world: Scene, seen: set[str]) -> None:
    where = f"binding of {binding.proposition!r}"
    if binding.proposition not in controller.outputs:
        raise ExecutionRefused(f"{where}: the controller has no action {binding.proposition!r} "
                               f"(its outputs: {', '.join(controller.outputs)})")
    if binding.proposition in seen:
        raise ExecutionRefused(f"{where}: bound twice")
    seen.add(binding.proposition)
    bins = {b.id for b in scene.bins}
    cubes = {c.id for c in scene.cubes} | event_cube_ids(scene)
    if binding.object not in bins | cubes:
        raise ExecutionRefused(f"{where}: unknown object {binding.object!r} "
                               f"(scene objects: {', '.join(sorted(bins | cubes))})")
    wanted = bins if binding.primitive == "drop" else cubes
    if binding.object not in wanted:
        kind = "bin" if binding.primitive == "drop" else "cube"
        raise ExecutionRefused(f"{where}: {binding.object!r} is not a {kind} of this scene")
    if binding.gripper not in ("left", "right"):
        raise ExecutionRefused(f"{where}: no {binding.gripper!r} arm (arms: left, right)")
    try:
        target = _planning_target(world, binding)
    except TargetUnavailable:
        return  # not placed now (added later, or covered): judged when it is to be done
    reason = primitives.check_reachable(sim, binding.gripper, binding.primitive, target)
    if reason is not None:
        raise ExecutionRefused(f"{where}: {binding.primitive} {binding.object} with the "
                               f"{binding.gripper} arm: {reason}")


def _planning_target(world: Scene, binding: ActionBinding) -> Target:
    """Where the binding's object is in ``world``, whatever its lid or what rests on it."""
    if binding.primitive == "drop":
        bin_ = next((b for b in world.bins if b.id == binding.object), None)
        if bin_ is None:
            raise TargetUnavailable(binding.object)
        return Target(bin_.id, (bin_.position[0], bin_.position[1], TABLE_TOP_Z))
    if not any(c.id == binding.object for c in world.cubes):
        raise TargetUnavailable(binding.object)
    place = world.table_position(binding.object)
    if place is None:
        raise TargetUnavailable(binding.object)
    return Target(binding.object, cube_centre(*place, world.stack_height(binding.object)))


def _matches(state: StrategyState, sensors: dict[str, bool], inputs: list[str]) -> list[str]:
    """The inputs on which ``state`` disagrees with ``sensors``."""
    return [n for n in inputs if state.inputs.get(n, False) != sensors[n]]


class Executor:
    """Runs one ExecuteRequest on a Simulation; ``step()`` until ``finished``.

    ``read_world`` returns perception's latest WorldState; only one whose ``scene_epoch`` is
    ``epoch`` (the scene load the simulation is in) is used. ``plan_world`` is what the request
    is checked against before it starts (the latest perceived world, or the scene as loaded).
    """

    def __init__(self, sim: Simulation, scene: Scene, request: ExecuteRequest,
                 read_world: Callable[[], WorldState],
                 on_status: Callable[[RobotStatus], None] | None = None, *,
                 epoch: int = 0, plan_world: Scene | None = None) -> None:
        validate_request(request, scene, sim, plan_world)
        self.on_status = on_status
        self.sim = sim
        self.scene = scene
        self.request = request
        self.read_world = read_world
        self.epoch = epoch
        self.controller = request.controller
        self._states = {s.id: s for s in self.controller.states}
        self._bindings: dict[str, ActionBinding] = {b.proposition: b for b in request.bindings}
        self.state: StrategyState | None = None
        self.started = sim.time
        self.goals_met: set[int] = set()
        self.actions_run: set[str] = set()
        self.held: dict[str, str] = {}     # arm -> the cube its last pickup took
        self.finished = False
        self.outcome: RobotStatus | None = None
        self.history: list[RobotStatus] = []
        # Set from any thread (``stop``): the run ends at the simulation's next tick.
        self.stop_requested = threading.Event()
        sim.interrupted = self.stop_requested.is_set

    def stop(self) -> None:
        """End the run at the next control tick, the arm left where it is (any thread)."""
        self.stop_requested.set()

    # --- helpers --------------------------------------------------------------------------

    def _world(self) -> WorldState:
        state = self.read_world()
        if state.scene_epoch != self.epoch:
            raise SensorsUnavailable(f"perception's world is of scene epoch {state.scene_epoch}"
                                     f", the robot's scene is epoch {self.epoch}")
        return state

    def _sensors(self, state: WorldState) -> dict[str, bool]:
        values = state.sensors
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
            if world is not None and state == "done":
                unmet = self.goal_unmet(world)
                if unmet:  # the controller's goals met, the table not as the steps leave it
                    log.warning("run %s: %s", self.request.run_id, "; ".join(unmet))
                    message = f"{message}; the table does not show: {'; '.join(unmet)}"
        status = RobotStatus(
            run_id=self.request.run_id, state=state, sim_time=self.sim.time,
            controller_state=self.state.id if self.state is not None else -1,
            actions_on=actions if actions is not None else self._actions_on(),
            goals_met=len(self.goals_met), message=message[:2000], final_world=world)
        self.history.append(status)
        if self.on_status is not None:
            self.on_status(status)
        return status

    def goal_unmet(self, world: Scene) -> list[str]:
        """What of the bound steps (in the instruction's order) ``world`` does not show done,
        by the task's goal check (``common.tasks``); [] when it shows them all."""
        scopes = [Scope(action=b.primitive, gripper=b.gripper, object=b.object)
                  for b in self.request.bindings]
        try:
            return tasks.get(world.task).goal_unmet(scopes, world)
        except ValueError as exc:   # a step the task has no template for
            return [str(exc)]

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

    def _changed(self, sensors: dict[str, bool], initial: list[StrategyState]) -> str:
        if not initial:
            return "the controller has no initial state"
        closest = min(initial, key=lambda s: len(_matches(s, sensors, self.controller.inputs)))
        changed = ", ".join(f"{n} is {'true' if sensors[n] else 'false'}"
                            for n in _matches(closest, sensors, self.controller.inputs))
        return f"the world changed since the plan was made: {changed}"

    def _finish(self, state: str, message: str) -> RobotStatus:
        self.finished = True
        self.sim.interrupted = None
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
        except RunInterrupted:
            self.sim.halt()
            return self._finish("stopped", STOPPED)

    def _step(self) -> RobotStatus:
        if self.stop_requested.is_set():
            raise RunInterrupted("stopped between steps")
        if self.sim.time - self.started >= self.request.time_limit_s:
            raise _Stop("timeout", f"time limit of {self.request.time_limit_s:g} s reached with "
                                   f"{len(self.goals_met)} of {self.controller.goals} goals met")
        perceived = self._world()
        sensors = self._sensors(perceived)
        previous = self.state
        if previous is None:
            candidates = [self._states[i] for i in self.controller.initial]
            where = "no initial state"
        else:
            candidates = [self._states[i] for i in previous.successors]
            where = f"controller state {previous.id}"
        matching = [s for s in candidates if not _matches(s, sensors, self.controller.inputs)]
        if not matching and previous is None:
            # The world is not the one the plan starts from: it may still be settling (a cube
            # an event just moved), or it changed since the plan was made, which asks for a
            # new plan, not for a run whose assumptions were never broken.
            if self.sim.time - self.started < START_SETTLE_S:
                self.sim.advance(IDLE_STEP)
                return self._status("running", "waiting for the world the plan starts from")
            raise _Stop("stale_plan", self._changed(sensors, candidates))
        if not matching:
            raise _Stop("violated", self._violation(sensors, candidates, where))
        nxt = matching[0]
        self._note_goals(previous, nxt)
        self.state = nxt
        if previous is not None and self._all_goals_met():
            # The move into nxt met the last goal: the task is done, and nxt's actions are
            # the controller's next round (a GR(1) goal is met again and again), not run.
            return self._finish("done", f"every goal met ({self.controller.goals})")
        turned_on = [n for n in self.controller.outputs
                     if nxt.outputs.get(n, False)
                     and (previous is None or not previous.outputs.get(n, False))]
        ran_any = False
        for name in turned_on:
            binding = self._bindings.get(name)
            if binding is None:
                continue  # a memory proposition, or an action with no primitive
            if ran_any:
                perceived = self._world()   # the world the previous primitive left
            self._run_primitive(name, binding, perceived)
            ran_any = True
        if not ran_any:
            self.sim.advance(IDLE_STEP)
        if self._all_goals_met():
            return self._finish("done", f"every goal met ({self.controller.goals})")
        return self._status("running")

    def _run_primitive(self, name: str, binding: ActionBinding, perceived: WorldState) -> None:
        """Aim ``binding``'s primitive at its object's perceived pose, run it, and confirm on
        a fresh WorldState what a release achieved; _Stop("failed") with the reason if not."""
        what = f"{name} ({binding.primitive} {binding.object} with the {binding.gripper} arm)"
        waited_until = self.sim.time + TARGET_SETTLE_S
        while True:  # a cube the environment is moving is out of sight for a moment
            try:
                target = perceived_target(perceived.world, perceived.unobserved,
                                          binding.primitive, binding.object)
                break
            except TargetUnavailable as exc:
                if self.sim.time >= waited_until:
                    raise _Stop("failed", f"{what} cannot start: {exc}") from None
            self.sim.advance(IDLE_STEP)
            perceived = self._world()
        self._status("running", f"{name}: {binding.primitive} {binding.object}",
                     actions=self._actions_on())
        result = primitives.PRIMITIVES[binding.primitive](self.sim, binding.gripper, target)
        if not result.ok:
            raise _Stop("failed", f"{what} failed: {result.reason}")
        self.actions_run.add(name)
        if binding.primitive == "pickup":
            self.held[binding.gripper] = binding.object
            return
        cube_id = self.held.pop(binding.gripper, None)
        if cube_id is not None:
            self._confirm(what, binding, cube_id)

    def _confirm(self, what: str, binding: ActionBinding, cube_id: str) -> None:
        """The perceived world after a release shows ``cube_id`` where ``binding`` put it (the
        cube may take a moment to settle, and the arm to clear the camera's view)."""
        goal = f"in {binding.object}" if binding.primitive == "drop" else f"on {binding.object}"
        waited_until = self.sim.time + CONFIRM_SETTLE_S
        while True:
            world = self._world().world
            cube = next((c for c in world.cubes if c.id == cube_id), None)
            placed = None if cube is None else (
                cube.in_ if binding.primitive == "drop" else cube.on)
            if placed == binding.object:
                return
            if self.sim.time >= waited_until:
                break
            self.sim.advance(IDLE_STEP)
        if cube is None:
            seen = "does not see it"
        elif cube.position is not None:
            seen = f"sees it at ({cube.position[0]:.3f}, {cube.position[1]:.3f})"
        else:
            seen = f"sees it {'on ' + cube.on if cube.on else 'in ' + str(cube.in_)}"
        raise _Stop("failed", f"{what}: after the release perception {seen}, not {goal}")

    def _note_goals(self, previous: StrategyState | None, nxt: StrategyState) -> None:
        if previous is None:
            return   # entering the initial state is no move
        if nxt.meets_goal >= 0:
            self.goals_met.add(nxt.meets_goal)

    def _all_goals_met(self) -> bool:
        return len(self.goals_met) >= self.controller.goals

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
    families = tasks.get(scene.task).sensors
    values: dict[str, bool] = {}
    for cube_id in world.cube_ids:
        try:
            token = object_token(scene, cube_id)
        except SceneError:
            token = cube_id
        on_table = any(o.id == cube_id for o in final.cubes) and final.table_position(cube_id) \
            is not None and cube_id not in held
        if "observed" in families:
            values[f"observed_{token}"] = bool(on_table)
        if "understack" in families:
            values[f"understack_{token}"] = world.cube_under(cube_id) is not None
    if "bin_clear" in families:
        for side in ("left", "right"):
            bin_id = world.bin_on_side(side)
            values[f"{side}_bin_clear"] = bin_id is not None and not world.lid_closed(bin_id)
    return values


def true_world_state(sim: Simulation, scene: Scene, *, frame_seq: int = 0,
                     epoch: int = 0) -> WorldState:
    """A WorldState made from the simulator's ground truth, as a perfect perception would see it.

    For tests and benchmarks only; the service reads perception's WorldStates.
    """
    world = sim.world
    held = {world.held_cube(s) for s in ("left", "right")} - {None}
    final = world.final_world()
    # A held cube is out of the scene format's places, or kept where it was: leave it out.
    objects = [o for o in final.objects if o.id not in held or o.type == "bin"]
    kept = Scene(name=final.name, task=final.task,
                 objects=[o for o in objects if o.on is None or o.on not in held])
    return WorldState(world=kept, sensors=true_sensors(sim, scene), sim_time=sim.time,
                      frame_seq=frame_seq, scene_epoch=epoch)
