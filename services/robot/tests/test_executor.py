"""Whole executions from hand-written controllers, violations, refusals and the time limit."""

from __future__ import annotations

import itertools

import msgspec
import pytest

from common.messages import ActionBinding, ExecuteRequest
from common.scenes import SceneEvent, load_scene
from common.spec import Assumption
from common.strategy import Controller, StrategyState
from services.robot.events import Environment
from services.robot.executor import (START_SETTLE_S, TARGET_SETTLE_S, ExecutionRefused,
                                     Executor, true_world_state)
from services.robot.simulation import Simulation
from services.robot.world_model import World

OBS, CLEAR = "observed_cube_blue", "right_bin_clear"


def one_cube_sort(clear_values=(False, True)) -> Controller:
    """pickup_right when the blue cube is seen, drop_right once the right bin is clear.

    Phases: idle (goal 0) -> pick (goal 0, pickup_right) -> hold (goal 1, right_gripper)
    -> drop (goal 1, drop_right) -> idle. As synth marks them, the move from pick into hold
    meets goal 0 and the move from drop back to idle meets goal 1: those two phases have a copy
    entered by that move (``meets_goal``), which behaves as the phase does. ``clear_values``
    are the bin states the controller assumes possible; leaving one out makes an assumption the
    environment can break.
    """
    phases = ("idle", "pick", "hold", "drop", "hold_met", "idle_met")
    base = {"hold_met": "hold", "idle_met": "idle"}
    meets = {"hold_met": 0, "idle_met": 1}
    outputs = {"idle": (False, False, False), "pick": (True, False, False),
               "hold": (False, False, True), "drop": (False, True, True)}
    goal = {"idle": 0, "pick": 0, "hold": 1, "drop": 1}
    valuations = list(itertools.product((False, True), clear_values))
    ids = {(p, v): i for i, (p, v) in enumerate(itertools.product(phases, valuations))}

    def next_phase(phase, obs, clear):
        phase = base.get(phase, phase)
        if phase == "idle":
            return "pick" if obs else "idle"
        if phase == "pick":
            return "hold_met"
        if phase == "hold":
            return "drop" if clear else "hold"
        return "idle_met"

    states = []
    for (phase, (obs, clear)), sid in ids.items():
        succ = [ids[(next_phase(phase, o, c), (o, c))] for o, c in valuations]
        pick, drop, grip = outputs[base.get(phase, phase)]
        states.append(StrategyState(
            id=sid, inputs={OBS: obs, CLEAR: clear},
            outputs={"pickup_right": pick, "drop_right": drop, "right_gripper": grip},
            goal=goal[base.get(phase, phase)], meets_goal=meets.get(phase, -1),
            successors=succ))
    initial = [ids[("idle", v)] for v in valuations]
    return Controller(inputs=[OBS, CLEAR], outputs=["pickup_right", "drop_right", "right_gripper"],
                      states=states, initial=initial, goals=2)


BINDINGS = [ActionBinding(proposition="pickup_right", primitive="pickup", gripper="right",
                          object="cube_blue_1"),
            ActionBinding(proposition="drop_right", primitive="drop", gripper="right",
                          object="bin_right")]


def _run(scene, controller, bindings=BINDINGS, promises=(), time_limit=120.0):
    sim = Simulation(World(scene))
    env = Environment(scene, sim.world)
    env.set_promises(list(promises))
    sim.add_hook("environment", 0.01, env)
    request = ExecuteRequest(run_id="test", controller=controller, bindings=bindings,
                             promises=list(promises), time_limit_s=time_limit)
    executor = Executor(sim, scene, request, lambda: true_world_state(sim, scene))
    list(executor.run())
    return executor.history, sim, env


def test_a_one_cube_sort_runs_to_done():
    statuses, sim, _ = _run(load_scene("sorting-01"), one_cube_sort())
    final = statuses[-1]
    assert final.state == "done", final.message
    assert final.goals_met == 2
    assert final.final_world.get("cube_blue_1").in_ == "bin_right"
    assert any("pickup_right" in s.message for s in statuses)
    assert "does not show" not in final.message   # the task's goal check agrees


