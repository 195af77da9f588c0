"""A cube described another way, said as the grammar reads it: "one (either) of the (two)
blue cubes" is "one blue cube", as "a blue cube" is (any of them will do), "each of the blue
cubes" is "all the blue cubes", "the outer cubes" are the leftmost and the rightmost, "the cube
that is red" is "the red cube", and a cube said to be there before what to do with it
("there's a red cube on the left. Put it in the left bin.") is what the "it" after it means.
Read whole, "one" was an anaphor and "of the blue cubes" was lost (the red cube was picked),
and "that is red" restricted nothing (both cubes were put away)."""

from __future__ import annotations

from services.grounder.lexicon import BIN_NOUNS, CANONICAL, COLOR_WORDS, CUBE_NOUNS
from services.grounder.quantities import COUNTS
from services.grounder.reading import SENTENCE_ENDS, is_verb, np_end

# A plural cube noun said as one of them ("one of the blue cubes" is one blue cube): the
# lexicon's plurals of the cube nouns, and "ones".
SINGULAR_OF = {w: base for w, base in CANONICAL.items()
               if base in CUBE_NOUNS and w != base}
SINGULAR_OF["ones"] = "cube"
# The nouns a colour said after them ("the cube that is red") goes before.
_CUBE_HEADS = {w for w, base in CANONICAL.items() if base in CUBE_NOUNS | {"one"}}


def descriptions(words: list[str]) -> list[str]:
    """``words`` with the descriptions of the module docstring said as the grammar reads them."""
    return _outer(_colour_clauses(_one_of(_there_is(words))))


_OUTER = {"outer", "outermost", "outside"}


def _outer(words: list[str]) -> list[str]:
    """"the (two) outer (red) cubes" as "the leftmost (red) cube and the rightmost (red) cube":
    the two ends of the row (read as it was, every cube was put away)."""
    out: list[str] = []
    i = 0
    while i < len(words):
        if words[i] == "the":
            j = i + 1 + (words[i + 1:i + 2] in (["two"], ["2"]))
            if words[j:j + 1] and words[j] in _OUTER:
                k = j + 1
                colour = words[k:k + 1] if words[k:k + 1] and words[k] in COLOR_WORDS else []
                k += len(colour)
                noun = words[k] if k < len(words) else ""
                if noun in SINGULAR_OF:
                    single = [SINGULAR_OF[noun]]
                    out += ["the", "leftmost", *colour, *single, "and", "the", "rightmost",
                            *colour, *single]
                    i = k + 1
                    continue
        out.append(words[i])
        i += 1
    return out


_PRONOUNS = {"it": False, "them": True}


def _there_is(words: list[str]) -> list[str]:
    """"there's a red cube on the left. Put it in the left bin." as "put the red cube on the
    left in the left bin.": read as it was, the first sentence was a verbless put of the red
    cube on the left bin, and the second put it there again. A sentence that is only "there
    is (are) NP" names what the next sentence's first "it" ("them") means; said with nothing
    after it, it is left as it was."""
    sentences_ = _sentences(words)
    out: list[str] = []
    k = 0
    while k < len(sentences_):
        sentence = sentences_[k]
        body = [w for w in sentence if w not in SENTENCE_ENDS]
        # ("there's" is read as "there")
        lead = 2 if body[1:2] in (["is"], ["are"], ["'s"]) else 1 if body[1:2] in (
            ["a"], ["an"], ["one"], ["two"], ["three"], ["some"]) else 0
        if body[:1] == ["there"] and lead and len(body) > lead and k + 1 < len(sentences_):
            phrase = body[lead:]
            if phrase[:1] in (["a"], ["an"], ["one"]):
                phrase = ["the"] + phrase[1:]
            plural = any(w.endswith("s") and w in SINGULAR_OF for w in phrase)
            nxt = sentences_[k + 1]
            at = next((i for i, w in enumerate(nxt) if _PRONOUNS.get(w) == plural), None)
            if at is not None and any(w in _CUBE_HEADS or w in SINGULAR_OF for w in phrase):
                out += nxt[:at] + phrase + nxt[at + 1:]
                k += 2
                continue
        if body[:1] == ["there"] and lead and not any(is_verb(w) for w in body):
            k += 1   # said of the table, nothing to do ("there's a red cube on the left." was
            continue  # a put of it in the left bin)
        out += sentence
        k += 1
    return out


def _sentences(words: list[str]) -> list[list[str]]:
    """The sentences of ``words``, and a clause after a comma that starts with a verb as one
    too ("there's a red cube, put it in the left bin")."""
    out, current = [], []
    for i, w in enumerate(words):
        if w == "," and current[:1] == ["there"] and i + 1 < len(words) and \
                is_verb(words[i + 1]):
            out.append(current + ["."])
            current = []
            continue
        current.append(w)
        if w in SENTENCE_ENDS:
            out.append(current)
            current = []
    return out + ([current] if current else [])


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
            if any(w in SINGULAR_OF for w in phrase) and not any(w in BIN_NOUNS for w in phrase):
                out += ["all", *phrase]
                i = end
                continue
        if words[i] == "just" and out and is_verb(out[-1]) and \
                words[i + 1:i + 2] in (["one"], ["a"], ["the"]):
            # "put just one red cube in the left bin" was parsed as two clauses ("I don't know
            # where to put it"); "just one of them" is "only one of them", asked about
            if words[i + 2:i + 3] == ["of"]:
                out.append("only")
            i += 1
            continue
        if words[i] in ("one", "either") and words[i + 1:i + 3] == ["of", "the"]:
            end = np_end(words, i + 2)
            phrase = words[i + 2:end] if end is not None else []
            nouns = [k for k, w in enumerate(phrase) if w in SINGULAR_OF]
            if nouns and not any(w in BIN_NOUNS for w in phrase):
                k = nouns[-1]
                modifiers = [w for w in phrase[1:k] if w not in COUNTS]
                out += ["one", *modifiers, SINGULAR_OF[phrase[k]], *phrase[k + 1:]]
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
