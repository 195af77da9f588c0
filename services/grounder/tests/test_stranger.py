"""Phrasings a stranger tried after the meaning rules landed, each a misreading or a misleading
question before its fix: a correction said with "oops", a guessed word the robot took for another
("oops" read as "tops"), a tower said as "a stack", a cube put on itself or on a cube in a hand,
and a question that proposed the very thing the user forbade."""

from __future__ import annotations

import pytest

from services.grounder.core import ground
from services.grounder.evaluation import scopes_match
from services.grounder.tests.steps import steps_of

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"


@pytest.mark.parametrize("text, expect", [
    ("Stack the green cube on the blue cube, oops, on the red cube.",
     [["pickup", "*a", G], ["stack", "*a", R]]),
    ("Put the red cube on the green cube, whoops, on the blue cube.",
     [["pickup", "*a", R], ["stack", "*a", B]]),
    ("Make a stack: red first, then green, then blue on top.",
     [["pickup", "*a", G], ["stack", "*a", R], ["pickup", "*b", B], ["stack", "*b", G]]),
])
def test_read_as_meant(text, expect, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert scopes_match(got, expect), (got, result.problems)


@pytest.mark.parametrize("text", [
    "Pick up the green cube with your left hand and put it on the green cube.",
    "Pick up the red cube, then pick up the green cube and stack it on the green cube.",
    "Pick up the red cube with your left hand, then put the blue cube on the red cube.",
])
def test_no_cube_on_itself_or_on_a_held_cube(text, scenes, model):
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert got == [] and result.problems, got


def test_a_word_taken_by_its_ending_alone_is_asked_about(scenes, model):
    # "flurps" is no plural the robot knows: it asks instead of reading it as some noun
    got, result = steps_of("Put the red cube on the blue cube, flurps, on the green cube.",
                           scenes("stacking-02"), model)
    assert got == [] and result.problems


def test_a_question_never_proposes_what_was_forbidden(scenes, model):
    # the bin not to use is understood (it was not, and the robot asked), the rest done
    got, result = steps_of("Don't put anything in the left bin. The blue cube goes in the "
                           "right bin.", scenes("sorting-02"), model)
    assert [s[::2] for s in got] == [["pickup", "cube_blue_1"], ["drop", "bin_right"]]
    assert [e.bins for e in result.exclusions] == [["bin_left"]]
    assert result.proposal == ""
    assert not any("left bin" in p and "Should I" in p for p in result.problems), \
        result.problems


@pytest.mark.parametrize("scene, text", [
    ("stacking-02", "Put the red cube under the blue cube."),
    ("stacking-02", "Place the green cube beside the red cube."),
    ("stacking-02", "Put the blue cube in front of the green cube."),
    ("stacking-02", "Set the red cube near the blue one."),
    ("sorting-02", "Put the red cube next to the left bin."),
])
def test_a_place_it_cannot_put_a_cube_is_said_not_read_as_on(scene, text, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert got == [] and any("only put a cube on another cube or into a bin" in p
                             for p in result.problems), (got, result.problems)


@pytest.mark.parametrize("scene, text, expect", [
    ("stacking-02", "Put the green cube on the cube in front of you.", None),
    ("sorting-02", "Take the cube next to the left bin and put it in the right bin.",
     [["pickup", "*a", "cube_red_1"], ["drop", "*a", "bin_right"]]),
    ("sorting-02", "Put the cube near the right bin into the left bin.", None),
])
def test_a_relation_that_picks_out_an_object_still_works(scene, text, expect, scenes, model):
    got, result = steps_of(text, scenes(scene), model)
    assert not any("only put a cube" in p for p in result.problems), result.problems
    if expect is not None:
        assert scopes_match(got, expect), (got, result.problems)


def test_a_tower_in_order_with_a_cube_in_the_way_is_left_to_the_stacking_templates(scenes, model):
    # stacking-03: the blue cube sits on the red cube, the base of the tower asked for; the steps
    # are the tower's, and the spec lets a cube go on the red cube only once it is clear, so the
    # robot asks for the block on top of it to be removed (as for any stack onto a covered cube)
    world = scenes("stacking-03")
    got, result = steps_of("I want a tower: red at the base, green above it, blue at the top.",
                           world, model)
    assert scopes_match(got, [["pickup", "*a", G], ["stack", "*a", R], ["pickup", "*b", B],
                              ["stack", "*b", G]]), (got, result.problems)
    reply = ground("I want a tower: red at the base, green above it, blue at the top.", world,
                   model)
    guards = [f.formula for f in reply.formulas if f.section == "sys_trans" and
              "understack_cube_red'" in f.formula]
    assert guards, [f.formula for f in reply.formulas]


def test_an_unknown_word_before_an_objects_noun_is_asked_about(scenes, model):
    # sorting-02 has a red and a blue cube: "zorp" may be what tells them apart; it had picked
    # the red cube
    got, result = steps_of("Put the zorp cube in the left bin.", scenes("sorting-02"), model)
    assert got == [] and any("zorp" in p for p in result.problems), (got, result.problems)


@pytest.mark.parametrize("text", [
    "Pick up one of the blue cubes.", "Put one of the blue cubes in the left bin.",
    "Pick up either of the blue cubes.", "Pick up one of the two blue blocks.",
    "Pick up one of the blue ones.", "Pick up only one of the blue cubes.",
])
def test_one_of_the_blue_cubes_is_a_blue_cube(text, scenes, model):
    # sorting-03: one red cube on the left, two blue ones. "one of the blue cubes" picked the
    # red cube, and "only one of the blue cubes" asked among all three
    world = scenes("sorting-03")
    blue = {"cube_blue_1", "cube_blue_2"}
    got, result = steps_of(text, world, model)
    asked = [sorted(k.object for k in c.candidates) for c in result.clarifications]
    assert (got and got[0][0] == "pickup" and got[0][2] in blue and not asked) or (
        got == [] and asked == [sorted(blue)]), (got, asked, result.problems)
    assert all(s[2] != "cube_red_1" for s in got)


def test_one_of_the_cubes_said_with_the_other_puts_both(scenes, model):
    got, result = steps_of("Put one of the blue cubes in the left bin and the other in the "
                           "right bin.", scenes("sorting-03"), model)
    assert [s[::2] for s in got][1::2] == [["drop", "bin_left"], ["drop", "bin_right"]]
    assert {s[2] for s in got if s[0] == "pickup"} == {"cube_blue_1", "cube_blue_2"}


@pytest.mark.parametrize("text", [
    "Pick up the red cube with both hands.", "Pick up the red cube using both arms.",
    "With two hands, put the red cube in the left bin.",
])
def test_one_cube_with_both_hands_asks_which_hand(text, scenes, model):
    # it was picked up with the right hand, as though nothing had been said of hands
    got, result = steps_of(text, scenes("sorting-03"), model)
    assert got == [] and result.problems == [
        "I hold a cube with one hand, not both: say which hand should pick up the red cube, "
        "the left or the right"], (got, result.problems)


def test_two_cubes_with_both_hands_is_one_in_each(scenes, model):
    got, result = steps_of("Pick up the blue cubes with both hands.", scenes("sorting-03"), model)
    assert sorted((s[1], s[2]) for s in got) == [("left", "cube_blue_2"), ("right", "cube_blue_1")]


@pytest.mark.parametrize("text", ["Pick up one of them.", "Put one of those in the left bin."])
def test_one_of_them_with_nothing_before_asks_which(text, scenes, model):
    # its own "one" counted as the thing "them" stood for: the red cube was picked
    got, result = steps_of(text, scenes("sorting-03"), model)
    assert got == [] and len(result.problems) == 1 and \
        result.problems[0].startswith("I can't tell which cubes you mean by"), result.problems


@pytest.mark.parametrize("text", ["Put the blue cubes in different bins.",
                                  "Put the blue cubes in separate bins."])
def test_different_bins_asks_which_goes_where(text, scenes, model):
    # it proposed both blue cubes in the right bin: the one thing "different bins" is not
    got, result = steps_of(text, scenes("sorting-03"), model)
    assert got == [] and not result.proposal and result.problems == [
        "Which bin should each cube go in? Say, for example, 'the red cubes in the left bin'"]


@pytest.mark.parametrize("text", ["Pick up the red cubes, one in each hand.",
                                  "Hold the red cubes, one in each hand.",
                                  "Pick up the red cubes, one per hand.",
                                  "Pick up the red cubes in both hands."])
def test_one_in_each_hand_holds_them_and_drops_nothing(text, scenes, model):
    # "in each hand" was a place to drop them: both red cubes went into the bins
    got, result = steps_of(text, scenes("sorting-04"), model)
    assert sorted((s[0], s[1], s[2]) for s in got) == [
        ("pickup", "left", "cube_red_2"), ("pickup", "right", "cube_red_1")], got


def test_a_cube_in_each_hand_said_of_one_cube_asks(scenes, model):
    got, result = steps_of("Pick up a red cube in each hand.", scenes("sorting-04"), model)
    assert got == [] and result.problems == [
        "I'd pick up only one cube, and you said each hand: say which cube each hand should "
        "pick up"], (got, result.problems)


@pytest.mark.parametrize("text, moved, onto", [
    ("Stack the red cube on the green one, no wait, the other way round.", G, R),
    ("Put the green cube on the red cube. Actually, the other way around.", R, G),
    ("Stack the red cube on the green cube, I mean vice versa.", G, R),
])
def test_the_other_way_round_swaps_the_two_cubes(text, moved, onto, scenes, model):
    # it asked what "the other way round" corrected, and said there were no words at all
    got, result = steps_of(text, scenes("stacking-02"), model)
    assert scopes_match(got, [["pickup", "*a", moved], ["stack", "*a", onto]]), \
        (got, result.problems)


def test_the_other_way_round_of_a_cube_and_a_bin_asks_once(scenes, model):
    got, result = steps_of("Put the red cube in the left bin, no, the other way round.",
                           scenes("sorting-02"), model)
    assert got == [] and result.problems == [
        "I'm not sure what 'the other way round' corrects: tell me the whole instruction again"]


@pytest.mark.parametrize("text", [
    "Put the blue cube in the bin on the left, please and thank you.",
    "Put the blue cube in the left bin, thank you very much.",
    "Put the blue cube in the left bin, thanks a lot.",
])
def test_thanks_said_before_it_is_done_are_only_thanks(text, scenes, model):
    # "please and thank you" was asked about as one of the bins
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert [s[::2] for s in got] == [["pickup", "cube_blue_1"], ["drop", "bin_left"]], \
        (got, result.problems, [c.phrase for c in result.clarifications])


def test_thanks_alone_is_nothing_to_do_not_no_words(scenes, model):
    _, result = steps_of("Thank you very much.", scenes("sorting-02"), model)
    assert result.problems == [
        "I could not find anything to pick up, drop or stack in the instruction"]


@pytest.mark.parametrize("text, cube, bin_", [
    ("Put the cube that is red in the left bin.", "cube_red_1", "bin_left"),
    ("Put the block which is blue in the right bin.", "cube_blue_1", "bin_right"),
    ("Put the one that's red in the left bin.", "cube_red_1", "bin_left"),
])
def test_a_cube_that_is_red_is_the_red_cube(text, cube, bin_, scenes, model):
    # "that is red" restricted nothing: both cubes were put in the bin
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert [s[::2] for s in got] == [["pickup", cube], ["drop", bin_]], (got, result.problems)


@pytest.mark.parametrize("text", [
    "Put the red cube and also the blue cube in the left bin.",
    "Put the red cube as well as the blue cube in the left bin.",
    "Put the red cube along with the blue cube in the left bin.",
])
def test_one_more_cube_said_another_way_goes_there_too(text, scenes, model):
    # the red cube was picked up and held, only the blue one put in the bin
    got, result = steps_of(text, scenes("sorting-02"), model)
    assert [s[::2] for s in got] == [["pickup", "cube_red_1"], ["drop", "bin_left"],
                                     ["pickup", "cube_blue_1"], ["drop", "bin_left"]], got


def test_all_but_one_red_cube_names_the_phrase_and_asks_once(scenes, model):
    # it asked "which cube you mean by 'one'"; with one red cube it is that one
    _, result = steps_of("Put all the cubes except one red cube in the left bin.",
                         scenes("sorting-04"), model)
    assert result.problems == ["I'm not sure which cube you mean by 'one red cube': say which "
                               "one to leave"]
    got, _ = steps_of("Put all the cubes except one red cube in the left bin.",
                      scenes("sorting-02"), model)
    assert [s[::2] for s in got] == [["pickup", "cube_blue_1"], ["drop", "bin_left"]]
    _, result = steps_of("Put all the cubes except for one of the red ones in the left bin.",
                         scenes("sorting-04"), model)
    assert len(result.problems) == 1, result.problems
