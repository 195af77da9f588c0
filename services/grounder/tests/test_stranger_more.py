"""More phrasings a stranger tried, each a misreading or a misleading question before its fix: a
destination after a source, unstacking, the other bin, a place not to put a cube, a lid waited
for, a hand for each cube, the words around an instruction ("right now", "would you?"), cubes
said by their place in a row, and what "everything" and "there's" stand for."""

from __future__ import annotations

import msgspec
import pytest

from services.grounder.evaluation import scopes_match
from services.grounder.exclusions import forbidden_actions, nothing_sentence
from services.grounder.symbols import World
from services.grounder.tagger import spelling_match
from services.grounder.tests.steps import steps_of

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"


@pytest.mark.parametrize("scene, text, expect", [
    # the destination was parsed inside the source ("the green cube onto the red cube"): the
    # robot asked where, or picked the cube up and held it
    ("stacking-04", "Move the blue cube from the green cube onto the red cube.",
     [["pickup", "*a", B], ["stack", "*a", R]]),
    ("stacking-04", "Lift the blue cube from the green cube onto the red cube.",
     [["pickup", "*a", B], ["stack", "*a", R]]),
    ("stacking-04", "Take the blue cube off the green cube onto the red cube.",
     [["pickup", "*a", B], ["stack", "*a", R]]),
    ("sorting-02", "Take the red cube from the table into the left bin.",
     [["pickup", "*a", R], ["drop", "*a", "bin_left"]]),
    ("sorting-02", "Move the red cube from the left into the right bin.",
     [["pickup", "*a", R], ["drop", "*a", "bin_right"]]),
])
def test_a_destination_after_a_source_is_where_the_cube_goes(scene, text, expect, scenes,
                                                            model):
    got, result = steps_of(text, scenes(scene), model)
    assert scopes_match(got, expect), (got, result.problems)


@pytest.mark.parametrize("text", [
    # read as "stack": the blue cube, on the green cube already, was picked up and put back
    "Unstack the blue cube on the green cube.",
    "Unstack the blue cube.",
    "Destack the blue cube from the green cube.",
])
def test_unstacking_takes_the_cube_off(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-04"), model)
    assert [s[::2] for s in got] == [["pickup", B]], (got, result.problems)


@pytest.mark.parametrize("word, meant", [
    ("unload", None), ("unselect", None), ("deselect", None), ("unstacks", "unstack"),
    ("dstack", "stack"), ("stak", "stack"), ("lfet", "left"),
])
def test_a_word_is_never_read_as_the_word_it_turns_around(word, meant):
    assert spelling_match(word) == meant


def test_restacking_is_stacking(scenes, model):
    got, result = steps_of("Restack the blue cube on the red cube.", scenes("stacking-04"),
                           model)
    assert scopes_match(got, [["pickup", "*a", B], ["stack", "*a", R]]), result.problems


@pytest.mark.parametrize("text", [
    # "the other one" took the bin just named: both cubes went into the left bin
    "Put the red cube in the left bin and the blue cube in the other one.",
    "Throw the red cube into the bin on the left and the blue cube into the other one.",
    "Put the red cube in the left bin. Put the blue cube in the other one.",
    "Put the red cube in the left bin, and put the blue cube in the other.",
])
def test_the_other_one_after_a_bin_is_the_other_bin(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"],
                              ["pickup", "*b", B], ["drop", "*b", "bin_right"]]), \
        (got, result.problems)


@pytest.mark.parametrize("text", [
    # the blue cube was picked up and held, only the red one put in the bin
    "Put the blue cube and then the red cube in the left bin.",
    "Put the blue cube, then the red cube in the left bin.",
    "Put the blue cube and afterwards the red cube in the left bin.",
])
def test_a_destination_said_once_after_two_cubes_is_where_both_go(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", B], ["drop", "*a", "bin_left"],
                              ["pickup", "*b", R], ["drop", "*b", "bin_left"]]), \
        (got, result.problems)