def test_the_tasks_goal_check_judges_the_world_by_the_bound_steps():
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))
    request = ExecuteRequest(run_id="test", controller=one_cube_sort(), bindings=BINDINGS)
    executor = Executor(sim, scene, request, lambda: true_world_state(sim, scene))
    assert executor.goal_unmet(scene) == ["cube_blue_1 is not in bin_right (drop)"]
    done = msgspec.structs.replace(scene, objects=[
        msgspec.structs.replace(o, position=None, in_="bin_right") if o.id == "cube_blue_1"
        else o for o in scene.objects])
    assert executor.goal_unmet(done) == []


def test_the_controller_waits_for_a_lid_the_person_opens():
    scene = load_scene("sorting-01")
    scene = msgspec.structs.replace(scene, objects=[
        msgspec.structs.replace(o, lid=True) if o.id == "bin_right" else o
        for o in scene.objects])
    promise = Assumption(formula="[]<>(right_bin_clear)", literals={CLEAR: True})
    statuses, sim, env = _run(scene, one_cube_sort(), promises=[promise])
    assert statuses[-1].state == "done", statuses[-1].message
    assert any("opens bin_right" in line for line in env.log_lines)


def test_an_environment_outside_the_assumptions_is_reported():
    scene = load_scene("sorting-01")
    scene = msgspec.structs.replace(scene, events=[
        SceneEvent(at=0.5, do="close_lid", target="bin_right")])
    statuses, _, _ = _run(scene, one_cube_sort(clear_values=(True,)))
    final = statuses[-1]
    assert final.state == "violated"
    assert final.message.startswith("assumption violated:")
    assert "right_bin_clear=false" in final.message


def _lid_closed_at_start(events=()):
    scene = load_scene("sorting-01")
    return msgspec.structs.replace(scene, events=list(events), objects=[
        msgspec.structs.replace(o, lid=True) if o.id == "bin_right" else o
        for o in scene.objects])


def test_a_world_that_is_not_the_plans_start_is_a_stale_plan_not_a_violation():
    # The plan starts from an open right bin (its only initial states); the lid is closed.
    statuses, sim, _ = _run(_lid_closed_at_start(), one_cube_sort(clear_values=(True,)))
    final = statuses[-1]
    assert final.state == "stale_plan", final.message
    assert final.message == "the world changed since the plan was made: right_bin_clear is false"
    assert final.controller_state == -1 and sim.time >= START_SETTLE_S


def test_a_run_waits_a_moment_for_the_world_its_plan_starts_from():
    scene = _lid_closed_at_start([SceneEvent(at=1.0, do="open_lid", target="bin_right")])
    statuses, _, _ = _run(scene, one_cube_sort(clear_values=(True,)))
    assert statuses[-1].state == "done", statuses[-1].message
    assert statuses[0].message == "waiting for the world the plan starts from"


def test_the_time_limit_ends_a_run():
    scene = load_scene("sorting-01")
    scene = msgspec.structs.replace(scene, objects=[
        msgspec.structs.replace(o, lid=True) if o.id == "bin_right" else o
        for o in scene.objects])
    statuses, sim, _ = _run(scene, one_cube_sort(), time_limit=15.0)
    assert statuses[-1].state == "timeout"
    assert 15.0 <= sim.time < 30.0


@pytest.mark.parametrize("bindings, reason", [
    ([ActionBinding(proposition="pickup_left", primitive="pickup", gripper="left",
                    object="cube_blue_1")], "no action 'pickup_left'"),
    ([ActionBinding(proposition="pickup_right", primitive="pickup", gripper="right",
                    object="cube_red_9")], "unknown object 'cube_red_9'"),
    ([ActionBinding(proposition="drop_right", primitive="drop", gripper="right",
                    object="cube_blue_1")], "'cube_blue_1' is not a bin"),
])
def test_bad_bindings_are_refused_with_the_reason(bindings, reason):
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))
    request = ExecuteRequest(run_id="bad", controller=one_cube_sort(), bindings=bindings)
    with pytest.raises(ExecutionRefused, match=reason):
        Executor(sim, scene, request, lambda: {})


def test_a_controller_reading_unknown_sensors_is_refused():
    scene = load_scene("sorting-01")
    controller = msgspec.structs.replace(one_cube_sort(), inputs=[OBS, CLEAR, "observed_cube_green"])
    request = ExecuteRequest(run_id="bad", controller=controller, bindings=BINDINGS)
    with pytest.raises(ExecutionRefused, match="observed_cube_green"):
        Executor(Simulation(World(scene)), scene, request, lambda: {})


