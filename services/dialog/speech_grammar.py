"""The grammars the decoder tries first: of the answers to a yes/no question, and of the answers
to a which-question ("the one on your left", "the blue one", "never mind"), over the words the
speech model knows (JSGF, as pocketsphinx reads it).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from services.dialog import speech_lm
from services.dialog.audio import RecognitionError
from services.dialog.speech_model import ANSWER_PHRASES, CANCEL_PHRASES, answer_phrases

# Penn Treebank tag (before any dash) -> the grammar's part of speech.
_PARTS = {"VB": "verb", "RP": "particle", "DT": "det", "PRP$": "det", "JJ": "adj", "JJS": "adj",
          "NN": "noun", "NNS": "noun", "PRP": "pronoun", "IN": "prep", "TO": "prep",
          "CC": "conj", "RB": "adverb", "UH": "interjection", "CD": "number"}


def parse_lexicon(text: str) -> dict[str, list[str]]:
    """``TAG: words`` lines (continuation lines keep the tag; ``word=canonical`` allowed;
    ``#`` comments) as word -> tags."""
    lexicon: dict[str, list[str]] = {}
    tag = ""
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        head = line.split()[0]
        if head.endswith(":") or ":" in head:
            tag, _, line = line.partition(":")
            tag = tag.strip()
        for item in line.split():
            word = item.partition("=")[0].lower()
            if tag and tag not in lexicon.setdefault(word, []):
                lexicon[word].append(tag)
    return lexicon


# Possessives in the grammar of answers to a which-question however rare in the corpus.
WHICH_POSSESSIVES = ("my", "your")


def jsgf_grammar(lexicon: Mapping[str, Iterable[str]], known: callable = lambda w: True, *,
                 which: bool = False) -> str:
    """A JSGF grammar of answers and instructions over the lexicon's words (only those for
    which ``known(word)``, i.e. that the pronunciation dictionary has); with ``which``, of the
    answers to a which-question instead: yes/no, a reference, or calling it off."""
    parts: dict[str, set[str]] = {p: set() for p in set(_PARTS.values())}
    possessives: set[str] = set()
    for word, tags in lexicon.items():
        if not word.replace("'", "").isalpha() or not known(word):
            continue
        for tag in tags:
            part = _PARTS.get(tag.split("-", 1)[0])
            if part:
                parts[part].add(word)
            if tag.startswith("PRP$"):
                possessives.add(word)
    answers = [p for p in ANSWER_PHRASES if all(known(w) for w in p.split())]
    cancel = [p for p in CANCEL_PHRASES if all(known(w) for w in p.split())]

    have = {part for part, words in parts.items() if words}

    def opt(part: str) -> str:  # an optional part, or nothing when the lexicon has no such word
        return f"[<{part}>] " if part in have else ""

    for needed in ("verb", "noun"):
        if needed not in have:
            raise RecognitionError(f"the lexicon has no word tagged as a {needed}")
    np_rule = f"{opt('det')}{opt('number')}" + ("( <adj> )* " if "adj" in have else "") + "<noun>"
    rules = {
        "answer": " | ".join(answers),
        "instruction": f"<clause> ( {opt('conj')}{opt('adverb')}<clause> )*",
        "clause": f"{opt('interjection')}{opt('adverb')}<verb> {opt('particle')}<np> "
                  + ("( <pp> )* " if "prep" in have else "") + f"{opt('particle')}{opt('adverb')}",
        "np": ("<pronoun> | " if "pronoun" in have else "") + np_rule,
    }
    if "prep" in have:
        rules["pp"] = "<prep> <np>"
    rules.update({part: " | ".join(sorted(words)) for part, words in parts.items() if words})
    public = "<answer> | <instruction>"
    if which:
        # an answer names one of the candidates: "the left one", "a red one", "the one on your
        # left"; the demonstratives and quantifiers of instructions ("that", "all") only make
        # it heard as something else, the possessives ("your") are how sides are said; "my"
        # and "your" always, for the question says "on my left" and people echo it or turn it
        # round ("the one on your left")
        if "det" in have:
            dets = parts["det"] & ({"the", "a", "an"} | possessives)
            dets |= {w for w in WHICH_POSSESSIVES if known(w)}
            rules["det"] = " | ".join(sorted(dets or parts["det"]))
        del rules["instruction"], rules["clause"]
        # what is referred to is a thing, never "it" or "them"; of the pronouns only the
        # listener and the speaker follow a preposition ("the one closest to you"): an open
        # pronoun lets a misheard word end as "on it"
        rules["np"] = np_rule
        rules.pop("pronoun", None)
        people = [w for w in ("you", "me") if known(w)]
        thing = "( <np> | <person> )" if people else "<np>"
        if people:
            rules["person"] = " | ".join(people)
        if "prep" in have:
            rules["pp"] = f"<prep> {thing}"
        # an adjective may follow the noun, as the question's phrases have it: "the one
        # closest to you", "the one nearest you"
        after = f"[<adj> [{thing}]] " if "adj" in have else ""
        rules["reference"] = (f"{opt('interjection')}<np> {after}"
                              + ("( <pp> )*" if "prep" in have else ""))
        public = "<answer> | <reference>"
        if cancel:
            rules["cancel"] = " | ".join(cancel)
            public += " | <cancel>"
    lines = ["#JSGF V1.0;", "grammar specrepair;", f"public <utterance> = {public};"]
    lines += [f"<{name}> = {' '.join(body.split())};" for name, body in rules.items()]
    return "\n".join(lines) + "\n"


def answer_grammar(known: Iterable[str]) -> str:
    """A JSGF grammar of the answer phrases whose words are all ``known``."""
    known = set(known)
    phrases = []
    for phrase in answer_phrases():
        words = [speech_lm.restore_apostrophe(w, known) for w in speech_lm.words_of(phrase)]
        if words and all(w in known for w in words) and " ".join(words) not in phrases:
            phrases.append(" ".join(words))
    if not phrases:
        raise RecognitionError("the speech model knows none of the answer phrases")
    return "#JSGF V1.0;\ngrammar answers;\npublic <answer> = " + " | ".join(phrases) + ";\n"
