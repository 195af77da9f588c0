"""A cube said with no verb of its own after a put: "put the red cube in the left bin and the blue
cube too", "..., then the blue one", "... . The blue cube as well." It means the same put with that
cube: "then do the same with the blue cube" (which the grounder reads). And a noun left out
after "the other": "put the red cube on the left in the left bin and the other in the right bin"
is "the other one", and on a table with bins "... and the blue cube in the other one" is "in the
other bin". A destination said once after two cubes put one after the other is where both go:
"put the blue cube and then the red cube in the left bin". A second "one" after "one blue
cube" is the other blue cube."""

from __future__ import annotations

from services.grounder.descriptions import SINGULAR_OF
from services.grounder.lexicon import COLOR_WORDS
from services.grounder.reading import (CLAUSE_BREAKS, PREPOSITIONS, SENTENCE_ENDS, is_verb,
                                       kind_of, np_end, np_with_place_end)

_LEADS = frozenset({",", "and", "then", "also", "now", "next", "after", "that", "."})
_TAILS = (("as", "well"), ("too",), ("also",), ("next",), ("please",), ("after", "that"))
_PUTTING = frozenset({"put", "place", "drop", "stack", "move", "set", "lay", "throw", "toss",
                      "bring", "carry", "get", "take"})


def ellipsis(words: list[str]) -> list[str]:
    """The words with each verbless cube after a put made "do the same with" it."""
    out: list[str] = []
    i = 0
    put_before = False
    while i < len(words):
        w = words[i]
        if w in _PUTTING:
            put_before = True
        if put_before and w in _LEADS and out:
            j = i
            while j < len(words) and words[j] in _LEADS:
                j += 1
            end = np_end(words, j) if j < len(words) and not is_verb(words[j]) else None
            if end is not None and kind_of(words[j:end]) == "cube":
                k = end
                for tail in _TAILS:
                    if tuple(words[k:k + len(tail)]) == tail:
                        k += len(tail)
                        break
                if k == len(words) or words[k] in SENTENCE_ENDS or words[k] in (",", "and"):
                    lead = [w] if w in SENTENCE_ENDS else []
                    out += lead + [",", "then", "do", "the", "same", "with"] + words[j:end]
                    i = k
                    continue
        out.append(w)
        i += 1
    return out


def headless_other(words: list[str]) -> list[str]:
    """"the other" with no noun after it (a place, a clause's end follows) as "the other one":
    read as it was, it grounded to no cube, and the robot would drop what it did not hold."""
    out: list[str] = []
    for i, w in enumerate(words):
        out.append(w)
        if w == "other" and i and words[i - 1] == "the" and (
                i + 1 == len(words) or words[i + 1] in PREPOSITIONS | CLAUSE_BREAKS):
            out.append("one")
    return out


_INTO = frozenset({"in", "into", "inside", "to"})
_NOT_INTO = frozenset({"next", "close", "closer", "closest", "near", "nearer", "nearest"})
_WHICH_ONE = frozenset({"other", "left", "right", "leftmost", "rightmost", "same", "empty",
                        "open", "closed", "near", "far", "nearest", "closest", "farthest",
                        "furthest", "first", "second", "middle"})


def other_bin(words: list[str]) -> list[str]:
    """"in the other one", "into the right one" (a clause's end after it) as "... bin", on a
    table with bins: nothing goes into a cube, and read as it was, "one" took the bin just
    named ("put the red cube in the left bin and the blue cube in the other one" put both in
    the left bin) or a cube ("put the red cube in the right one": "I can't stack cubes")."""
    out = list(words)
    for i in range(1, len(out) - 2):
        if out[i - 1] not in _INTO or out[i] != "the" or (
                out[i - 1] == "to" and i > 1 and out[i - 2] in _NOT_INTO):
            continue
        k = i + 1
        while k < len(out) and k <= i + 2 and out[k] in _WHICH_ONE:
            k += 1
        if k > i + 1 and k < len(out) and out[k] == "one" and (
                k + 1 == len(out) or out[k + 1] in CLAUSE_BREAKS):
            out[k] = "bin"
    return out


_THEN = frozenset({"then", "afterwards", "next"})


def shared_destination(words: list[str]) -> list[str]:
    """"put X, (and) then Y <destination>" as "put X <destination>, (and) then Y
    <destination>": read as it was, X was picked up and held while Y was put there."""
    out = list(words)
    i = 0
    while i < len(out):
        if out[i] not in _PUTTING:
            i += 1
            continue
        first = np_with_place_end(out, i + 1)
        if first is None or kind_of(out[i + 1:first]) != "cube":
            i += 1
            continue
        j = first
        while j < len(out) and out[j] in _LEADS | _THEN:
            j += 1
        second = np_with_place_end(out, j) if j > first else None
        if not any(w in _THEN for w in out[first:j]) or second is None or \
                kind_of(out[j:second]) != "cube" or second >= len(out) or \
                out[second] not in PREPOSITIONS:
            i += 1
            continue
        end = second + 1
        while end < len(out) and out[end] not in CLAUSE_BREAKS:
            end += 1
        out[first:first] = out[second:end]
        i = end + (end - second)
    return out


def another_one(words: list[str]) -> list[str]:
    """"put one blue cube on the red cube and one on the green cube" as "... and the other blue
    cube on the green cube": read as it was, the second "one" took the red cube just named (and
    the robot refused to pick it up from under the blue one)."""
    out = list(words)
    for i in range(len(out) - 2):
        if out[i] not in ("one", "a", "an"):
            continue
        # ("one blue cube": from "blue", "one" being a noun phrase of its own)
        end = np_end(out, i + 1) if out[i] == "one" else np_end(out, i)
        phrase = out[i + 1:end] if end is not None else []
        if out[i] == "one" and out[i + 1:i + 3] == ["of", "the"]:   # "one of the red cubes"
            end = np_end(out, i + 2)
            phrase = out[i + 3:end] if end is not None else []
            phrase = phrase[:-1] + [SINGULAR_OF.get(phrase[-1], "")] if phrase else []
        if not phrase or kind_of(phrase) != "cube" or phrase[-1] not in _SINGULAR:
            continue
        for k in range(end, len(out) - 2):
            if out[k] in SENTENCE_ENDS:
                break
            if out[k] in (",", "and") and out[k + 1] == "one" and out[k + 2] in PREPOSITIONS:
                out[k + 1:k + 2] = ["the", "other", *phrase]
                return out
    return out


_SINGULAR = frozenset(SINGULAR_OF.values())


def gapped_one(words: list[str], colours: dict[str, int]) -> list[str]:
    """"put the blue cube in the middle in the left bin and the one on the right in the right
    bin": the second "one" is a blue cube too when the table has several, else a cube (read as
    it was, "the one on the right" was the right bin, and a cube never picked up was dropped in
    it). ``colours``: how many cubes of each colour the table has."""
    out = list(words)
    last: list[str] | None = None   # the colour and noun of the cube phrase said last
    for i, w in enumerate(out):
        if w in SENTENCE_ENDS:
            last = None
        if w in COLOR_WORDS and i + 1 < len(out) and out[i + 1] in _SINGULAR:
            last = [w, out[i + 1]]
        if last and w == "one" and i >= 2 and out[i - 1] == "the" and \
                out[i - 2] in ("and", ",", "then") and any(
                v in ("in", "into") for v in out[i + 1:i + 8]):
            out[i:i + 1] = last if colours.get(last[0], 0) > 1 else last[1:]
            return out
    return out
