"""Yes/no answers in the ways people say them.

``classify`` reads one reply to a yes/no question and says ``yes``, ``no`` or ``unclear``. A
negated phrase wins over the affirmative word inside it ("of course not", "I will not"); hedges
("maybe", "I don't know", "not sure") and replies that say both are unclear; so is anything that
is not an answer at all (a new instruction, noise). ``answer_words_only`` tells an unclear reply
made of answer words ("no it will") from one that is something else said instead.

``cancels`` says whether a reply to a "which one do you mean?" question calls the task off
("never mind", "forget it", "neither of them") rather than pick one out; ``resets`` whether an
utterance asks to start over from the conversation's scene ("start over", "reset the table").
"""

from __future__ import annotations

import re
from typing import Literal

Answer = Literal["yes", "no", "unclear"]

# Whole phrases, longest first where one contains another. Matched on word boundaries in the
# normalized reply (lower case, apostrophes dropped: "won't" -> "wont").
HEDGES = (
    "i dont know", "dont know", "i do not know", "not sure", "im not sure", "no idea",
    "not certain", "maybe", "perhaps", "possibly", "probably", "might", "i guess", "who knows",
    "depends", "it depends", "unsure", "hard to say", "sometimes",
)
NO_PHRASES = (
    "of course not", "certainly not", "definitely not", "absolutely not", "surely not",
    "sure not", "not at all", "no way", "it will not", "it wont", "they will not", "they wont",
    "i will not", "i wont", "we will not", "we wont", "it does not", "it doesnt", "i do not",
    "i dont", "do not", "dont", "it cannot", "it cant", "i cannot", "i cant", "will not", "wont",
    "never", "nope", "nah", "no", "negative", "not really", "wrong", "incorrect", "false",
    "please dont", "not",
)
YES_PHRASES = (
    "of course", "yes please", "yes", "yeah", "yea", "yep", "yup", "ya", "sure", "surely",
    "certainly", "definitely", "absolutely", "it will", "they will", "i will", "we will",
    "it does", "i do", "ok", "okay", "alright", "all right", "correct", "right", "affirmative",
    "go ahead", "sounds good", "thats right", "true", "indeed", "fine", "it should", "it can",
    "i can", "please do", "why not", "i think so", "i believe so", "i hope so",
)
# Yes said with a negation in it: read as yes before the negations are looked for ("why not"
# is no "not", "no problem" no "no").
AFFIRMING = ("why not", "i dont see why not", "dont see why not", "no problem",
             "not a problem", "no doubt", "no worries", "no question")
# Words that may come with an answer without changing it ("yes, it will, thanks").
FILLERS = frozenset(
    "a and er erm hmm i im it ill its please robot sir so the thanks thank then think um uh "
    "well will you yes no that is be".split())
MAX_ANSWER_WORDS = 8


def normalize(text: str) -> str:
    """Lower case, apostrophes dropped, everything but letters and digits made a space."""
    text = text.lower().replace("’", "'").replace("'", "")
    return " ".join(re.sub(r"[^a-z0-9]+", " ", text).split())


def _pattern(phrases: tuple[str, ...]) -> re.Pattern[str]:
    ordered = sorted(phrases, key=len, reverse=True)
    return re.compile(r"\b(?:" + "|".join(re.escape(p) for p in ordered) + r")\b")


_AFFIRMING = _pattern(AFFIRMING)
_HEDGE = _pattern(HEDGES)
_NO = _pattern(NO_PHRASES)
_YES = _pattern(YES_PHRASES)


def classify(text: str) -> Answer:
    """``yes``, ``no`` or ``unclear`` for one reply to a yes/no question."""
    words = normalize(text)
    if not words or len(words.split()) > MAX_ANSWER_WORDS or _HEDGE.search(words):
        return "unclear"
    words = _AFFIRMING.sub("yes", words)
    said_no = bool(_NO.search(words))
    rest = _NO.sub(" ", words)
    said_yes = bool(_YES.search(rest))
    if said_no == said_yes:  # both, or neither
        return "unclear"
    # The reply must be an answer and not, say, an instruction that happens to contain "right".
    leftover = [w for w in _YES.sub(" ", rest).split() if w not in FILLERS]
    if len(leftover) > 2:
        return "unclear"
    return "no" if said_no else "yes"


_ANSWER_WORDS = frozenset(
    word for phrase in YES_PHRASES + NO_PHRASES + HEDGES + AFFIRMING for word in phrase.split()
) | FILLERS


def answer_words_only(text: str) -> bool:
    """Whether every word of ``text`` is a word of some answer (or one that comes with an
    answer): "no it will" and "yes it won't" say both or neither, and are still no instruction
    said instead of an answer, as "put it in the left bin" is."""
    words = normalize(text).split()
    return bool(words) and all(word in _ANSWER_WORDS for word in words)


# Replies to a which-question that call the task off. The whole reply must be one of them, give or
# take a few words around it ("oh, never mind then"): "never mind the blue one, take the red one"
# is an answer, for the grounder to read.
CANCEL_PHRASES = frozenset((
    "never mind", "nevermind", "forget it", "forget about it", "forget that", "cancel",
    "cancel that", "cancel it", "nothing", "none", "none of them", "neither", "neither of them",
    "neither one", "stop", "abort", "leave it", "skip it", "dont bother", "no thanks",
    "no thank you", "do nothing", "dont do anything", "dont do it", "i changed my mind",
    "ive changed my mind", "changed my mind",
))
_CANCEL_FILLERS = frozenset(
    "oh ah um uh er erm hmm well just please then actually sorry ok okay robot so all right "
    "thanks thank you".split())


def _says_only(text: str, phrases: frozenset[str], fillers: frozenset[str]) -> bool:
    """Whether the whole reply is one of ``phrases``, once ``fillers`` are taken off its ends."""
    words = normalize(text).split()
    while words and words[0] in fillers and " ".join(words) not in phrases:
        words.pop(0)
    while words and words[-1] in fillers and " ".join(words) not in phrases:
        words.pop()
    return " ".join(words) in phrases


def cancels(text: str) -> bool:
    """Whether a reply to a which-question calls the task off instead of choosing."""
    return _says_only(text, CANCEL_PHRASES, _CANCEL_FILLERS)


# Utterances that ask for the conversation's scene again, in place of an instruction. The whole
# utterance must be one of them, give or take the fillers around it ("okay, let's start over"):
# "reset the red cube" is an instruction, for the grounder to read.
RESET_PHRASES = frozenset((
    "start over", "start again", "start from scratch", "start afresh", "begin again",
    "reset", "reset it", "reset the table", "reset the scene", "reset everything",
    "set the table up again", "set up the table again", "put everything back",
    "put it all back", "back to the start", "from the top", "new scene", "restart",
))
_RESET_FILLERS = _CANCEL_FILLERS | frozenset("lets let us can could would you i want to".split())


def resets(text: str) -> bool:
    """Whether the utterance asks to start over from the conversation's scene."""
    return _says_only(text, RESET_PHRASES, _RESET_FILLERS)
