"""Steps said out of order: "put the blue cube in the left bin after you put the red cube in the
right bin", "before putting the red cube away, put the blue one in the left bin", "..., but
first put the red cube in the right bin", "... once the red cube is in the right bin", "put the
red cubes in the left bin, starting with the one on the left".

The grounder carries steps out in the order their words come, so each of these is rewritten in
the order meant, joined by "then". The part that comes first may be said as an action ("you put
X in Y", "putting X in Y") or as the state it leaves ("the red cube is in the right bin", "X goes
on Y"): a state becomes the put that makes it. When the words of the earlier part cannot be read
as either, the robot says it is not sure of the order and does nothing (doing both in the order
said would be another task).
"""

from __future__ import annotations

from services.grounder.descriptions import SINGULAR_OF
from services.grounder.lexicon import CANONICAL, COLOR_WORDS
from services.grounder.reading import (PREPOSITIONS, SENTENCE_ENDS, Reading, is_verb, np_end,
                                       sentences)

_UNSURE = ("I'm not sure in which order you want it done: tell me the steps one after another, "
           "with 'then'")
_CONDITIONAL = ("I can't make what I do depend on how things are: tell me just what to do, and I "
                "will ask you about what I need to know")
_STATE_VERBS = (("is", "put"), ("has", "been", "put"), ("has", "gone"), ("ends", "up"),
                ("is",), ("goes",), ("gets",), ("sits",), ("lands",), ("was", "put"))
_THAT = frozenset({"that", "this", "it", "which"})
_JOIN = [",", "then"]


def ordering(words: list[str], reading: Reading) -> list[str]:
    """The words with every step said out of order put in order (the module docstring)."""
    out: list[str] = []
    for sentence in sentences(words):
        out += _sentence(_starting_with(_colour_first(sentence, reading)), reading)
    return out


_FIRST_LEADS = frozenset({",", "but", "do", "put", "with", "start", "the", "please", "and"})
_CUBE_WORDS = frozenset({"cube", "cubes", "one", "ones", "block", "blocks"})


def _colour_first(words: list[str], reading: Reading) -> list[str]:
    """"..., but do the blue ones first", "..., blue first": the cubes of a colour first. When
    the instruction does them first already the words are dropped; else the robot asks for the
    order (read as it was, the red cube went first, or "a cube in a bin stays there")."""
    for p, w in enumerate(words):
        if w != "first" or p + 1 < len(words) and words[p + 1] not in (",", ":", ";", ".", "!",
                                                                        "and", "then"):
            continue
        k = p - 1
        while k >= 0 and words[k] in _CUBE_WORDS:
            k -= 1
        if k < 1 or words[k] not in COLOR_WORDS:
            continue
        colour, start = words[k], k
        while start > 0 and words[start - 1] in _FIRST_LEADS:
            start -= 1
        if start == k or "," not in words[start:k] and words[start] != "but":
            continue   # ("put the blue cube first": not said after the rest)
        said = [v for v in words[:start] if v in COLOR_WORDS]
        if not said:
            continue
        if said[0] == colour:
            return words[:start] + words[p + 1:]
        reading.problems.append(_UNSURE)
        return words
    return words


_STARTING = (("starting", "with"), ("beginning", "with"), ("start", "with"),
             ("begin", "with"))


def _starting_with(words: list[str]) -> list[str]:
    """"put the red cubes in the left bin, starting with the one on the left" as "put the red
    cube on the left in the left bin, then put the other red cubes in the left bin": read as it
    was, "starting" was a word not known, and the question proposed a blue cube too."""
    verb = next((i for i, w in enumerate(words) if is_verb(w)), None)
    if verb is None:
        return words
    for k in range(verb + 1, len(words) - 2):
        lead = next((len(p) for p in _STARTING if tuple(words[k + 1:k + 1 + len(p)]) == p), 0)
        if words[k] != "," or not lead:
            continue
        said = words[k + 1 + lead:]
        end = said[-1:] if said[-1:] and said[-1] in SENTENCE_ENDS else []
        first = said[:len(said) - len(end)]
        things = words[verb + 1:k]
        place = next((j for j, w in enumerate(things) if w in PREPOSITIONS), None)
        if place is None or not first:
            return words
        phrase, destination = things[:place], things[place:]
        plural = [w for w in phrase if w in SINGULAR_OF]
        if len(plural) != 1 or phrase[-1] != plural[0]:
            return words
        kind = [w for w in phrase[:-1] if w not in ("the", "all", "both")] + \
            [SINGULAR_OF[plural[0]]]
        if "one" in first:   # "the one on the left": a red cube
            at = first.index("one")
            first = first[:at] + kind + first[at + 1:]
        others = ["the", "other"] + phrase[len(phrase) - len(kind):]
        return words[:verb + 1] + first + destination + _JOIN + [words[verb]] + others + \
            destination + end
    return words


