"""Waiting to see something: "wait until you see the red cube, then put it in the left bin",
"once the blue cube shows up, stack it on the green one", "put it in the left bin as soon as you
see the red cube", "wait for the right bin to open, then drop the red cube in it".

The robot never moves a cube it does not see, nor drops into a bin that is not clear: every step
already waits for what it needs (the paper's sensors guard each action). So a condition on seeing
the very thing the rest moves, or puts something on or in, adds nothing to the steps: the rule
takes the condition out and gives its noun phrase to the rest's pronoun ("it"). A condition on
anything else ("wait until you see the red cube, then put the blue cube in the left bin") would
order steps by an event the robot cannot make part of its task: it says so and does nothing,
rather than do the rest without waiting.

Perception verbs that this rule does not read are left in the words, where they make the robot
ask (``understood``): "see" is never taken for a verb of moving.
"""

from __future__ import annotations

from services.grounder.reading import (PREPOSITIONS, SENTENCE_ENDS, Reading, kind_of, np_end,
                                       noun_phrases, sentences)

SEE = frozenset({"see", "spot", "notice", "find", "observe", "detect", "sees", "spots"})
# "... NP appears": the words after the noun phrase, longest first
_APPEARS = (("comes", "into", "view"), ("is", "in", "view"), ("shows", "up"), ("show", "up"),
            ("turns", "up"), ("turn", "up"), ("pops", "up"), ("pop", "up"), ("is", "there"),
            ("is", "back"), ("is", "visible"), ("is", "open"), ("is", "clear"),
            ("becomes", "visible"), ("gets", "there"), ("comes", "back"), ("appears",),
            ("appear",), ("arrives",), ("arrive",), ("opens",), ("open",), ("comes",))
_WHEN = (("as", "soon", "as"), ("when",), ("once",), ("after",), ("whenever",), ("if",),
         ("until",), ("till",))
_LEADS = {",", "and", "then", "so", "now", "please", "just", "first"}
# Words of seeing that, left in the words when this rule could not read them, make the robot ask.
PERCEPTION_WORDS = (SEE - {"find"}) | {"appear", "appears", "arrive", "arrives", "show", "shows", "visible",
                          "view", "pops", "turns"}


def sightings(words: list[str], reading: Reading) -> list[str]:
    """The words without their conditions on seeing (the module docstring); a condition the rule
    cannot fold in becomes a problem of ``reading``."""
    out: list[str] = []
    for sentence in sentences(words):
        out += _sentence(sentence, reading)
    return out


def _sentence(words: list[str], reading: Reading) -> list[str]:
    for _ in range(4):
        found = _condition(words)
        if found is None:
            return words
        start, end, seen = found
        before, after = words[:start], words[end:]
        while before and before[-1] in (",", "and"):
            before = before[:-1]
        while after and after[0] in _LEADS:
            after = after[1:]
        end_mark = [w for w in after[-1:] if w in SENTENCE_ENDS]
        if all(w in SENTENCE_ENDS for w in after):
            before, after = before + end_mark, []
        rest_words = [w for w in before + after if w not in SENTENCE_ENDS and w != ","]
        if not rest_words:
            reading.problems.append(f"what should I do once I see {' '.join(seen)}? Tell me in one instruction")
            return words
        if before and after:   # "pick up X, once you see it, put it ..."
            rest = before + [","] + after
            target = after
        else:
            rest = before or after
            target = rest
        replaced = _give_pronoun(target, seen, after_a_phrase=bool(noun_phrases(before)) and
                                 bool(after))
        if replaced is not None:
            rest = (before + [","] + replaced) if before and after else replaced
        elif seen != ["it"] and not _mentions(rest, seen):
            reading.problems.append(
                f"I can't wait for {' '.join(seen)} and then do something else: I can wait for "
                f"something only to move it, or to put a cube on it or in it; tell me again "
                f"without the waiting")
            return words
        words = rest
    return words


