"""A common English word is not read as the lexicon word one letter away: "stuck" is not
"stack", "tube" not "cube", "sight" not "right" (before, "the lid is stuck" asked which cube
'stuck' meant, and "put the tube in the left bin" which cube 'the tube' was); typos still are."""

from __future__ import annotations

import pytest

from services.grounder.english import is_common
from services.grounder.tagger import spelling_match
from services.grounder.tests.steps import steps_of


@pytest.mark.parametrize("word", ["stuck", "tube", "sight", "fight", "form", "pen", "pot",
                                  "bed", "tip", "cab", "pill"])
def test_a_common_word_is_not_a_typo(word):
    assert is_common(word) and spelling_match(word) is None


@pytest.mark.parametrize("typo, meant", [("bleu", "blue"), ("blok", "block"), ("leff", "left"),
                                         ("cubr", "cube"), ("rigth", "right"), ("pik", "pick"),
                                         ("rigt", "right")])
def test_a_typo_is_still_read_as_the_word_meant(typo, meant):
    assert not is_common(typo) and spelling_match(typo) == meant


def test_an_unknown_common_word_is_said_not_guessed(scenes, model):
    steps, result = steps_of("The lid is stuck, so put the red cube in the left bin.",
                             scenes("sorting-02"), model)
    assert not result.clarifications, [c.span for c in result.clarifications]
    # asked about ("Should I put the red cube in the left bin?"), the word named
    assert any("'stuck'" in p for p in result.problems), result.problems
    assert steps == [] and result.proposal == "put the red cube in the left bin"
    steps, result = steps_of("Put the tube in the left bin.", scenes("sorting-02"), model)
    assert not result.clarifications and "I don't know the word 'tube'" in result.problems
    assert not any(action == "pickup" for action, _, _ in steps)
