"""Doing less or other than asked (each was done before its fix, found as a stranger): a cube
named that no step touches ("... and the blue cube too", "a tower of all three cubes"), a count
that does not fit the table ("three cubes" of four, "... but keep one"), and a place given to a
second cube with no verb of its own ("... and the blue cube next to it")."""

from __future__ import annotations

import pytest

from services.grounder.core import analyze
from services.grounder.evaluation import scopes_match
from services.grounder.tests.steps import steps_of

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"


@pytest.mark.parametrize("scene, text, says", [
    # ("safe" is a word it does not know, no longer read as "same")
    ("sorting-02", "Put the red cube in the left bin, the blue cube somewhere safe.",
     "I don't know what 'safe' means here. Should I put the red cube in the left bin?"),
    ("sorting-02", "Put the red cube in the left bin with the blue cube.",
     "I'm not sure what to do with the blue cube."),
    ("stacking-02", "Make a tower of all three cubes.",   # (whole_tower.py: an order proposed)
     "I'm not sure in which order to stack them. Should I put the red cube on the green cube, "
     "then put the blue cube on the red cube?"),
    ("sorting-04", "Put three cubes in the left bin.", "I see 4 cubes: which 3 do you mean?"),
    ("sorting-02", "Put two red cubes in the left bin.", "I see only 1 red cube, not 2"),
    ("sorting-04", "Put the red cubes in the left bin but keep one.", "Which one should I leave?"),
    ("sorting-04", "Put every cube except one in the left bin.", "Which one should I leave?"),
    ("sorting-04", "Put all the cubes but one in the right bin.", "Which one should I leave?"),
    ("stacking-02", "Stack the red cube on the green cube and the blue cube next to it.",
     "not next to something"),
])
def test_it_asks_instead_of_doing_less_or_other(scene, text, says, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert got == [] and any(says in p for p in result.problems), result.problems


@pytest.mark.parametrize("scene, text, expect", [
    # a landmark, a place taken off, a count that fits, an exception said by colour
    ("sorting-04", "Pick up the red cube closest to the blue cube on the right and drop it in "
                   "the left bin.", [["pickup", "*a", "cube_red_2"], ["drop", "*a", "bin_left"]]),
    ("stacking-03", "Take the blue cube off the red cube and put it on the green cube.",
     [["pickup", "*a", B], ["stack", "*a", G]]),
    ("sorting-04", "Put two of the blue cubes in the right bin.",
     [["pickup", "*a", "cube_blue_1"], ["drop", "*a", "bin_right"],
      ["pickup", "*b", "cube_blue_2"], ["drop", "*b", "bin_right"]]),
    ("sorting-04", "Put every cube except the blue ones in the right bin.",
     [["pickup", "*a", "cube_red_1"], ["drop", "*a", "bin_right"],
      ["pickup", "*b", "cube_red_2"], ["drop", "*b", "bin_right"]]),
    ("stacking-02", "Put the red cube on the green cube and the blue cube on the red cube.",
     [["pickup", "*a", R], ["stack", "*a", G], ["pickup", "*b", B], ["stack", "*b", R]]),
])
def test_what_is_all_done_is_still_done(scene, text, expect, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert scopes_match(got, expect), (got, result.problems)


@pytest.mark.parametrize("text", ["Take the red cube and give it to me.", "Hand me the red cube",
                                  "bring me the blue cube please"])
def test_it_cannot_hand_a_cube_to_a_person(text, scenes, model):
    """("give" was spelled "five" and the pickup done alone)"""
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == [] and "not hand it to you" in result.problems[0]


def test_for_me_is_only_polite(scenes, model):
    got, _ = steps_of("Can you put the red cube in the left bin for me?", scenes("sorting-02"),
                      model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]])


@pytest.mark.parametrize("text, bin_", [
    ("Put the red cube in the left bin and the blue cube too.", "bin_left"),
    ("Put the red cube in the right bin, the blue cube as well.", "bin_right"),
    ("Put the red cube in the left bin. Then the blue cube.", "bin_left"),
])
def test_a_cube_with_no_verb_of_its_own_is_put_the_same_way(text, bin_, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", bin_],
                              ["pickup", "*b", B], ["drop", "*b", bin_]]), (got, result.problems)


def test_not_on_a_cube_another_was_put_on(scenes, model):
    got, result = steps_of("Put the red cube on the green cube and the blue cube too.",
                           scenes("stacking-02"), model)
    assert got == [] and result.problems == [
        "I can't put a second cube on the green cube after putting the red cube on it: tell me "
        "where the second one goes"]


@pytest.mark.parametrize("text", [
    "Grab the blue cube on your right and put it on the closest cube. Repeat that for the other "
    "blue cube.",
    "Grab the blue cube on your right and put it on the closest cube. Do this with the other "
    "blue cube too.",
    "Grab the blue cube on your right and put it on the closest cube. Do the same with the other "
    "blue cube and then put it on the green cube"])
def test_repeating_a_stack_onto_the_same_cube_is_asked_about(text, model):
    """(planned before, the second stack blocked for good by the first: the robot would have
    waited for someone to clear the cube it had just covered)"""
    from services.grounder.corpus import corpus_scene
    got, result = steps_of(text, corpus_scene("tower-stack-02"), model)
    assert got == [] and "I can't put a second cube on" in result.problems[0]


def test_anything_else_is_everything_the_instruction_does_not_name(scenes, model):
    """("... and don't touch anything else" had forbidden the red cube too, and refused)"""
    got, result = steps_of("Put the red cube in the left bin and don't touch anything else.",
                           scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]])
    assert [e.cubes for e in result.exclusions] == [[B]]


@pytest.mark.parametrize("text", ["Don't do anything.", "Do nothing", "Put nothing in the left "
                                                                      "bin."])
def test_nothing_to_do(text, scenes, model):
    """("put nothing in the left bin" asked which cube 'nothing' was)"""
    result = analyze(text, scenes("sorting-02"), model)
    assert result.nothing and not result.steps and not result.clarifications
