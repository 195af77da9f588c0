"""How people phrase instructions, and asking when a phrase fits several objects.

Each sentence is grounded on a scene where it has one reading (or, where it has several, the
grounder asks). The development set of real people's instructions, where CI has it beside the
repository, is scored too and must stay out of the training corpus.
"""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest

from common.messages import Choice
from common.scenes import load_scene
from services.grounder.core import analyze, ground
from services.grounder.corpus import load_corpus
from services.grounder.evaluation import NEAR_DUPLICATE, _bigrams, score_dev

SCENES = Path(__file__).resolve().parents[3] / "tests" / "scenes"
DEV = Path(__file__).resolve().parents[4] / "shared" / "crowd-dev"
TWO_BLUE = load_scene(str(SCENES / "two-blue-stacking.json"))
TWO_BLUE_SORT = load_scene(str(SCENES / "two-blue-sorting.json"))


def steps(text, scene, model, choices=()):
    result = analyze(text, scene, model, choices)
    return [(s.action, s.arm, s.object) for s in result.steps], result


@pytest.mark.parametrize("text,expected", [
    ("remove thered block", [("pickup", "right", "cube_red_1")]),
    ("Pickup the left-most cube", [("pickup", "right", "cube_blue_1")]),
    ("get rid of the right most block", [("pickup", "right", "cube_blue_2")]),
    ("grab the block in front of you", [("pickup", "right", "cube_red_1")]),
    ("lift the block farthest away from you", [("pickup", "right", "cube_green_1")]),
    ("Could you please take the cube that is farthest from you?",
     [("pickup", "right", "cube_green_1")]),
    ("you now want to remove the red block", [("pickup", "right", "cube_red_1")]),
    ("Use your left arm to pick up the green cube", [("pickup", "left", "cube_green_1")]),
    ("With your left hand, take the red cube", [("pickup", "left", "cube_red_1")]),
    ("then a red one on the green one", [("pickup", "right", "cube_red_1"),
                                         ("stack", "right", "cube_green_1")]),
    ("Remove green and red block.", [("pickup", "right", "cube_green_1"),
                                     ("pickup", "left", "cube_red_1")]),
])
def test_real_phrasing_on_one_reading(model, text, expected):
    got, result = steps(text, TWO_BLUE, model)
    assert got == expected, (result.problems, result.clarifications)


BOTH_SIDES = load_scene(str(SCENES / "blue-both-sides.json"))
TWO_RED = load_scene(str(SCENES / "two-red-stacking.json"))


@pytest.mark.parametrize("scene,text,expected", [
    # ordinals counted from a side
    ("rows-sort-02", "pick up the third red cube from the right", ["cube_red_2"]),
    ("rows-sort-02", "grab the 2nd red block counting from your left", ["cube_red_2"]),
    (BOTH_SIDES, "take the second blue cube from the right", ["cube_blue_3"]),
    # superlatives, alone and composed with a side: the right ones, then the nearest
    (BOTH_SIDES, "pick up the closest blue cube", ["cube_blue_1"]),
    (BOTH_SIDES, "pick up the nearest blue cube on your right", ["cube_blue_2"]),
    (BOTH_SIDES, "grab the blue block that is farthest from you", ["cube_blue_3"]),
    # measured from another object, and narrowed by a later sentence
    (BOTH_SIDES, "take the cube nearest the left bin", ["cube_red_1"]),
    (BOTH_SIDES, "take the cube nearest the left bin. it's the blue one.", ["cube_blue_1"]),
    (BOTH_SIDES, "lift the blue cube that is furthest from the red cube", ["cube_blue_2"]),
    # the bottom of a stack, and what rests on what
    ("tower-stack-01", "lift the lowest cube", ["cube_green_1"]),
    ("tower-stack-01", "pick up the bottom block", ["cube_green_1"]),
    ("tower-stack-01", "take the cube which is sitting on the green one", ["cube_blue_1"]),
    ("tower-stack-01", "grab the block on top of the green cube", ["cube_blue_1"]),
    # a row's middle one; "right in front of" is exactly in front
    ("rows-sort-03", "take the middle blue cube", ["cube_blue_2"]),
    ("front-sort-01", "grab the block right in front of you", ["cube_blue_1"]),
])
def test_composed_references_pick_the_one_meant(model, scenes, scene, text, expected):
    world = scenes(scene) if isinstance(scene, str) else scene
    got, result = steps(text, world, model)
    assert [o for action, _, o in got if action == "pickup"] == expected, \
        (result.problems, result.clarifications)


