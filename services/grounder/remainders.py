""""The rest": the cubes an instruction does not name otherwise ("put the red cube in the right
bin and the rest in the left bin", "... then put the others on the green one"), spelled out as
one step each in the plain words the grammar reads. Before, the grammar read "the rest" as
"it": the cube just put in the right bin was to be moved again, and nothing was asked.

A cube the instruction names by a phrase that fits several ("the red cube" with three) leaves
the rest unknown: the robot asks rather than guessing which are left. A sorting rule's "the
rest" ("blue to the left, the rest to the right") is the sorting rules' (they come first).
"""

from __future__ import annotations

from services.grounder.arrangements import REMAINDER
from services.grounder.reading import (ObjectsOf, Reading, name_of, noun_phrases,
                                       np_with_place_end, split_kinds)
from services.grounder.symbols import World

_PLURAL = {"cubes", "blocks", "bricks", "ones", "pieces", "all", "both", "every", "each", "two",
           "three", "four", "and"}
_VERBS = {"put", "place", "drop", "move", "set", "stack", "throw", "toss", "lay"}


def remainders(words: list[str], world: World, objects_of: ObjectsOf,
               reading: Reading) -> list[str]:
    """``words`` with each clause about "the rest" said cube by cube."""
    found = _find(words)
    if found is None:
        return words
    at, length = found
    others = words[:at] + ["."] + words[at + length:]
    named: set[str] = set()
    for a, b in noun_phrases(others):
        # (with what says where it is: "the red cube closest to you" is one)
        b = max(b, np_with_place_end(others, a) or b)
        cubes, _ = split_kinds(objects_of(others[a:b]), world)
        if len(cubes) > 1 and not _PLURAL & set(others[a:b]):
            reading.problems.append(f"I'm not sure which cubes '{' '.join(words[at:at + length])}'"
                                    f" are until I know which one you mean by "
                                    f"'{' '.join(others[a:b])}': name it another way")
            return words
        named |= set(cubes)
    left_out = named | {c for e in reading.exclusions for c in e.cubes} | set(reading.hidden)
    # (a cube already in a bin stays there: not one of the rest)
    rest = [c for c in world.cubes if c not in left_out and world.objects[c].in_ is None]
    if not rest:
        reading.problems.append(f"There are no cubes left for "
                                f"'{' '.join(words[at:at + length])}'")
        return words
    cut = next((j for j in range(at - 1, -1, -1) if words[j] in _BREAKS), -1)
    end = next((j for j in range(at + length, len(words)) if words[j] in _BREAKS
                and (words[j] != "and" or words[j + 1:j + 2] and words[j + 1] in _VERBS)),
               len(words))
    said_verb = next((w for w in words[cut + 1:at] if w in _VERBS), None)
    verb = said_verb or next((w for w in reversed(words[:cut + 1]) if w in _VERBS), "put")
    tail = words[at + length:end]
    steps = [w for c in rest for w in [",", verb, *name_of(world, c), *tail]][1:]
    out = words[:cut + 1] + (["then"] if cut >= 0 and words[cut] not in (".", "!", "?") else
                             []) + steps + words[end:]
    return remainders(out, world, objects_of, reading) if _find(out) else out


_BREAKS = {",", ";", "and", "then", ".", "!", "?"}


def _find(words: list[str]) -> tuple[int, int] | None:
    """Where the first "the rest" is, and its length."""
    for i in range(len(words)):
        for phrase in REMAINDER:
            if words[i:i + len(phrase)] == phrase:
                return i, len(phrase)
    return None
