"""What people mean besides "put X in Y" (issue 26): prohibitions and exclusions, corrections,
towers in order, sorting rules, stacks as things, and asking instead of acting on what was not
understood.

Each sentence of the issue is here, on a built-in scene where it has one reading, beside
phrasings of our own for the same rule. Scopes are compared as in the development sets: a
multiset, ``*a`` any arm (the same letter the same arm).
"""

from __future__ import annotations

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
    # 4. sorting rules: every cube of the colour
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


def test_the_robot_asks_before_acting_on_a_word_it_does_not_know(model, scenes):
    # item 6: never go by the rest when the unknown word could change what is done
    reply = ground("Zorp the red cube into the left bin.", scenes("sorting-02"), model)
    assert not reply.scopes and not reply.spec_text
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
