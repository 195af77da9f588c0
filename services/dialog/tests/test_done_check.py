"""A run ends as complete only when perception's world shows it (services/dialog/done_check.py):
the robot's "done" alone, which anyone holding its credential can send, is not enough."""

from __future__ import annotations

import msgspec

from common import keys
from common.messages import ActionBinding, WorldState
from common.propositions import sensor_valuation
from common.scenes import load_scene
from services.dialog.done_check import unseen
from services.dialog.tests.fakes import says
from services.dialog.tests.test_loop import sorting_case

PICK = "Pick up the blue block with your right hand"


def test_a_done_perception_does_not_show_ends_the_session_as_a_failure():
    session, stack = sorting_case()
    stack.run_shows = False   # perception sees the blue cube still on the table
    stack.run(session, session.on_utterance(PICK, scene="sorting-01"))
    out = stack.run(session, session.on_utterance("yes"))
    assert session.done and session.result.executed and not session.result.task_complete
    assert "Done: the task is complete." not in says(out)
    assert says(out, "error") == ["The robot reported the task done, but I don't see it done:"
                                  " the blue cube is not in my hand."]


def test_the_world_is_read_again_until_it_is_of_the_moment_the_robot_said_done():
    session, stack = sorting_case()
    stack.run(session, session.on_utterance(PICK, scene="sorting-01"))
    checks, answer = [], stack.answer

    def answer_with_old_frames_first(session, call):
        if call.key == keys.WORLD and session.state == "checking":
            checks.append(call)
            if len(checks) < 3:   # frames from before the robot's done (at 12 s)
                old = WorldState(world=stack.scene, sensors=sensor_valuation(stack.scene),
                                 sim_time=11.0)
                return session.on_reply(call.id, old)
        return answer(session, call)
    stack.answer = answer_with_old_frames_first
    stack.run(session, session.on_utterance("yes"))
    assert len(checks) == 3 and [c.delay_s for c in checks] == [0.0, 0.1, 0.1]
    assert session.result.task_complete


def _blue_to(where: str, world_change: dict, task_scene: str = "sorting-01") -> list[str]:
    scene = load_scene(task_scene)
    objects = [msgspec.structs.replace(o, position=None, **world_change)
               if o.id == "cube_blue_1" else o for o in scene.objects]
    world = msgspec.structs.replace(scene, objects=objects)
    steps = [ActionBinding(proposition="pickup_right", primitive="pickup", gripper="right",
                           object="cube_blue_1"),
             ActionBinding(proposition="drop_right", primitive="drop", gripper="right",
                           object=where)]
    return unseen(steps, WorldState(world=world, sensors=sensor_valuation(world)))


def test_a_drop_is_seen_done_only_with_the_cube_in_its_bin():
    assert _blue_to("bin_right", {"in_": "bin_right"}) == []
    assert _blue_to("bin_right", {"in_": "bin_left"}) == [
        "the blue cube is not in the right bin"]
    scene = load_scene("sorting-01")   # still on the table
    steps = [ActionBinding(proposition="pickup_right", primitive="pickup", gripper="right",
                           object="cube_blue_1"),
             ActionBinding(proposition="drop_right", primitive="drop", gripper="right",
                           object="bin_right")]
    assert unseen(steps, WorldState(world=scene, sensors=sensor_valuation(scene))) == [
        "the blue cube is not in the right bin"]