def single_goal_sort(clear_values=(False, True)) -> Controller:
    """``one_cube_sort`` as synth makes it for one goal: one goal counter throughout, and the
    move back to idle after the drop marked as meeting goal 0."""
    two = one_cube_sort(clear_values)
    after_drop = {sid for s in two.states if s.outputs["drop_right"] for sid in s.successors}
    states = [msgspec.structs.replace(s, goal=0, meets_goal=0 if s.id in after_drop else -1)
              for s in two.states]
    return msgspec.structs.replace(two, states=states, goals=1)


def test_a_single_goal_is_met_by_the_move_that_meets_it():
    statuses, _, _ = _run(load_scene("sorting-01"), single_goal_sort())
    final = statuses[-1]
    assert final.state == "done", final.message
    assert final.goals_met == 1
    assert final.final_world.get("cube_blue_1").in_ == "bin_right"
    # done on the step after the drop (the move into the marked idle state), not before
    drop_step = max(i for i, s in enumerate(statuses) if "drop_right:" in s.message)
    assert all(s.goals_met == 0 for s in statuses[:drop_step + 1])


def test_the_initial_state_meets_no_goal():
    """Idle states marked too: entering the first one is no move, so the run still sorts."""
    controller = single_goal_sort()
    idle = {s.id for s in controller.states if not any(s.outputs.values())}
    controller = msgspec.structs.replace(controller, states=[
        msgspec.structs.replace(s, meets_goal=0) if s.id in idle else s
        for s in controller.states])
    statuses, _, _ = _run(load_scene("sorting-01"), controller)
    assert statuses[-1].state == "done", statuses[-1].message
    assert statuses[-1].final_world.get("cube_blue_1").in_ == "bin_right"


def test_with_meets_goal_having_run_every_action_is_not_enough():
    """The one marked state is never entered: every bound action runs, the goal is not met."""
    controller = single_goal_sort()
    states = [msgspec.structs.replace(s, meets_goal=-1) for s in controller.states]
    lone = msgspec.structs.replace(states[0], id=len(states), meets_goal=0)
    controller = msgspec.structs.replace(controller, states=[*states, lone])
    statuses, _, _ = _run(load_scene("sorting-01"), controller, time_limit=20.0)
    assert statuses[-1].state == "timeout", statuses[-1].message
    assert statuses[-1].goals_met == 0
    assert statuses[-1].final_world.get("cube_blue_1").in_ == "bin_right"


def test_a_world_of_another_scene_epoch_is_not_used():
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))
    request = ExecuteRequest(run_id="epoch", controller=one_cube_sort(), bindings=BINDINGS)
    executor = Executor(sim, scene, request, lambda: true_world_state(sim, scene, epoch=3),
                        epoch=4)
    final = list(executor.run())[-1]
    assert final.state == "failed" and "epoch 3" in final.message and "epoch 4" in final.message
    assert executor.actions_run == set() and executor.state is None


def test_a_cube_perception_does_not_see_fails_the_pickup_with_the_reason():
    """The sensors say the cube is there, but the world perception reports has it hidden."""
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))

    def hidden_cube():
        state = true_world_state(sim, scene)
        return msgspec.structs.replace(state, unobserved=["cube_blue_1"])

    request = ExecuteRequest(run_id="hidden", controller=one_cube_sort(), bindings=BINDINGS)
    final = list(Executor(sim, scene, request, hidden_cube).run())[-1]
    assert final.state == "failed"
    assert "pickup_right" in final.message and "cube_blue_1 is not observed" in final.message
    assert sim.time >= TARGET_SETTLE_S  # it waited for the cube to come into sight first


def test_a_cube_out_of_sight_for_a_moment_is_waited_for():
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))

    def hidden_for_a_second():
        state = true_world_state(sim, scene)
        if sim.time < 1.0:
            return msgspec.structs.replace(state, unobserved=["cube_blue_1"])
        return state

    request = ExecuteRequest(run_id="moment", controller=one_cube_sort(), bindings=BINDINGS)
    final = list(Executor(sim, scene, request, hidden_for_a_second).run())[-1]
    assert final.state == "done", final.message


