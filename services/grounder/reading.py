"""The words the rules of ``meaning`` read, and what they make of them: a ``Reading`` (the
instruction to ground and what it excludes), the word classes, sentences, clauses and simple noun
phrases over the tokenizer's words."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from services.grounder.lexicon import BIN_NOUNS, COLOR_WORDS, CUBE_NOUNS, LEXICON
from services.grounder.symbols import World

FILLERS = frozenset({"um", "umm", "uh", "uhh", "uhm", "erm", "er", "hmm", "hm", "mm", "ah",
                     "oh", "huh", "eh"})
NOUNS = CUBE_NOUNS | BIN_NOUNS | {"one", "ones", "cubes", "blocks", "bins", "pieces",
                                   "bricks", "boxes", "box", "stack", "pile", "tower"}
DETERMINERS = {"the", "a", "an", "this", "that", "these", "those", "your", "my", "both",
                "all", "any", "each", "every", "its"}
PREPOSITIONS = {"on", "onto", "in", "into", "to", "atop", "upon", "inside", "over"}
SIDES = {"left", "right"}
HANDS = {"hand", "arm", "gripper", "claw"}
CLAUSE_BREAKS = {",", ";", ".", "!", "?", ":", "and", "but", "then"}
SENTENCE_ENDS = {".", "!", "?", ";"}
STACK_NOUNS = {"stack", "pile", "tower"}
# Words the rules read that the tokenizer would otherwise split as run-together ("a lone").
KEEP = frozenset({"alone", "anything", "whatever", "whichever", "everything", "nothing",
                   "another", "without", "instead", "apart", "besides", "somewhere"})
MOVE_VERBS = {"pick", "take", "grab", "lift", "move", "touch", "put", "place", "stack", "drop",
               "set", "get", "remove", "disturb", "use", "shift", "carry", "knock", "bump",
               "lay", "hold", "hit", "push"}


@dataclass
class Exclusion:
    """Something the user said must not happen, with the words that said it."""

    phrase: str
    cubes: list[str] = field(default_factory=list)   # never picked up
    bins: list[str] = field(default_factory=list)    # never dropped into
    onto: list[str] = field(default_factory=list)    # cubes nothing is stacked on
    hand: str | None = None                          # never used


@dataclass
class Reading:
    """The instruction to ground, and what it excludes."""

    text: str
    exclusions: list[Exclusion] = field(default_factory=list)
    hidden: list[str] = field(default_factory=list)   # cubes a selection took out of the pool
    problems: list[str] = field(default_factory=list)
    nothing: bool = False        # the whole instruction was what not to do
    corrected: bool = False      # a correction replaced some of it
    retracted: bool = False      # a correction took some of it back ("actually, don't")
    kept_before_retraction: bool = False   # and something said before that part is left
    proposal: str = ""           # what it would do, asked "Should I ...?" in ``problems``
    proposed: list[tuple[str, str]] = field(default_factory=list)  # its stacks: (cube, onto)
    whole: bool = False          # ``problems`` say all of it: what grounding found is not added


ObjectsOf = Callable[[list[str]], list[str]]


# ---- sentences, clauses, noun phrases ---------------------------------------------------------

def sentences(words: list[str]) -> list[list[str]]:
    out, current = [], []
    for w in words:
        current.append(w)
        if w in SENTENCE_ENDS:
            out.append(current)
            current = []
    if current:
        out.append(current)
    return out


def joined(sentences: list[list[str]]) -> list[str]:
    return [w for s in sentences for w in s]


def noun_phrases(words: list[str]) -> list[tuple[int, int]]:
    """Spans ``(start, end)`` of simple noun phrases: determiners, modifiers, a noun ("the left
    bin", "the green one", "all the red cubes"), or a bare colour ("blue")."""
    spans = []
    i = 0
    while i < len(words):
        j = i
        while j < len(words) and words[j] in DETERMINERS | {"of", "two", "three", "four"} \
                and j + 1 < len(words):
            j += 1
        k = j
        while k < len(words) and (words[k] in COLOR_WORDS or words[k] in SIDES
                                  or words[k] in ("other", "lone", "single", "top", "middle",
                                                  "bottom", "blue", "nearest", "closest",
                                                  "leftmost", "rightmost", "far", "near",
                                                  "remaining", "last")):
            k += 1
        if k < len(words) and words[k] in NOUNS and (words[k] not in STACK_NOUNS or k > i):
            spans.append((i, k + 1))
            i = k + 1
        elif k > j and any(w in COLOR_WORDS for w in words[j:k]) and k > i:
            spans.append((i, k))
            i = k
        else:
            i += 1
    return spans


def kind_of(words: list[str]) -> str | None:
    if any(w in BIN_NOUNS or w in ("bins",) for w in words):
        return "bin"
    if any(w in CUBE_NOUNS or w in COLOR_WORDS or w in ("cubes", "blocks") for w in words):
        return "cube"
    return None


def is_verb(word: str) -> bool:
    return any(t.startswith("VB") for t in LEXICON.get(word, [])) and word not in (
        "is", "are", "be", "was", "like", "want", "need")


def name_of(world: World, object_id: str) -> list[str]:
    """Words that name one object uniquely, for the grammar to read back."""
    from services.grounder.references import describe
    return describe(world, object_id).split()


def np_end(words: list[str], j: int) -> int | None:
    """The end of the noun phrase starting at ``j``, or None."""
    for a, b in noun_phrases(words[j:j + 8]):
        if a == 0:
            # "the red cubes and the blue one"
            end = j + b
            while end + 1 < len(words) and words[end] in ("and", "or", "nor"):
                nxt = noun_phrases(words[end + 1:end + 9])
                if nxt and nxt[0][0] == 0:
                    end = end + 1 + nxt[0][1]
                else:
                    break
            return end
        return None
    return None


_PLACES = {"left", "right", "middle", "center", "centre", "end", "edge"}


def np_with_place_end(words: list[str], j: int) -> int | None:
    """Where the noun phrase at ``j`` ends with what says where it is: "the one on the far
    right", "the cube in the middle", "the block nearest the left bin", "the cube closest to
    you"; None when no noun phrase starts there."""
    end = np_end(words, j)
    if end is None:
        return None
    k = end
    if k < len(words) and words[k] in ("on", "in", "at", "to", "towards", "toward"):
        m = k + 1
        m += words[m:m + 1] in (["the"], ["your"], ["my"])
        m += words[m:m + 1] in (["far"], ["very"])
        if m < len(words) and words[m] in _PLACES and (m + 1 == len(words) or (
                words[m + 1] not in NOUNS and words[m + 1] not in HANDS)):  # (not "the left bin")
            m += 1
            m += words[m:m + 1] == ["side"]
            if words[m:m + 3] == ["of", "the", "table"]:
                m += 3
            return m
    if k < len(words) and words[k] in ("nearest", "closest", "next", "near", "by", "beside"):
        m = k + 1 + (words[k + 1:k + 2] == ["to"])
        if words[m:m + 1] in (["you"], ["me"]):
            return m + 1
        landmark = np_end(words, m)
        if landmark is not None:
            return landmark
    return end


def clauses(sentence: list[str]) -> list[tuple[int, int]]:
    """Spans of the clauses of a sentence, cut at commas, semicolons, "without" ("put X on Y
    without touching Z") and "and"/"but"/"then" before a verb or a prohibition."""
    cuts = [0]
    for i, w in enumerate(sentence):
        if w in (",", ";", ":") or (w == "without" and i > 0) or (
                w in ("and", "but", "then") and i + 1 < len(sentence)
                                    and (is_verb(sentence[i + 1])
                                         or (w != "then" and sentence[i + 1] == "not")
                                         or sentence[i + 1] in ("do", "don't", "never",
                                                                "just", "then", "ignore",
                                                                "keep", "leave", "hands"))):
            cuts.append(i)
    cuts.append(len(sentence))
    return [(a, b) for a, b in zip(cuts, cuts[1:]) if b > a]


def split_kinds(objects: list[str], world: World) -> tuple[list[str], list[str]]:
    cubes = [o for o in objects if world.type_of(o) == "cube"]
    bins = [o for o in objects if world.type_of(o) == "bin"]
    return cubes, bins
