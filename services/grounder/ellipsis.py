"""A cube said with no verb of its own after a put: "put the red cube in the left bin and the blue
cube too", "..., then the blue one", "... . The blue cube as well." It means the same put with that
cube: "then do the same with the blue cube" (which the grounder reads). And a noun left out
after "the other": "put the red cube on the left in the left bin and the other in the right bin"
is "the other one"."""

from __future__ import annotations

from services.grounder.reading import (CLAUSE_BREAKS, PREPOSITIONS, SENTENCE_ENDS, is_verb,
                                       kind_of, np_end)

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
