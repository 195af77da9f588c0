"""The recognizer's language model and pronunciation dictionary, built from sentences.

- ``kneser_ney``: an interpolated Kneser–Ney n-gram model (Chen and Goodman, *An Empirical
  Study of Smoothing Techniques for Language Modeling*, 1998, section 3: one absolute discount
  per order, D = n1 / (n1 + 2 n2); lower orders estimated from continuation counts N1+(. w)),
  ``arpa_text`` writes it in the ARPA back-off format that pocketsphinx reads: a seen n-gram
  carries its interpolated probability, a context its interpolation weight as back-off weight.
- ``class_model``: the same sentences with the words that fill one slot (``SLOT_CLASSES``) as
  their class, expanded back to words; ``mixture``: two such models interpolated as one
  back-off model; ``with_frames``: instructions with ways of asking before them.
- ``pronunciations``: each word's phones from the CMU dictionary; a word the dictionary lacks is
  a compound of two dictionary words ("leftmost" = left + most), a contraction written without
  its apostrophe ("dont"), or else spelled out letter by letter. None is ever left out.
- ``build``: the mixed model and the dictionary, over instruction texts, answer phrases and
  ways of asking, with a manifest that holds the
  hash of the inputs (the packaged model is rebuilt when they change; a test checks it).

Pure: text in, text out; the caller reads and writes the files.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

BUILDER_VERSION = 6
ORDER = 3
# Words that fill the same slot of an instruction: the class model (``class_model``) makes what
# was said with one of them as likely with the others ("put a blue block on ..." where the
# corpus mostly says "the"; a color or a bin's name that a scene's sentences never used with
# that verb). Only the words the sentences have take part.
SLOT_CLASSES: dict[str, tuple[str, ...]] = {
    "DET": ("the", "a"),
    "COLOR": ("red", "blue", "green", "yellow", "orange", "purple", "black", "white", "pink",
              "gray", "brown"),
    "CUBE": ("cube", "block", "brick", "piece", "square"),
    "CUBES": ("cubes", "blocks", "bricks", "pieces"),
    "BIN": ("bin", "basket", "container", "bucket", "tray", "crate"),
    "SIDE": ("left", "right"),
    "MOST": ("leftmost", "rightmost", "closest", "nearest", "farthest", "furthest", "innermost",
             "outermost", "topmost", "lowest"),
    "PICK": ("grab", "take", "get", "grasp"),
    "PUT": ("put", "place", "set", "drop"),
    "HAND": ("hand", "arm", "gripper"),
    "ORDINAL": ("first", "second", "third", "fourth", "fifth"),
    "NUMBER": ("two", "three", "four", "five"),
}
# The classes whose every word is in the model even where no sentence says it: counts and
# ordinals are a closed set that the grounder reads whole ("the four red cubes" is understood
# in a scene whose sentences only ever said "two"), and a word missing from the model is a word
# the recognizer can never hear (it heard "put the for red cubes").
CLOSED_CLASSES = ("ORDINAL", "NUMBER")
# The classes whose words are all alike in the class model: which color or side is meant is
# the scene's business, and "a" is as good as "the" wherever one of them is said. In the
# others a word's share goes as the square root of its count (with all alike, the rare
# "lowest" took as much of the superlatives as "leftmost", and "of course" was heard "put the
# lowest").
UNIFORM_CLASSES = ("DET", "COLOR", "SIDE")
CLASS_EXPONENT = 0.5
# The class model's share of the mixture with the word model.
CLASS_WEIGHT = 0.3
# How many instructions each way of asking ("could you", ``build``'s frames) is put before.
FRAME_USES = 8
START, END = "<s>", "</s>"
# ARPA's stand-in for log10(0): the start symbol is a context, never a predicted word.
LOG10_ZERO = -99.0

_WORD = re.compile(r"[a-z0-9]+(?:'[a-z]+)?")
_DIGITS = {"0": "zero", "1": "one", "2": "two", "3": "three", "4": "four", "5": "five",
           "6": "six", "7": "seven", "8": "eight", "9": "nine", "10": "ten"}
# Ordinals as written ("the 2nd red cube") and as said ("the second red cube").
_ORDINALS = {"1st": "first", "2nd": "second", "3rd": "third", "4th": "fourth", "5th": "fifth",
             "6th": "sixth", "7th": "seventh", "8th": "eighth", "9th": "ninth", "10th": "tenth"}


def words_of(text: str) -> list[str]:
    """The spoken words of a written text: lower case, punctuation gone, small numbers and
    ordinals as words ("2" -> "two", "2nd" -> "second")."""
    text = text.lower().replace("’", "'")
    return [_DIGITS.get(w) or _ORDINALS.get(w, w) for w in _WORD.findall(text)]


# --- the n-gram model --------------------------------------------------------------------------

def _discount(counts: Iterable[int]) -> float:
    """Chen and Goodman's single discount for one order: n1 / (n1 + 2 n2), kept in (0, 1)."""
    histogram = Counter(c for c in counts if c <= 2)
    n1, n2 = histogram[1], histogram[2]
    if n1 == 0:
        return 0.5
    return min(max(n1 / (n1 + 2 * n2), 0.05), 0.95)


