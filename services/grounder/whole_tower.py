"""A tower of all the cubes whose order nobody said ("stack all the cubes", "make a tower of
the blocks", "put all the cubes on top of each other", "stack them all on the green one", "put
the other cubes on the red one"): the robot proposes an order and asks "Should I ...?"; a yes
grounds the proposal, so the plan is one the person heard first (``core`` grounds the proposal
again and asks for the order instead when it would not come out as these steps). Before, such an
instruction was read as every cube put on every other, and refused with a muddle ("I can't put
the red cube on itself").

The proposed tower keeps what already stands: it is built on the one stack there is (its cubes
stay as they are), or on the cube the person named ("on the green one"), or otherwise on the
cube nearest the middle of the table; the rest go on it from left to right. With two stacks, or
a cube under another that is not in the base stack, it asks for the order instead.
"""

from __future__ import annotations

from services.grounder.arrangements import (ALL_CUBES, propose_stacks, say_to_whole,
                                            stacks_of)
from services.grounder.lexicon import COLOR_WORDS
from services.grounder.reading import Reading, kind_of, name_of, sentences
from services.grounder.symbols import World

_PILE_VERBS = ("stack", "pile")
_MAKE_VERBS = ("make", "build", "form", "create")
_TOWER_NOUNS = ("tower", "stack", "pile")
_EACH_OTHER = (["on", "top", "of", "each", "other"], ["on", "top", "of", "one", "another"],
               ["on", "each", "other"], ["on", "one", "another"])
# All the cubes but the one they go on ("put the other cubes on the red one").
_THE_OTHERS = (["the", "other", "cubes"], ["the", "other", "blocks"], ["the", "other", "ones"],
               ["the", "others"], ["all", "the", "others"], ["every", "other", "cube"])


def whole_tower(words: list[str], world: World, reading: Reading) -> list[str]:
    """``words`` unchanged; for a sentence asking for a tower of every cube, in no order, a
    proposal (``reading.proposal``) and the question that asks it (``reading.problems``)."""
    for sentence in sentences(words):
        colors = [w for w in sentence if w in COLOR_WORDS]
        subset = _of_one_colour(sentence, colors)
        if subset is not None and _asks_for_tower_of(sentence):
            return _tower_of_colour(words, world, reading, subset)
        if len(set(colors)) > 1 or (colors and not _said_as_base(sentence, colors[0])):
            continue   # (an order said by colours: arrangements.towers reads it)
        if not _asks_for_whole_tower(sentence, bool(colors)) or len(world.cubes) < 2:
            continue
        base = None
        if colors:
            named = [c for c in world.cubes if world.color_of(c) == colors[0]]
            if len(named) != 1:
                return say_to_whole(reading, words,
                                    f"I see {len(named) or 'no'} {colors[0]} cubes: tell me "
                                    f"which one goes at the bottom")
            base = named[0]
        order = _order(world, base)
        if order is None:
            return say_to_whole(reading, words, UNSURE)
        pairs = [(above, below) for below, above in zip(order, order[1:])
                 if world.rests_on(above) != below]
        if not pairs:
            return say_to_whole(reading, words, "The cubes are all in one stack already.")
        return propose_stacks(words, world, reading, pairs)
    return words


UNSURE = "I'm not sure in which order to stack the cubes: tell me which goes on which, bottom first"

_PLURALS = ("cubes", "blocks", "bricks", "ones", "pieces")


def _of_one_colour(sentence: list[str], colors: list[str]) -> str | None:
    """The colour of "the two red cubes", "both green blocks", "the red ones": a tower of the
    cubes of one colour; None when the sentence names no such set."""
    if len(set(colors)) != 1:
        return None
    at = sentence.index(colors[0])
    return colors[0] if sentence[at + 1:at + 2] and sentence[at + 1] in _PLURALS else None


