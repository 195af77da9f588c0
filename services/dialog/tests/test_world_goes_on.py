"""A conversation's world goes on: a session that continues one starts from the world as it is
(no scene loaded), "start over" loads the conversation's scene again, and a session may open by
saying what the robot sees. The loop with fake services."""

from __future__ import annotations

import pytest

from common import keys
from common.scenes import load_scene
from services.dialog import answers
from services.dialog.actions import Call, Speak
from services.dialog.loop import Session
from services.dialog.tests.fakes import says
from services.dialog.tests.test_loop import sorting_case

SEEN_03 = "I see a red cube on my left, two blue cubes, and two open bins."


def calls(actions) -> list[str]:
    return [a.key for a in actions if isinstance(a, Call)]


def test_a_look_loads_the_scene_says_what_the_robot_sees_and_waits_for_an_instruction():
    session, stack = sorting_case()
    stack.scene = load_scene("sorting-03")
    out = stack.run(session, session.on_utterance(None, scene="sorting-03", look=True))
    assert calls(out) == [keys.SCENE, keys.WORLD]
    assert says(out) == [SEEN_03]
    assert session.state == "new" and session.awaiting_reply
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    assert calls(out)[:2] == [keys.WORLD, keys.GROUND]  # the scene is not loaded twice


def test_a_session_that_continues_a_conversation_starts_from_the_world_as_it_is():
    session, stack = sorting_case()
    out = stack.run(session, session.on_utterance(
        "Pick up the blue block with your right hand", scene="sorting-01", continues=True))
    assert keys.SCENE not in calls(out)
    assert calls(out)[:2] == [keys.WORLD, keys.GROUND]


@pytest.mark.parametrize("words", ["start over", "Okay, let's start over.", "reset the table",
                                   "Please reset the table"])
def test_start_over_loads_the_conversations_scene_again_and_says_what_the_robot_sees(words):
    session, stack = sorting_case()
    stack.scene = load_scene("sorting-03")
    out = stack.run(session, session.on_utterance(words, scene="sorting-03", continues=True))
    assert calls(out) == [keys.SCENE, keys.WORLD]
    assert says(out) == [f"I've set the table up again. {SEEN_03}"]
    assert session.state == "new" and session.awaiting_reply


def test_start_over_without_a_scene_says_there_is_none_to_go_back_to():
    session, stack = sorting_case()
    out = stack.run(session, session.on_utterance("start over", continues=True))
    assert calls(out) == [] and session.state == "new"
    assert says(out) == ["I can't start over: this conversation has no scene of its own to go "
                         "back to. Tell me what to do."]


def test_start_over_as_the_one_instruction_of_a_session_is_read_as_an_instruction():
    session, stack = sorting_case()
    out = stack.run(session, session.on_utterance("start over", scene="sorting-01",
                                                  ask_again=False))
    assert keys.GROUND in calls(out)  # grounded (and not understood, by a real grounder)


def test_reset_words_are_whole_utterances_only():
    assert answers.resets("start over") and answers.resets("could you reset the table please")
    assert not answers.resets("reset the red cube")
    assert not answers.resets("start over and put the red cube in the left bin")
    assert not answers.resets("yes")


def test_a_session_called_off_says_so_in_its_result():
    from services.dialog.tests.test_clarify import PICK, blue_cubes, case, picked
    session, stack, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    stack.run(session, session.on_utterance(PICK, scene="sorting-03"))
    out = stack.run(session, session.on_utterance("never mind"))
    (done,) = [a for a in out if isinstance(a, Speak) and a.kind == "done"]
    assert done.result.cancelled and done.result.verdict is None
    plain, fake = sorting_case()
    fake.run(plain, plain.on_utterance("Pick up the blue block with your right hand"))
    fake.run(plain, plain.on_utterance("yes"))
    assert plain.result is not None and not plain.result.cancelled
