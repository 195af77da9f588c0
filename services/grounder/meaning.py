"""What people mean besides "put X in Y": prohibitions, corrections, towers in order, sorting
rules, stacks as things — read before the grammar, as rules over the words.

``read(text, world, objects_of)`` returns a ``Reading``: the positive instruction to ground (in
plain words the grammar reads), and what the user excluded. Each rule is general, over word
classes (a colour, a side, a noun of a cube or a bin), never over whole sentences:

- **prohibitions** ("do not / don't / never pick up X", "without moving X", "hands off X",
  "ignore X", "leave X alone / where it is", "X stays put", "keep your right hand still", "X
  should not go in Y", "..., not the left one") are taken out of the instruction and kept as
  exclusions: a cube never picked up, a bin never dropped into, a hand never used. A pronoun
  right after a fronted prohibition means its object ("without moving the blue cube, put the
  green cube on top of it").
- **selections** ("everything except X", "apart from X, all the cubes", "whichever cube isn't
  red", "the cube that is neither green nor red") take X out of what the phrase may mean.
- **corrections** ("..., I mean Y", "... wait, no, Y", "hmm, actually Y is better", "no, sorry,
  Y", "scratch that, Y"): Y replaces what it corrects — a whole clause when it has a verb, the
  last place when it is a place ("on the blue cube"), else the last noun phrase of its kind.
- **towers in order** ("a tower: blue at the base, red above it, green at the very top",
  "stack them up with red on the bottom, then blue, then green"): the stacks, bottom-up.
- **sorting rules** ("blue belongs on the left", "left bin gets the blue cubes", "anything blue
  into the right bin, whatever is left over into the left bin"): every cube of the colour.
- **stacks as things** ("the stack / the pile", "whatever is sitting on the red cube", "the
  lone cube", "add the blue cube to the pile").

What a rule cannot read is left in the words, where the grounder's unknown words make the robot
ask instead of act (``core.analyze``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from services.grounder.lexicon import BIN_NOUNS, COLOR_WORDS, CUBE_NOUNS, LEXICON
from services.grounder.symbols import World
from services.grounder.tagger import tokenize

# Words that say nothing to the robot, dropped first ("so, uh, could you ...").
FILLERS = frozenset({"um", "umm", "uh", "uhh", "uhm", "erm", "er", "hmm", "hm", "mm", "ah",
                     "oh", "huh", "eh"})
_NOUNS = CUBE_NOUNS | BIN_NOUNS | {"one", "ones", "cubes", "blocks", "bins", "pieces",
                                   "bricks", "boxes", "box", "stack", "pile", "tower"}
_DETERMINERS = {"the", "a", "an", "this", "that", "these", "those", "your", "my", "both",
                "all", "any", "each", "every", "its"}
_PREPOSITIONS = {"on", "onto", "in", "into", "to", "atop", "upon", "inside", "over"}
_SIDES = {"left", "right"}
_HANDS = {"hand", "arm", "gripper", "claw"}
_CLAUSE_BREAKS = {",", ";", ".", "!", "?", ":", "and", "but", "then"}
_SENTENCE_ENDS = {".", "!", "?", ";"}
_STACK_NOUNS = {"stack", "pile", "tower"}
# Words the rules read that the tokenizer would otherwise split as run-together ("a lone").
_KEEP = frozenset({"alone", "anything", "whatever", "whichever", "everything", "nothing",
                   "another", "without", "instead", "apart", "besides", "somewhere"})
_MOVE_VERBS = {"pick", "take", "grab", "lift", "move", "touch", "put", "place", "stack", "drop",
               "set", "get", "remove", "disturb", "use", "shift", "carry", "knock", "bump",
               "lay", "hold", "hit", "push"}


@dataclass
class Exclusion:
    """Something the user said must not happen, with the words that said it."""

    phrase: str
    cubes: list[str] = field(default_factory=list)   # never picked up
    bins: list[str] = field(default_factory=list)    # never dropped into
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


ObjectsOf = Callable[[list[str]], list[str]]


def read(text: str, world: World, objects_of: ObjectsOf) -> Reading:
    """The positive instruction of ``text`` and its exclusions (see the module docstring).
    ``objects_of(words)`` grounds a noun phrase to the objects it may mean."""
    words = [w for w in tokenize(text, keep=_KEEP) if w not in FILLERS]
    reading = Reading(text="")
    words = _corrections(words, reading)
    words = _stack_things(words, world, objects_of, reading)
    words = _partitives(words)
    words = _selections(words, world, objects_of, reading)
    words = _prohibitions(words, world, objects_of, reading)
    if world.scene.task == "stacking":
        words = _towers(words, world, reading)
    else:
        words = _sorting_rules(words, world, reading)
    words = _after_done(words)
    reading.text = " ".join(words)
    content = [w for w in words if w not in _CLAUSE_BREAKS and w not in ("please", "just",
                                                                           "ok", "okay", "so",
                                                                           "now", "also")]
    if not content and reading.exclusions:
        reading.nothing = True
    return reading


# ---- sentences, clauses, noun phrases ---------------------------------------------------------

def _sentences(words: list[str]) -> list[list[str]]:
    out, current = [], []
    for w in words:
        current.append(w)
        if w in _SENTENCE_ENDS:
            out.append(current)
            current = []
    if current:
        out.append(current)
    return out


def _join(sentences: list[list[str]]) -> list[str]:
    return [w for s in sentences for w in s]


def noun_phrases(words: list[str]) -> list[tuple[int, int]]:
    """Spans ``(start, end)`` of simple noun phrases: determiners, modifiers, a noun ("the left
    bin", "the green one", "all the red cubes"), or a bare colour ("blue")."""
    spans = []
    i = 0
    while i < len(words):
        j = i
        while j < len(words) and words[j] in _DETERMINERS | {"of", "two", "three", "four"} \
                and j + 1 < len(words):
            j += 1
        k = j
        while k < len(words) and (words[k] in COLOR_WORDS or words[k] in _SIDES
                                  or words[k] in ("other", "lone", "single", "top", "middle",
                                                  "bottom", "blue", "nearest", "closest",
                                                  "leftmost", "rightmost", "far", "near",
                                                  "remaining", "last")):
            k += 1
        if k < len(words) and words[k] in _NOUNS and (words[k] not in _STACK_NOUNS or k > i):
            spans.append((i, k + 1))
            i = k + 1
        elif k > j and any(w in COLOR_WORDS for w in words[j:k]) and k > i:
            spans.append((i, k))
            i = k
        else:
            i += 1
    return spans


def _kind(words: list[str]) -> str | None:
    if any(w in BIN_NOUNS or w in ("bins",) for w in words):
        return "bin"
    if any(w in CUBE_NOUNS or w in COLOR_WORDS or w in ("cubes", "blocks") for w in words):
        return "cube"
    return None


def _is_verb(word: str) -> bool:
    return any(t.startswith("VB") for t in LEXICON.get(word, [])) and word not in (
        "is", "are", "be", "was", "like", "want", "need")


def name_of(world: World, object_id: str) -> list[str]:
    """Words that name one object uniquely, for the grammar to read back."""
    from services.grounder.references import describe
    return describe(world, object_id).split()


# ---- corrections -----------------------------------------------------------------------------

_MARKERS = (("scratch", "that"), ("i", "mean"), ("i", "meant"), ("make", "that"),
            ("or", "rather"), ("wait", "no"), ("no", "wait"), ("no", "sorry"),
            ("sorry", "no"), ("no",), ("actually",), ("rather",), ("sorry",),
            ("correction",), ("instead",))
_MARKER_WORDS = {w for m in _MARKERS for w in m} | {","}
_TRAILING = (("is", "better"), ("would", "be", "better"), ("is", "fine"), ("instead",),
             ("please",), ("is", "what", "i", "want"), ("better",))


def _marker_at(words: list[str], i: int) -> int:
    """The length of the correction marker run starting at ``i`` (0 when none)."""
    j = i
    found = False
    while j < len(words):
        for marker in _MARKERS:
            if tuple(words[j:j + len(marker)]) == marker:
                j += len(marker)
                found = True
                break
        else:
            if found and words[j] in (",", ".", "!"):
                j += 1
                continue
            break
    return j - i if found else 0


def _corrections(words: list[str], reading: Reading) -> list[str]:
    """Replace what a correction corrects (the module docstring)."""
    for _ in range(8):
        spot = _find_correction(words)
        if spot is None:
            return words
        start, marker_end = spot
        end = marker_end
        while end < len(words) and words[end] not in _SENTENCE_ENDS:
            end += 1
        fix = _strip_trailing(words[marker_end:end])
        before = words[:start]
        while before and before[-1] in (",", ".", "!", ";"):
            before = before[:-1]
        # what is corrected: this sentence up to the marker, or the sentence before
        s = len(before)
        while s > 0 and before[s - 1] not in _SENTENCE_ENDS:
            s -= 1
        corrected = before[s:]
        if not fix:
            reading.problems.append("you started to correct something but did not say what "
                                    "instead: tell me the whole instruction again")
            return words[:s] + words[end:]
        replaced = _apply_fix(corrected, fix)
        if replaced is None:
            reading.problems.append(f"I'm not sure what {' '.join(fix)!r} corrects: tell me "
                                    f"the whole instruction again")
            return words[:s] + words[end:]
        reading.corrected = True
        words = words[:s] + replaced + words[end:]
    return words


def _find_correction(words: list[str]) -> tuple[int, int] | None:
    for i in range(1, len(words)):
        if words[i - 1] not in (",", ".", "!", ";") and not (
                words[i] in ("i", "scratch", "actually", "or", "rather", "make")
                and words[i - 1] not in ("you", "to")):
            continue
        n = _marker_at(words, i)
        if n == 0:
            continue
        if words[i:i + 1] == ["make"] and not any(w in _NOUNS or w in COLOR_WORDS
                                                  for w in words[i + n:i + n + 4]):
            continue
        start = i
        while start > 0 and words[start - 1] in ("wait", ","):
            start -= 1   # "wait, no, ...": the "wait" belongs to the marker
        if words[start] == ",":
            start += 1
        content_before = [w for w in words[:start] if w not in (",", ".", "!", ";")]
        if content_before:
            return start, i + n
    return None


def _strip_trailing(fix: list[str]) -> list[str]:
    changed = True
    while changed:
        changed = False
        for tail in _TRAILING:
            if len(fix) > len(tail) and tuple(fix[-len(tail):]) == tail:
                fix = fix[:-len(tail)]
                changed = True
    return [w for w in fix if w != ","] if len(fix) > 1 else fix


def _apply_fix(corrected: list[str], fix: list[str]) -> list[str] | None:
    if not corrected:
        return None
    if _is_verb(fix[0]) or fix[0] in ("pick",):
        # a whole clause again: its pronoun means what the corrected clause moved
        spans = noun_phrases(corrected)
        first = corrected[spans[0][0]:spans[0][1]] if spans else None
        out = []
        for w in fix:
            out.extend(first if w in ("it", "them") and first else [w])
        return out + ["."]
    if fix[0] in _PREPOSITIONS:
        cut = max((i for i, w in enumerate(corrected) if w in _PREPOSITIONS and i > 0),
                  default=None)
        if cut is None:
            return None
        while cut > 0 and corrected[cut - 1] in ("on", "of", "top") and corrected[cut] in (
                "top", "of"):
            cut -= 1
        return corrected[:cut] + fix + ["."]
    spans = noun_phrases(fix)
    if not spans:
        return None
    kind = _kind(fix)
    targets = [sp for sp in noun_phrases(corrected)
               if kind is None or _kind(corrected[sp[0]:sp[1]]) in (kind, None)]
    if not targets:
        return None
    a, b = targets[-1]
    phrase = fix[spans[0][0]:spans[0][1]]
    if phrase[-1] == "one" and kind is None:
        pass
    return corrected[:a] + phrase + corrected[b:] + ["."]


# ---- stacks as things ------------------------------------------------------------------------

def _stacks(world: World) -> list[list[str]]:
    """Each stack of two or more cubes, bottom first."""
    out = []
    for cube in world.cubes:
        if world.rests_on(cube) is None and world.has_on_top(cube):
            tower, top = [cube], cube
            while True:
                above = next((c for c in world.cubes if world.rests_on(c) == top), None)
                if above is None or above in tower:
                    break
                tower.append(above)
                top = above
            out.append(tower)
    return out


def _stack_things(words: list[str], world: World, objects_of: ObjectsOf, reading: Reading
                  ) -> list[str]:
    """"the pile" as a place (its top cube) or as a thing (its cubes), "whatever is on X", "the
    lone cube", "add X to Y", "X should end up on Y"."""
    if world.scene.task != "stacking":
        return words
    stacks = _stacks(world)
    out: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        if w in ("whatever", "what", "whichever") and i + 1 < len(words) and words[i + 1] in (
                "is", "sits", "rests", "lies"):
            j = i + 2
            while j < len(words) and words[j] in ("sitting", "resting", "lying", "stacked",
                                                  "placed", "now", "currently"):
                j += 1
            if j < len(words) and words[j] in ("on", "atop", "upon"):
                j += 2 if words[j + 1:j + 3] == ["top", "of"] else 0
                np = _np_at(words, j + 1)
                below = objects_of(words[j + 1:np]) if np is not None else []
                above = [c for c in world.cubes if len(below) == 1
                         and world.rests_on(c) == below[0]]
                if len(above) == 1:
                    out += name_of(world, above[0])
                    i = np
                    continue
                if np is not None:
                    reading.problems.append(f"I see nothing on {' '.join(words[j + 1:np])}")
                    return words
        if w in ("lone", "single", "lonely", "solitary", "loose") and out and out[-1] == "the" \
                and i + 1 < len(words) and words[i + 1] in CUBE_NOUNS and stacks:
            alone = [c for c in world.cubes
                     if world.rests_on(c) is None and not world.has_on_top(c)]
            if len(alone) == 1:
                out = out[:-1] + name_of(world, alone[0])
                i += 2
                continue
        if w in _STACK_NOUNS and out and out[-1] in ("the", "that", "this", "your"):
            if len(stacks) != 1:
                reading.problems.append("I see " + ("no stack" if not stacks else
                                                    f"{len(stacks)} stacks")
                                        + f" on the table (you said 'the {w}'): tell me which "
                                          f"cube you mean")
                return words
            tower = stacks[0]
            out.pop()
            place = len(out) >= 1 and out[-1] in ("on", "onto", "to", "atop", "of", "upon")
            if len(out) >= 3 and out[-3:] == ["the", "top", "of"]:
                out = out[:-3]
                place = True
                if not out or out[-1] not in ("on", "onto", "to", "atop"):
                    out.append("on")
            if place:
                if out[-1] == "to":
                    out[-1] = "on"
                out += name_of(world, tower[-1])
            else:
                names = [name_of(world, c) for c in reversed(tower)]
                for k, n in enumerate(names):
                    out += (["and"] if k else []) + n
            i += 1
            continue
        out.append(w)
        i += 1
    # "add X to Y": put X on Y; "X should end up on Y": put X on Y
    result: list[str] = []
    for sentence in _sentences(out):
        if sentence and sentence[0] == "add" and "on" in sentence:
            sentence = ["put"] + sentence[1:]
        for modal in ("should", "must", "will", "can"):
            if modal in sentence:
                m = sentence.index(modal)
                rest = sentence[m + 1:]
                for verb in (["end", "up"], ["go"], ["be"], ["sit"], ["end"], ["wind", "up"]):
                    if rest[:len(verb)] == verb and rest[len(verb):len(verb) + 1] and \
                            rest[len(verb)] in _PREPOSITIONS and m > 0:
                        sentence = ["put"] + sentence[:m] + rest[len(verb):]
                        break
        result += sentence
    return [w for k, w in enumerate(result) if not (w == "over" and k + 1 < len(result)
                                                    and result[k + 1] in ("onto", "on", "to"))]


# ---- partitives ------------------------------------------------------------------------------

def _partitives(words: list[str]) -> list[str]:
    """"Of the two red cubes, take the one nearer to you": the one of those red cubes."""
    out = []
    for sentence in _sentences(words):
        if sentence[:2] == ["of", "the"] and "," in sentence:
            comma = sentence.index(",")
            head = sentence[2:comma]
            colors = [w for w in head if w in COLOR_WORDS]
            rest = sentence[comma + 1:]
            if colors and "one" in rest:
                k = rest.index("one")
                rest = rest[:k] + [colors[0], "cube"] + rest[k + 1:]
                sentence = rest
        out += sentence
    return out


# ---- selections ------------------------------------------------------------------------------

def _selections(words: list[str], world: World, objects_of: ObjectsOf,
                reading: Reading) -> list[str]:
    """"everything except X", "apart from X, all ...", "whichever cube isn't red", "the cube
    that is neither green nor red": X out of the pool the phrase is read in."""
    out: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        two = tuple(words[i:i + 2])
        lead = 2 if two in (("apart", "from"), ("other", "than"), ("except", "for"),
                            ("aside", "from")) else 1 if w in ("except", "besides",
                                                                "excluding", "but") else 0
        if lead and (w != "but" or (out and out[-1] in ("cubes", "all", "everything"))):
            j = i + lead
            np = _np_at(words, j)
            if np is not None:
                phrase = " ".join(words[i:np])
                excluded = objects_of(words[j:np])
                if excluded:
                    reading.exclusions.append(Exclusion(phrase=phrase, cubes=excluded))
                    reading.hidden += excluded
                    i = np
                    if i < len(words) and words[i] == "," and (not out or out[-1] == ","):
                        i += 1
                    continue
        if w in ("whichever", "whatever", "which", "that") and i + 1 < len(words):
            # "whichever cube isn't red", "the cube that is not red", "... neither green nor red"
            j = i + 1
            noun = None
            if w in ("whichever", "whatever") and words[j] in _NOUNS:
                noun = words[j]
                j += 1
            if j + 1 < len(words) and words[j] in ("is", "are"):
                colors, k = _negated_colors(words, j + 1)
                if colors:
                    cubes = [c for c in world.cubes if world.color_of(c) in colors]
                    left = [c for c in world.cubes if c not in cubes]
                    reading.exclusions.append(Exclusion(phrase=" ".join(words[i:k]),
                                                        cubes=cubes))
                    if noun is not None and len(left) == 1:
                        out += name_of(world, left[0])   # the one cube it can be
                    elif noun is not None:
                        reading.hidden += cubes
                        out += ["the", noun]
                    else:
                        reading.hidden += cubes
                    i = k
                    continue
        out.append(w)
        i += 1
    return out


def _negated_colors(words: list[str], j: int) -> tuple[list[str], int]:
    """The colours of "not red" / "neither green nor red" at ``j``, and where they end."""
    if j < len(words) and words[j] == "not" and j + 1 < len(words) \
            and words[j + 1] in COLOR_WORDS:
        return [words[j + 1]], j + 2
    if j < len(words) and words[j] == "neither":
        colors, k = [], j + 1
        while k < len(words) and (words[k] in COLOR_WORDS or words[k] in ("nor", "or", ",")):
            if words[k] in COLOR_WORDS:
                colors.append(words[k])
            k += 1
        return colors, k
    return [], j


def _np_at(words: list[str], j: int) -> int | None:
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


# ---- prohibitions ----------------------------------------------------------------------------

def _clauses(sentence: list[str]) -> list[tuple[int, int]]:
    """Spans of the clauses of a sentence, cut at commas, semicolons and "and"/"but"/"then"
    before a verb or a prohibition."""
    cuts = [0]
    for i, w in enumerate(sentence):
        if w in (",", ";", ":") or (w in ("and", "but", "then") and i + 1 < len(sentence)
                                    and (_is_verb(sentence[i + 1])
                                         or sentence[i + 1] in ("do", "don't", "never",
                                                                "just", "then", "ignore",
                                                                "keep", "leave", "hands"))):
            cuts.append(i)
    cuts.append(len(sentence))
    return [(a, b) for a, b in zip(cuts, cuts[1:]) if b > a]


def _prohibitions(words: list[str], world: World, objects_of: ObjectsOf,
                  reading: Reading) -> list[str]:
    out_sentences = []
    pending_pronoun: list[str] | None = None
    for sentence in _sentences(words):
        kept: list[str] = []
        for a, b in _clauses(sentence):
            clause = sentence[a:b]
            lead = clause[:1] if clause and clause[0] in (",", ";", ":", "and", "but",
                                                          "then") else []
            body = clause[len(lead):]
            found = _prohibition(body, world, objects_of) or _not_that(body, kept, world,
                                                                        objects_of)
            if found is None:
                if pending_pronoun is not None and any(w not in _CLAUSE_BREAKS for w in body):
                    body = [w for v in body for w in (pending_pronoun if v == "it" else [v])]
                    pending_pronoun = None
                kept += (lead if kept else []) + body
                continue
            exclusion, subject, remainder = found
            reading.exclusions.append(exclusion)
            if subject:
                pending_pronoun = subject
            if remainder:
                kept += (lead if kept else []) + remainder
        kept = _tidy_clause(kept)
        if kept:
            out_sentences.append(kept + ([] if kept[-1] in _SENTENCE_ENDS else ["."]))
    return _join(out_sentences)


def _tidy_clause(words: list[str]) -> list[str]:
    while words and words[0] in (",", ";", ":", "and", "but", "then", "just"):
        words = words[1:]
    while words and words[-1] in (",", ";", ":", "and", "but"):
        words = words[:-1]
    if words and all(w in _SENTENCE_ENDS or w in ("please", "just", "ok", "okay")
                     for w in words):
        return []
    return words


def _prohibition(body: list[str], world: World, objects_of: ObjectsOf
                 ) -> tuple[Exclusion, list[str] | None, list[str]] | None:
    """``(exclusion, subject, remainder)`` when the clause says what not to do; ``subject`` is
    the noun phrase a following "it" means; ``remainder`` what the clause says to do besides."""
    words = [w for w in body if w not in ("please", "just", "also")]
    phrase = " ".join(w for w in body if w not in (",", "."))
    if not words:
        return None
    # a hand: "keep your right hand still", "don't use your left arm", "only use your left hand"
    hand = _hand_kept_still(words)
    if hand is not None:
        return Exclusion(phrase=phrase, hand=hand), None, []
    start = 0
    while start < len(words) and words[start] in ("so", "now", "ok", "okay", "and", "but"):
        start += 1
    words = words[start:]
    neg = None
    if words[:2] in (["do", "not"], ["does", "not"]) or words[:1] == ["never"]:
        neg = 2 if words[0] in ("do", "does") else 1
        rest = words[neg:]
        while rest and rest[0] in ("ever", "even", "please"):
            rest = rest[1:]
        if rest[:1] == ["move"] and rest[1:3] in (["any", "of"], ["anything"]) or \
                rest[:2] in (["touch", "anything"], ["move", "anything"]):
            return Exclusion(phrase=phrase, cubes=list(world.cubes)), None, []
        if rest and rest[0] in _MOVE_VERBS or rest[:2] == ["pick", "up"]:
            verb_end = 1
            while verb_end < len(rest) and rest[verb_end] in ("up", "down", "away", "with"):
                verb_end += 1
            if rest[0] == "use":
                side = next((w for w in rest if w in _SIDES), None)
                if side is not None and any(w in _HANDS for w in rest):
                    return Exclusion(phrase=phrase, hand=side), None, []
            np = _np_at(rest, verb_end)
            if np is None:
                return None
            target = rest[verb_end:np]
            cubes, bins = _split_kinds(objects_of(target), world)
            after = rest[np:]
            if bins and not cubes:
                return Exclusion(phrase=phrase, bins=bins), None, []
            if after and after[0] in ("in", "into", "on", "onto") and cubes:
                # "don't put the red cube in the right bin": that bin, for every cube here
                place_np = _np_at(after, 1)
                if place_np is not None:
                    _, places = _split_kinds(objects_of(after[1:place_np]), world)
                    if places:
                        return Exclusion(phrase=phrase, bins=places), target, []
            return Exclusion(phrase=phrase, cubes=cubes), target, []
        return None
    if words[:1] == ["without"] and len(words) > 1 and words[1] in _MOVE_VERBS | {
            "moving", "touching", "disturbing", "using", "picking", "lifting"}:
        rest = words[2:]
        if rest[:1] == ["up"]:
            rest = rest[1:]
        np = _np_at(rest, 0)
        if np is None:
            return None
        if words[1] == "using":
            side = next((w for w in rest[:np] if w in _SIDES), None)
            if side is not None:
                return Exclusion(phrase=phrase, hand=side), None, rest[np:]
        cubes, _ = _split_kinds(objects_of(rest[:np]), world)
        return Exclusion(phrase=phrase, cubes=cubes), rest[:np], rest[np:]
    if words[:2] == ["hands", "off"] or words[:1] in (["ignore"], ["avoid"]) or \
            words[:2] in (["stay", "away"], ["keep", "away"]):
        skip = 2 if words[0] in ("hands", "stay", "keep") else 1
        if words[skip:skip + 1] == ["from"]:
            skip += 1
        np = _np_at(words, skip)
        if np is None:
            return None
        cubes, bins = _split_kinds(objects_of(words[skip:np]), world)
        return Exclusion(phrase=phrase, cubes=cubes, bins=bins), words[skip:np], words[np:]
    if words[:1] == ["leave"]:
        np = _np_at(words, 1)
        if np is not None:
            tail = words[np:]
            for still in (["alone"], ["where", "it", "is"], ["where", "they", "are"],
                          ["as", "it", "is"], ["as", "they", "are"], ["in", "place"],
                          ["be"], ["untouched"], ["there"]):
                if tail[:len(still)] == still:
                    cubes, bins = _split_kinds(objects_of(words[1:np]), world)
                    return Exclusion(phrase=phrase, cubes=cubes, bins=bins), words[1:np], \
                        tail[len(still):]
        return None
    # "X stays put", "X should stay where it is", "X should not go in the right bin"
    np = _np_at(words, 0)
    if np is not None and np < len(words):
        subject, tail = words[:np], words[np:]
        modal = 1 if tail[0] in ("should", "must", "will", "shall", "can") else 0
        verb = tail[modal:]
        if verb[:1] in (["stay"], ["stays"], ["remain"], ["remains"]) and (
                verb[1:2] in (["put"], ["where"], ["still"], ["there"], ["in"], ["as"])
                or len(verb) == 1):
            cubes, bins = _split_kinds(objects_of(subject), world)
            return Exclusion(phrase=phrase, cubes=cubes, bins=bins), None, []
        if verb[:1] == ["not"] or (modal == 0 and verb[:2] in (["do", "not"], ["does", "not"])):
            rest = verb[1:] if verb[0] == "not" else verb[2:]
            if rest[:1] in (["go"], ["be"], ["end"]) and len(rest) > 1:
                k = 1 + (rest[1:2] == ["up"])
                if rest[k:k + 1] and rest[k] in _PREPOSITIONS:
                    place_np = _np_at(rest, k + 1)
                    if place_np is not None:
                        _, places = _split_kinds(objects_of(rest[k + 1:place_np]), world)
                        if places:
                            return Exclusion(phrase=phrase, bins=places), subject, []
    return None


def _not_that(body: list[str], before: list[str], world: World, objects_of: ObjectsOf
              ) -> tuple[Exclusion, None, list[str]] | None:
    """"..., not the left one" after "in the right bin": the left bin is excluded; the noun
    "one" is the noun of the last noun phrase before it."""
    if body[:1] != ["not"] or _np_at(body, 1) != len(body) - (body[-1:] == ["."]) or not before:
        return None
    target = [w for w in body[1:] if w != "."]
    spans = noun_phrases(before)
    if target[-1] in ("one", "ones") and spans:
        noun = before[spans[-1][1] - 1]
        target = target[:-1] + [noun if noun in _NOUNS else "one"]
    cubes, bins = _split_kinds(objects_of(target), world)
    if not cubes and not bins:
        return None
    return Exclusion(phrase=" ".join(body), cubes=cubes, bins=bins), None, []


def _hand_kept_still(words: list[str]) -> str | None:
    """The hand of "keep your right hand still / out of this / free", "don't use your left
    arm"; the other hand of "use only your left hand"."""
    side = next((w for w in words if w in _SIDES), None)
    if side is None or not any(w in _HANDS for w in words):
        return None
    if words[0] in ("keep", "hold") and any(w in ("still", "free", "out", "away", "idle",
                                                  "empty", "down", "back", "behind")
                                            for w in words):
        return side
    if words[:1] == ["only"] or words[1:2] == ["only"] or "only" in words[:4]:
        return "right" if side == "left" else "left"
    return None


def _split_kinds(objects: list[str], world: World) -> tuple[list[str], list[str]]:
    cubes = [o for o in objects if world.type_of(o) == "cube"]
    bins = [o for o in objects if world.type_of(o) == "bin"]
    return cubes, bins


# ---- towers in order -------------------------------------------------------------------------

_BOTTOM = ({"base", "bottom", "foundation"}, "bottom")
_TOP = ({"top"}, "top")


def _towers(words: list[str], world: World, reading: Reading) -> list[str]:
    """A tower said as its colours in order, bottom-up: the stacks that build it."""
    out = []
    for sentence in _sentences(words):
        order = _tower_order(sentence)
        if order is None:
            out += sentence
            continue
        cubes = []
        for color in order:
            of_color = [c for c in world.cubes if world.color_of(c) == color]
            if len(of_color) != 1:
                reading.problems.append(f"I see {len(of_color) or 'no'} {color} cubes: tell me "
                                        f"which one goes in the tower")
                return words
            cubes.append(of_color[0])
        for below, above in zip(cubes, cubes[1:]):
            out += ["put"] + name_of(world, above) + ["on"] + name_of(world, below) + \
                [",", "then"]
        out = out[:-2] + ["."]
    return out


def _tower_order(sentence: list[str]) -> list[str] | None:
    """The colours of a tower sentence bottom-up, or None when it is not one."""
    said_tower = any(w in ("tower", "pile", "build") for w in sentence) or \
        any(sentence[i:i + 2] in (["stack", "them"], ["pile", "them"]) for i in
            range(len(sentence)))
    colors = [(i, w) for i, w in enumerate(sentence) if w in COLOR_WORDS]
    if not said_tower or len({c for _, c in colors}) < 2:
        return None
    bottom, middle, top = [], [], []
    for k, (i, color) in enumerate(colors):
        end = colors[k + 1][0] if k + 1 < len(colors) else len(sentence)
        start = colors[k - 1][0] + 1 if k else 0
        after = sentence[i + 1:end]
        before = sentence[start:i]
        near = after[:6] + before[-3:]
        if any(w in _BOTTOM[0] for w in near) or "first" in before[-2:]:
            bottom.append(color)
        elif any(w in _TOP[0] for w in after[:6]) or "last" in before[-2:] \
                or "finally" in before[-2:]:
            top.append(color)
        else:
            middle.append(color)
    order = bottom + middle + top
    if len(set(order)) != len(order):
        return None
    return order


# ---- sorting rules ---------------------------------------------------------------------------

_REMAINDER = (["whatever", "is", "left", "over"], ["whatever", "is", "left"],
              ["whatever", "remains"], ["the", "rest"], ["everything", "else"],
              ["all", "cubes", "else"], ["anything", "else"], ["the", "others"],
              ["the", "other", "ones"], ["the", "remaining", "ones"], ["the", "remaining",
                                                                       "cubes"])


def _sorting_rules(words: list[str], world: World, reading: Reading) -> list[str]:
    """Rules that say where each colour goes: every cube of the colour, to that bin; "the rest"
    is every colour no rule of the instruction names."""
    sentences = _sentences(words)
    rules_of = [_rules_of(sentence) for sentence in sentences]
    present = list(dict.fromkeys(world.color_of(c) for c in world.cubes))
    said = [c for rules in rules_of if rules for c, _ in rules if c is not None]
    out = []
    for sentence, rules in zip(sentences, rules_of):
        if rules is None:
            out += sentence
            continue
        for color, side in rules:
            colors = [color] if color is not None else [c for c in present if c not in said]
            for c in colors:
                if c in present:
                    out += ["put", "all", "the", c, "cubes", "in", "the", side, "bin", "."]
    return out


def _rules_of(sentence: list[str]) -> list[tuple[str | None, str]] | None:
    """``[(colour or None for the rest, side)]`` when the whole sentence is sorting rules."""
    words = [w for w in sentence if w not in ("please", "just")]
    if words[:1] == ["sort"]:
        colon = next((i for i, w in enumerate(words) if w in (",", ":")), None)
        if colon is None:
            return None
        words = words[colon + 1:]
    parts: list[list[str]] = [[]]
    for w in words:
        if w in (",", ";", ".", "and", "!", ":"):
            if parts[-1]:
                parts.append([])
        else:
            parts[-1].append(w)
    parts = [p for p in parts if p]
    if len(parts) < 1:
        return None
    rules = []
    for part in parts:
        rule = _rule(part)
        if rule is None:
            return None
        rules.append(rule)
    if not any(_ruly(p) for p in parts) and len(rules) < 2:
        return None
    return rules


def _ruly(part: list[str]) -> bool:
    """A word only a rule uses ("belongs", "gets", "anything")."""
    return any(w in ("belongs", "belong", "gets", "get", "anything", "everything", "whatever",
                     "goes", "receives", "takes") for w in part)


def _rule(part: list[str]) -> tuple[str | None, str] | None:
    side = next((w for w in part if w in _SIDES), None)
    if side is None:
        return None
    for rest in _REMAINDER:
        if any(part[k:k + len(rest)] == rest for k in range(len(part))):
            after = part[part.index(rest[-1]) + 1:]   # "whatever is left over into the left bin"
            side = next((w for w in after if w in _SIDES), side)
            return None, side
    colors = [w for w in part if w in COLOR_WORDS]
    if len(colors) != 1:
        return None
    allowed = COLOR_WORDS | _SIDES | {"the", "all", "any", "anything", "everything", "cube",
                                      "cubes", "ones", "one", "block", "blocks", "belongs",
                                      "belong", "goes", "go", "to", "into", "in", "on", "bin",
                                      "side", "gets", "get", "takes", "receives", "is", "for",
                                      "should", "must", "can", "box", "basket", "that",
                                      "are", "cube", "pieces", "piece", "every"}
    if any(w not in allowed for w in part):
        return None
    return colors[0], side


# ---- "once that's done" ---------------------------------------------------------------------

def _after_done(words: list[str]) -> list[str]:
    """"once that is done, ..." and "when you are done, ...": then; "once you have dropped X in
    Y, ...": drop X in Y, then ...; "X can go in Y": put X in Y."""
    out: list[str] = []
    i = 0
    while i < len(words):
        seq = words[i:i + 4]
        if seq[:1] in (["once"], ["when"], ["after"]) and seq[1:4] in (
                ["that", "is", "done"], ["it", "is", "done"], ["you", "are", "done"]):
            out.append("then")
            i += 4
            continue
        if seq[:1] in (["once"], ["after"], ["when"]) and seq[1:3] == ["you", "have"] and \
                (not out or out[-1] in _SENTENCE_ENDS) and "," in words[i:]:
            comma = words.index(",", i)
            out += words[i + 3:comma] + [",", "then"]
            i = comma + 1
            continue
        out.append(words[i])
        i += 1
    return _modal_go(out)


def _modal_go(words: list[str]) -> list[str]:
    """"the blue cube can go in the right bin" (should, must, will): put it there."""
    out: list[str] = []
    for sentence in _sentences(words):
        for a, b in reversed(_clauses(sentence)):
            clause = sentence[a:b]
            lead = 1 if clause and clause[0] in (",", ";", ":", "and", "but", "then") else 0
            while lead < len(clause) and clause[lead] == "then":
                lead += 1
            np = _np_at(clause, lead)
            if np is not None and clause[np:np + 1] in (["can"], ["should"], ["must"],
                                                        ["will"], ["could"]) \
                    and clause[np + 1:np + 2] == ["go"] and clause[np + 2:np + 3] and \
                    clause[np + 2] in _PREPOSITIONS:
                clause = clause[:lead] + ["put"] + clause[lead:np] + clause[np + 2:]
                sentence = sentence[:a] + clause + sentence[b:]
        out += sentence
    return out