@dataclass
class BackoffModel:
    """A back-off n-gram model in memory: ``probability[n][gram]`` for the n-grams it lists,
    ``backoff[n][context]`` for the contexts of length n it has seen (plain numbers, not logs)."""
    order: int
    probability: list[dict]
    backoff: list[dict]

    @classmethod
    def empty(cls, order: int) -> "BackoffModel":
        return cls(order, [dict() for _ in range(order + 1)], [dict() for _ in range(order + 1)])

    def p(self, gram: tuple[str, ...]) -> float:
        """P(gram[-1] | gram[:-1]), backing off through the contexts it has not seen."""
        gram = gram[-self.order:]
        n = len(gram)
        if gram in self.probability[n]:
            return self.probability[n][gram]
        if n == 1:
            return 0.0
        return self.backoff[n - 1].get(gram[:-1], 1.0) * self.p(gram[1:])


def kneser_ney(sentences: Sequence[Sequence[str]], order: int = ORDER) -> BackoffModel:
    """The interpolated Kneser–Ney model of ``sentences`` (lists of words)."""
    if order < 1:
        raise ValueError(f"the order must be at least 1, not {order}")
    padded = [[START] + list(s) + [END] for s in sentences if s]
    if not padded:
        raise ValueError("no sentences to build a language model from")
    raw: list[Counter] = [Counter() for _ in range(order + 1)]
    for sentence in padded:
        for n in range(1, order + 1):
            for i in range(1 if n == 1 else 0, len(sentence) - n + 1):
                raw[n][tuple(sentence[i:i + n])] += 1
    # The counts each order is estimated from: raw for the highest order and for n-grams that
    # start a sentence (nothing can precede <s>), continuation counts N1+(. w) otherwise.
    counts: list[Counter] = [Counter() for _ in range(order + 1)]
    counts[order] = raw[order]
    for n in range(order - 1, 0, -1):
        continuation = Counter(gram[1:] for gram in raw[n + 1])
        for gram, count in raw[n].items():
            counts[n][gram] = count if gram[0] == START else continuation[gram]
    vocabulary = sorted({w for s in padded for w in s} - {START})
    discounts = {n: _discount(counts[n].values()) for n in range(1, order + 1)}

    # Per context: the total count and the number of distinct followers.
    totals: list[dict] = [defaultdict(int) for _ in range(order + 1)]
    followers: list[dict] = [defaultdict(int) for _ in range(order + 1)]
    for n in range(1, order + 1):
        for gram, count in counts[n].items():
            totals[n][gram[:-1]] += count
            followers[n][gram[:-1]] += 1

    model = BackoffModel.empty(order)
    probability, backoff = model.probability, model.backoff
    # Unigrams: interpolated with the uniform distribution over the vocabulary.
    total, types = totals[1][()], followers[1][()]
    weight = discounts[1] * types / total
    uniform = 1.0 / len(vocabulary)
    for word in vocabulary:
        probability[1][(word,)] = max(counts[1][(word,)] - discounts[1], 0) / total \
            + weight * uniform
    for n in range(2, order + 1):
        d = discounts[n]
        for context, context_total in totals[n].items():
            backoff[n - 1][context] = d * followers[n][context] / context_total
        for gram, count in counts[n].items():
            context = gram[:-1]
            probability[n][gram] = (max(count - d, 0) / totals[n][context]
                                    + backoff[n - 1][context] * model.p(gram[1:]))
    return model


