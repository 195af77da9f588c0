"""Yes and no in the ways people say them; everything else is unclear."""

import pytest

from services.dialog.answers import answer_words_only, cancels, classify

YES = ["yes", "Yes.", "yeah", "Yeah!", "yep", "sure", "Sure thing", "it will", "It will.",
       "of course", "Of course!", "yes it will", "yes, please", "ok", "okay", "absolutely",
       "uh, yes", "I think so", "correct", "yes it will stay there",
       # a negation inside a yes
       "why not", "Sure, why not.", "no problem", "not a problem", "I don't see why not"]
NO = ["no", "No.", "nope", "nah", "it won't", "It will not.", "I will not", "I won't",
      "of course not", "no way", "never", "no, it will not", "definitely not", "not really"]
UNCLEAR = ["", "   ", "maybe", "I don't know", "not sure", "yes and no", "hmm",
           "pick up the red cube", "put it in the right bin", "what is a block", "perhaps",
           "it might", "blue", "no yes"]


@pytest.mark.parametrize("text", YES)
def test_yes(text):
    assert classify(text) == "yes"


@pytest.mark.parametrize("text", NO)
def test_no(text):
    assert classify(text) == "no"


@pytest.mark.parametrize("text", UNCLEAR)
def test_unclear(text):
    assert classify(text) == "unclear"


CANCELS = ["never mind", "Never mind.", "oh, never mind then", "nevermind", "forget it",
           "Forget about it!", "cancel", "nothing", "neither", "none of them", "stop",
           "no thanks", "I changed my mind", "just forget it, please"]
CHOOSES = ["the one on your left", "the left one", "no", "yes", "left",
           "never mind the blue one, take the red one", "the one that is not in the bin",
           "nothing on it", "okay", ""]


@pytest.mark.parametrize("text", CANCELS)
def test_calling_it_off(text):
    assert cancels(text)


@pytest.mark.parametrize("text", CHOOSES)
def test_an_answer_to_a_which_question_is_not_calling_it_off(text):
    assert not cancels(text)


@pytest.mark.parametrize("text", ["no it will", "Yes, it won't.", "I don't know", "no yes",
                                  "it will not", "sure not"])
def test_an_unclear_reply_of_answer_words_is_told_from_something_said_instead(text):
    assert answer_words_only(text)


@pytest.mark.parametrize("text", ["pick up the red cube", "no, put it in the left bin",
                                  "the right in the", "what time is it", "", "blue"])
def test_something_said_instead_of_an_answer_is_not_made_of_answer_words(text):
    assert not answer_words_only(text)
