"""What people mean besides "put X in Y" (issue 26): prohibitions and exclusions, corrections,
towers in order, sorting rules, stacks as things, and asking instead of acting on what was not
understood.

Each sentence of the issue is here, on a built-in scene where it has one reading, beside
phrasings of our own for the same rule. Scopes are compared as in the development sets: a
multiset, ``*a`` any arm (the same letter the same arm).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from services.grounder.core import analyze, ground
from services.grounder.evaluation import outcome, scopes_match

R, G, B = "cube_red_1", "cube_green_1", "cube_blue_1"
B2, R2 = "cube_blue_2", "cube_red_2"
LEFT, RIGHT = "bin_left", "bin_right"


def pick(cube, arm="*a"):
    return ["pickup", arm, cube]


def stack(cube, arm="*a"):
    return ["stack", arm, cube]


def drop(bin_id, arm="*a"):
    return ["drop", arm, bin_id]


def got(text, world, model):
    result = analyze(text, world, model)
    return [[s.action, s.arm, s.object] for s in result.steps], result


# stacking-02: red (left), green (middle), blue (right) on the table; sorting-02: a red cube on
# the left, a blue one on the right, two open bins; sorting-04: two red cubes, two blue cubes;
# stacking-04: the blue cube on the green cube, the red cube alone.
CASES = [
    # 1. negation and exclusion
    ("stacking-02", "Please do not pick up the green cube. Stack the red cube on the blue cube.",
     [pick(R), stack(B)]),
    ("stacking-02", "Don't touch the red cube, just put the green cube on the blue cube.",
     [pick(G), stack(B)]),
    ("stacking-02", "Never lift the blue cube. Put the red cube on the green one.",
     [pick(R), stack(G)]),
    ("stacking-02", "Without moving the red cube, stack the blue cube on top of it.",
     [pick(B), stack(R)]),
    ("stacking-02", "Hands off the green cube! Put the blue cube on the red cube.",
     [pick(B), stack(R)]),
    ("stacking-02", "Ignore the red cube and put the green cube on the blue cube.",
     [pick(G), stack(B)]),
    ("stacking-02", "Leave the blue cube where it is and put the red cube on it.",
     [pick(R), stack(B)]),
    ("stacking-02", "Take whichever cube is neither red nor blue and put it on the red one.",
     [pick(G), stack(R)]),
    ("stacking-02", "Keep your right hand still and put the green cube on the red cube.",
     [pick(G, "left"), stack(R, "left")]),
    ("stacking-02", "Keep your left arm still, then put the blue cube on the green cube.",
     [pick(B, "right"), stack(G, "right")]),
    ("sorting-02", "Put the blue cube in the right bin, not the left one.",
     [pick(B), drop(RIGHT)]),
    ("sorting-02", "Drop the red cube into the left bin, not the right one.",
     [pick(R), drop(LEFT)]),
    ("sorting-02", "Put whichever cube isn't blue into the right bin.",
     [pick(R), drop(RIGHT)]),
    ("sorting-02", "The blue cube should not go in the left bin; put it in the right bin.",
     [pick(B), drop(RIGHT)]),
    ("sorting-04", "Everything except the blue cubes goes into the right bin.",
     [pick(R), drop(RIGHT), pick(R2, "*b"), drop(RIGHT, "*b")]),
    ("sorting-04", "Apart from the red ones, put all the cubes in the left bin.",
     [pick(B), drop(LEFT), pick(B2, "*b"), drop(LEFT, "*b")]),
    ("sorting-04", "The blue cubes stay put; the red cubes go into the left bin.",
     [pick(R), drop(LEFT), pick(R2, "*b"), drop(LEFT, "*b")]),
    # "and" instead of ";": the rest was lost ("Okay, I won't move ..." and nothing done)
    ("sorting-04", "The blue cubes stay where they are and the red cubes go in the left bin.",
     [pick(R), drop(LEFT), pick(R2, "*b"), drop(LEFT, "*b")]),
    ("sorting-04", "The red cubes remain where they are and the blue cubes go in the right bin.",
     [pick(B), drop(RIGHT), pick(B2, "*b"), drop(RIGHT, "*b")]),
    ("sorting-02", "The blue cube stays put and the red one goes in the left bin.",
     [pick(R), drop(LEFT)]),
    ("stacking-02", "Don't move any of the cubes.", []),
    ("stacking-02", "Please don't touch anything.", []),
    # 2. corrections: the later words replace what they correct
    ("stacking-02", "Put the red cube on the green cube. Wait, no, on the blue cube.",
     [pick(R), stack(B)]),
    ("stacking-02", "Stack the blue cube on the red cube, wait, no, on the green cube.",
     [pick(B), stack(G)]),
    ("sorting-02", "Put the blue cube in the left bin, I mean the right bin.",
     [pick(B), drop(RIGHT)]),
    ("sorting-02", "Put the red cube in the right bin, I mean the left bin.",
     [pick(R), drop(LEFT)]),
    ("sorting-02", "Drop the blue cube in the right bin. Hmm, actually the left bin is better.",
     [pick(B), drop(LEFT)]),
    ("sorting-02", "Drop the red cube in the left bin. Actually, the right bin.",
     [pick(R), drop(RIGHT)]),
    ("stacking-02", "Lift the red cube... no, sorry, the green one.", [pick(G)]),
    ("stacking-02", "Pick up the blue cube, no, the red one.", [pick(R)]),
    ("stacking-02", "Put the green cube on the red cube. Scratch that, put it on the blue cube.",
     [pick(G), stack(B)]),
    ("stacking-02", "Stack the red cube on the blue cube. Scratch that, stack the green cube on "
                    "the blue cube.", [pick(G), stack(B)]),
    # 3. towers in a given order, bottom-up
    ("stacking-02", "I want a tower: blue at the base, red above it, green at the very top.",
     [pick(R), stack(B), pick(G, "*b"), stack(R, "*b")]),
    ("stacking-02", "Build a tower with green at the bottom, then red, then blue on top.",
     [pick(R), stack(G), pick(B, "*b"), stack(R, "*b")]),
    ("stacking-02", "Stack them up with red on the bottom, then blue, then green.",
     [pick(B), stack(R), pick(G, "*b"), stack(B, "*b")]),
    ("stacking-02", "First set the green cube on the blue cube, and once that's done put the red "
                    "cube on the green cube.", [pick(G), stack(B), pick(R, "*b"), stack(G, "*b")]),
    ("stacking-02", "Put the blue cube on the red cube and when that is done put the green cube "
                    "on the blue cube.", [pick(B), stack(R), pick(G, "*b"), stack(B, "*b")]),
    ("stacking-02", "Stack the cubes with the blue one at the base and the red one at the very "
                    "top.", [pick(G), stack(B), pick(R, "*b"), stack(G, "*b")]),
    ("stacking-02", "Stack all the cubes, the green one on the bottom and blue on top.",
     [pick(R), stack(G), pick(B, "*b"), stack(R, "*b")]),
    # 4. sorting rules: every cube of the colour
    ("dup-sort-02", "The blue cubes get dropped into the right bin.",
     [pick(B), drop(RIGHT), pick(B2, "*b"), drop(RIGHT, "*b")]),
    ("dup-sort-02", "The blue cubes should be placed in the left bin.",
     [pick(B), drop(LEFT), pick(B2, "*b"), drop(LEFT, "*b")]),
    ("dup-sort-02", "The red cube closest to you needs to go in the left bin.",
     [pick(R), drop(LEFT)]),
    ("sorting-02", "Blue belongs on the left and red belongs on the right.",
     [pick(B), drop(LEFT), pick(R, "*b"), drop(RIGHT, "*b")]),
    ("sorting-04", "Red belongs in the right bin and blue belongs in the left bin.",
     [pick(R), drop(RIGHT), pick(R2, "*b"), drop(RIGHT, "*b"),
      pick(B, "*c"), drop(LEFT, "*c"), pick(B2, "*d"), drop(LEFT, "*d")]),
    ("sorting-02", "Sort by colour: blue cube to the left bin, red cube to the right bin.",
     [pick(B), drop(LEFT), pick(R, "*b"), drop(RIGHT, "*b")]),
    ("sorting-04", "Sort them by color: red ones to the left bin and blue ones to the right bin.",
     [pick(R), drop(LEFT), pick(R2, "*b"), drop(LEFT, "*b"),
      pick(B, "*c"), drop(RIGHT, "*c"), pick(B2, "*d"), drop(RIGHT, "*d")]),
    ("sorting-04", "Anything blue into the right bin, whatever is left over into the left bin.",
     [pick(B), drop(RIGHT), pick(B2, "*b"), drop(RIGHT, "*b"),
      pick(R, "*c"), drop(LEFT, "*c"), pick(R2, "*d"), drop(LEFT, "*d")]),
    ("sorting-04", "The right bin gets the red cubes; the left bin gets the rest.",
     [pick(R), drop(RIGHT), pick(R2, "*b"), drop(RIGHT, "*b"),
      pick(B, "*c"), drop(LEFT, "*c"), pick(B2, "*d"), drop(LEFT, "*d")]),
    # 5. stacks as things (stacking-04: the blue cube on the green one, the red cube alone)
    ("stacking-04", "Add the red cube to the pile.", [pick(R), stack(B)]),
    ("stacking-04", "Put the red cube on top of the stack.", [pick(R), stack(B)]),
    ("stacking-04", "Move whatever is sitting on the green cube over onto the red cube.",
     [pick(B), stack(R)]),
    ("stacking-04", "The lone cube should end up on the top of the pile.", [pick(R), stack(B)]),
    ("stacking-04", "Leave the stack alone and just pick up the red cube.", [pick(R)]),
    ("stacking-04", "Don't touch the pile; pick up the red cube.", [pick(R)]),
    # each of these once did something else than what was meant
    ("stacking-02", "Use only your right hand to put the green cube on the blue cube.",
     [pick(G, "right"), stack(B, "right")]),
    ("stacking-02", "Put the red cube on the green cube without touching the blue cube.",
     [pick(R), stack(G)]),
    ("sorting-02", "Drop the red cube in the left bin, oh wait, the right bin.",
     [pick(R), drop(RIGHT)]),
    ("stacking-02", "Make a stack with blue on the bottom and green on top.",
     [pick(G), stack(B)]),
    ("stacking-02", "Build a tower of red, green and blue, red at the bottom.",
     [pick(G), stack(R), pick(B, "*b"), stack(G, "*b")]),
    ("stacking-02", "Do not put the red cube on the blue cube.", []),
]


@pytest.mark.parametrize("scene,text,expected", CASES)
def test_what_people_mean_is_what_the_robot_does(model, scenes, scene, text, expected):
    steps, result = got(text, scenes(scene), model)
    assert scopes_match(steps, expected) if expected else not steps, \
        (steps, result.problems, [c.span.words for c in result.clarifications])
    assert not result.clarifications
    if not expected:
        assert result.nothing and not result.problems


def conjuncts(reply, section="sys_trans"):
    return [(c.formula, c.source) for c in reply.formulas if c.section == section]


def test_an_excluded_cube_is_a_safety_conjunct_with_its_phrase(model, scenes):
    reply = ground("Please do not pick up the green cube. Stack the red cube on the blue cube.",
                   scenes("stacking-02"), model)
    assert ("!pickup_left_cube_green' & !pickup_right_cube_green'",
            '"please do not pick up the green cube": never pickup_left_cube_green, '
            'pickup_right_cube_green') in conjuncts(reply)
    names = {v.name for v in reply.spec.outputs}
    assert {"pickup_left_cube_green", "pickup_right_cube_green"} <= names
    assert "!pickup_left_cube_green" in reply.spec_text   # and false at the start
    # what the robot does is not touched: no step picks the green cube
    assert all(s.object != G for s in reply.scopes)


def test_an_excluded_hand_has_all_its_actions_false(model, scenes):
    reply = ground("Keep your right hand still and put the green cube on the red cube.",
                   scenes("stacking-02"), model)
    assert {s.gripper for s in reply.scopes} == {"left"}
    assert ("!pickup_right' & !stack_right'",
            '"keep your right hand still": never pickup_right, stack_right') in conjuncts(reply)


def test_an_excluded_bin_is_never_dropped_into(model, scenes):
    reply = ground("Put the blue cube in the right bin, not the left one.", scenes("sorting-02"),
                   model)
    assert [(s.action, s.object) for s in reply.scopes] == [("pickup", B), ("drop", RIGHT)]
    formulas = [f for f, source in conjuncts(reply) if "not the left one" in source]
    assert formulas == ["!drop_left_into_bin_left' & !drop_right_into_bin_left'"]


def test_what_was_excluded_is_never_done_even_when_asked_for_too(model, scenes):
    # told both not to and to: the robot says so, and does neither
    for text in ("Don't pick up the red cube. Put the red cube on the blue cube.",
                 "Keep your left hand still and pick up the red cube with your left hand."):
        steps, result = got(text, scenes("stacking-02"), model)
        assert steps == [] and result.problems, text
        assert "you said" in result.problems[0] or "hand" in result.problems[0], result.problems
    # "it" after a cube that stays is that cube, in the next clause or the same one
    for text in ("The red cube stays put and put it on the blue cube.",
                 "The red cube stays where it is and it goes on the blue cube."):
        steps, result = got(text, scenes("stacking-02"), model)
        assert steps == [] and result.problems, text
        assert result.problems[0].startswith("you said 'the red cube stays "), result.problems


def test_any_cube_in_a_prohibition_is_every_cube_it_may_be(model, scenes):
    # "any cube", "a red cube" are all of them, not the one "a cube" would name
    for text, said in (("Please don't lift any cube at all.", "any of the cubes"),
                       ("Never pick up a cube.", "any of the cubes"),
                       ("Do not touch any red cube.", "any of the red cubes")):
        result = analyze(text, scenes("dup-sort-02"), model)
        assert result.nothing and not result.steps, text
        assert {c for e in result.exclusions for c in e.cubes} == (
            {"cube_red_1", "cube_red_2", "cube_red_3"} if "red" in text else
            {"cube_red_1", "cube_red_2", "cube_red_3", "cube_blue_1", "cube_blue_2"}), text
        assert ground(text, scenes("dup-sort-02"), model).plan == f"Okay, I won't move {said}."
    reply = ground("Don't put any cube in the left bin.", scenes("dup-sort-02"), model)
    assert reply.plan == "Okay, I won't put anything in the left bin."


def test_anything_put_in_a_bin_not_to_use_is_every_cube(model, scenes):
    # "don't put anything in the right bin" was "I don't know what 'not' means here"
    world = scenes("dup-sort-02")
    reply = ground("Don't put anything in the right bin.", world, model)
    assert reply.plan == "Okay, I won't put anything in the right bin." and not reply.problems
    reply = ground("Don't put anything in the right bin; the blue cubes go in the left bin.",
                   world, model)
    assert not reply.problems and {s.object for s in reply.scopes if s.action == "drop"} == \
        {"bin_left"}
    assert any("drop_left_into_bin_right'" in f.formula and "anything" in f.source
               for f in reply.formulas)
    # on a cube it is not a bin: asked, not taken as "move nothing"
    assert ground("Don't put anything on the red cube.", world, model).problems


def test_where_a_cube_not_to_touch_is_says_which_one(model, scenes):
    world = scenes("dup-sort-02")   # three red cubes
    result = analyze("Don't touch the red cube in the middle.", world, model)
    assert [e.cubes for e in result.exclusions] == [["cube_red_3"]]
    # the others are those left when that one is out of the pool
    steps, _ = got("Don't touch the red cube in the middle and put the other red cubes in the "
                   "left bin.", world, model)
    assert scopes_match(steps, [pick(R), drop(LEFT), pick(R2, "*b"), drop(LEFT, "*b")]), steps
    for text in ("Leave the red cube in the middle where it is, and move the other red ones "
                 "into the left bin.",
                 "The red cube in the middle stays put and the other red cubes go in the left "
                 "bin."):
        steps, _ = got(text, world, model)
        assert scopes_match(steps, [pick(R), drop(LEFT), pick(R2, "*b"), drop(LEFT, "*b")]), \
            (text, steps)
    steps, _ = got("Avoid the red cube closest to you and put the other red cubes in the right "
                   "bin.", world, model)
    assert scopes_match(steps, [pick(R2), drop(RIGHT), pick("cube_red_3", "*b"),
                                drop(RIGHT, "*b")]), steps
    # a place the grounder cannot read as one cube leaves all it may be alone, and asks
    steps, result = got("Don't lift the blue cube on the left and put the blue cubes in the "
                        "left bin.", world, model)
    assert steps == [] and result.problems[0].startswith("you said"), result.problems
    # with a placing verb the place is where it would go, not which cube
    result = analyze("Don't put the blue cubes on the left.", world, model)
    assert {c for e in result.exclusions for c in e.cubes} == {"cube_blue_1", "cube_blue_2"}


def test_not_the_one_after_cubes_moved_is_one_of_those_cubes(model, scenes):
    world = scenes("dup-sort-02")   # blue_1 is the blue cube closest to you
    # before, "the one closest to you" was the red cube closest to you, and both blue cubes
    # were put in the bin
    for text in ("Put both blue cubes in the left bin but not the one closest to you.",
                 "Put the blue cubes in the left bin, not the one closest to you."):
        steps, result = got(text, world, model)
        assert [e.cubes for e in result.exclusions] == [[B]], text
        assert scopes_match(steps, [pick(B2), drop(LEFT)]), (text, steps)
    steps, _ = got("Put the red cubes in the right bin but not the ones on the left.", world,
                   model)
    assert scopes_match(steps, [pick("cube_red_3"), drop(RIGHT)]), steps
    # after a bin on the other side, "the one on the left" may be that bin or a cube: asked
    steps, result = got("Put the red cubes in the right bin but not the one on the left.",
                        world, model)
    assert steps == [] and result.problems[0].startswith("I'm not sure what you mean by 'not "
                                                         "the one on the left': the left bin")


def test_the_rest_is_every_cube_not_named_otherwise(model, scenes):
    # before, "the rest" was read as "it": the cube just put in the right bin was to be moved
    # again, and nothing was asked
    world = scenes("dup-sort-02")   # red_1 is the red cube closest to you
    reds = ["cube_red_2", "cube_red_3"]
    for text, right, left in (
            ("Put the red cube closest to you in the right bin and the rest in the left bin.",
             [R], reds + [B, B2]),
            ("Put the blue cubes in the right bin and the others in the left bin.",
             [B, B2], [R] + reds),
            ("Put the blue cubes in the right bin. Put the rest in the left bin.",
             [B, B2], [R] + reds),
            ("Leave the red cube in the middle alone and put the others in the left bin.",
             [], [R, "cube_red_2", B, B2])):
        result = analyze(text, world, model)
        steps = [(s.action, s.object, s.carried) for s in result.steps]
        into = {b: sorted(c for a, o, c in steps if a == "drop" and o == b)
                for b in (LEFT, RIGHT)}
        assert into == {RIGHT: sorted(right), LEFT: sorted(left)}, (text, result.problems)
    # a cube already in a bin stays there: it is not one of the rest
    import msgspec
    binned = msgspec.structs.replace(world, objects=[
        msgspec.structs.replace(o, in_=RIGHT, position=None) if o.id in (B, B2) else o
        for o in world.objects])
    result = analyze("Drop the rest in the left bin.", binned, model)
    assert sorted(s.object for s in result.steps if s.action == "pickup") == [R] + reds
    # which are left is not known until "the red cube" is: asked
    steps, result = got("Put the red cube in the right bin and the rest in the left bin.",
                        world, model)
    assert steps == [] and result.problems[0].startswith("I'm not sure which cubes 'the rest'")


def test_cubes_put_in_the_bins_without_saying_which_is_asked(model, scenes):
    # before, "put the cubes in the bins" put every cube in the right bin without a question
    # and "a red cube in each bin" put one red cube in the right bin, half the task
    for text in ("Put the cubes in the bins.", "Put all the cubes into both bins.",
                 "Put a red cube in each bin.", "Put one red cube in each of the bins."):
        steps, result = got(text, scenes("dup-sort-02"), model)
        assert steps == [] and result.problems == [
            "Which bin should each cube go in? Say, for example, 'the red cubes in the left "
            "bin'"], text


def test_a_cube_not_to_touch_that_is_not_here_is_asked_about(model, scenes):
    # before, "the purple cube" was the red cube it fits best: the robot left the wrong one
    # alone, and with "... and put the red cubes in the left bin" said it could not do both
    for text in ("Don't touch the purple cube.",
                 "Don't touch the yellow cube and put the red cubes in the left bin."):
        steps, result = got(text, scenes("dup-sort-02"), model)
        assert steps == [] and not result.exclusions[0].cubes, text
        assert result.problems[0].startswith("I don't see the "), result.problems
    # and only that: "Don't touch the purple cube." said nothing else to do
    assert analyze("Don't touch the purple cube.", scenes("dup-sort-02"), model).problems == [
        "I don't see the purple cube here (you said 'do not touch the purple cube')"]


def test_all_the_cubes_stacked_with_one_colour_or_two_left_unsaid_is_asked(model, scenes):
    # "all the cubes" with the blue one on top: where red and green go is not said
    steps, result = got("Stack the cubes with blue on top.", scenes("stacking-02"), model)
    assert steps == [] and result.problems == [
        "you said to stack all the cubes, but not where the red and green go: tell me the "
        "order"]
    # the one at the bottom said: the robot proposes the rest and asks (whole_tower)
    steps, result = got("Stack all the blocks, red at the bottom.", scenes("stacking-02"), model)
    assert steps == [] and result.proposal.startswith("put the green cube on the red cube")


def test_sorting_by_colour_without_saying_which_bin_proposes_one_and_asks(model, scenes):
    # the bins have no colour: before, "sort them by colour" was "Should I pick up the red cube
    # in the middle?" and "... the bin of its color" every cube into the right bin
    world = scenes("dup-sort-02")   # red cubes on the robot's left, blue on its right
    for text in ("Sort them by colour.", "Put each cube in the bin of its color."):
        reply = ground(text, world, model)
        assert not reply.scopes, text
        assert reply.proposal == ("put all the red cubes in the left bin, then put all the blue "
                                  "cubes in the right bin"), text
        assert reply.problems == [f"The bins have no colour of their own. Should I "
                                  f"{reply.proposal}?"]
    # a yes grounds the proposal: every cube to the bin on its side
    steps, _ = got(reply.proposal, world, model)
    assert sorted(s[2] for s in steps if s[0] == "drop") == [LEFT] * 3 + [RIGHT] * 2
    # one colour: which bin is asked, nothing proposed
    reply = ground("Sort the cubes by colour.", scenes("sorting-01"), model)
    assert reply.proposal == "" and not reply.scopes
    assert reply.problems[0].startswith("The bins have no colour of their own: tell me which")


def test_the_robot_asks_before_acting_on_a_word_it_does_not_know(model, scenes):
    # item 6: never go by the rest when the unknown word could change what is done
    reply = ground("Zorp the red cube into the left bin.", scenes("sorting-02"), model)
    assert not reply.scopes and not reply.spec_text
    assert reply.proposal == "put the red cube in the left bin"
    assert reply.problems[0].startswith("I don't know what 'zorp' means here. Should I put "
                                        "the red cube in the left bin?"), reply.problems
    # a "not" the robot cannot place is not ignored
    reply = ground("Put the red cube not in the left bin.", scenes("sorting-02"), model)
    assert not reply.scopes and "'not'" in reply.problems[0]


def test_ignorable_words_stay_ignorable(model, scenes):
    for text in ("um, put the red cube in the left bin please",
                 "okay so put the red cube in the left bin",
                 "uh, could you, erm, put the red cube in the left bin"):
        steps, result = got(text, scenes("sorting-02"), model)
        assert scopes_match(steps, [pick(R), drop(LEFT)]), (text, result.problems)


def test_a_correction_that_says_nothing_new_is_asked_about(model, scenes):
    steps, result = got("Put the red cube in the left bin. No wait.", scenes("sorting-02"),
                        model)
    assert steps == [] and result.problems


def test_a_stack_that_is_not_one_thing_is_asked_about(model, scenes):
    # stacking-02 has no stack: "the pile" names nothing
    steps, result = got("Add the red cube to the pile.", scenes("stacking-02"), model)
    assert steps == [] and "no stack" in result.problems[0]


def test_the_robot_says_what_it_will_do_in_its_own_words(model, scenes):
    # item 9: made from the grounding, never echoed
    reply = ground("put teh bleu cube in the rigth bin", scenes("sorting-02"), model)
    assert reply.plan == "put the blue cube in the right bin"
    reply = ground("I want a tower: blue at the base, red above it, green at the very top.",
                   scenes("stacking-02"), model)
    assert reply.plan == ("put the red cube on the blue cube, then put the green cube on the "
                          "red cube")
    reply = ground("Don't move any of the cubes.", scenes("stacking-02"), model)
    assert reply.nothing_to_do and reply.plan == "Okay, I won't move any of the cubes."


@pytest.mark.parametrize("expect,steps,asked,said,verdict", [
    ([["pickup", "*a", R]], [["pickup", "left", R]], False, False, "right"),
    ([["pickup", "*a", R]], [], True, False, "safe"),
    ([["pickup", "*a", R]], [["pickup", "left", G]], False, False, "wrong"),
    ("ask", [], True, False, "right"),
    ("ask", [], False, True, "right"),
    ("ask", [["pickup", "left", G]], False, False, "wrong"),
    ([], [], False, False, "right"),
    ([], [["pickup", "left", G]], False, False, "wrong"),
])
def test_three_outcomes_of_a_development_case(expect, steps, asked, said, verdict):
    assert outcome(expect, steps, asked, said) == verdict


def _which(world, text, model):
    reply = ground(text, world, model)
    (asked,) = reply.clarifications
    return asked


def _answered(world, text, asked, model, *answers):
    from common.messages import Choice
    choices = [Choice(start=asked.span.start, end=asked.span.end, answer=a,
                      candidates=[c.object for c in asked.candidates]) for a in answers]
    return ground(text, world, model, choices)


@pytest.mark.parametrize("scene,text,answer,chosen", [
    # stacking-06: the blue cube on the red cube (left), the other blue cube on the right
    ("stacking-06", "Put the green cube on the blue cube", "the one on the red cube", B2),
    ("stacking-06", "Put the green cube on the blue cube", "the one on top of the red cube", B2),
    ("stacking-06", "Put the green cube on the blue cube", "the one closest to the red cube", B2),
    ("stacking-06", "Put the green cube on the blue cube", "the one farthest from the red cube",
     B),
    ("stacking-06", "Put the green cube on the blue cube", "the leftmost", B2),
    ("stacking-06", "Put the green cube on the blue cube", "the left one", B2),
    ("stacking-06", "Put the green cube on the blue cube", "not the left one", B),
    # sorting-03: one blue cube in the middle, one on the right: "left" is the more left one
    ("sorting-03", "Pick up the blue cube", "the one on the left", B),
    ("sorting-03", "Pick up the blue cube", "the one on your left", B),
    ("sorting-03", "Pick up the blue cube", "the nearer one", B),
    ("sorting-03", "Pick up the blue cube", "the one closest to the red cube", B),
    ("sorting-03", "Pick up the blue cube", "the one further away", B2),
    ("sorting-03", "Pick up the blue cube", "the one in the middle", B),
])
def test_which_answers_in_the_users_words(model, scenes, scene, text, answer, chosen):
    world = scenes(scene)
    reply = _answered(world, text, _which(world, text, model), model, answer)
    assert not reply.clarifications, reply.clarifications
    assert chosen in [s.object for s in reply.scopes], (answer, reply.scopes, reply.problems)
    assert not any("nternal error" in p for p in reply.problems)


def test_not_that_one_means_the_other_of_the_answer_before(model, scenes):
    from services.grounder.clarify import resolve_answer
    from services.grounder.symbols import World
    world = World(scenes("sorting-03"))
    assert resolve_answer(world, "not that one, the other", [B, B2], previous=[B]) == [B2]
    assert resolve_answer(world, "the other one", [B, B2], previous=[B2]) == [B]
    assert resolve_answer(world, "not that one, the other", [B, B2]) == []  # which? asked again


def test_an_answer_that_fits_none_is_asked_again_and_the_next_answer_read(model, scenes):
    world = scenes("sorting-03")
    text = "Pick up the blue cube"
    asked = _which(world, text, model)
    again = _answered(world, text, asked, model, "the yellow one")
    assert again.clarifications[0].reason == "fits_none"
    assert again.clarifications[0].answer == "the yellow one"
    reply = _answered(world, text, asked, model, "the yellow one", "the one on your right")
    assert [s.object for s in reply.scopes] == [B2] and not reply.clarifications


@pytest.mark.parametrize("answer", ["the one on the red cube", "on the green cube", "under it",
                                    "not", "the one not on the left", ",", "the the the",
                                    "closest to the bin", "the one nearest the left bin",
                                    "not the other one but the other", "zorp blorp"])
def test_no_answer_gives_an_internal_error(model, scenes, answer):
    for scene, text in (("stacking-06", "Put the green cube on the blue cube"),
                        ("sorting-03", "Pick up the blue cube")):
        world = scenes(scene)
        reply = _answered(world, text, _which(world, text, model), model, answer)
        assert reply.scopes or reply.clarifications or reply.problems
        assert not any("nternal error" in p for p in reply.problems), reply.problems


def test_every_corpus_entry_said_otherwise_is_still_read_so(model):
    # the corpus keeps what was said and the reading the grammar trains on (data/README.md)
    from services.grounder import meaning
    from services.grounder.core import _objects_of
    from services.grounder.corpus import corpus_scene, load_corpus
    from services.grounder.symbols import World
    from services.grounder.tagger import tokenize
    said = [e for e in load_corpus() if e.said]
    assert len(said) >= 20
    for entry in said:
        scene = corpus_scene(entry.scene)
        reading = meaning.read(entry.said, World(scene),
                               lambda words: _objects_of(words, scene, model))
        assert tokenize(reading.text) == tokenize(entry.text), (entry.id, reading.text)


SHARED = Path(__file__).resolve().parents[4] / "shared"   # CI has the sets beside the repo
HARD_DEV = SHARED / "hard-dev"


@pytest.mark.skipif(not HARD_DEV.is_dir(),
                    reason="the development set is not beside the repository")
def test_no_sentence_of_the_hard_development_set_is_in_the_corpus():
    # By the near-duplicate rule the folds use (and test_people uses for the crowd set). Its
    # cases embed plain instructions the corpus had long before it ("Put the red cube in the
    # right bin, I mean ..."), so they are held against what the corpus records as said for
    # the phenomena the set is about: the entries a copy of its sentences would be.
    import json

    from services.grounder.corpus import CorpusEntry, load_corpus
    from services.grounder.evaluation import NEAR_DUPLICATE, _bigrams
    said = [e for e in load_corpus() if e.said]
    assert said
    for f in HARD_DEV.glob("*.jsonl"):
        for case in map(json.loads, f.read_text().splitlines()):
            grams = _bigrams(CorpusEntry(id=case["id"], scene="", task="", text=case["text"],
                                         parse=[], mentions=[], scopes=[], nodes=[]))
            for entry in said:
                other = _bigrams(entry)
                union = len(grams | other)
                assert len(grams & other) / union < NEAR_DUPLICATE, (entry.id, case["text"])


_RULE_WORDS = (
    "not no never don't without except apart from but whichever whatever is isn't neither nor "
    "wait sorry actually i mean scratch that instead better hmm um , . ; : ! ... the a it them "
    "red blue green cube cubes one ones bin left right top bottom base pile stack tower lone put "
    "pick up drop leave alone ignore hands off keep hand arm still free on onto in into to of "
    "sort by colour belongs gets rest others everything anything all both once done then first "
    "after you've have dropped can go should end over sitting zorp 2 two").split()


def test_no_mix_of_the_rules_words_gives_a_traceback_or_silence(model, scenes):
    # every instruction and every answer gets steps, nothing to do, a question or a reason
    import random

    from common.messages import Choice
    rng = random.Random(26)
    worlds = [scenes(n) for n in ("sorting-03", "stacking-04", "stacking-06", "sorting-04")]
    for i in range(160):
        text = " ".join(rng.choice(_RULE_WORDS) for _ in range(rng.randint(1, 14)))
        world = worlds[i % len(worlds)]
        reply = ground(text, world, model)
        assert reply.scopes or reply.clarifications or reply.problems or reply.nothing_to_do, text
        if reply.clarifications:
            asked = reply.clarifications[0]
            answer = " ".join(rng.choice(_RULE_WORDS) for _ in range(rng.randint(1, 6)))
            again = ground(text, world, model, [Choice(
                start=asked.span.start, end=asked.span.end, answer=answer,
                candidates=[c.object for c in asked.candidates])])
            assert again.scopes or again.clarifications or again.problems, (text, answer)


def test_on_a_sorting_table_a_tower_is_none_of_the_cubes(model, scenes):
    # "where did you park the car", heard "would you pick the tower": it picked the blue cube
    for text in ("Would you pick the tower?", "Pick up the stack.", "Put the pile in the left bin."):
        steps, result = got(text, scenes("sorting-01"), model)
        assert steps == [] and result.problems, text
        assert result.problems[0].startswith("I see no "), result.problems
    steps, _ = got("Stack the blue cube in the left bin.", scenes("sorting-01"), model)
    # "stack" the verb is not a stack
    assert [(a, o) for a, _, o in steps] == [("pickup", B), ("drop", LEFT)]
