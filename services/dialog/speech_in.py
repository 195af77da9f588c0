"""Speech in: a WAV recording to text.

- With ``VOSK_MODEL`` naming a Vosk model directory: a Vosk recognizer restricted to the
  grounder's vocabulary and the answer words (everything else comes out as ``[unk]``, dropped).
- Otherwise: pocketsphinx with the US English model in its wheel and a JSGF grammar generated
  from the grounder's lexicon: an utterance is either a yes/no answer, or an instruction made of
  clauses "verb [particle] noun-phrase (preposition noun-phrase)*", where each part of speech is
  the set of lexicon words with that Penn Treebank tag. Words that the pronunciation dictionary
  lacks are left out of the grammar. While the robot asks which object a phrase means, a second
  grammar is used instead: a yes/no answer, a noun phrase with its prepositional phrases ("the
  one on your left", "the blue one") or calling it off ("never mind"). One grammar for both made
  spoken instructions come out as noun phrases.

The lexicon is data (``TAG: word word ...`` lines): the grounder's own when the caller passes it
(the command line may import the grounder), else ``data/lexicon.txt`` beside this module.
Audio is resampled to the 16 kHz mono 16-bit that both recognizers expect.
"""

from __future__ import annotations

import io
import json
import logging
import os
import re
import threading
import wave
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

VOSK_ENV = "VOSK_MODEL"
SAMPLE_RATE = 16_000
LEXICON_FILE = Path(__file__).parent / "data" / "lexicon.txt"
# Read as data, never imported: services do not import each other.
GROUNDER_CORPUS = Path(__file__).resolve().parents[1] / "grounder" / "data" / "corpus.jsonl"
MAX_SECONDS = 60.0

# The answers people give to a yes/no question, as they are spelt in the dictionary.
ANSWER_PHRASES = (
    "yes", "yeah", "yep", "yup", "sure", "of course", "it will", "yes it will", "yes please",
    "okay", "ok", "absolutely", "certainly", "definitely", "correct", "i think so", "it does",
    "no", "nope", "nah", "it won't", "it will not", "i will not", "i won't", "of course not",
    "no way", "never", "no it won't", "no it will not", "definitely not", "not really",
    "maybe", "i don't know", "not sure",
)
# Calling the task off when asked which object was meant (services.dialog.answers.cancels).
CANCEL_PHRASES = ("never mind", "forget it", "cancel", "nothing", "neither", "none of them",
                  "neither of them", "stop")

# Penn Treebank tag (before any dash) -> the grammar's part of speech.
_PARTS = {"VB": "verb", "RP": "particle", "DT": "det", "PRP$": "det", "JJ": "adj", "JJS": "adj",
          "NN": "noun", "NNS": "noun", "PRP": "pronoun", "IN": "prep", "TO": "prep",
          "CC": "conj", "RB": "adverb", "UH": "interjection", "CD": "number"}


class RecognitionError(RuntimeError):
    """Audio that cannot be recognized (bad WAV, no recognizer); the message says why."""


# --- the lexicon -------------------------------------------------------------------------------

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


# A word of the corpus is in the grammar when this many instructions use it: rarer words (typos,
# one-off synonyms) make a grammar this loose that the decoder hears them everywhere.
MIN_INSTRUCTIONS = 4


def corpus_lexicon(path: Path = GROUNDER_CORPUS,
                   min_instructions: int = MIN_INSTRUCTIONS) -> dict[str, list[str]]:
    """Word -> Penn Treebank tags as the grounder's annotated corpus uses them (the leaves
    ``(TAG word)`` of its parse trees), for the words at least ``min_instructions``
    instructions use; {} when there is no corpus."""
    lexicon: dict[str, list[str]] = {}
    used: dict[str, int] = {}
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return lexicon
    for line in lines:
        try:
            entry = json.loads(line)
        except ValueError:
            continue
        seen: set[str] = set()
        for tree in entry.get("parse", []) if isinstance(entry, dict) else []:
            for tag, word in re.findall(r"\(([A-Z$]+) ([^()\s]+)\)", str(tree)):
                word = word.lower()
                seen.add(word)
                if tag not in lexicon.setdefault(word, []):
                    lexicon[word].append(tag)
        for word in seen:
            used[word] = used.get(word, 0) + 1
    return {w: tags for w, tags in lexicon.items() if used.get(w, 0) >= min_instructions}


