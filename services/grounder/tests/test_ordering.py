"""Steps said out of order are done in the order meant (``ordering``), a bare "leave X" leaves X
alone, a word it does not know last in its clause ("twice") makes it ask, and a cube put "on
the table" is refused in those words. Each was a misreading before: the first ones ran in the
order of the words ("put the blue cube in the left bin after you put the red cube in the right
bin" put the blue one first), "... and leave the blue one" put the blue cube in the bin too, and
"... twice" did it once without asking."""

from __future__ import annotations

import pytest

from services.grounder.evaluation import scopes_match
from services.grounder.tests.steps import steps_of

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"
RED_RIGHT_THEN_BLUE_LEFT = [["pickup", "*a", R], ["drop", "*a", "bin_right"],
                            ["pickup", "*b", B], ["drop", "*b", "bin_left"]]
BLUE_LEFT_THEN_RED_RIGHT = RED_RIGHT_THEN_BLUE_LEFT[2:] + RED_RIGHT_THEN_BLUE_LEFT[:2]


@pytest.mark.parametrize("text, expect", [
    ("Put the blue cube in the left bin after you put the red cube in the right bin.",
     RED_RIGHT_THEN_BLUE_LEFT),
    ("Drop the blue cube in the left bin but only after the red one is in the right bin",
     RED_RIGHT_THEN_BLUE_LEFT),
    ("Put the blue cube in the left bin, after putting the red cube in the right bin.",
     RED_RIGHT_THEN_BLUE_LEFT),
    ("Put the blue cube in the left bin, but first put the red cube in the right bin.",
     RED_RIGHT_THEN_BLUE_LEFT),
    ("Put the blue cube in the left bin once the red cube is in the right bin.",
     RED_RIGHT_THEN_BLUE_LEFT),
    ("After the red cube is in the right bin, put the blue cube in the left bin.",
     RED_RIGHT_THEN_BLUE_LEFT),
    ("Before putting the red cube in the right bin, put the blue one in the left bin.",
     BLUE_LEFT_THEN_RED_RIGHT),
    ("Before you put the red cube in the right bin, put the blue one in the left bin.",
     BLUE_LEFT_THEN_RED_RIGHT),
    ("Put the blue cube in the left bin before the red cube goes in the right bin.",
     BLUE_LEFT_THEN_RED_RIGHT),
    ("Put the red cube in the right bin, and after that the blue cube in the left bin.",
     RED_RIGHT_THEN_BLUE_LEFT),
])
def test_in_the_order_meant(text, expect, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got[0][2] == expect[0][2] and scopes_match(got, expect), (got, result.problems)


def test_a_tower_in_the_order_meant(scenes, model):
    got, result = steps_of("Put the red cube on the green cube after you put the green cube on "
                           "the blue cube.", scenes("stacking-02"), model)
    assert scopes_match(got, [["pickup", "*a", G], ["stack", "*a", B],
                              ["pickup", "*b", R], ["stack", "*b", G]]), (got, result.problems)


@pytest.mark.parametrize("text, says", [
    ("Put the blue cube in the left bin after lunch.", "I'm not sure in which order"),
    ("Put the red cube in the left bin twice.", "I don't know what 'twice' means here. "
                                                "Should I put the red cube in the left bin?"),
])
def test_what_it_cannot_order_or_read_stops_it(text, says, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == [] and any(says in p for p in result.problems), result.problems


@pytest.mark.parametrize("text", [
    "Put the red cube in the left bin and leave the blue one.",
    "Leave the blue one and put the red one in the left bin",
    "Leave the blue cube on the table, put the red one in the left bin.",
])
def test_a_bare_leave_leaves_it_alone(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]]), \
        (got, result.problems)


def test_leave_with_a_place_still_puts_it_there(scenes, model):
    got, _ = steps_of("Leave the red cube in the left bin.", scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]])


def test_on_the_table_is_not_a_place_it_can_put_a_cube(scenes, model):
    got, result = steps_of("Put the blue cube on the table.", scenes("stacking-02"), model)
    assert got == []
    assert result.problems == ["I can only put a cube on another cube or into a bin, not on "
                               "the table: tell me where it should go"]


def test_a_condition_on_how_things_are_is_not_dropped(scenes, model):
    """("... if the blue cube is in the right bin" put the blue cube there too)"""
    got, result = steps_of("Put the red cube in the left bin if the blue cube is in the right "
                           "bin.", scenes("sorting-02"), model)
    assert got == [] and "I can't make what I do depend on how things are" in result.problems[0]


def test_if_you_can_is_only_polite(scenes, model):
    got, _ = steps_of("If you can, put the red cube in the left bin.", scenes("sorting-02"),
                      model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]])