def test_a_cube_put_nowhere_is_asked_about_though_another_is_put_somewhere(scenes, model):
    # a later clause putting another cube somewhere does not place this one
    got, result = steps_of("Put the blue cube first, and then the red cube in the left bin.",
                           scenes("sorting-02"), model)
    assert got == [] and any("where to put the blue cube" in p for p in result.problems), \
        (got, result.problems)


@pytest.mark.parametrize("text", [
    # "one" took the cube on the right: "I can't stack cubes in the sorting task"
    "Put the red cube in the right one.",
    "The red cube shouldn't go in the left bin, put it in the right one.",
    "Move the red cube to the right one.",
])
def test_into_the_right_one_is_the_right_bin(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_right"]]), \
        (got, result.problems)


@pytest.mark.parametrize("text", [
    # read as "don't touch the blue cube": "... but to do the rest I would have to pick up
    # the blue cube"
    "Don't put the blue cube on the red cube, put it on the green cube.",
    "Do not stack the blue cube on the red cube. Stack it on the green cube.",
    "The blue cube should not go on the red cube. Put it on the green cube.",
])
def test_a_cube_not_to_be_put_on_another_is_put_elsewhere(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert scopes_match(got, [["pickup", "*a", B], ["stack", "*a", G]]), (got, result.problems)
    assert [e.onto for e in result.exclusions] == [[R]]


@pytest.mark.parametrize("text", [
    "Don't put the blue cube on the red cube. Stack them all.",
    "Don't put anything on the red cube. Stack them all.",
    "Nothing goes on the red cube. Build a tower.",
])
def test_a_tower_is_never_proposed_on_a_cube_said_to_stay_clear(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert got == [] and result.proposal == "", result.proposal
    assert any("tell me which cube goes on which" in p for p in result.problems), \
        result.problems


def test_a_cube_said_to_stay_clear_is_never_stacked_on(scenes, model):
    got, result = steps_of("Don't put anything on the green cube, put the blue cube on the "
                           "red cube.", scenes("stacking-02"), model)
    assert scopes_match(got, [["pickup", "*a", B], ["stack", "*a", R]]), result.problems
    got, result = steps_of("Don't put the blue cube on the red cube, put it on the red cube.",
                           scenes("stacking-02"), model)
    assert got == [] and any("put a cube on the red cube" in p for p in result.problems)


def test_only_a_cube_to_stay_clear_is_what_the_robot_wont_do(scenes, model):
    _, result = steps_of("Don't put anything on the red cube.", scenes("stacking-02"), model)
    assert result.nothing and [e.onto for e in result.exclusions] == [[R]]
    world = World(scenes("stacking-02"))
    assert nothing_sentence(result.exclusions, world) == \
        "Okay, I won't put anything on the red cube."
    assert forbidden_actions(result.exclusions[0], scenes("stacking-02")) == [
        "stack_left_onto_cube_red", "stack_right_onto_cube_red"]


@pytest.mark.parametrize("text", ["Build a tower.", "Make one tower.", "Can you build a tower?"])
def test_a_tower_of_no_cubes_said_is_a_tower_of_them_all_proposed(text, scenes, model):
    # "make one tower" picked up the red cube; "build a tower" was a word not known
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert got == [] and result.proposal.startswith("put the red cube on the green cube"), \
        (got, result.problems)


@pytest.mark.parametrize("text", [
    # "the lid" was read as a cube: the robot asked which cube it was
    "When the lid opens, put the blue cube in the right bin.",
    "Once the right lid opens, drop the blue cube in the right bin.",
    "As soon as the lid of the right bin is open, put the blue cube in it.",
    "Wait for the lid to open, then put the blue cube in the right bin.",
])
def test_waiting_for_a_lid_is_waiting_for_its_bin(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-05"), model)
    assert scopes_match(got, [["pickup", "*a", B], ["drop", "*a", "bin_right"]]), \
        (got, result.problems)


def test_waiting_for_another_bins_lid_is_not_taken_as_nothing(scenes, model):
    got, result = steps_of("When the left lid opens, put the blue cube in the right bin.",
                           scenes("sorting-05"), model)
    assert got == [] and any("I can't wait for the left bin" in p for p in result.problems)


@pytest.mark.parametrize("text", ["Put everything away.", "Move all the cubes."])
def test_many_cubes_put_nowhere_ask_where_once(text, scenes, model):
    # each cube was refused for the hand holding another
    got, result = steps_of(text, scenes("sorting-04"), model)
    assert got == [] and result.problems == [
        "I don't know where to put the 4 cubes: tell me which bin they go in"]


@pytest.mark.parametrize("text, expect", [
    # "the blue cube with your right hand" was coordinated with "your left hand": the robot
    # proposed the red cube with its right hand
    ("Pick up the red cube with your left hand and the blue cube with your right hand.",
     [["pickup", "left", R], ["pickup", "right", B]]),
    # "in your left hand" was lost: the hands were taken the other way round
    ("Take the red cube in your left hand and the blue cube in your right hand.",
     [["pickup", "left", R], ["pickup", "right", B]]),
    # "your right one" was the right bin: the blue cube was dropped in it
    ("Pick up the red cube with your left hand and the blue cube with your right one.",
     [["pickup", "left", R], ["pickup", "right", B]]),
    ("Put the red cube in the right bin with your left hand and the blue cube in the left bin "
     "with your right hand.",
     [["pickup", "left", R], ["drop", "left", "bin_right"], ["pickup", "right", B],
      ["drop", "right", "bin_left"]]),
])
def test_a_hand_said_for_each_cube_is_the_hand_it_takes(text, expect, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == expect, (got, result.problems)


@pytest.mark.parametrize("text", [
    # the blue cube was picked up with the left hand, against what was said
    "Pick up the red cube and the blue cube with your right hand.",
    "Pick up the red cube with your right hand. Then pick up the blue cube with your right hand.",
])
def test_two_cubes_for_one_hand_said_are_asked_about(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == [] and any("I can hold only one cube in my right hand" in p
                             for p in result.problems), (got, result.problems)


@pytest.mark.parametrize("text", [
    "Put the red cube in the left bin... no, hold on, put it in the right bin.",
    "Put the red cube in the left bin, hang on, the right bin.",
    "Put the red cube in the left bin, wait a second, the right bin.",
])
def test_hold_on_corrects(text, scenes, model):
    # "hold on, put it in the right bin" dropped into the right bin a cube never picked up
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_right"]]), \
        (got, result.problems)


@pytest.mark.parametrize("text", ["Put the red cube at the bottom.",
                                  "Move the red cube to the bottom."])
def test_a_cube_put_at_the_bottom_is_not_put_on_the_bottom_cube(text, scenes, model):
    # the red cube, at the top of the tower, was put on the green cube under the blue one
    got, result = steps_of(text, scenes("stacking-05"), model)
    assert got == [] and any("not at the bottom" in p or "not to the bottom" in p
                             for p in result.problems), (got, result.problems)


@pytest.mark.parametrize("text", [
    # "of the" was not read: the question proposed "put it in the right bin"
    "Move all of the blue cubes to the right bin.",
    "Put each of the blue cubes in the right bin.",
])
def test_all_of_the_cubes_are_all_the_cubes(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-04"), model)
    assert scopes_match(got, [["pickup", "*a", "cube_blue_1"], ["drop", "*a", "bin_right"],
                              ["pickup", "*b", "cube_blue_2"], ["drop", "*b", "bin_right"]]), \
        (got, result.problems)


@pytest.mark.parametrize("text", [
    # the red cube was put in place of one blue cube, and the other moved twice
    "Put the blue cubes in the right bin and the red cube too.",
    "Put the blue cubes in the right bin, then do the same with the red cube.",
])
def test_the_same_with_another_cube_after_several(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-03"), model)
    assert sorted(s[2] for s in got if s[0] == "pickup") == [
        "cube_blue_1", "cube_blue_2", "cube_red_1"], (got, result.problems)
    assert {s[2] for s in got if s[0] == "drop"} == {"bin_right"}


@pytest.mark.parametrize("text, first", [
    # "starting" was a word not known, and the question proposed a blue cube too
    ("Put the red cubes in the left bin, starting with the one on the left.", "cube_red_1"),
    ("Put the red cubes in the left bin, starting with the one on the right.", "cube_red_2"),
])
def test_starting_with_one_of_them_puts_it_first(text, first, scenes, model):
    got, result = steps_of(text, scenes("sorting-04"), model)
    assert [s[2] for s in got if s[0] == "pickup"][0] == first, (got, result.problems)
    assert sorted(s[2] for s in got if s[0] == "pickup") == ["cube_red_1", "cube_red_2"]
    assert {s[2] for s in got if s[0] == "drop"} == {"bin_left"}


@pytest.mark.parametrize("text", [
    # "on top of everything" was every cube: "I can't put the blue cube on itself"
    "Put the red cube on top of the green cube, then the blue cube on top of everything.",
    "Put the red cube on the green cube and the blue cube on top of them.",
    "Put the red cube on the green cube and the blue cube on top of them all.",
])
def test_on_top_of_everything_is_on_the_top_cube(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["stack", "*a", G],
                              ["pickup", "*b", B], ["stack", "*b", R]]), (got, result.problems)


@pytest.mark.parametrize("text", [
    # "right now" and "right?" were the right bin: the red cube was dropped in it
    "Put the red cube in the left bin right now.",
    "Put the red cube in the left bin right away.",
    "Put the red cube in the left bin, right?",
    "Put the red cube in the left bin right.",
    # asked about "would you" as a bin
    "Put the red cube in the left bin, would you?",
    # "I can't put the red cube in the left bin and then move it again"
    "Please put the red cube in the left bin when you get a chance.",
])
def test_words_around_an_instruction_are_not_a_place(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]]), \
        (got, result.problems)


def test_the_bin_on_the_right_now_is_still_the_right_bin(scenes, model):
    got, result = steps_of("Put the blue cube in the bin on the right now.", scenes("sorting-02"),
                           model)
    assert scopes_match(got, [["pickup", "*a", B], ["drop", "*a", "bin_right"]]), result.problems


@pytest.mark.parametrize("text", ["Put the navy cube in the right bin.",
                                  "Put the crimson cube in the left bin."])
def test_a_cube_described_by_a_word_not_known_is_not_guessed(text, scenes, model):
    # "Should I put the red cube in the right bin?" for "the navy cube"
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == [] and result.proposal == "" and "won't guess" in result.problems[0], \
        result.problems


@pytest.mark.parametrize("text", [
    # the first sentence was a verbless put of the red cube in the left bin, and the second
    # put it there again: "I can't put the red cube in the left bin and then move it again"
    "There's a red cube on the left. Put it in the left bin.",
    "There's a red cube on the left, put it in the left bin.",
])
def test_a_cube_said_to_be_there_is_what_it_means_next(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]]), \
        (got, result.problems)


@pytest.mark.parametrize("text", ["There's a red cube on the left.", "There is a blue cube."])
def test_a_cube_said_to_be_there_is_nothing_to_do(text, scenes, model):
    # "there's a red cube on the left." put it in the left bin
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == [] and result.problems == [
        "I could not find anything to pick up, drop or stack in the instruction"]


@pytest.mark.parametrize("text", ["Put the two outer cubes in the right bin.",
                                  "Put the outermost cubes in the right bin."])
def test_the_outer_cubes_are_the_two_ends(text, scenes, model):
    # every cube was put away (or asked about with three of them)
    got, result = steps_of(text, scenes("sorting-04"), model)
    assert sorted(s[2] for s in got if s[0] == "pickup") == ["cube_blue_2", "cube_red_1"], \
        (got, result.problems)


@pytest.mark.parametrize("text", ["Put the inner cubes in the left bin.",
                                  "Put the middle cubes in the left bin.",
                                  "Put the nearest cubes in the right bin.",
                                  "Put the left cubes in the left bin."])
def test_cubes_said_by_a_place_in_a_row_are_asked_about(text, scenes, model):
    # "Should I put it in the right bin?", or a proposal of one of them
    got, result = steps_of(text, scenes("sorting-04"), model)
    assert got == [] and result.proposal == "" and \
        result.problems[0].startswith("I'm not sure which cubes you mean by"), result.problems


@pytest.mark.parametrize("scene, text, picked", [
    # "Should I pick up the red cube?", the cube the others were to come off
    ("stacking-03", "Take everything off the red cube.", ["cube_blue_1"]),
    ("stacking-03", "Remove everything from the red cube.", ["cube_blue_1"]),
    ("stacking-05", "Take everything off the green cube.", ["cube_red_1", "cube_blue_1"]),
])
def test_everything_off_a_cube_is_the_cubes_on_it(scene, text, picked, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert [s[2] for s in got if s[0] == "pickup"] == picked, (got, result.problems)


def test_everything_off_a_clear_cube_is_nothing_there(scenes, model):
    got, result = steps_of("Take everything off the green cube.", scenes("stacking-03"), model)
    assert got == [] and result.problems == ["I see nothing on the green cube"]


@pytest.mark.parametrize("text", [
    # done as if the second sentence were not said: the robot waited for the left bin
    "Put the red cube in the left bin. If it's closed, use the right bin.",
    "If it's closed, use the right bin.",
])
def test_what_to_do_if_a_bin_is_closed_is_said_to_be_beyond_the_robot(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-07"), model)
    assert got == [] and result.problems[0].startswith("I can't make what I do depend on how "
                                                       "things are"), result.problems


@pytest.mark.parametrize("text", ["Put the red cube in the left bin if it is possible.",
                                  "Put the red cube in the left bin if that's ok."])
def test_if_it_is_possible_is_a_courtesy(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-07"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"]]), \
        result.problems


@pytest.mark.parametrize("text, cubes", [
    # asked which cube "only" was
    ("Put only the red cubes in the left bin.", ["cube_red_1", "cube_red_2"]),
    # parsed as two clauses: "I don't know where to put it"
    ("Put just one red cube in the left bin.", 1),
    # "first" was taken for a place in a row
    ("First the red ones into the left bin, then the blue ones into the right bin.", 4),
])
def test_only_just_and_first_are_read(text, cubes, scenes, model):
    got, result = steps_of(text, scenes("sorting-04"), model)
    picked = sorted(s[2] for s in got if s[0] == "pickup")
    assert (picked == cubes if isinstance(cubes, list) else len(picked) == cubes), \
        (got, result.problems)


@pytest.mark.parametrize("text", ["Put the blue cube anywhere but on the red cube.",
                                  "Put the blue cube anywhere except on the red cube."])
def test_anywhere_but_a_place_is_never_that_place(text, scenes, model):
    # "I don't know the word 'anywhere'. I'll go by the rest": the blue cube on the red cube
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert got == [] and result.proposal == "" and result.problems, got


def test_to_a_cube_is_asked_about_as_on_it(scenes, model):
    # asked "I don't know where to put the blue cube", though the green cube was said
    got, result = steps_of("Move the blue cube to the green cube.", scenes("stacking-02"), model)
    assert got == [] and result.proposal == "put the blue cube on the green cube"
    assert result.problems == ["By 'to the green cube' do you mean on it? Should I put the "
                               "blue cube on the green cube?"]
    # and not proposed where the user said nothing goes
    got, result = steps_of("Don't put anything on the green cube. Move the blue cube to the "
                           "green cube.", scenes("stacking-02"), model)
    assert got == [] and result.proposal == "" and result.problems


@pytest.mark.parametrize("text", ["Put the red cubes in the left bin and the right bin.",
                                  "Put the red cubes in the left and right bins.",
                                  "Put all the cubes in the left bin and the right bin."])
def test_cubes_said_as_many_split_between_the_bins_are_asked_about(text, scenes, model):
    # one was put in each bin, which where guessed
    got, result = steps_of(text, scenes("sorting-04"), model)
    assert got == [] and result.problems[0].startswith("Which bin should each cube go in?")


def test_two_cubes_said_one_by_one_go_in_the_bins_in_the_order_said(scenes, model):
    got, result = steps_of("Put the red cube and the blue cube in the left and right bins.",
                           scenes("sorting-02"), model)
    assert scopes_match(got, [["pickup", "*a", R], ["drop", "*a", "bin_left"],
                              ["pickup", "*b", B], ["drop", "*b", "bin_right"]]), result.problems


@pytest.mark.parametrize("scene, text", [
    # one cube, stacked three times (after the first, with nothing in the hand)
    ("stacking-06", "Put a blue cube on each of the other cubes."),
    ("stacking-02", "Put the blue cube on the red cube and on the green cube."),
])
def test_one_cube_put_in_two_places_is_asked_about(scene, text, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert got == [] and any(p.startswith("A cube goes in one place only") for p in
                             result.problems), (got, result.problems)


@pytest.mark.parametrize("scene, text, expect", [
    # the second "one" took the cube just named: refused, or "a cube in a bin stays there"
    ("stacking-06", "Put one blue cube on the red cube and one on the green cube.",
     [["pickup", "*a", "cube_blue_2"], ["stack", "*a", R], ["pickup", "*b", "cube_blue_1"],
      ["stack", "*b", G]]),
    ("sorting-04", "Put one red cube in the left bin and one in the right bin.",
     [["pickup", "*a", "cube_red_2"], ["drop", "*a", "bin_left"], ["pickup", "*b", R],
      ["drop", "*b", "bin_right"]]),
    ("sorting-04", "Put one of the red cubes in the left bin and one in the right bin.",
     [["pickup", "*a", "cube_red_2"], ["drop", "*a", "bin_left"], ["pickup", "*b", R],
      ["drop", "*b", "bin_right"]]),
])
def test_a_second_one_is_another_of_the_same(scene, text, expect, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert scopes_match(got, expect), (got, result.problems)


@pytest.mark.parametrize("text, bin_", [
    # nothing picked the bin out: the robot asked which bin, or found nowhere to put the cube
    ("Put the blue cube in the empty bin.", "bin_right"),
    ("Put the blue cube in the same bin as the red cube.", "bin_left"),
    ("Put the blue cube in the bin with the red cube in it.", "bin_left"),
    ("Put the blue cube in the bin the red cube is in.", "bin_left"),
])
def test_a_bin_said_by_what_is_in_it(text, bin_, scenes, model):
    world = scenes("sorting-02")
    binned = msgspec.structs.replace(world, objects=[
        msgspec.structs.replace(o, in_="bin_left", position=None) if o.id == R else o
        for o in world.objects])
    got, result = steps_of(text, binned, model)
    assert [s[::2] for s in got] == [["pickup", B], ["drop", bin_]], (got, result.problems)


def test_an_empty_bin_with_both_empty_is_asked_about(scenes, model):
    got, result = steps_of("Put the blue cube in the empty bin.", scenes("sorting-02"), model)
    assert got == [] and (result.clarifications or result.problems)


@pytest.mark.parametrize("text", [
    # said after the instruction, the hand was not read: the right hand was used
    "Put the blue cube on the green cube. Use your left hand only.",
    "Put the blue cube on the green cube. Do it with your left hand, please.",
])
def test_a_hand_said_after_the_instruction_is_its_hand(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert got == [["pickup", "left", B], ["stack", "left", G]], (got, result.problems)


@pytest.mark.parametrize("scene, text, expect", [
    # the cube in the middle was lost, or the order turned
    ("stacking-02", "Stack red on top of blue on top of green.",
     [["pickup", "*a", B], ["stack", "*a", G], ["pickup", "*b", R], ["stack", "*b", B]]),
    ("stacking-02", "Build a tower with red on top of blue on top of green.",
     [["pickup", "*a", B], ["stack", "*a", G], ["pickup", "*b", R], ["stack", "*b", B]]),
    # what stands already stays: the blue cube was picked up and put back on the green one
    ("stacking-04", "Put the red cube on the blue cube on the green cube.",
     [["pickup", "*a", R], ["stack", "*a", B]]),
    ("stacking-04", "Build a tower: green at the bottom, then blue, then red.",
     [["pickup", "*a", R], ["stack", "*a", B]]),
])
def test_a_tower_said_as_a_chain_is_built_bottom_first(scene, text, expect, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert scopes_match(got, expect), (got, result.problems)


def test_a_tower_that_stands_already_is_said_to(scenes, model):
    got, result = steps_of("Build a tower with red on top of blue on top of green.",
                           scenes("stacking-05"), model)
    assert got == [] and result.problems == ["That tower stands already."]


@pytest.mark.parametrize("text", [
    # done with the red cube first, against what was said
    "Put the red cube in the left bin and the blue cube in the right bin, blue first.",
    "Put the red cube in the left bin, but do the blue cube first: it goes in the right bin.",
])
def test_a_colour_said_first_after_the_rest_is_asked_about(text, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert got == [] and result.problems[0].startswith("I'm not sure in which order"), \
        (got, result.problems)


def test_a_colour_said_first_that_is_first_already_is_done(scenes, model):
    got, result = steps_of("Put the blue cube in the right bin and the red cube in the left "
                           "bin, blue first.", scenes("sorting-02"), model)
    assert [s[2] for s in got if s[0] == "pickup"] == [B, R], (got, result.problems)


@pytest.mark.parametrize("text, cube", [
    # "a bin" took the right bin, and the robot refused: "you said 'do not use the right bin'"
    ("Don't use the right bin. Put the red cube in a bin.", R),
    ("Avoid the right bin. Put the blue cube in a bin.", B),
])
def test_any_bin_is_the_bin_left_to_use(text, cube, scenes, model):
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert [s[::2] for s in got] == [["pickup", cube], ["drop", "bin_left"]], \
        (got, result.problems)


def test_a_cube_kept_where_it_is_is_not_moved(scenes, model):
    # "keep" was read as "hold": "I can't put a cube on the red cube while I hold it"
    got, result = steps_of("Keep the red cube where it is and put the green cube on top of it.",
                           scenes("stacking-02"), model)
    assert scopes_match(got, [["pickup", "*a", G], ["stack", "*a", R]]), result.problems
    assert [e.cubes for e in result.exclusions] == [[R]]


def test_nothing_put_on_a_cube_is_that_cube_kept_clear(scenes, model):
    _, result = steps_of("Put nothing on the blue cube.", scenes("stacking-02"), model)
    assert result.nothing and [e.onto for e in result.exclusions] == [[B]]


@pytest.mark.parametrize("scene, text, second", [
    # "the one on the right" was the right bin: a cube never picked up was dropped in it
    ("sorting-03", "Put the blue cube in the middle in the left bin and the one on the right "
                   "in the right bin.", "cube_blue_2"),
    ("sorting-02", "Put the red cube in the left bin and the one on the right in the right bin.",
     B),
])
def test_the_one_in_a_second_put_is_a_cube(scene, text, second, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert [s[2] for s in got if s[0] == "pickup"][1:] == [second], (got, result.problems)
    assert [s for s in got if s[0] == "drop"][-1][2] == "bin_right"


@pytest.mark.parametrize("text", [
    # picked the green cube up again from where it was put
    "Put the green cube on the red cube and hold it there.",
    # asked where to put the green cube
    "Put the green cube on the red cube and leave it there.",
])
def test_a_cube_left_where_it_is_put_stays_there(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert scopes_match(got, [["pickup", "*a", G], ["stack", "*a", R]]), (got, result.problems)


def test_a_cube_said_to_be_between_others_is_not_guessed(scenes, model):
    # the question proposed both red cubes
    got, result = steps_of("Put the cube between the red cubes in the right bin.",
                           scenes("sorting-04"), model)
    assert got == [] and result.proposal == "" and result.problems, result.problems
