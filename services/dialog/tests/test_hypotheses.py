"""The rule that chooses among a spoken instruction's hypotheses (shared by the dialog loop and
``bench speech``)."""

from __future__ import annotations

import pytest

from common.messages import GroundReply
from services.dialog.hypotheses import Weighing, choose, weigh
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