def arpa_text(model: BackoffModel, header: Sequence[str] = ()) -> str:
    """``model`` in the ARPA back-off format; ``header`` lines go before ``\\data\\`` as
    comments. The start symbol is listed as a word that is never predicted."""
    order, probability, backoff = model.order, model.probability, model.backoff
    lines = [f"# {line}" for line in header]
    lines += ["", "\\data\\"]
    sizes = {n: len(probability[n]) + (1 if n == 1 else 0) for n in range(1, order + 1)}
    lines += [f"ngram {n}={sizes[n]}" for n in range(1, order + 1)]
    for n in range(1, order + 1):
        lines += ["", f"\\{n}-grams:"]
        entries = sorted(probability[n].items())
        if n == 1:
            entries = sorted(entries + [((START,), None)])
        for gram, p in entries:
            logp = LOG10_ZERO if p is None else math.log10(p)
            row = f"{logp:.6f}\t{' '.join(gram)}"
            if n < order and gram in backoff[n]:
                row += f"\t{math.log10(backoff[n][gram]):.6f}"
            elif n < order and gram == (START,):
                row += "\t0.000000"
            lines.append(row)
    lines += ["", "\\end\\", ""]
    return "\n".join(lines)


def kneser_ney_arpa(sentences: Sequence[Sequence[str]], order: int = ORDER,
                    header: Sequence[str] = ()) -> str:
    """The ARPA text of the interpolated Kneser–Ney model of ``sentences``."""
    return arpa_text(kneser_ney(sentences, order), header)


# --- words that fill the same slot -------------------------------------------------------------

def class_model(sentences: Sequence[Sequence[str]], classes: Mapping[str, Sequence[str]],
                order: int = ORDER, exponent: float = 0.5,
                uniform: Iterable[str] = (), closed: Iterable[str] = ()) -> BackoffModel:
    """A class n-gram model over the same words: each word of a class is its class in the
    n-grams (Brown et al., *Class-based n-gram models of natural language*, 1992), so that
    what was said with one color or one determiner is as likely with the others,
    P(w | h) = P(class(w) | classes(h)) P(w | class(w)). A word's share of its class goes as its
    count to ``exponent`` (0: all alike, 1: as often as seen), in the ``uniform`` classes all
    alike. Only words the sentences have are in a class, and a class needs two of them; but a
    ``closed`` class has all its words when the sentences say one of them, each counted once
    more than it was seen."""
    uniform, closed = set(uniform), set(closed)
    seen = Counter(w for s in sentences for w in s)
    token_of: dict[str, str] = {}
    members: dict[str, dict[str, float]] = {}
    for name, words in classes.items():
        said = [w for w in dict.fromkeys(words) if seen[w] and w not in token_of]
        present = ([w for w in dict.fromkeys(words) if w not in token_of]
                   if name in closed and said else said)
        if len(present) < 2:
            continue
        token = f"[{name}]"
        power = 0.0 if name in uniform else exponent
        extra = 1 if name in closed else 0
        weights = {w: (seen[w] + extra) ** power for w in present}
        total = sum(weights.values())
        members[token] = {w: x / total for w, x in weights.items()}
        token_of.update((w, token) for w in present)
    tokens = kneser_ney([[token_of.get(w, w) for w in s] for s in sentences], order)

    def expand(gram: tuple[str, ...]) -> Iterable[tuple[tuple[str, ...], float]]:
        """The word n-grams a class n-gram stands for, each with its last word's share."""
        choices = [list(members[t].items()) if t in members else [(t, 1.0)] for t in gram]
        for combination in itertools.product(*choices):
            yield tuple(w for w, _ in combination), combination[-1][1]

    words = BackoffModel.empty(order)
    for n in range(1, order + 1):
        for gram, p in tokens.probability[n].items():
            for word_gram, share in expand(gram):
                words.probability[n][word_gram] = p * share
        for context, weight in tokens.backoff[n].items():
            for word_context, _ in expand(context):
                words.backoff[n][word_context] = weight
    return words


def mixture(models: Sequence[BackoffModel], weights: Sequence[float]) -> BackoffModel:
    """The linear interpolation of back-off models as one back-off model (as SRILM's
    ``ngram -mix-lm`` makes it): every n-gram any of them lists gets the mixed probability, and
    each context the back-off weight that makes its distribution sum to one."""
    if len(models) != len(weights) or not models:
        raise ValueError("one weight per model")
    order = max(m.order for m in models)
    mixed = BackoffModel.empty(order)
    total = sum(weights)
    shares = [w / total for w in weights]
    for n in range(1, order + 1):
        grams = set().union(*(m.probability[n] for m in models if n <= m.order))
        for gram in sorted(grams):  # sorted: the sums below the same in every process
            mixed.probability[n][gram] = sum(s * m.p(gram) for s, m in zip(shares, models))
    for n in range(1, order):
        followers: dict[tuple[str, ...], list[tuple[str, ...]]] = defaultdict(list)
        for gram in mixed.probability[n + 1]:
            followers[gram[:-1]].append(gram)
        for context, grams in followers.items():
            listed = sum(mixed.probability[n + 1][g] for g in grams)
            lower = sum(mixed.p(g[1:]) for g in grams)
            mixed.backoff[n][context] = max(1.0 - listed, 1e-9) / max(1.0 - lower, 1e-9)
    return mixed