def default_lexicon() -> dict[str, list[str]]:
    """The words people use with the robot: those of the grounder's corpus when it is there
    (a vocabulary small enough to recognize well), else the lexicon data file."""
    return corpus_lexicon() or parse_lexicon(LEXICON_FILE.read_text())


def write_lexicon(lexicon: Mapping[str, Iterable[str]], path: Path = LEXICON_FILE) -> None:
    """Store ``lexicon`` (e.g. the grounder's) as the data file this module reads."""
    by_tag: dict[str, set[str]] = {}
    for word, tags in lexicon.items():
        for tag in tags:
            by_tag.setdefault(tag, set()).add(word)
    header = LEXICON_FILE.read_text().splitlines()[:4] if LEXICON_FILE.exists() else []
    lines = [h for h in header if h.startswith("#")]
    lines += [f"{tag}: {' '.join(sorted(words))}" for tag, words in sorted(by_tag.items())]
    path.write_text("\n".join(lines) + "\n")


def vocabulary(lexicon: Mapping[str, Iterable[str]]) -> list[str]:
    """Every word an utterance may contain: the lexicon's and the answers'."""
    words = set(lexicon)
    for phrase in ANSWER_PHRASES + CANCEL_PHRASES:
        words.update(phrase.split())
    return sorted(w for w in words if w.replace("'", "").isalpha())


def jsgf_grammar(lexicon: Mapping[str, Iterable[str]], known: callable = lambda w: True, *,
                 which: bool = False) -> str:
    """A JSGF grammar of answers and instructions over the lexicon's words (only those for
    which ``known(word)``, i.e. that the pronunciation dictionary has); with ``which``, of the
    answers to a which-question instead: yes/no, a reference, or calling it off."""
    parts: dict[str, set[str]] = {p: set() for p in set(_PARTS.values())}
    for word, tags in lexicon.items():
        if not word.replace("'", "").isalpha() or not known(word):
            continue
        for tag in tags:
            part = _PARTS.get(tag.split("-", 1)[0])
            if part:
                parts[part].add(word)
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
        # an answer names one of the candidates: "the left one", "a red one"; the demonstratives
        # and quantifiers of instructions ("that", "all") only make it heard as something else
        if "det" in have:
            rules["det"] = " | ".join(sorted(parts["det"] & {"the", "a", "an"}) or parts["det"])
        del rules["instruction"], rules["clause"]
        rules["reference"] = f"{opt('interjection')}<np> " + ("( <pp> )*" if "prep" in have else "")
        public = "<answer> | <reference>"
        if cancel:
            rules["cancel"] = " | ".join(cancel)
            public += " | <cancel>"
    lines = ["#JSGF V1.0;", "grammar specrepair;", f"public <utterance> = {public};"]
    lines += [f"<{name}> = {' '.join(body.split())};" for name, body in rules.items()]
    return "\n".join(lines) + "\n"


# --- audio -------------------------------------------------------------------------------------