def _condition(words: list[str]) -> tuple[int, int, list[str]] | None:
    """The first condition on seeing: (start, end, the noun phrase seen), or None."""
    for i in range(len(words)):
        j = i
        if words[j] == "wait":
            j += 1
            if j < len(words) and words[j] in ("until", "till", "for"):
                j += 1
            elif j < len(words) and words[j] == "to" and words[j + 1:j + 2] == ["see"]:
                j += 1
            else:
                continue
        else:
            lead = next((len(w) for w in _WHEN if tuple(words[j:j + len(w)]) == w), 0)
            if not lead:
                continue
            j += lead
        found = _seen_at(words, j)
        if found is not None:
            return i, found[0], found[1]
    return None


def _seen_at(words: list[str], j: int) -> tuple[int, list[str]] | None:
    """After "wait until" / "once": "you (can) see NP", "NP appears", or "NP to appear"; the
    end of the condition and its noun phrase."""
    k = j
    if words[k:k + 1] == ["you"]:
        k += 1
        if k < len(words) and words[k] in ("can", "do", "have"):
            k += 1
    if k < len(words) and words[k] in SEE:
        k += 1
        end = _np(words, k)
        return (end, words[k:end]) if end is not None else None
    if k != j:
        return None
    lid = _lid(words, j)
    end = lid[0] if lid is not None else _np(words, j)
    if end is None:
        return None
    phrase = lid[1] if lid is not None else words[j:end]
    k = end + (1 if words[end:end + 1] == ["to"] else 0)
    for tail in _APPEARS:
        if tuple(words[k:k + len(tail)]) == tail:
            return k + len(tail), phrase
    if words[j - 1:j] == ["for"] and (end == len(words) or words[end] in _LEADS
                                      or words[end] in SENTENCE_ENDS):
        return end, phrase   # "wait for the red cube, then ..."
    return None


def _lid(words: list[str], j: int) -> tuple[int, list[str]] | None:
    """A bin's lid at ``j`` as the bin waited for: "the lid", "its lid" (the bin the rest puts
    into: "it"), "the left lid", "the lid of the right bin"; its end and the bin's phrase.
    Read as a cube, "when the lid opens, ..." asked which cube the lid was."""
    if words[j:j + 2] in (["the", "lid"], ["its", "lid"]):
        if words[j + 2:j + 4] == ["of", "the"]:
            end = np_end(words, j + 3)
            if end is not None and kind_of(words[j + 3:end]) == "bin":
                return end, words[j + 3:end]
            return None
        return j + 2, ["it"]
    if words[j:j + 1] == ["the"] and words[j + 1:j + 2] in (["left"], ["right"]) and \
            words[j + 2:j + 3] == ["lid"]:
        return j + 3, ["the", words[j + 1], "bin"]
    return None


def _np(words: list[str], k: int) -> int | None:
    if words[k:k + 1] == ["it"]:
        return k + 1
    end = np_end(words, k)
    return end if end is not None and kind_of(words[k:end]) is not None else None


def _give_pronoun(rest: list[str], seen: list[str], after_a_phrase: bool) -> list[str] | None:
    """``rest`` with the words that can only mean what was seen given ``seen``: an "it" or
    "there" right after "on", "in", "of" (what something is put on or in: "drop it in there",
    "on top of it"), a "there" after its object ("drop it there"), and the first "it" when no noun
    phrase came before it (``after_a_phrase``: one came before the condition, "take the blue
    cube, once you see the red cube, put it on the red cube"). None when there is none."""
    if seen == ["it"]:
        return None
    spans = noun_phrases(rest)
    out: list[str] = []
    given = False
    for i, w in enumerate(rest):
        after_preposition = bool(out) and out[-1] in PREPOSITIONS | {"of"}
        if w == "there" and not after_preposition and i:
            out += (["in"] if kind_of(seen) == "bin" else ["on"]) + seen
            given = True
        elif w in ("it", "there") and after_preposition:
            out += seen
            given = True
        elif w == "it" and not given and not after_a_phrase and not any(
                e <= i for _, e in spans):
            out += seen
            given = True
        else:
            out.append(w)
    return out if given else None


def _mentions(rest: list[str], seen: list[str]) -> bool:
    return any(rest[a:b] == seen for a, b in noun_phrases(rest))