def test_the_arm_aims_at_the_perceived_pose_not_the_true_one():
    """Perception places the cube 12 cm from where it is: the gripper closes on nothing."""
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))

    def misplaced():
        state = true_world_state(sim, scene)
        objects = [msgspec.structs.replace(o, position=(o.position[0], o.position[1] + 0.12))
                   if o.id == "cube_blue_1" and o.position is not None else o
                   for o in state.world.objects]
        return msgspec.structs.replace(state, world=msgspec.structs.replace(
            state.world, objects=objects))

    request = ExecuteRequest(run_id="off", controller=one_cube_sort(), bindings=BINDINGS)
    final = list(Executor(sim, scene, request, misplaced).run())[-1]
    assert final.state == "failed" and "the pads touch nothing" in final.message


def _person_after(seconds, robot_picks=()):
    scene = load_scene("stacking-05")   # red on blue on green
    sim = Simulation(World(scene))
    env = Environment(scene, sim.world)
    env.set_promises([Assumption(formula="!understack_cube_green",
                                 literals={"understack_cube_green": False})],
                     robot_picks=robot_picks)
    sim.add_hook("environment", 0.01, env)
    sim.advance(seconds)
    return sim.world


def test_the_person_clears_a_cube_by_taking_the_blocks_off_it_one_by_one():
    assert _person_after(12.0).parked == {"cube_red_1", "cube_blue_1"}


def test_the_person_leaves_a_cube_the_robot_will_pick_up_itself():
    # "Put the blue cube on the red cube": the robot takes the blue cube off the green one.
    world = _person_after(12.0, robot_picks={"cube_blue_1"})
    assert world.parked == {"cube_red_1"} and world.cube_under("cube_green_1") == "cube_blue_1"


def _sort_seen_through(edit_world):
    """A one-cube sort whose perceived world passes through ``edit_world(world, sim)``."""
    scene = load_scene("sorting-01")
    sim = Simulation(World(scene))

    def perceived():
        state = true_world_state(sim, scene)
        return msgspec.structs.replace(state, world=edit_world(state.world, sim))

    request = ExecuteRequest(run_id="confirm", controller=one_cube_sort(), bindings=BINDINGS)
    return list(Executor(sim, scene, request, perceived).run())[-1]


def test_a_released_cube_seen_in_place_a_moment_late_is_confirmed():
    first_in_bin = []

    def late(world, sim):
        cube = world.get("cube_blue_1") if any(c.id == "cube_blue_1" for c in world.cubes) \
            else None
        if cube is not None and cube.in_ is not None:
            first_in_bin.append(sim.time)
            if sim.time - first_in_bin[0] < 1.0:   # the arm still hides it
                return msgspec.structs.replace(world, objects=[
                    o for o in world.objects if o.id != "cube_blue_1"])
        return world

    final = _sort_seen_through(late)
    assert final.state == "done", final.message


def test_a_released_cube_never_seen_in_place_fails_the_run_with_what_was_seen():
    def beside_the_bin(world, sim):
        return msgspec.structs.replace(world, objects=[
            msgspec.structs.replace(o, in_=None, position=(0.62, -0.30))
            if o.id == "cube_blue_1" and o.in_ is not None else o for o in world.objects])

    final = _sort_seen_through(beside_the_bin)
    assert final.state == "failed"
    assert final.message.endswith("after the release perception sees it at (0.620, -0.300), "
                                  "not in bin_right")


def test_a_scripted_cube_is_never_put_on_one_in_the_robots_hand_nor_on_its_work():
    # stacking-07 puts the blue cube on the red one at 5 s: here the robot holds the red cube
    # then. The person waits; once the hand has put the red cube on the green one and left,
    # that is the robot's work, and the person leaves it alone.
    from services.robot import primitives
    from services.robot.primitives import true_target

    scene = load_scene("stacking-07")
    sim = Simulation(World(scene))
    env = Environment(scene, sim.world)
    sim.add_hook("environment", 0.01, env)
    assert primitives.pickup(sim, "left", true_target(sim, "cube_red_1")).ok
    sim.advance(max(0.0, 5.5 - sim.world.time))
    assert primitives.holding(sim, "left") == "cube_red_1"
    assert sim.world.cube_under("cube_red_1") is None  # nothing was put on it in the hand
    assert any("waits, the robot's hand is at one of them" in line for line in env.log_lines)
    assert primitives.stack(sim, "left", true_target(sim, "cube_green_1")).ok
    assert primitives.retreat(sim, "left").ok
    sim.advance(3.0)
    final = sim.world.final_world()
    assert final.get("cube_red_1").on == "cube_green_1"
    assert final.get("cube_blue_1").position is not None  # still where it stood
    assert any("dropped, the robot has moved cube_red_1" in line for line in env.log_lines)
