"""A cube described another way, said as the grammar reads it: "one (either) of the (two)
blue cubes" is "one blue cube", as "a blue cube" is (any of them will do), "each of the blue
cubes" is "all the blue cubes", and "the cube that is red" is "the red cube". Read whole, "one" was an anaphor and "of the blue cubes" was lost (the
red cube was picked), and "that is red" restricted nothing (both cubes were put away)."""

from __future__ import annotations

from services.grounder.lexicon import BIN_NOUNS, CANONICAL, COLOR_WORDS, CUBE_NOUNS
from services.grounder.quantities import COUNTS
from services.grounder.reading import np_end

# A plural cube noun said as one of them ("one of the blue cubes" is one blue cube): the
# lexicon's plurals of the cube nouns, and "ones".
_ONE_OF = {w: base for w, base in CANONICAL.items() if base in CUBE_NOUNS and w != base}
_ONE_OF["ones"] = "cube"
# The nouns a colour said after them ("the cube that is red") goes before.
_CUBE_HEADS = {w for w, base in CANONICAL.items() if base in CUBE_NOUNS | {"one"}}


def descriptions(words: list[str]) -> list[str]:
    """``words`` with the descriptions of the module docstring said as the grammar reads them."""
    return _colour_clauses(_one_of(words))


def _one_of(words: list[str]) -> list[str]:
    """"one of the (two) blue cubes" and "either of the blue cubes" as "one blue cube": read
    whole, "one" was an anaphor and "of the blue cubes" was lost (the red cube was picked)."""
    out: list[str] = []
    i = 0
    while i < len(words):
        if words[i] == "each" and words[i + 1:i + 3] == ["of", "the"]:
            # "each of the blue cubes" is all of them ("each of the bins" is left as it is)
            end = np_end(words, i + 2)
            phrase = words[i + 2:end] if end is not None else []
            if any(w in _ONE_OF for w in phrase) and not any(w in BIN_NOUNS for w in phrase):
                out += ["all", *phrase]
                i = end
                continue
        if words[i] in ("one", "either") and words[i + 1:i + 3] == ["of", "the"]:
            end = np_end(words, i + 2)
            phrase = words[i + 2:end] if end is not None else []
            nouns = [k for k, w in enumerate(phrase) if w in _ONE_OF]
            if nouns and not any(w in BIN_NOUNS for w in phrase):
                k = nouns[-1]
                modifiers = [w for w in phrase[1:k] if w not in COUNTS]
                out += ["one", *modifiers, _ONE_OF[phrase[k]], *phrase[k + 1:]]
                i = end
                continue
        out.append(words[i])
        i += 1
    return out


def _colour_clauses(words: list[str]) -> list[str]:
    """"the cube that is red", "the block which is blue", "the one that's green": the colour
    before the noun. A noun that has a colour already, or a "not" after "is", is left as it is
    (``prohibitions.selections`` reads "the cube that is not red")."""
    out: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        if w in ("that", "which") and words[i + 1:i + 2] in (["is"], ["are"]) and \
                words[i + 2:i + 3] and words[i + 2] in COLOR_WORDS and out and \
                out[-1] in _CUBE_HEADS and \
                not any(v in COLOR_WORDS for v in out[-3:]):
            out.insert(len(out) - 1, words[i + 2])
            i += 3
            continue
        out.append(w)
        i += 1
    return out
