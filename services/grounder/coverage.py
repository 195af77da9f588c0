"""What the instruction names that the steps leave out: "put the red cube in the left bin and
the blue cube too" read as the red cube only, "make a tower of all three cubes" read as one
pickup. A cube named as something to act on that no step picks up, stacks onto or carries is a
sign that part of the instruction was not understood: the robot asks before doing the rest.

A phrase names something to act on unless a relation comes before it ("the red cube next to
the blue one", "off the red cube", "on the green cube": a landmark or a place, which the steps
already account for); "a tower of ..." still names what the tower is made of. A phrase with a
colour names the cubes of that colour (one of them must be touched; all of them when it is
plural); a plural phrase with no colour ("all three cubes", "the cubes") names every cube. A
cube the user excluded, or took out of the pool ("except ..."), is accounted for.
"""

from __future__ import annotations

from services.grounder.discourse import PLURAL_WORDS
from services.grounder.lexicon import COLOR_WORDS
from services.grounder.reading import STACK_NOUNS, kind_of, noun_phrases
from services.grounder.symbols import World
from services.grounder.tagger import tokenize

_RELATIONS = frozenset({"on", "onto", "in", "into", "to", "atop", "upon", "inside", "over",
                        "of", "off", "from", "near", "beside", "by", "than", "under", "below",
                        "above", "behind", "between", "next", "closest", "nearest",
                        "besides", "except", "but", "without", "like", "as"})
_PLURAL_NOUNS = frozenset({"cubes", "blocks", "pieces", "bricks", "squares", "ones", "boxes"})
_NUMBERS = frozenset({"two", "three", "four", "five", "2", "3", "4", "5"})


def left_out(text: str, steps, world: World, accounted: set[str]) -> list[str]:
    """The cubes ``text`` names as things to act on that no step touches and that are not
    ``accounted`` for (excluded, or out of the pool), in the order named."""
    touched = {s.object for s in steps} | {s.carried for s in steps} | accounted
    words = tokenize(text)
    out: list[str] = []
    for a, b in noun_phrases(words):
        phrase = words[a:b]
        if kind_of(phrase) != "cube" or _after_a_relation(words, a):
            continue
        colours = {w for w in phrase if w in COLOR_WORDS}
        named = [c for c in world.cubes if c not in accounted
                 and (not colours or world.color_of(c) in colours)]
        plural = any(w in PLURAL_WORDS or w in _PLURAL_NOUNS or w in _NUMBERS for w in phrase)
        if not plural and not colours:
            continue   # "the cube", "the other one": resolved, or asked about, already
        missing = [c for c in named if c not in touched]
        if missing and (plural or len(missing) == len(named)):
            out += [c for c in missing[:1 if not plural else None] if c not in out]
    return out


def _after_a_relation(words: list[str], start: int) -> bool:
    if words[start] == "of":   # (a phrase may start at its "of": "two of the blue cubes")
        start += 1
    before = words[start - 1] if start else ""
    if before == "of" and start >= 2 and (words[start - 2] in STACK_NOUNS or words[start - 2]
                                          in ("all", "both", "each") or words[start - 2] in
                                          _NUMBERS):
        return False   # "a tower of all three cubes", "all of the red cubes"
    return before in _RELATIONS