class ArpaModel:
    """An ARPA back-off model read back, to score word sequences (the recognizer's confidence
    and the tests)."""

    def __init__(self, arpa: str):
        self.probability: dict[tuple[str, ...], float] = {}
        self.backoff: dict[tuple[str, ...], float] = {}
        self.order = 0
        section = 0
        for line in arpa.splitlines():
            if line.startswith("\\") and line.endswith("-grams:"):
                section = int(line[1:line.index("-")])
                self.order = max(self.order, section)
                continue
            if not section or not line.strip() or line.startswith("\\"):
                continue
            parts = line.split()
            n = section
            gram = tuple(parts[1:1 + n])
            self.probability[gram] = float(parts[0])
            if len(parts) > 1 + n:
                self.backoff[gram] = float(parts[1 + n])
        if not self.order:
            raise ValueError("not an ARPA model: no n-gram sections")
        self.vocabulary = frozenset(g[0] for g in self.probability if len(g) == 1)
        # the least likely word the model has (the start symbol, never predicted, aside)
        self.rarest = min((p for g, p in self.probability.items()
                           if len(g) == 1 and p > LOG10_ZERO), default=LOG10_ZERO)

    def score(self, gram: tuple[str, ...]) -> float:
        """The log10 probability of ``gram``'s last word after the words before it, backing off
        to shorter contexts as ARPA says."""
        if gram in self.probability:
            return self.probability[gram]
        if len(gram) == 1:
            raise KeyError(f"{gram[0]!r} is not in the vocabulary")
        return self.backoff.get(gram[:-1], 0.0) + self.score(gram[1:])

    def log10(self, words: Sequence[str], unknown: float | None = None) -> float:
        """log10 P(<s> words </s>). A word the model lacks is a KeyError, or with ``unknown``
        scores that much, and the words after it are scored afresh (no n-gram reaches back
        past it)."""
        sentence = [START] + list(words) + [END]
        total, start = 0.0, 0
        for i in range(1, len(sentence)):
            if unknown is not None and sentence[i] not in self.vocabulary:
                total += unknown
                start = i + 1
                continue
            total += self.score(tuple(sentence[max(start, i - self.order + 1):i + 1]))
        return total


# --- pronunciations ----------------------------------------------------------------------------

def parse_cmudict(text: str, wanted: Iterable[str] | None = None) -> dict[str, list[str]]:
    """word -> its pronunciations (phone strings) from CMU dictionary lines ``word(2) PH ...``;
    only the ``wanted`` words when given."""
    keep = set(wanted) if wanted is not None else None
    entries: dict[str, list[str]] = {}
    for line in text.splitlines():
        head, _, phones = line.partition(" ")
        word = head.split("(", 1)[0]
        if not phones.strip() or (keep is not None and word not in keep):
            continue
        entries.setdefault(word, []).append(" ".join(phones.split("#", 1)[0].split()))
    return entries


@dataclass(frozen=True)
class Pronunciation:
    word: str
    phones: tuple[str, ...]      # one or more pronunciations
    source: str     # "cmudict", "prefix p+w", "compound a+b", "contraction x", "spelled"


