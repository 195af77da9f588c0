"""How the hands are said: "one in each hand" is "with each hand" (read whole, "in each hand"
was a place to drop the cubes in: "pick up the red cubes, one in each hand" put them in the
bins), "in your left hand" and "with your left one" are "with your left hand", a hand said in a
sentence of its own after the instruction is read for it, and one cube
lifted "with both hands" or "with each hand" is asked about, not done with one hand as though
nothing had been said of hands."""

from __future__ import annotations

from services.grounder.plan import Step
from services.grounder.reading import HANDS as _HAND, SENTENCE_ENDS, sentences
from services.grounder.references import describe
from services.grounder.symbols import World

_HANDS = {"hands", "arms", "grippers", "claws"}
_BOTH = {"both", "two", "2"}


def hands_said(words: list[str]) -> list[str]:
    """"(one) in each hand", "one per hand", "in both hands", "in your left hand" as "with each
    hand", "with both hands", "with your left hand", and "with your left one" as "with your
    left hand"; the rest as it is."""
    out: list[str] = []
    i = 0
    while i < len(words):
        lead = 1 if words[i] == "one" and words[i + 1:i + 2] in (["in"], ["per"]) else 0
        j = i + lead
        if words[j:j + 2] == ["in", "each"] and words[j + 2:j + 3] and words[j + 2] in _HAND:
            out += ["with", "each", words[j + 2]]
            i = j + 3
        elif lead and words[j] == "per" and words[j + 1:j + 2] and words[j + 1] in _HAND:
            out += ["with", "each", words[j + 1]]
            i = j + 2
        elif words[j:j + 2] == ["in", "both"] and words[j + 2:j + 3] and words[j + 2] in _HANDS:
            out += ["with", "both", words[j + 2]]
            i = j + 3
        elif words[j:j + 2] in (["in", "your"], ["in", "the"], ["in", "my"], ["into", "your"]) \
                and words[j + 2:j + 3] in (["left"], ["right"]) and words[j + 3:j + 4] and \
                words[j + 3] in _HAND:
            # "take the red cube in your left hand": the hand, not a place to drop it ("in
            # your left hand" was lost, and the hands were taken the other way round)
            out += ["with", "your", words[j + 2], words[j + 3]]
            i = j + 4
        elif words[j:j + 2] in (["with", "your"], ["with", "my"], ["using", "your"]) and \
                words[j + 2:j + 3] in (["left"], ["right"]) and words[j + 3:j + 4] == ["one"]:
            # "... and the blue cube with your right one": a hand ("one" was the right bin,
            # and the blue cube was dropped in it)
            out += [words[j], "your", words[j + 2], "hand"]
            i = j + 4
        else:
            out.append(words[i])
            i += 1
    return out


def hand_said_after(words: list[str]) -> list[str]:
    """A sentence after the instruction that only says the hand ("... . Use your left hand
    only.", "... . Do it with your right hand.") put before it, where a hand said first is read
    for what follows: said after, it was not read at all, and the robot used the other hand."""
    parts = sentences(words)
    for k, sentence in enumerate(parts):
        if k and _only_a_hand(sentence):
            use = ["use", "your", next(w for w in sentence if w in ("left", "right")), "hand"]
            if "only" in sentence:
                use.insert(1, "only")
            rest = [w for j, part in enumerate(parts) if j != k for w in part]
            return use + ["."] + rest
    return words


def _only_a_hand(sentence: list[str]) -> bool:
    said = [w for w in sentence
            if w not in SENTENCE_ENDS and w not in (",", "please", "only", "just")]
    if said[:2] == ["do", "it"] or said[:2] == ["do", "this"]:
        said = said[2:]
    if said[:1] in (["use"], ["with"], ["using"]):
        said = said[1:]
    else:
        return False
    if said[:1] in (["your"], ["the"], ["my"]):
        said = said[1:]
    return len(said) == 2 and said[0] in ("left", "right") and said[1] in _HAND


def one_cube_in_two_hands(words: list[str], steps: list[Step], world: World) -> str | None:
    """"Pick up the red cube with both hands", "a red cube with each hand": a hand holds a
    cube, two hold two; one cube lifted is not done with one hand as though nothing had been
    said of hands (it asks). None when both hands are not said, or more than one cube is
    lifted."""
    both = any(w in _BOTH and any(v in _HANDS for v in words[k + 1:k + 4])
               for k, w in enumerate(words))
    each = any(w == "each" and words[k + 1:k + 2] and words[k + 1] in _HAND
               for k, w in enumerate(words))
    lifted = {s.object for s in steps if s.action == "pickup"}
    if not (both or each) or len(lifted) != 1:
        return None
    if each:
        return ("I'd pick up only one cube, and you said each hand: say which cube each hand "
                "should pick up")
    return (f"I hold a cube with one hand, not both: say which hand should pick up "
            f"{describe(world, next(iter(lifted)))}, the left or the right")
