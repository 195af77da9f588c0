"""Waiting to see something (``sightings``): a condition on seeing what the rest moves, or puts
something on or in, is folded into the steps (they wait for it already); one on anything else
makes the robot say so and do nothing; a "see" it cannot read is never taken for "set". Each was
a misreading before ("wait for the red cube and then put it in the left bin" dropped nothing into
the left bin; "wait until you see the red cube" picked the red cube up, "see" spelled "set")."""

from __future__ import annotations

import msgspec
import pytest

from services.grounder.evaluation import scopes_match
from services.grounder.tests.steps import steps_of

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"
PUT_RED_LEFT = [["pickup", "*a", R], ["drop", "*a", "bin_left"]]


@pytest.mark.parametrize("text", [
    "Wait until you see the red cube, then put it in the left bin.",
    "wait for the red cube and then put it in the left bin",
    "Once the red cube shows up put it in the left bin",
    "As soon as you spot the red cube, drop it into the left bin.",
    "Put it in the left bin as soon as you see the red cube.",
    "Put the red cube in the left bin once you see it.",
    "When the red cube appears, place it in the left bin please",
    "Grab the red cube, hold it until the left bin opens and then drop it in there.",
    "Wait until the left bin opens, then put the red cube there.",
    "Wait for the left bin to open, then put the red cube in it.",
])
def test_waiting_for_what_is_moved_is_folded_in(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, PUT_RED_LEFT), (got, result.problems)
    assert not result.problems


@pytest.mark.parametrize("text, expect", [
    ("Wait until you see the red cube, then put the blue cube on it.",
     [["pickup", "*a", B], ["stack", "*a", R]]),
    ("Once the green cube appears, stack the red cube on top of it.",
     [["pickup", "*a", R], ["stack", "*a", G]]),
    # "it" is the cube in the hand, not the one waited for
    ("Take the blue cube, wait until you see the red cube, then put it on the red cube.",
     [["pickup", "*a", B], ["stack", "*a", R]]),
])
def test_waiting_for_where_it_goes(text, expect, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert scopes_match(got, expect), (got, result.problems)


@pytest.mark.parametrize("text, says", [
    ("Wait until you see the red cube, then put the blue cube in the left bin.",
     "I can't wait for the red cube and then do something else"),
    ("Wait until you see the red cube.", "what should I do once I see the red cube?"),
    ("See the red cube? Put it in the left bin.", "I don't know what 'see' means here"),
])
def test_what_it_cannot_fold_in_stops_it(text, says, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == []
    assert any(says in p for p in result.problems), result.problems


@pytest.mark.parametrize("text", ["The red cube shows up in the left bin.",
                                  "Put it in the left bin."])
def test_a_drop_of_nothing_is_left_to_synthesis(text, scenes, model):
    """No cube to put: the drop stays alone, its specification is unsatisfiable and explained
    ("I can't drop it in the left bin: you didn't ask me to pick anything up first")."""
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert [a for a, _, _ in got] in ([], ["drop"])
    assert all(s.carried is None for s in result.steps)


def test_see_is_not_spelled_set():
    from services.grounder.parsing import parse_text
    tokens = parse_text("wait until you see the red cube").tokens
    assert [t.canonical for t in tokens if t.text == "see"] == ["see"]


def test_it_may_be_the_cube_a_hand_already_holds(scenes, model):
    """A conversation's world goes on: with the red cube in the left hand, "drop it in the right
    bin" releases that cube from that hand (it had planned the right hand dropping nothing)."""
    world = scenes("sorting-02")
    held = msgspec.structs.replace(
        world, objects=[msgspec.structs.replace(o, held_by="left", position=None)
                        if o.id == R else o for o in world.objects])
    got, result = steps_of("drop it in the right bin", held, model)
    assert got == [["drop", "left", "bin_right"]], result.problems
    assert result.steps[0].carried == R
