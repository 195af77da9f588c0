"""The rule that chooses among a spoken instruction's hypotheses (shared by the dialog loop and
``bench speech``)."""

from __future__ import annotations

import pytest

from common.messages import GroundReply
from services.dialog.hypotheses import Spoken, Weighing, choose, reading, weigh
from services.dialog.tests.fakes import grounding, paper_spec, scope

SPEC = paper_spec("sort_pickup_blue")


def picks(hand: str) -> GroundReply:
    return grounding("sorting", SPEC, {"cube_blue_1": "the blue block"},
                     [scope("pickup", hand, "cube_blue_1", f"pickup_{hand}")])


NOT = GroundReply(task="sorting", problems=["I don't know the word 'lock'"])


def test_the_best_that_grounds_is_checked_against_the_next_best_only():
    assert weigh([picks("right")], 3) == Weighing("ground", 1)
    assert weigh([picks("right"), picks("right")], 3) == Weighing("take", 0)
    assert weigh([picks("right"), NOT], 3) == Weighing("take", 0)
    assert weigh([picks("right")], 1) == Weighing("take", 0)
    assert weigh([picks("left"), picks("right")], 2) == Weighing("confirm", confirm=(0, 1))


def test_a_best_that_does_not_ground_tries_the_others_in_turn_and_confirms_the_first_that_does():
    assert weigh([NOT], 3) == Weighing("ground", 1)
    assert weigh([NOT, NOT], 3) == Weighing("ground", 2)
    assert weigh([NOT, NOT, picks("left")], 3) == Weighing("confirm", confirm=(2,))
    assert weigh([NOT, NOT, NOT], 3) == Weighing("not_heard")
    assert weigh([NOT], 1) == Weighing("not_heard")
    with pytest.raises(ValueError):
        weigh([], 2)


def test_choose_runs_the_rule_to_its_end_grounding_only_what_it_asks_for():
    reads = {"left": picks("left"), "right": picks("right")}
    asked: list[str] = []

    def ground(text: str) -> GroundReply:
        asked.append(text)
        return reads.get(text, NOT)

    assert choose(["lift", "right", "left"], ground)[0] == Weighing("confirm", confirm=(1,))
    assert asked == ["lift", "right"]
    asked.clear()
    assert choose(["right", "right", "left"], ground)[0] == Weighing("take", 0)
    assert asked == ["right", "right"]
    assert choose([], ground) == (Weighing("not_heard"), [])


def test_heard_through_noise_the_best_is_taken_only_when_the_next_agrees():
    assert weigh([picks("right"), picks("right")], 2, agree=True) == Weighing("take", 0)
    # the other recognizer heard nothing that grounds, or there is none: asked about
    assert weigh([picks("right"), NOT], 3, agree=True) == Weighing("confirm", confirm=(0,))
    assert weigh([picks("right")], 1, agree=True) == Weighing("confirm", confirm=(0,))
    assert weigh([picks("left"), picks("right")], 2, agree=True) == \
        Weighing("confirm", confirm=(0, 1))


def test_heard_in_a_noisy_recording_what_would_be_taken_is_said_back_first():
    assert weigh([picks("right"), picks("right")], 2, agree=True, read_back=True) == \
        Weighing("confirm", confirm=(0,))
    assert weigh([NOT, picks("right"), picks("right")], 3, read_back=True) == \
        Weighing("confirm", confirm=(1,))
    assert weigh([picks("right")], 1, read_back=True) == Weighing("confirm", confirm=(0,))
    # what is confirmed anyway, or still to be grounded, is as it was
    assert weigh([picks("left"), picks("right")], 2, read_back=True) == \
        Weighing("confirm", confirm=(0, 1))
    assert weigh([picks("right")], 2, read_back=True) == Weighing("ground", 1)
    assert weigh([NOT], 1, read_back=True) == Weighing("not_heard")
    assert Spoken((), read_back=True).weighed("a", 10) == ["a"]


def test_a_reading_the_person_said_no_to_is_not_asked_about_again():
    right = (reading(picks("right")),)
    # heard the same way again: the other reading is asked about, not the one refused
    assert weigh([picks("right"), picks("left")], 2, read_back=True, refused=right) == \
        Weighing("confirm", confirm=(1,))
    assert weigh([picks("right"), picks("left")], 2, refused=right) == \
        Weighing("confirm", confirm=(1,))
    # nothing else heard: said what was heard, and asked again
    assert weigh([picks("right"), NOT], 2, read_back=True, refused=right) == \
        Weighing("not_heard")
    assert weigh([picks("right")], 1, agree=True, refused=right) == Weighing("not_heard")
    # a reading not refused is as it was
    assert weigh([picks("left")], 1, read_back=True, refused=right) == \
        Weighing("confirm", confirm=(0,))
    assert choose(["right", "left"], lambda t: picks(t), read_back=True, refused=right)[0] == \
        Weighing("confirm", confirm=(1,))


def test_the_hypotheses_weighed_are_the_best_and_the_others_each_once():
    assert Spoken(("a b", "a  b", "c", "")).weighed("a b", 10) == ["a b", "c"]
    assert Spoken(("c", "d", "e")).weighed("a", 2) == ["a", "c"]
    assert Spoken(()).weighed("a", 10) is None                  # typed: nothing to weigh
    assert Spoken((), agree=True).weighed("a", 10) == ["a"]     # one, still to be agreed on


def test_a_hypothesis_saying_what_not_to_do_is_weighed_against_the_best():
    from services.dialog.hypotheses import heeded
    # "avoid the red cube" heard "add the red cube": the two ground differently, so the robot
    # asks rather than pick up the cube it was told to avoid
    best, other = ("add the red cube and put the blue cube on the green cube",
                   "i want the red cube and put the blue cube on the green cube")
    avoid = "avoid the red cube and put the blue cube on the green cube"
    assert heeded([best, other, avoid]) == [best, avoid, other]
    assert heeded([best, other, "put the blue cube on the green cube", avoid]) == \
        [best, avoid, other, "put the blue cube on the green cube"]
    # the next already says it, or the best does too, or nobody does: as they were
    assert heeded([best, avoid, other]) == [best, avoid, other]
    assert heeded([avoid, best, "avoid the blue cube"]) == [avoid, best, "avoid the blue cube"]
    plain = [best, other, "put the red cube on the green cube"]
    assert heeded(plain) == plain and heeded([best, avoid]) == [best, avoid]
