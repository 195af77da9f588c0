"""What people type: case, punctuation, misspellings, politeness, and bad input of every kind."""

import time

import pytest

from services.grounder.core import ground
from services.grounder.tagger import tag, tokenize

SORT = [("pickup", "right", "cube_blue_1"), ("drop", "right", "bin_right")]


def _scopes(reply):
    return [(s.action, s.gripper, s.object) for s in reply.scopes]


@pytest.mark.parametrize("text", [
    "Pick up the blue cube and drop it in the right bin.",
    "PICK UP THE BLUE CUBE AND DROP IT IN THE RIGHT BIN",
    "pick up the blue cube, and drop it in the right bin!!!",
    "Please pick up the blue cube and then drop it in the right bin, thanks.",
    "pick up the bleu cube and drop it in the rihgt bin",
    "Could you please pick up the blue block? Then drop it in the right bin.",
])
def test_variants_of_one_instruction(model, scenes, text):
    assert _scopes(ground(text, scenes("sorting-02"), model)) == SORT


def test_misspelt_words_are_read_by_spelling_and_never_dropped():
    tokens = tag(tokenize("grabb teh bleu cubr zorp"))
    assert [t.word for t in tokens] == ["grab", "the", "blue", "cube", "zorp"]
    assert tokens[-1].how == "unknown" and tokens[-1].tags == ["FW"]


def test_unknown_word_is_reported(model, scenes):
    reply = ground("pick up the blue cube zorpily quickly and drop it in the right bin xqzt",
                   scenes("sorting-02"), model)
    assert any("xqzt" in p for p in reply.problems)


@pytest.mark.parametrize("text", ["", "   ", "🙂🙂🙂", "...", "prends le cube bleu",
                                  "拿起蓝色的方块", "Nimm den blauen Würfel und leg ihn rechts ab"])
def test_bad_input_gets_a_clear_result(model, scenes, text):
    reply = ground(text, scenes("sorting-02"), model)
    assert reply.problems
    assert reply.scopes == [] or all(s.object for s in reply.scopes)


def test_objects_not_on_the_table(model, scenes):
    reply = ground("Pick up the yellow cube and put it in the left bin", scenes("sorting-02"), model)
    assert any("I don't see a yellow cube" in p for p in reply.problems)
    assert reply.scopes == []
    reply = ground("Put the green cube in the left bin", scenes("sorting-02"), model)
    assert any("I don't see a green cube" in p for p in reply.problems)
    reply = ground("Put the red cube in the bin", scenes("stacking-01"), model)
    assert any("I don't see a bin" in p for p in reply.problems)


def test_ten_thousand_characters_is_bounded(model, scenes):
    text = "Pick up the blue cube and drop it in the right bin. " * 200
    started = time.perf_counter()
    reply = ground(text[:10_000], scenes("sorting-02"), model)
    assert time.perf_counter() - started < 10
    assert reply.scopes
    reply = ground("x" * 10_000, scenes("sorting-02"), model)
    assert reply.problems


def test_one_long_sentence_is_bounded(model, scenes):
    text = " and ".join(["pick up the blue cube"] * 300)
    started = time.perf_counter()
    ground(text, scenes("sorting-02"), model)
    assert time.perf_counter() - started < 10
