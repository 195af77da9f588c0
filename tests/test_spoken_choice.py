"""What the dialog makes of speech, with the real grounder: the choice among a spoken
instruction's hypotheses (``services.dialog.hypotheses``) and the spoken answers to a
which-question, grounded through ``Choice`` as the dialog sends them."""

from __future__ import annotations

import pytest

from common.messages import Choice, GroundReply
from common.scenes import load_scene
from services.dialog.hypotheses import Weighing, choose, grounds
from services.grounder.core import ground


def test_the_hypotheses_are_grounded_in_turn_with_the_real_grounder():
    from services.grounder.core import ground

    world = load_scene("sorting-01")
    asked: list[str] = []

    def grounder(text: str) -> GroundReply:
        asked.append(text)
        return ground(text, world)

    said = "pick up the blue cube with your right hand"
    texts = ["put the red cube in the lift bin", said,
             "pick up the blue cube with your left hand"]
    step, replies = choose(texts, grounder)
    assert step == Weighing("confirm", confirm=(1,)) and asked == texts[:2]
    assert grounds(replies[1]) and not grounds(replies[0])
    asked.clear()
    step, _ = choose([said, texts[2], texts[0]], grounder)
    assert step == Weighing("confirm", confirm=(0, 1)) and asked == [said, texts[2]]
    assert choose([], grounder) == (Weighing("not_heard"), [])


@pytest.fixture(scope="module")
def recognizer():
    from services.dialog.speech_in import Recognizer
    return Recognizer(vosk_model="")


@pytest.mark.parametrize("said", ["the one on my left", "my left", "on the left",
                                  "the one on your left", "the left one"])
def test_a_spoken_left_in_answer_to_which_one_chooses_the_cube_on_the_left(recognizer, said):
    from services.dialog.speech_out import synthesize
    world = load_scene("stacking-06")   # two blue cubes: on the robot's left and right
    asked = ground("pick up the blue cube", world)
    (question,) = asked.clarifications
    left = next(c.object for c in question.candidates if c.distinct == "on your left")
    hearing = recognizer.recognize(synthesize(said, voice="en-us+f2"), "which")
    choice = Choice(start=question.span.start, end=question.span.end, answer=hearing.text,
                    candidates=[c.object for c in question.candidates])
    reply = ground("pick up the blue cube", world, choices=[choice])
    assert [s.object for s in reply.scopes] == [left], hearing
