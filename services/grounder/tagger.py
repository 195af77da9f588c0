"""Tokens and tags: split what people type into sentences and words, and tag every word.

Known words take their tags from the lexicon. An unknown word is tagged by a fallback, never
dropped: first the closest lexicon word by spelling (Damerau-Levenshtein distance 1, or 2 for
words of seven letters or more; "bleu" -> "blue", "cubr" -> "cube"; never a common English
word, ``english.py``: "stuck" is not "stack"), then its suffix ("-est" is a
superlative, "-ly" an adverb, "-s" a plural noun), and otherwise ``FW`` (foreign word) with the
word kept and reported as not understood.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field

from services.grounder.english import is_common
from services.grounder.lexicon import (BIN_NOUNS, CANONICAL, COLOR_WORDS, LEADING_WORDS, LEXICON,
                                       MIN_CORRECTABLE, PHRASE_REWRITES, PUNCTUATION,
                                       REWRITES)

MAX_CHARS = 10_000
MAX_SENTENCE_TOKENS = 40
MAX_TOKENS = 400

_TOKEN = re.compile(r"[a-z0-9]+(?:['’\-][a-z0-9]+)*|[.,;:!?&+]|[^\sa-z0-9]")


@dataclass
class Token:
    """One word of the instruction: the surface form, the word the grammar reads, its tags."""

    index: int          # position in the whole instruction
    text: str           # as typed, lowercased
    word: str           # the lexicon word it was read as ("bleu" -> "blue")
    canonical: str      # the form features read ("cubes" -> "cube")
    tags: list[str] = field(default_factory=list)
    how: str = "lexicon"   # lexicon | spelling | suffix | unknown | punctuation


def normalize(text: str) -> str:
    """Lowercase, with accents and typographic quotes folded to ASCII where they have a form."""
    text = unicodedata.normalize("NFKC", text).lower()
    text = text.replace("’", "'").replace("‘", "'").replace("“", '"').replace("”", '"')
    return text


def tokenize(text: str, keep: frozenset = frozenset()) -> list[str]:
    """Word and punctuation tokens of a normalized text; any other symbol is its own token.

    Contractions and run-together or hyphenated forms become the words they stand for
    ("it's" -> it is, "left-most" -> leftmost, "thecenter" -> the center), and several words
    for one become that one ("get rid of" -> remove). A word in ``keep`` is never split."""
    raw = _TOKEN.findall(normalize(text[:MAX_CHARS]))
    out: list[str] = []
    for token in raw:
        if token in REWRITES:
            out.extend(REWRITES[token])
        elif token.endswith("'s") and len(token) > 2:
            out.append(token[:-2])
        elif token in ('"', "'", "(", ")", "[", "]", "*", "_", "~", "`"):
            continue  # quoting and emphasis carry no words
        elif token not in LEXICON and token not in keep and \
                (parts := split_run_together(token)) is not None:
            out.extend(parts)
        else:
            out.append(token)
        if len(out) >= MAX_TOKENS:
            break
    return _drop_idle_words(_rewrite_phrases(out))[:MAX_TOKENS]


# "right" before a place that is not a side only says "exactly" ("the cube right in front of
# you", "right next to the bin"); after these words it is the side ("on your right in front").
_PLACES_AFTER_INTENSIFIER = (("in", "front"), ("next", "to"), ("beside",), ("behind",),
                             ("by",), ("on", "top"), ("above",), ("below",), ("under",),
                             ("into",), ("onto",), ("inside",),
                             # and of time: "... in the left bin right now" dropped the cube in
                             # the right bin
                             ("now",), ("away",), ("here",), ("there",), ("after",), ("then",))
_SIDE_BEFORE = frozenset({"the", "your", "my", "to", "on", "at", "far", "his", "her", "its",
                          "from", "and", "or", "most"})


# "the blue ones go in the right bin": a thing said to go somewhere is a thing to put there;
# without the verb it reads as the verbless clause it means ("the blue ones in the right bin").
_GO = frozenset({"go", "goes", "belong", "belongs"})
_PLACE_WORDS = frozenset({"in", "into", "on", "onto", "to", "inside"})


def _is_thing_word(word: str) -> bool:
    tags = LEXICON.get(word, [])
    return (any(t.startswith(("NN", "PRP")) for t in tags) or word in COLOR_WORDS) \
        and word not in ("left", "right")


def _bin_said(words: list[str]) -> bool:
    """Whether the sentence at the end of ``words`` names a bin."""
    for word in reversed(words):
        if word in (".", "!", "?", ";"):
            return False
        if CANONICAL.get(word, word) in BIN_NOUNS:
            return True
    return False


def _drop_idle_words(words: list[str]) -> list[str]:
    """Without the words that add nothing the grammar reads: an intensifying "right", and "go"
    between a thing and its place."""
    out: list[str] = []
    for i, word in enumerate(words):
        if word in _GO and out and _is_thing_word(out[-1]) \
                and i + 1 < len(words) and words[i + 1] in _PLACE_WORDS:
            continue
        if word == "right" and (not out or out[-1] not in _SIDE_BEFORE) and (any(
                tuple(words[i + 1:i + 1 + len(place)]) == place
                for place in _PLACES_AFTER_INTENSIFIER)
                or (out and (i + 1 == len(words) or words[i + 1] in ("?", ".", "!"))
                    and (out[-1] == "," or _bin_said(out)))):
            # (and a "right" asking to agree: "... in the left bin, right?" was the right bin;
            # "move the blue cube right" is left as said)
            continue
        out.append(word)
    return out


_LONGEST_PHRASE = max(len(k) for k in PHRASE_REWRITES)


def _rewrite_phrases(words: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(words):
        for n in range(_LONGEST_PHRASE, 1, -1):
            replacement = PHRASE_REWRITES.get(tuple(words[i:i + n]))
            if replacement is not None:
                out.extend(replacement)
                i += n
                break
        else:
            out.append(words[i])
            i += 1
    return out


def split_run_together(token: str) -> list[str] | None:
    """Two known words typed as one ("thecenter", "redcube", "left-bin"), or None.

    A hyphenated word splits at its hyphens when every part is known; otherwise a small
    leading word ("the", "on") may be split off a known word, or the word may be two known
    words of three letters or more."""
    if "-" in token:
        parts = [p for p in token.split("-") if p]
        if parts and all(p in LEXICON for p in parts):
            return parts
        return None
    if not token.isalpha() or len(token) < 5:
        return None
    for lead in LEADING_WORDS:
        rest = token[len(lead):]
        if token.startswith(lead) and len(rest) >= 3 and rest in LEXICON:
            return [lead, rest]
    for cut in range(3, len(token) - 2):
        head, rest = token[:cut], token[cut:]
        if head in LEXICON and rest in LEXICON and head.isalpha():
            return [head, rest]
    return None


def _distance(a: str, b: str, limit: int) -> int:
    """Damerau-Levenshtein (optimal string alignment) distance, cut off above ``limit``."""
    if abs(len(a) - len(b)) > limit:
        return limit + 1
    previous2: list[int] = []
    previous = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        current = [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            cost = 0 if ca == cb else 1
            current[j] = min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + cost)
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                current[j] = min(current[j], previous2[j - 2] + 1)
        if min(current) > limit:
            return limit + 1
        previous2, previous = previous, current
    return previous[-1]


# Words that turn a meaning around are never read as a word one letter away ("not" is not
# "now", "nor" not "for"): the robot must see them, to ask when it cannot place them.
NEVER_CORRECTED = frozenset({"not", "nor", "never", "no", "except", "without", "instead"})
# Nor is a word read as the word it turns around by a prefix, or the other way: "unload" is
# not "load", "unselect" not "select", "restack" not "unstack" (an unknown word is asked about).
_REVERSING_PREFIXES = ("un", "de", "dis")
_CORRECTABLE = sorted(w for w in LEXICON if len(w) >= MIN_CORRECTABLE and w.isalpha())
_SPELLING_CACHE: dict[str, str | None] = {}


def spelling_match(word: str) -> str | None:
    """The lexicon word closest in spelling to an unknown ``word``, or None if none is close."""
    if word in _SPELLING_CACHE:
        return _SPELLING_CACHE[word]
    match = None
    if word.isascii() and word.isalpha() and len(word) >= MIN_CORRECTABLE \
            and word not in NEVER_CORRECTED and not is_common(word):
        limit = 2 if len(word) >= 7 else 1
        best = limit + 1
        for candidate in _CORRECTABLE:
            if _turned_around(word, candidate):
                continue
            d = _distance(word, candidate, limit)
            # Ties go to the longer candidate (more letters in common), then alphabetical.
            if d < best or (d == best and match is not None and len(candidate) > len(match)):
                best, match = d, candidate
        if best > limit:
            match = None
    if len(_SPELLING_CACHE) < 10_000:
        _SPELLING_CACHE[word] = match
    return match


def _turned_around(word: str, candidate: str) -> bool:
    """Whether ``word`` and ``candidate`` differ by a reversing prefix on one of them, the rest
    alike ("unstacks" and "stack", "restack" and "destack")."""
    for prefix in _REVERSING_PREFIXES:
        if word.startswith(prefix) == candidate.startswith(prefix):
            continue
        rests = [w[len(prefix):] if w.startswith(prefix) else w for w in (word, candidate)]
        if min(len(r) for r in rests) >= 3 and _distance(*rests, 2) <= 2:
            return True
    return False


def _suffix_tags(word: str) -> list[str] | None:
    if not (word.isascii() and word.isalpha()) or len(word) < 4:
        return None
    if word.endswith("est") or word.endswith("most"):
        return ["JJS"]
    if word.endswith("ly"):
        return ["RB"]
    if word.endswith("s") and not word.endswith("ss"):
        stem = spelling_match(word[:-1]) or (word[:-1] if word[:-1] in LEXICON else None)
        if stem is not None and any(t.startswith("NN") for t in LEXICON[stem]):
            return ["NNS"]
    return None


def tag(words: list[str], offset: int = 0) -> list[Token]:
    """Tag a list of tokens; every token comes back, known or not."""
    tokens: list[Token] = []
    for i, text in enumerate(words):
        index = offset + i
        if text in PUNCTUATION:
            tokens.append(Token(index, text, text, text, [PUNCTUATION[text]], "punctuation"))
        elif text in LEXICON:
            tokens.append(Token(index, text, text, CANONICAL[text], list(LEXICON[text])))
        elif text.isdigit():
            tokens.append(Token(index, text, text, text, ["CD"], "suffix"))
        elif (match := spelling_match(text)) is not None:
            tokens.append(Token(index, text, match, CANONICAL[match], list(LEXICON[match]),
                                "spelling"))
        elif (tags := _suffix_tags(text)) is not None:
            canonical = text
            if tags == ["NNS"]:
                stem = spelling_match(text[:-1]) or text[:-1]
                canonical = CANONICAL.get(stem, stem)
            tokens.append(Token(index, text, text, canonical, tags, "suffix"))
        else:
            tokens.append(Token(index, text, text, text, ["FW"], "unknown"))
    for token, following in zip(tokens, tokens[1:]):
        if token.canonical == "far" and following.canonical in ("left", "right"):
            # "on your far left" is the leftmost, not the one far from the robot
            token.canonical = FAR_SIDE
    return tokens


# The canonical form of "far" before a side ("the far left"): it says "the most", not "far away".
FAR_SIDE = "far_side"


def split_sentences(tokens: list[Token]) -> list[list[Token]]:
    """Sentences at final punctuation, and long sentences cut further at "and"/"then"/commas."""
    sentences: list[list[Token]] = []
    current: list[Token] = []
    for token in tokens:
        current.append(token)
        if token.tags == ["."]:
            sentences.append(current)
            current = []
    if current:
        sentences.append(current)
    out: list[list[Token]] = []
    for sentence in sentences:
        while len(sentence) > MAX_SENTENCE_TOKENS:
            cut = max((i for i, t in enumerate(sentence[:MAX_SENTENCE_TOKENS])
                       if t.word in ("and", "then", ",") and i > 0), default=MAX_SENTENCE_TOKENS)
            out.append(sentence[:cut])
            sentence = sentence[cut:]
        if any(t.tags != ["."] and t.tags != [","] for t in sentence):
            out.append(sentence)
    return out
