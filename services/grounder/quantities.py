"""How many: "put three cubes in the left bin" with four on the table, "put two red cubes away"
with one, "put the red cubes in the left bin but keep one". A number the robot cannot match to
the cubes it sees is never rounded to all of them or to some it picks: it asks which ones, or
says how many it sees."""

from __future__ import annotations

from services.grounder.lexicon import COLOR_WORDS
from services.grounder.reading import Reading, kind_of, noun_phrases, np_end
from services.grounder.symbols import World

COUNTS = {"two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "2": 2, "3": 3, "4": 4, "5": 5,
           "6": 6}
_SPARED = (("but", "keep"), ("but", "leave"), ("all", "but"), ("except", "for"), ("except",),
           ("but",), ("keep",), ("leave",), ("save",))
_ONE_OF_THEM = ("one", "two", "three", "1", "2", "3")
_AFTER_ONE = frozenset({".", ",", "of", "!", "and", "cube", "block", "cubes", "blocks", "in",
                        "into", "on", "onto", "out", "behind", "back", "aside"})


def spared_some(words: list[str], reading: Reading) -> list[str]:
    """``words`` unchanged; "... but keep one", "all but two", "except one" (which is not said)
    is a problem of ``reading``. Read before the selections, which would pick one."""
    for i in range(len(words)):
        for spared in _SPARED:
            n = len(spared)
            if tuple(words[i:i + n]) == spared and words[i + n:i + n + 1] and \
                    words[i + n] in _ONE_OF_THEM and (
                        i + n + 1 >= len(words) or words[i + n + 1] in _AFTER_ONE):
                reading.problems.append(
                    f"Which {'one' if words[i + n] in ('one', '1') else 'ones'} should I "
                    f"leave? Tell me by colour or where it is")
                return words
    return words


# How many, said vaguely: "half of the cubes", "some of the red ones", "a few cubes", "every
# other cube".
_VAGUE = (("half", "of"), ("half", "the"), ("some", "of"), ("most", "of"), ("many", "of"),
          ("few", "of"), ("a", "few"), ("several",), ("a", "couple"), ("a", "handful"),
          ("every", "other"))


def _vague_count(words: list[str]) -> tuple[str, int, int] | None:
    """The words of the first cubes said with a vague number ("half of the cubes"), and where
    the vague words are (``words[a:b]``); None when there are none."""
    for i in range(len(words)):
        for vague in _VAGUE:
            n = len(vague)
            if tuple(words[i:i + n]) != vague:
                continue
            j = i + n
            while j < len(words) and words[j] == "of":
                j += 1
            start = j - 1 if vague[-1] == "the" else j
            end = np_end(words, start) if start < len(words) else None
            if end is not None and kind_of(words[start:end]) == "cube":
                return " ".join(words[i:end]), i, start
    return None


# Where a cube is in the row, said before a plural ("the middle cubes").
_WHERE_IN_A_ROW = frozenset({"inner", "innermost", "middle", "central", "centermost", "nearest",
                             "closest", "farthest", "furthest", "near", "far", "left", "right",
                             "leftmost", "rightmost", "front", "back", "top", "bottom",
                             "topmost", "lowest", "highest"})
_PLURAL_CUBES = frozenset({"cubes", "blocks", "bricks", "squares", "pieces", "ones", "objects",
                           "things", "boxes"})


def counts(words: list[str], world: World, reading: Reading) -> list[str]:
    """``words`` unchanged; a count that does not fit the table, or one said vaguely ("half of
    the cubes": read as it was, all of them were moved), is a problem of ``reading``."""
    vague = _vague_count(words)
    if vague is not None:
        said, a, b = vague
        reading.problems.append(f"I'm not sure which cubes you mean by {said!r}: tell me "
                                f"which ones")
        return words[:a] + words[b:]   # ("half" is said here, not as a word not known)
    for a, b in noun_phrases(words):
        phrase = words[a:b]
        start = a
        while start > 0 and words[start - 1] in _WHERE_IN_A_ROW:
            start -= 1   # ("the inner cubes": the phrase is "cubes" alone)
        if start < a and words[start - 1:start] == ["the"]:
            start -= 1
        else:
            start = a    # ("first the red ones, then ...": an order, not a place)
        where = [w for w in words[start:b] if w in _WHERE_IN_A_ROW]
        if where and phrase[-1] in _PLURAL_CUBES:
            phrase = words[start:b]
            # "the middle cubes", "the nearest cubes": which of them that is depends on a row
            # nobody said ("Should I put it in the right bin?" was asked)
            said = " ".join(phrase)
            reading.problems.append(f"I'm not sure which cubes you mean by {said!r}: tell me "
                                    f"which ones, by colour or where each one is")
            return words
        count = next((COUNTS[w] for w in phrase if w in COUNTS), None)
        if words[a - 1:a] == ["of"] and a >= 2 and words[a - 2] in COUNTS:
            count = COUNTS[words[a - 2]]   # "two of the blue cubes"
        if count is None or kind_of(phrase) != "cube":
            continue
        colours = {w for w in phrase if w in COLOR_WORDS}
        cubes = [c for c in world.cubes if c not in reading.hidden
                 and (not colours or world.color_of(c) in colours)]
        kind = " or ".join(sorted(colours)) + " " if colours else ""
        if count > len(cubes):
            seen = len(cubes)
            reading.problems.append(
                f"I see only {seen} {kind}cube{'s' if seen != 1 else ''}, not {count}")
        elif count < len(cubes):
            reading.problems.append(
                f"I see {len(cubes)} {kind}cubes: which {count} do you mean? Tell me by colour "
                f"or where they are")
    return words