@pytest.mark.parametrize("scene,text,expected", [
    # colour words alone name cubes
    (TWO_RED, "put green on the left red", [("pickup", "right", "cube_green_1"),
                                             ("stack", "right", "cube_red_1")]),
    # "after that" and "hey robot" are no objects to ask about
    ("stacking-02", "Stack the green cube on the red cube, and after that the blue cube on the "
                    "green cube.", [("pickup", "right", "cube_green_1"),
                                    ("stack", "right", "cube_red_1"),
                                    ("pickup", "right", "cube_blue_1"),
                                    ("stack", "right", "cube_green_1")]),
    ("sorting-02", "hey robot, grab the blue cube and drop it in the right bin",
     [("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]),
    # "the other one" and "the last" are the ones not dealt with yet, of the kind said before
    ("sorting-03", "Put the blue cube on your right into the right bin, then the other one "
                   "into the same bin.", [("pickup", "right", "cube_blue_2"), ("drop", "right", "bin_right"),
                            ("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]),
    ("sorting-04", "Move the rightmost blue block to the right bin. After that move the last "
                   "blue block to the same bin.",
     [("pickup", "right", "cube_blue_2"), ("drop", "right", "bin_right"),
      ("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]),
    # a thing said to go somewhere is put there
    ("sorting-03", "first grab the red one and throw it in the left bin, then both blue ones go "
                   "in the right bin",
     [("pickup", "left", "cube_red_1"), ("drop", "left", "bin_left"),
      ("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right"),
      ("pickup", "right", "cube_blue_2"), ("drop", "right", "bin_right")]),
    ("sorting-02", "the red cube goes in the left bin",
     [("pickup", "left", "cube_red_1"), ("drop", "left", "bin_left")]),
    # "do the same with", requests and wishes, a same-colour source and target
    ("sorting-02", "Put the red cube in the left bin and do the same with the blue cube",
     [("pickup", "left", "cube_red_1"), ("drop", "left", "bin_left"),
      ("pickup", "left", "cube_blue_1"), ("drop", "left", "bin_left")]),
    ("sorting-02", "Could you please put the blue cube in the right bin?",
     [("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]),
    ("sorting-02", "can you put the red cube in the left bin",
     [("pickup", "left", "cube_red_1"), ("drop", "left", "bin_left")]),
    ("sorting-02", "I want the red cube in the left bin",
     [("pickup", "left", "cube_red_1"), ("drop", "left", "bin_left")]),
    ("stacking-02", "you now want to remove the center block", [("pickup", "right",
                                                                 "cube_green_1")]),
    ("rows-stack-01", "put a green cube on the far green cube",
     [("pickup", "right", "cube_green_1"), ("stack", "right", "cube_green_3")]),
])
def test_real_phrasing_of_whole_instructions(model, scenes, scene, text, expected):
    world = scenes(scene) if isinstance(scene, str) else scene
    got, result = steps(text, world, model)
    assert got == expected, (result.problems, result.clarifications)


RED_LEFT = [("pickup", "left", "cube_red_1"), ("drop", "left", "bin_left")]
BLUE_RIGHT = [("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]
# tower-stack-02: the blue cube on the right onto the closest cube, then the other blue cube
# onto the green cube (TOWER_OTHER; onto the same closest cube is refused: test_coverage.py)
_TOWER_FIRST = [("pickup", "right", "cube_blue_2"), ("stack", "right", "cube_red_2")]
TOWER_OTHER = _TOWER_FIRST + [("pickup", "right", "cube_blue_1"),
                              ("stack", "right", "cube_green_1")]


@pytest.mark.parametrize("scene,text,expected", [
    # the robot addressed before a request, with or without the comma
    ("sorting-04", "Hey robot, could you put both red cubes in the left bin?",
     RED_LEFT + [("pickup", "left", "cube_red_2"), ("drop", "left", "bin_left")]),
    ("sorting-04", "hey robot could you put both red cubes in the left bin",
     RED_LEFT + [("pickup", "left", "cube_red_2"), ("drop", "left", "bin_left")]),
    # the words around a request: none is a word the robot does not know
    ("sorting-02", "Go ahead and drop the red cube in the left bin.", RED_LEFT),
    ("sorting-02", "ok so put the blue cube in the right bin", BLUE_RIGHT),
    ("sorting-02", "You have to put the red cube in the left bin", RED_LEFT),
    ("sorting-02", "Would you mind putting the blue cube in the right bin?", BLUE_RIGHT),
    ("sorting-02", "It would be great if you could drop the red cube in the left bin", RED_LEFT),
    ("sorting-02", "put the red cube in the left bin and the blue cube in the right bin as "
                   "well", RED_LEFT + BLUE_RIGHT),
    # "off"/"from" another cube: the one resting on it, nothing to ask
    ("stacking-05", "take the red cube off the blue one", [("pickup", "right", "cube_red_1")]),
    ("stacking-05", "remove the red block from the blue block",
     [("pickup", "right", "cube_red_1")]),
    # "it" for a bin talked about while waiting for it
    ("sorting-05", "Take the blue cube, wait until the right bin opens, then drop the cube in it",
     BLUE_RIGHT),
    ("sorting-05", "Grab the blue cube. Wait for the right bin to open, then put the cube in it.",
     BLUE_RIGHT),
    # "the same bin": the bin said last
    ("sorting-03", "Put the red cube in the left bin, then the blue cube on your right in the "
                   "right bin and the other blue cube in the same bin",
     RED_LEFT + [("pickup", "right", "cube_blue_2"), ("drop", "right", "bin_right"),
                 ("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]),
    # every cube, everything, a wish, the pace said
    ("sorting-02", "please put every cube in the left bin",
     [("pickup", "left", "cube_blue_1"), ("drop", "left", "bin_left")] + RED_LEFT),
    ("sorting-02", "put everything in the right bin",
     BLUE_RIGHT + [("pickup", "right", "cube_red_1"), ("drop", "right", "bin_right")]),
    ("sorting-02", "I'd like the blue cube in the right bin", BLUE_RIGHT),
    ("sorting-04", "move the blue cubes to the right bin, one at a time",
     BLUE_RIGHT + [("pickup", "right", "cube_blue_2"), ("drop", "right", "bin_right")]),
    # the hand said in a clause of its own ("to" left out, or a sentence before)
    ("sorting-02", "use your left hand pick up the blue cube and drop it into the right bin",
     [("pickup", "left", "cube_blue_1"), ("drop", "left", "bin_right")]),
    ("sorting-02", "Use your right hand. Put the red cube in the left bin.",
     [("pickup", "right", "cube_red_1"), ("drop", "right", "bin_left")]),
    # three cubes picked up and then put away: two hands cannot hold them all at once
    ("dup-sort-02", "Pick up the red cubes and put them in the left bin",
     [step for cube in ("cube_red_1", "cube_red_2", "cube_red_3")
      for step in (("pickup", "left", cube), ("drop", "left", "bin_left"))]),
    ("dup-sort-02", "with your right hand pick up the red cubes and put them in the left bin",
     [step for cube in ("cube_red_1", "cube_red_2", "cube_red_3")
      for step in (("pickup", "right", cube), ("drop", "right", "bin_left"))]),
    # "do the same with ..., dropping it ...": the repeated steps go where the participle says
    ("sorting-02", "Put the red cube in the left bin, then do the same with the blue cube, "
                   "dropping it in the right bin", RED_LEFT + BLUE_RIGHT),
    # "do the same with X" said without the comma, with its own clause for where X goes, as
    # "that", or as "repeat"
    ("tower-stack-02", "grab the blue cube on your right put it on the closest cube then do the "
                       "same with the other blue cube put it on the green cube", TOWER_OTHER),
    ("tower-stack-02", "Grab the blue cube on your right. Put it on the closest cube. Then do "
                       "that with the other blue cube: put it on the green cube.", TOWER_OTHER),
    # waiting for a bin to open: said many ways, and "drop it in" into the bin just named
    ("lid-sort-01", "Take the red cube. As soon as the left bin opens, drop it in.", RED_LEFT),
    ("lid-sort-01", "grab the red cube, hold it until the left bin opens and then drop it in "
                    "there", RED_LEFT),
    ("lid-sort-01", "wait till the left bin opens then drop the red cube in it", RED_LEFT),
    ("lid-sort-01", "hold onto the red cube until the left bin is open, then put it in the left "
                    "bin", RED_LEFT),
    ("lid-sort-01", "the left bin opens later: wait for it before you drop the red cube in it",
     RED_LEFT),
    # a put with nowhere said, and the next clause saying where ("lift" heard as "put")
    ("stacking-04", "put the red piece and place it on top of the blue piece",
     [("pickup", "right", "cube_red_1"), ("stack", "right", "cube_blue_1")]),
    # "in" a cube is on it ("on" often heard as "in")
    ("stacking-07", "stack the leftmost block in the block in the center",
     [("pickup", "right", "cube_red_1"), ("stack", "right", "cube_green_1")]),
    # a verb of picking with a destination carries the cube there
    ("sorting-02", "take the blue cube to the right bin", BLUE_RIGHT),
    ("sorting-02", "pick up the red cube and take it over to the left bin", RED_LEFT),
    ("sorting-02", "get the red cube into the left bin", RED_LEFT),
    ("sorting-02", "pick the blue cube in the right bin", BLUE_RIGHT),
    ("sorting-02", "pick the blue cube in the bin on the right", BLUE_RIGHT),
    ("front-sort-01", "grab the block in front of you in the right bin",
     [("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]),
    ("stacking-06", "take the green cube onto the red cube",
     [("pickup", "right", "cube_green_1"), ("stack", "right", "cube_red_1")]),
])
def test_requests_are_grounded_without_unknown_words_or_questions(model, scenes, scene, text,
                                                                 expected):
    got, result = steps(text, scenes(scene), model)
    assert (got, result.problems, result.clarifications) == (expected, [], [])


@pytest.mark.parametrize("answer,chosen", [
    ("the one nearest you", "cube_blue_1"), ("the one farthest from you", "cube_blue_3"),
    ("the one on your left", "cube_blue_1"), ("the third one", "cube_blue_2"),
])
def test_an_answer_by_distance_or_rank_picks_among_three(model, answer, chosen):
    reply = ground("Pick up the blue cube", BOTH_SIDES, model)
    (asked,) = reply.clarifications
    assert [c.object for c in asked.candidates] == ["cube_blue_1", "cube_blue_3", "cube_blue_2"]
    choice = Choice(start=asked.span.start, end=asked.span.end, answer=answer,
                    candidates=[c.object for c in asked.candidates])
    reply = ground("Pick up the blue cube", BOTH_SIDES, model, [choice])
    assert [s.object for s in reply.scopes] == [chosen], reply.clarifications


@pytest.mark.parametrize("text", [
    "take the blue cube closest to the right bin", "take the blue cube next to the right bin",
])
def test_a_description_after_a_verb_of_picking_is_no_destination(model, scenes, text):
    got, result = steps(text, scenes("sorting-02"), model)
    assert got == [("pickup", "right", "cube_blue_1")], (result.problems, result.clarifications)


def test_in_a_bin_describes_a_cube_when_a_bin_holds_one(model, scenes):
    # the red cube already in the left bin: "the blue cube in the right bin" is a description
    # (of no cube here), not where to carry the blue cube
    scene = scenes("sorting-02")
    objects = [msgspec.structs.replace(o, in_="bin_left", position=None)
               if o.id == "cube_red_1" else o for o in scene.objects]
    scene = msgspec.structs.replace(scene, objects=objects)
    got, _ = steps("pick the blue cube in the right bin", scene, model)
    assert got == [("pickup", "right", "cube_blue_1")]
    got, _ = steps("take the blue cube to the right bin", scene, model)
    assert got == [("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]


@pytest.mark.parametrize("scene,text,where", [
    ("sorting-02", "put the red cube", "which bin"),
    ("sorting-02", "pick up the red cube and move it", "which bin"),
    ("stacking-06", "take the bottom block and put the green block", "which cube"),
])
def test_a_put_that_says_nowhere_is_reported_not_half_done(model, scenes, scene, text, where):
    # the robot would pick the cube up and hold it: it says what it lacks instead
    got, result = steps(text, scenes(scene), model)
    assert got == []
    assert any("I don't know where to put" in p and where in p for p in result.problems)


def test_a_hand_that_holds_a_cube_picks_up_no_other(model, scenes):
    # "stack all three" says nothing of what goes on what: read as puts, the right hand would
    # pick up twice; an order is proposed instead, on the stack that stands (whole_tower.py)
    _, result = steps("stack all three", scenes("stacking-03"), model)
    assert not result.steps
    assert result.problems == ["I'm not sure in which order to stack them. Should I put the "
                               "green cube on the blue cube?"]
    _, result = steps("Put the red cube and the green cube on the blue cube.",
                      scenes("stacking-02"), model)
    assert not result.steps and any("second cube" in p or "while it holds" in p
                                    for p in result.problems), result.problems


def test_equally_near_cubes_are_asked_about(model, scenes):
    # rows-sort-02: the four red cubes stand in a row at one distance from the robot
    reply = ground("Pick up the nearest red cube on your right", scenes("rows-sort-02"), model)
    assert not reply.scopes
    (asked,) = reply.clarifications
    assert {c.object for c in asked.candidates} == {"cube_red_3", "cube_red_4"}
    assert len({c.description for c in asked.candidates}) == 2
    assert all(c.description.count(c.distinct) == 1 for c in asked.candidates)


def test_a_phrase_that_fits_two_cubes_is_asked_about_with_both_named(model):
    reply = ground("Put the red cube on the blue cube.", TWO_BLUE, model)
    assert not reply.scopes and not reply.spec_text
    (asked,) = reply.clarifications
    assert asked.reason == "ambiguous" and asked.span.words == "the blue cube"
    assert [c.object for c in asked.candidates] == ["cube_blue_1", "cube_blue_2"]  # left first
    assert [c.distinct for c in asked.candidates] == ["on your left", "on your right"]


@pytest.mark.parametrize("answer,chosen", [
    ("the one on your left", "cube_blue_1"), ("the left one", "cube_blue_1"),
    ("the second one", "cube_blue_2"), ("on your right", "cube_blue_2"),
    ("the rightmost", "cube_blue_2"),
])
def test_the_answer_is_grounded_against_the_candidates(model, answer, chosen):
    choice = Choice(start=5, end=8, answer=answer, candidates=["cube_blue_1", "cube_blue_2"])
    got, result = steps("Put the red cube on the blue cube.", TWO_BLUE, model, [choice])
    assert got[-1] == ("stack", "right", chosen), result.clarifications


def test_an_answer_that_fits_none_asks_again(model):
    choice = Choice(start=5, end=8, answer="the green one",
                    candidates=["cube_blue_1", "cube_blue_2"])
    reply = ground("Put the red cube on the blue cube.", TWO_BLUE, model, [choice])
    assert reply.clarifications[0].reason == "fits_none"
    assert reply.clarifications[0].answer == "the green one"


def test_a_reference_to_nothing_said_before_is_asked_about(model):
    reply = ground("put the other one in the left bin", TWO_BLUE_SORT, model)
    assert reply.clarifications and reply.clarifications[0].reason == "no_referent"
    assert not reply.scopes


def test_the_discourse_decides_and_a_later_sentence_refines(model):
    got, _ = steps("Pick up the blue cube on the left. Then put the blue cube on the green one.",
                   TWO_BLUE, model)
    assert ("pickup", "right", "cube_blue_1") in got
    got, result = steps("Take the blue cube. It's the one on the right.", TWO_BLUE, model)
    assert got == [("pickup", "right", "cube_blue_2")], result.clarifications


def test_an_indefinite_never_names_the_cube_it_is_put_on(model):
    got, _ = steps("put a blue cube on the right blue cube", TWO_BLUE, model)
    assert got == [("pickup", "right", "cube_blue_1"), ("stack", "right", "cube_blue_2")]


def test_what_cannot_be_done_is_said_not_asked(model):
    _, result = steps("put the red cube in the left bin and then put it in the right bin",
                      load_scene("sorting-02"), model)
    assert not result.steps and any("a cube in a bin stays there" in p for p in result.problems)
    _, result = steps("put the red cube on the green cube, then pick up the green cube",
                      TWO_BLUE, model)
    assert not result.steps and any("after putting the red cube on it" in p
                                    for p in result.problems)


@pytest.mark.skipif(not DEV.is_dir(), reason="the development set is not beside the repository")
def test_the_development_set_of_real_instructions(model):
    result = score_dev(DEV, model)
    assert result["correct"] >= 58, result["misses"]


@pytest.mark.skipif(not DEV.is_dir(), reason="the development set is not beside the repository")
def test_no_development_sentence_is_in_the_corpus():
    import json

    from services.grounder.corpus import CorpusEntry
    dev = [CorpusEntry(id=c["id"], scene="", task="", text=c["text"], parse=[], mentions=[],
                       scopes=[], nodes=[])
           for f in DEV.glob("*.jsonl") for c in map(json.loads, f.read_text().splitlines())]
    corpus = [_bigrams(e) for e in load_corpus()]
    for entry in dev:
        grams = _bigrams(entry)
        for other in corpus:
            union = len(grams | other)
            assert not union or len(grams & other) / union < NEAR_DUPLICATE, entry.text


def test_a_cube_is_never_put_on_one_that_rests_on_it(model, scenes):
    # stacking-06: one blue cube stands on the red one, the other on the table
    world = scenes("stacking-06")
    for text in ("Put the red cube on the blue cube",
                 "Pick up the red cube and put it on the blue cube"):
        reply = ground(text, world, model)
        assert not reply.clarifications, text
        assert [(s.action, s.object) for s in reply.scopes] == [
            ("pickup", "cube_red_1"), ("stack", "cube_blue_1")], text
    # the green cube could go on either blue cube: asked
    reply = ground("Put the green cube on the blue cube", world, model)
    (asked,) = reply.clarifications
    assert {c.object for c in asked.candidates} == {"cube_blue_1", "cube_blue_2"}