def pcm16k(wav_bytes: bytes) -> bytes:
    """16 kHz mono 16-bit PCM of a WAV (any rate, mono or stereo, 8/16/32-bit)."""
    from scipy.signal import resample_poly

    try:
        with wave.open(io.BytesIO(wav_bytes)) as w:
            rate, channels, width = w.getframerate(), w.getnchannels(), w.getsampwidth()
            frames = w.readframes(w.getnframes())
    except (wave.Error, EOFError) as exc:
        raise RecognitionError(f"not a PCM WAV file ({exc or type(exc).__name__})") from None
    dtype = {1: np.uint8, 2: np.int16, 4: np.int32}.get(width)
    if dtype is None:
        raise RecognitionError(f"unsupported sample width {width * 8} bits")
    samples = np.frombuffer(frames, dtype=dtype).astype(np.float64)
    if width == 1:
        samples = (samples - 128.0) * 256.0
    elif width == 4:
        samples /= 65536.0
    if channels > 1:
        samples = samples.reshape(-1, channels).mean(axis=1)
    if len(samples) > MAX_SECONDS * rate:
        raise RecognitionError(f"the recording is longer than {MAX_SECONDS:g} s")
    if rate != SAMPLE_RATE:
        divisor = np.gcd(SAMPLE_RATE, rate)
        samples = resample_poly(samples, SAMPLE_RATE // divisor, rate // divisor)
    # Half a second of silence on each side helps the recognizers find the speech's edges.
    pad = np.zeros(SAMPLE_RATE // 2)
    samples = np.concatenate([pad, samples, pad])
    return np.clip(samples, -32768, 32767).astype(np.int16).tobytes()


# --- recognizers -------------------------------------------------------------------------------

class Recognizer:
    """Transcribes WAV recordings; one decoder, used by one thread at a time."""

    def __init__(self, lexicon: Mapping[str, Iterable[str]] | None = None, *,
                 vosk_model: str | None = None):
        self.lexicon = dict(lexicon) if lexicon is not None else default_lexicon()
        self.vosk_model = vosk_model if vosk_model is not None else os.environ.get(VOSK_ENV)
        self.engine = "vosk" if self.vosk_model else "pocketsphinx"
        self._lock = threading.Lock()
        self._decoder = None
        self.grammar = ""
        self.which_grammar = ""

    def transcribe(self, wav_bytes: bytes, *, which: bool = False) -> str:
        """The words heard in the recording, lower case ("" when nothing was recognized);
        ``which``: it answers a which-question (pocketsphinx listens with that grammar)."""
        audio = pcm16k(wav_bytes)
        with self._lock:
            if self.engine == "vosk":
                return self._vosk(audio)
            return self._pocketsphinx(audio, which)

    def _pocketsphinx(self, audio: bytes, which: bool = False) -> str:
        decoder = self._sphinx()
        decoder.activate_search("which" if which else "specrepair")
        decoder.start_utt()
        decoder.process_raw(audio, full_utt=True)
        decoder.end_utt()
        hypothesis = decoder.hyp()
        return " ".join(hypothesis.hypstr.split()) if hypothesis is not None else ""

    def _sphinx(self):
        if self._decoder is None:
            import pocketsphinx

            model = Path(pocketsphinx.get_model_path()) / "en-us"
            decoder = pocketsphinx.Decoder(hmm=str(model / "en-us"),
                                           dict=str(model / "cmudict-en-us.dict"),
                                           lm=None, loglevel="FATAL")
            def known(word: str) -> bool:
                return decoder.lookup_word(word) is not None
            self.grammar = jsgf_grammar(self.lexicon, known)
            self.which_grammar = jsgf_grammar(self.lexicon, known, which=True)
            decoder.add_jsgf_string("specrepair", self.grammar)
            decoder.add_jsgf_string("which", self.which_grammar)
            decoder.activate_search("specrepair")
            self._decoder = decoder
        return self._decoder

    def _vosk(self, audio: bytes) -> str:
        import vosk

        if self._decoder is None:
            if not Path(self.vosk_model).is_dir():
                raise RecognitionError(f"{VOSK_ENV}={self.vosk_model} is not a model directory")
            vosk.SetLogLevel(-1)
            self._decoder = vosk.Model(self.vosk_model)
        words = vocabulary(self.lexicon) + ["[unk]"]
        recognizer = vosk.KaldiRecognizer(self._decoder, SAMPLE_RATE, json.dumps(words))
        recognizer.AcceptWaveform(audio)
        text = json.loads(recognizer.FinalResult()).get("text", "")
        return " ".join(w for w in text.split() if w != "[unk]")


_default: Recognizer | None = None
_default_lock = threading.Lock()


def recognizer() -> Recognizer:
    """The process's recognizer over the lexicon data file."""
    global _default
    with _default_lock:
        if _default is None:
            _default = Recognizer()
        return _default