def _asks_for_tower_of(sentence: list[str]) -> bool:
    """"stack the red cubes", "pile up the green blocks", "build a tower of the two red cubes",
    "put the red cubes on top of each other": a tower, no cube said to go on another."""
    def has(seq: list[str]) -> bool:
        return any(sentence[i:i + len(seq)] == seq for i in range(len(sentence)))
    each_other = any(has(seq) for seq in _EACH_OTHER)
    verb = next((i for i, w in enumerate(sentence) if w in _PILE_VERBS + _MAKE_VERBS + (
        "put", "place", "set")), None)
    if verb is None:
        return False
    if sentence[verb] in _PILE_VERBS:
        return each_other or not any(w in ("on", "onto", "atop", "in", "into")
                                     for w in sentence[verb:])
    if sentence[verb] in _MAKE_VERBS:
        return any(w in _TOWER_NOUNS for w in sentence[verb:])
    return each_other


def _tower_of_colour(words: list[str], world: World, reading: Reading, color: str
                     ) -> list[str]:
    """A tower of the cubes of one colour, proposed and asked as for all the cubes: on the one
    of them that already stands on a stack, else on the one nearest the middle of the table,
    the others on it from left to right; asked for the order when one of them is covered."""
    cubes = [c for c in world.cubes if world.color_of(c) == color]
    if len(cubes) < 2:
        return say_to_whole(reading, words, f"I see {len(cubes) or 'no'} {color} cube"
                                            f"{'' if len(cubes) == 1 else 's'}: a tower needs two")
    standing = [c for c in cubes if world.rests_on(c) is not None]
    if any(world.has_on_top(c) for c in cubes) or len(standing) > 1:
        return say_to_whole(reading, words, UNSURE)
    base = standing[0] if standing else min(
        cubes, key=lambda c: abs((world.position(c) or (0, 0))[1]))
    rest = sorted((c for c in cubes if c != base), key=lambda c: -(world.position(c) or (0, 0))[1])
    order = [base, *rest]
    return propose_stacks(words, world, reading, list(zip(order[1:], order)))


def _asks_for_whole_tower(sentence: list[str], base_said: bool) -> bool:
    def has(seq: list[str], start: int = 0) -> bool:
        return any(sentence[i:i + len(seq)] == seq for i in range(start, len(sentence)))
    verb = next((i for i, w in enumerate(sentence) if w in _PILE_VERBS + _MAKE_VERBS + (
        "put", "place", "set")), None)
    if verb is None:
        return False
    all_cubes = any(has(seq, verb) for seq in ALL_CUBES)
    if sentence[verb] in _PILE_VERBS:
        return all_cubes or sentence[verb + 1:verb + 3] in (["them", "up"], ["up", "the"]) \
            or sentence[verb + 1:verb + 2] == ["them"] and "on" not in sentence[verb:]
    if sentence[verb] in _MAKE_VERBS:
        # ("build a tower", "make one tower": no cube said, so all of them; "make one tower"
        # picked up the red cube)
        return any(w in _TOWER_NOUNS for w in sentence[verb:]) and (
            all_cubes or base_said or has(["of", "them"], verb) or has(["with", "them"], verb)
            or kind_of(sentence[verb + 1:]) is None)
    # "put all the cubes on the red one": one tower on it (each cube put on the red one would
    # be refused with a muddle, "I can't put the red cube on itself")
    onto = base_said and any(w in ("on", "onto") for w in sentence[verb:])
    others = any(has(seq, verb) for seq in _THE_OTHERS)
    return (all_cubes or others and onto) and (any(has(seq, verb) for seq in _EACH_OTHER) or onto)


def _said_as_base(sentence: list[str], color: str) -> bool:
    """"... on the green one", "... with the green cube at the bottom": the colour is the base."""
    at = sentence.index(color)
    before, after = sentence[max(0, at - 4):at], sentence[at + 1:at + 6]
    return "on" in before[-3:] or "onto" in before[-3:] or any(
        w in ("bottom", "base", "foundation") for w in after)


def _order(world: World, base: str | None) -> list[str] | None:
    """The cubes bottom first, as the module says; None when it cannot tell."""
    stacks = stacks_of(world)
    if len(stacks) > 1:
        return None
    if stacks:
        tower = stacks[0]
        if base is not None and base != tower[0]:
            return None   # (the named base is not the bottom of the stack that stands)
    else:
        tower = [base or min(world.cubes, key=lambda c: abs((world.position(c) or (0, 0))[1]))]
    rest = sorted((c for c in world.cubes if c not in tower),
                  key=lambda c: -(world.position(c) or (0, 0))[1])
    return tower + rest