def pronounce(word: str, dictionary: Mapping[str, list[str]]) -> Pronunciation:
    """The pronunciations of ``word``: the dictionary's, else a contraction missing its
    apostrophe, a prefix before a dictionary word, a compound of two dictionary words, or the
    word spelled out."""
    if word in dictionary:
        return Pronunciation(word, tuple(dictionary[word]), "cmudict")
    bare = word.replace("'", "")
    for i in range(1, len(bare)):
        candidate = bare[:i] + "'" + bare[i:]
        if candidate in dictionary:
            return Pronunciation(word, tuple(dictionary[candidate]), f"contraction {candidate}")
    # A prefix said before a dictionary word ("unstack" = un + stack, not spelled out as
    # letters; "restack" = re + stack, not res + tack).
    for prefix, said in _PREFIXES:
        rest = bare[len(prefix):]
        if bare.startswith(prefix) and len(rest) >= 3 and rest in dictionary:
            return Pronunciation(word, tuple(f"{said} {p}" for p in dictionary[rest]),
                                 f"prefix {prefix}+{rest}")
    # The longest first part wins ("leftmost" = left + most, not lef + tmost).
    for i in range(len(bare) - 2, 2, -1):
        head, tail = bare[:i], bare[i:]
        if head in dictionary and tail in dictionary and len(tail) >= 2:
            return Pronunciation(word, (f"{dictionary[head][0]} {dictionary[tail][0]}",),
                                 f"compound {head}+{tail}")
    letters = []
    for letter in bare:
        name = _LETTER_NAMES.get(letter) if letter.isalpha() else None
        if letter.isdigit():
            name = dictionary.get(_DIGITS[letter], [None])[0]
        if name is None:
            raise ValueError(f"cannot pronounce {word!r}: no way to say {letter!r}")
        letters.append(name)
    return Pronunciation(word, (" ".join(letters),), "spelled")


_PREFIXES = (("un", "AH N"), ("re", "R IY"), ("de", "D IY"))

# The names of the letters (CMU phones), for words that can only be spelled out.
_LETTER_NAMES = {
    "a": "EY", "b": "B IY", "c": "S IY", "d": "D IY", "e": "IY", "f": "EH F", "g": "JH IY",
    "h": "EY CH", "i": "AY", "j": "JH EY", "k": "K EY", "l": "EH L", "m": "EH M", "n": "EH N",
    "o": "OW", "p": "P IY", "q": "K Y UW", "r": "AA R", "s": "EH S", "t": "T IY", "u": "Y UW",
    "v": "V IY", "w": "D AH B AH L Y UW", "x": "EH K S", "y": "W AY", "z": "Z IY",
}


def corrections(vocabulary: Counter, dictionary: Mapping[str, list[str]]) -> dict[str, str]:
    """Typed words that are typos of another word of the text: a word the dictionary lacks,
    one edit (insertion, deletion, substitution, transposition) from a more frequent word the
    dictionary has ("blu" -> "blue", "teh" -> "the"). Nobody says a typo."""
    known = sorted((w for w in vocabulary if w in dictionary), key=lambda w: -vocabulary[w])
    fixed = {}
    for word in vocabulary:
        if word in dictionary or "'" in word or not word.isalpha():
            continue  # a word with digits is no typo of a word with letters
        for candidate in known:
            if vocabulary[candidate] > vocabulary[word] and _one_edit(word, candidate):
                fixed[word] = candidate
                break
    return fixed