def _sentence(words: list[str], reading: Reading) -> list[str]:
    end = words[-1:] if words[-1:] and words[-1] in SENTENCE_ENDS else []
    body = words[:len(words) - len(end)]
    for _ in range(4):
        rewritten = _once(body)
        if rewritten is None:
            return body + end
        if rewritten in (_UNSURE, _CONDITIONAL):
            reading.problems.append(rewritten)
            return body + end
        body = rewritten
    return body + end


def _once(words: list[str]) -> list[str] | str | None:
    """One step of rewriting: the words in order, ``_UNSURE``, or None when none is out of
    order."""
    if words[:1] in (["before"], ["after"]) and words[1:2] and words[1] not in _THAT:
        # "before putting X in Y, A" / "after the red cube is in Y, A"
        cut = words.index(",") if "," in words else None
        if cut is None:
            return _UNSURE
        earlier = _action(words[1:cut])
        if earlier is None:
            return _UNSURE
        rest = _trim(words[cut + 1:])
        return rest + _JOIN + earlier if words[0] == "before" else earlier + _JOIN + rest
    for i, w in enumerate(words):
        if w in ("if", "unless", "whether") and _is_state(words[i + 1:]):
            return _CONDITIONAL   # "... if the blue cube is in the right bin"
    for i in range(1, len(words)):
        w, prev = words[i], words[i - 1]
        if w == "first" and prev in (",", "but", "and") and i + 1 < len(words):
            # "A, but first B" (B is done first)
            return _trim(words[i + 1:]) + _JOIN + _trim(words[:i])
        if w == "before" and prev in (",", "but", "and") and words[i + 1:i + 2] and \
                words[i + 1] in ("that", "this") and i + 2 < len(words):
            # "A, but before that, B"
            return _trim(words[i + 2:]) + _JOIN + _trim(words[:i])
        if w in ("after", "before", "once") and words[i + 1:i + 2] and \
                words[i + 1] not in _THAT and prev not in ("right", "just", "soon", "shortly",
                                                           "and", "then"):
            # "A (but only) after B", "A before B", "A once X is in Y"
            later_part = _action(words[i + 1:])
            if later_part is None:
                return None if w == "once" else _UNSURE
            first = _trim(words[:i])
            return first + _JOIN + later_part if w == "before" else later_part + _JOIN + first
    return None


def _action(words: list[str]) -> list[str] | None:
    """The words of an earlier step as an action ("put X in Y"), or None."""
    words = _trim(words)
    while words[:1] and words[0] in ("you", "you've", "'ve", "have", "will", "are", "do"):
        words = words[1:]
    if not words:
        return None
    head = words[0]
    if head.endswith("ing") and head in CANONICAL and is_verb(CANONICAL[head]):
        return [CANONICAL[head]] + words[1:]      # "putting the red cube in the right bin"
    if is_verb(head) and head not in ("is", "are", "was"):
        return [CANONICAL.get(head, head)] + words[1:]   # "you dropped the red cube in ..."
    np = np_end(words, 0)
    if np is None:
        return None
    tail = words[np:]
    if tail[:1] and tail[0] in PREPOSITIONS:   # (the tokenizer drops an idle "goes")
        return ["put"] + words
    for verb in _STATE_VERBS:
        if tuple(tail[:len(verb)]) == verb and tail[len(verb):len(verb) + 1] and \
                tail[len(verb)] in PREPOSITIONS:
            return ["put"] + words[:np] + tail[len(verb):]   # "the red cube is in the bin"
    return None


def _trim(words: list[str]) -> list[str]:
    while words and words[0] in (",", "but", "and", "only", "then"):
        words = words[1:]
    while words and words[-1] in (",", "but", "and", "only"):
        words = words[:-1]
    return words


def _is_state(words: list[str]) -> bool:
    """Whether ``words`` start with how something is ("the blue cube is in the right bin",
    "there is a cube on the red one"), not with a courtesy ("if you can", "if possible")."""
    if words[:2] in (["there", "is"], ["there", "are"]):
        return True
    if words[:1] in (["it"], ["they"], ["that"], ["this"]) and words[1:2] in (
            ["is"], ["are"], ["isn't"], ["aren't"], ["was"]) and words[2:3] not in (
            ["possible"], ["ok"], ["okay"], ["alright"], ["fine"], ["easy"], ["not"]):
        return True   # "if it's closed, use the right bin" (was done as if not said)
    if words[:2] in (["the", "lid"], ["its", "lid"]) and words[2:3] in (["is"], ["was"]):
        return True   # ("the lid" is no noun phrase of a cube or a bin)
    np = np_end(words, 0)
    return np is not None and words[np:np + 1] in (["is"], ["are"], ["isn't"], ["aren't"],
                                                   ["has"], ["was"])