def _one_edit(a: str, b: str) -> bool:
    """Whether ``a`` and ``b`` differ by one insertion, deletion, substitution or swap of two
    neighbouring letters."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [i for i in range(len(a)) if a[i] != b[i]]
        return len(diff) == 1 or (len(diff) == 2 and diff[1] == diff[0] + 1
                                  and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])
    short, long_ = sorted((a, b), key=len)
    return any(long_[:i] + long_[i + 1:] == short for i in range(len(long_)))


# --- the whole model ---------------------------------------------------------------------------

@dataclass
class SpeechModel:
    arpa: str
    dictionary: str                  # pocketsphinx dictionary lines
    manifest: dict = field(default_factory=dict)


def inputs_hash(instructions: Sequence[str], answers: Sequence[str],
                frames: Sequence[str] = ()) -> str:
    """What the model is built from, as one hash: the builder's version and settings, every
    instruction text, answer phrase and request frame, in order."""
    blob = json.dumps({"version": BUILDER_VERSION, "order": ORDER, "classes": SLOT_CLASSES,
                       "class_weight": CLASS_WEIGHT, "class_exponent": CLASS_EXPONENT,
                       "uniform_classes": UNIFORM_CLASSES, "closed_classes": CLOSED_CLASSES,
                       "frame_uses": FRAME_USES, "frames": list(frames),
                       "instructions": list(instructions), "answers": list(answers)},
                      ensure_ascii=False, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def restore_apostrophe(word: str, known: Iterable[str] | Mapping[str, object]) -> str:
    """``word`` with the apostrophe a contraction written without it lacks ("dont" ->
    "don't"), when ``known`` has that form; else ``word``."""
    if "'" in word:
        return word
    for i in range(1, len(word)):
        candidate = word[:i] + "'" + word[i:]
        if candidate in known:
            return candidate
    return word


def with_frames(instructions: Sequence[Sequence[str]], frames: Sequence[Sequence[str]],
                uses: int = FRAME_USES) -> list[list[str]]:
    """Instructions with a way of asking before them: each frame before ``uses`` of them,
    spread through the list; an instruction that starts with a frame already gets none."""
    frames = [list(f) for f in frames if f]
    bare = [s for s in instructions if s and not any(list(s[:len(f)]) == f for f in frames)]
    if not bare or not frames:
        return []
    count = uses * len(frames)
    step = max(len(bare) // count, 1)
    return [frames[k % len(frames)] + list(bare[(k * step) % len(bare)])
            for k in range(count)]


def build(instructions: Sequence[str], answers: Sequence[str], cmudict: str,
          frames: Sequence[str] = ()) -> SpeechModel:
    """The n-gram model over the instruction texts and answer phrases (one utterance each), and
    the dictionary of exactly its words. ``cmudict`` is the CMU dictionary's text; ``frames``
    are ways of asking ("could you") that go before some of the instructions (``with_frames``).
    The answers' contractions get their apostrophes back ("i dont know" -> "i don't know": the
    classifier's phrases are written without)."""
    digest = inputs_hash(instructions, answers, frames)
    instruction_words = [words_of(t) for t in instructions]
    instruction_words += with_frames(instruction_words, [words_of(f) for f in frames])
    answer_words = [words_of(t) for t in answers]
    typed = Counter(w for s in instruction_words + answer_words for w in s)
    closed = [w for name in CLOSED_CLASSES for w in SLOT_CLASSES[name]]
    dictionary = parse_cmudict(cmudict, wanted=_lookups([*typed, *closed]))
    answer_words = [[restore_apostrophe(w, dictionary) for w in s] for s in answer_words]
    sentences = [s for s in instruction_words + answer_words if s]
    typed = Counter(w for s in sentences for w in s)
    fixed = corrections(typed, dictionary)
    sentences = [[fixed.get(w, w) for w in s] for s in sentences]
    model = kneser_ney(sentences, ORDER)
    if CLASS_WEIGHT > 0:
        classes = class_model(sentences, SLOT_CLASSES, ORDER, CLASS_EXPONENT, UNIFORM_CLASSES,
                              CLOSED_CLASSES)
        model = mixture([model, classes], [1 - CLASS_WEIGHT, CLASS_WEIGHT])
    # the model's words: the sentences' and those the closed classes brought
    vocabulary = sorted(w for (w,) in model.probability[1] if w not in (START, END))
    prons = [pronounce(w, dictionary) for w in vocabulary]
    header = [f"specrepair speech language model, builder version {BUILDER_VERSION}",
              f"interpolated Kneser-Ney, order {ORDER}, {len(sentences)} utterances, "
              f"{len(vocabulary)} words", f"inputs sha256 {digest}"]
    if CLASS_WEIGHT > 0:
        header.append(f"mixed with a class model of the same order ({CLASS_WEIGHT:g} of it)")
    arpa = arpa_text(model, header)
    dict_lines = []
    for p in prons:
        for i, phones in enumerate(p.phones):
            dict_lines.append(f"{p.word if i == 0 else f'{p.word}({i + 1})'} {phones}")
    manifest = {
        "builder_version": BUILDER_VERSION, "order": ORDER, "inputs_sha256": digest,
        "instructions": len(instructions), "answers": len(answers), "frames": len(frames),
        "utterances": len(sentences), "words": len(vocabulary),
        "corrected": dict(sorted(fixed.items())),
        "not_in_cmudict": {p.word: p.source for p in prons if p.source != "cmudict"},
        "vocabulary": vocabulary,
    }
    return SpeechModel(arpa=arpa, dictionary="\n".join(dict_lines) + "\n", manifest=manifest)


def _lookups(words: Iterable[str]) -> set[str]:
    """The dictionary entries that pronouncing ``words`` may need: the words, their
    apostrophe forms, their parts, the digits' names."""
    wanted = set(_DIGITS.values())
    for word in words:
        bare = word.replace("'", "")
        wanted.add(word)
        wanted.update(bare[:i] + "'" + bare[i:] for i in range(1, len(bare)))
        wanted.update(bare[:i] for i in range(1, len(bare)))
        wanted.update(bare[i:] for i in range(1, len(bare)))
    return wanted
