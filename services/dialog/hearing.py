"""What was heard: the decoder's settings, its results, and deciding from them what the dialog
acts on (an instruction, an answer, or speech not for the robot). Pure: no decoder, no audio.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Literal, NamedTuple

from services.dialog import answers
from services.dialog.audio import RecognitionError
from services.dialog.speech_model import MODEL_DIR

SETTINGS_FILE = MODEL_DIR / "decoder.json"

# What the dialog waits for: an instruction, the answer to a yes/no question, or the answer to a
# which-question ("the one on your left", "never mind").
Expect = Literal["instruction", "answer", "which"]
EXPECTS = ("instruction", "answer", "which")


@dataclass(frozen=True)
class DecoderSettings:
    """What the decoder runs with; ``specrepair bench speech --tune`` measures and writes them."""
    bestpath: bool = False          # a second pass over the lattice (slower)
    beam: float = 1e-48             # pocketsphinx's defaults for the beams
    wbeam: float = 7e-29
    lw: float = 6.5                 # language weight
    wip: float = 0.65               # word insertion penalty
    pad_s: float = 0.3              # silence added at both ends
    cmn: str = "batch"              # cepstral mean normalisation: the utterance's ("batch")
    # With live CMN: passes of the front end over the utterance before it is decoded, each
    # moving the estimate from the acoustic model's towards the utterance's own (0: decode from
    # the model's; a short answer needs several, for the model's estimate weighs 500 frames).
    cmn_passes: int = 0
    # The search's speed: the front end's frames scored every ``ds``-th (pocketsphinx's
    # downsampling; 1 scores all) and the phone lookahead's window in frames (0: none).
    ds: int = 1
    pl_window: int = 5
    # An instruction is rejected (not for the robot) when its words' mean posterior
    # probability (best path only) or its language-model log10 probability per word is lower.
    min_posterior: float = 0.5
    min_lm_per_word: float = -1.5
    # An answer from the answers' grammar is taken without asking the trigram model when its
    # mean word posterior is at least this (0: the trigram model is always asked too).
    min_answer_posterior: float = 0.6
    # The dialog weighs the hypotheses whose score is within this of the best's (the natural
    # log of the ratio of the scores pocketsphinx gives its N-best entries); the others are
    # dropped from ``Hearing.nbest``.
    nbest_margin: float = 99.0
    # Noise (``denoise``): a recording whose estimated signal-to-noise ratio is below
    # ``noisy_db`` goes through the noise front end before pocketsphinx, and pocketsphinx's
    # hypothesis is taken only when accepted with a mean word posterior of at least
    # ``sure_posterior`` (above 1: never); otherwise Whisper, when installed, hears it too.
    noisy_db: float = 25.0
    # An answer is noisy below this: the answers' grammar turns other people talking into
    # answers (babble at 20 dB, estimated at 28-34 dB, was heard as the other answer half the
    # time), and a quiet answer has its pauses (a recording's or the detector's) around it.
    noisy_answer_db: float = 35.0
    sure_posterior: float = 1.01
    # Whisper's N best are ordered by their mean token log probability plus this much of
    # the trigram model's log10 probability per word (SPEECH.md: chosen on the tuning voices).
    whisper_lm_weight: float = 0.5
    # Whisper's other transcripts of an instruction that score within this of its best (and
    # pass ``min_lm_per_word``) go to the dialog with it, which asks "Did you say ...?" when
    # they mean something else (Whisper leaves out a word it is unsure of: "the red cube" for
    # "the nearest red cube"). Chosen on the tuning voices (SPEECH.md).
    whisper_nbest_margin: float = 0.5
    # Whisper's transcript of an instruction is held to the model's words; it is not for the
    # robot when Whisper's free transcript is likelier than that by more than this (mean
    # natural log probability per token). Chosen on the tuning voices (SPEECH.md).
    whisper_free_gap: float = 0.15
    # ... and the trigram model's bar for Whisper's instructions, below ``min_lm_per_word``:
    # held to the robot's words Whisper writes no word salad, and what is not for the robot
    # is told by ``whisper_free_gap``; at -1.2 "take the lowest block", heard right, was
    # rejected (-1.26 in the model of the other scenes). Chosen on the tuning voices.
    whisper_min_lm_per_word: float = -1.3
    # Pocketsphinx's hypothesis of a noisy instruction goes before Whisper's when Whisper's
    # mean log probability per token of it, plus this much of the trigram model's log10
    # probability per word, is the higher (``Recognizer._likelier``). Chosen on the tuning
    # voices (SPEECH.md).
    rescore_lm_weight: float = 1.0
    # A yes/no answer is chosen among answer phrases by Whisper's log probability of each
    # (``whisper.scores``): a "no" when the best "no" phrase beats the best "yes" phrase by at
    # least this much (natural log) and the other checks of ``choose_answer`` pass; otherwise
    # the robot asks again. Chosen on the tuning voices (SPEECH.md).
    answer_margin: float = 0.5
    # ... and a "yes" by at least this much: noise swallows a negation ("of course not" heard
    # "of course", "it won't" "yes", "nah" "yeah") far more often than it makes one up.
    answer_margin_yes: float = 2.0
    # ... and by this much through noise when Whisper's free transcript is not itself a "yes"
    # phrase (what it wrote held to the robot's words stands in, or "of yes"): every "yes"
    # heard for a "no" on the eval voices through babble at 10 dB (2026-12-24, night: "nah" as "of
    # yes" and "yeah", "no way" as "i will") won by 2.1-2.9 so, and on the tuning voices a
    # wrong "yes" has won by as much as 3.9 (SPEECH.md).
    answer_margin_yes_unwritten: float = 4.0
    # ... and by this much through noise when the answers' grammar heard a "no": `en-us+m1`'s
    # "nah" through pink noise at 20 dB was "yeah" freely, by 2.2, the grammar's "nah". On
    # the tuning voices it cost no right answer at 10 or 20 dB (SPEECH.md).
    answer_margin_yes_disputed: float = 3.0
    # Through noise Whisper's transcript of an answer must be the same answer as its scores,
    # or, when it is no answer at all, the answers' grammar's best must be the very phrase
    # its scores chose, scored within this much (natural log) of the likeliest text: espeak's
    # "correct" was written "your left" and "sure" "so left", which the grammar heard right;
    # the margin keeps out an answer that fits the sound far worse than what Whisper wrote
    # ("no" at -10 where "command" was -3). The same answer in other words is not enough
    # (the grammar's "why not" for Whisper's "yeah", said "nah"). Chosen on the tuning
    # voices (SPEECH.md).
    answer_grammar_fit: float = 3.0
    # An instruction estimated below ``noisy_db`` is heard with the sound between the loudest
    # voice's harmonics turned down by this much (``harmonics``; 0: as it came), by Whisper
    # and by pocketsphinx (through the noise front end). Chosen on the tuning voices
    # (docs/benchmarks.md, the eleventh day).
    harmonic_floor_db: float = -6.0
    # Noise around and between the words that spreads less than this over time
    # (``denoise.noise_spread_db``) is steady (a fan, pink noise: about 2 dB; other people
    # talking: 5 dB or more), and there the answers' grammar may stand in for an answer
    # Whisper's scores leave unsure (``choose_answer``). 0: never.
    steady_spread_db: float = 3.5
    # A noisy instruction Whisper rejects is still said back ("Did you say ...?") in
    # pocketsphinx's words when pocketsphinx itself accepted it and the noise is steady
    # (``steady_spread_db``; through babble its words are the people behind's): nothing is
    # done before the person says yes, and an instruction heard right is not lost (espeak's
    # "can you pick up the top block" through pink noise at 10 dB, rejected by Whisper's
    # trigram bar).
    read_back_pocketsphinx: bool = True

    @classmethod
    def load(cls, path: Path = SETTINGS_FILE) -> "DecoderSettings":
        """The settings in ``path``; the defaults above when there is no such file."""
        try:
            data = json.loads(path.read_text())
        except OSError:
            return cls()
        except ValueError:
            raise RecognitionError(f"{path} is not JSON") from None
        known = {f.name for f in fields(cls)}
        values = data.get("settings", data) if isinstance(data, dict) else {}
        return cls(**{k: v for k, v in values.items() if k in known})

    def save(self, path: Path = SETTINGS_FILE, measured: dict | None = None) -> None:
        path.write_text(json.dumps({"settings": asdict(self), "measured": measured or {}},
                                   indent=1) + "\n")


@dataclass(frozen=True)
class Hearing:
    """One recognized utterance. ``text`` is what the dialog acts on ("" when nothing was heard
    or the speech was rejected); ``nbest`` the distinct hypotheses, best first (the first is
    ``text`` when it was accepted); ``heard`` the decoder's best before rejection, with its
    mean word ``posterior`` and language-model log10 probability per word."""
    text: str
    expect: Expect
    nbest: tuple[str, ...] = ()
    heard: str = ""
    rejected: bool = False
    reason: str = ""
    posterior: float = 1.0
    lm_per_word: float = 0.0
    search: str = "instruction"
    audio_s: float = 0.0
    decode_s: float = 0.0
    engine: str = "pocketsphinx"
    snr_db: float | None = None    # the recording's estimated signal-to-noise ratio
    denoised: bool = False         # pocketsphinx heard it through the noise front end
    # Heard by Whisper through noise (or what pocketsphinx rejected): the dialog takes the
    # best hypothesis only when the next (pocketsphinx's) means the same, else asks
    # "Did you say ...?" (``hypotheses.weigh``).
    needs_agreement: bool = False
    # Heard by Whisper in a noisy recording (estimated below ``noisy_db``): said back ("Did you
    # say ...?") before it is acted on, even when the two recognizers agree: through babble
    # at 10 dB they agreed on "the blue cube" for "the blue cubes", "first" for "farthest".
    read_back: bool = False

    def to_json(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Decoded:
    text: str
    nbest: list[str]
    posterior: float
    # per hypothesis of ``nbest``: how much lower its score is than the best's (see
    # ``DecoderSettings.nbest_margin``); empty when unknown
    margins: list[float] = field(default_factory=list)


class Transcribed(NamedTuple):
    """What Whisper made of a recording (``Recognizer.whisper_texts``)."""
    scored: list[tuple[str, float, float]]   # held to the model's words: (text, score, lm)
    free: list[str]                          # its free transcripts, matched to the words
    no_speech: float
    gap: float      # its free best's mean token log probability over its held best's

    @property
    def free_best(self) -> str:
        """Whisper's free best, matched to the model's words ("" when it wrote nothing)."""
        return self.free[0] if self.free else ""


def close_hypotheses(decoded: Decoded, settings: DecoderSettings) -> tuple[str, ...]:
    """The hypotheses of ``decoded`` within the settings' margin of the best (the best
    always)."""
    if not decoded.margins:
        return tuple(decoded.nbest)
    return tuple(text for k, (text, margin) in enumerate(zip(decoded.nbest, decoded.margins))
                 if k == 0 or margin <= settings.nbest_margin)


def answer_accepted(answer: Decoded, settings: DecoderSettings) -> bool:
    """Whether the answers' grammar heard an answer it is sure of (its words' mean posterior
    is known only with the best path on), so that the trigram model need not be asked.

    Never with ``min_answer_posterior`` 0: the grammar turns anything into some answer ("pick
    up the red cube" into "it cannot"), so without a bar to pass the trigram model is asked
    too, and an instruction said instead of an answer is heard as one."""
    return bool(answer.text) and _answers_have_a_bar(settings) and \
        answer.posterior >= settings.min_answer_posterior


def _answers_have_a_bar(settings: DecoderSettings) -> bool:
    """Whether the answers' grammar's results are weighed by their posterior (known only with
    the best path on) against a bar above 0."""
    return settings.bestpath and settings.min_answer_posterior > 0


def decide(expect: Expect, answer: Decoded | None, instruction: Decoded | None,
           lm_per_word: float, settings: DecoderSettings) -> Hearing:
    """What was heard, from the answers' grammar's result (when an answer was expected) and
    the trigram model's (needed unless the answer was accepted).

    The trigram model's hypothesis is rejected as not for the robot when its words' mean
    posterior or its language-model probability per word is too low. When an answer was
    expected and the grammar was not sure: what the trigram model heard wins when it is an
    answer or an instruction of three words or more (the user said something else), and
    otherwise the grammar's answer."""
    if answer is not None and answer_accepted(answer, settings):
        return _answer_hearing(expect, answer)
    if instruction is None or not instruction.text:
        if answer is not None and answer.text:
            return _answer_hearing(expect, answer)
        return Hearing(text="", expect=expect, reason="nothing heard")
    reasons = []
    if instruction.posterior < settings.min_posterior:
        reasons.append(f"mean word posterior {instruction.posterior:.2f} < "
                       f"{settings.min_posterior:g}")
    if lm_per_word < settings.min_lm_per_word:
        reasons.append(f"language model log10 per word {lm_per_word:.2f} < "
                       f"{settings.min_lm_per_word:g}")
    heard = Hearing(text="" if reasons else instruction.text, expect=expect,
                    nbest=close_hypotheses(instruction, settings), heard=instruction.text,
                    rejected=bool(reasons),
                    reason="not for the robot: " + "; ".join(reasons) if reasons else "",
                    posterior=instruction.posterior, lm_per_word=round(lm_per_word, 4))
    if answer is None or not answer.text:
        return heard
    if heard.rejected:
        # When the grammar's answer fell below its bar, the two agree: not for the robot.
        # Otherwise the grammar's answer (short answers are what it is for).
        if _answers_have_a_bar(settings):
            return heard
        return _answer_hearing(expect, answer)
    is_answer = answers.classify(instruction.text) != "unclear"
    if is_answer or len(instruction.text.split()) >= 3:
        return heard  # an answer in other words, or an instruction instead of an answer
    return _answer_hearing(expect, answer)


def choose_answer(texts: Sequence[str], scores: Sequence[float], grammar_best: str,
                  phrases: Iterable[str], settings: DecoderSettings,
                  whisper_best: str | None = None, grammar_heard: str = "",
                  whisper_free: str | None = None, steady: bool = False) -> tuple[str, str]:
    """The answer taken among ``texts`` scored by Whisper (``scores``, log probabilities), and
    why none was ("" when one was): the answer Whisper's scores choose (``_scored_answer``);
    or, when none is and the noise is ``steady`` (a fan, not people talking), the answers'
    grammar's (``grammar_heard``) when it is an answer phrase, Whisper's free transcript
    (``whisper_free``) is not an answer phrase of the other kind, and Whisper's scores lean
    its way by ``settings.answer_margin_yes`` (a "yes") or ``settings.answer_margin`` (a
    "no"). Through steady noise the grammar, through the noise front end, hears short answers
    that Whisper does not write (espeak's "definitely" is "have you not see"); through babble
    it hears the people behind as answers."""
    known = {answers.normalize(p) for p in phrases}
    best = _best_by_kind(texts, scores, known)
    text, why = _scored_answer(scores, grammar_best, known, best, settings, whisper_best,
                               grammar_heard, whisper_free)
    if text or not steady:
        return text, why
    kind = answers.classify(grammar_heard)
    if kind == "unclear" or answers.normalize(grammar_heard) not in known:
        return text, why
    if whisper_free is not None and answers.normalize(whisper_free) in known and \
            answers.classify(whisper_free) not in ("unclear", kind):
        return text, why
    other = "no" if kind == "yes" else "yes"
    lean = best.get(kind, (-math.inf, ""))[0] - best.get(other, (-math.inf, ""))[0]
    if lean < (settings.answer_margin_yes if kind == "yes" else settings.answer_margin):
        return text, why
    return grammar_heard, ""


def _best_by_kind(texts: Sequence[str], scores: Sequence[float],
                  known: set[str]) -> dict[str, tuple[float, str]]:
    """The best-scored answer phrase among ``texts`` of each kind ("yes", "no"): only texts
    that are answer phrases count (Whisper's "definitely art" is no answer, though the
    classifier reads it as yes)."""
    best: dict[str, tuple[float, str]] = {}
    for text, score in zip(texts, scores):
        kind = answers.classify(text)
        if kind != "unclear" and answers.normalize(text) in known and \
                score > best.get(kind, (-math.inf, ""))[0]:
            best[kind] = (score, text)
    return best


def _scored_answer(scores: Sequence[float], grammar_best: str, known: set[str],
                   best: dict[str, tuple[float, str]], settings: DecoderSettings,
                   whisper_best: str | None, grammar_heard: str,
                   whisper_free: str | None) -> tuple[str, str]:
    """The answer Whisper's scores choose (``scores``, log probabilities, of the candidate
    texts), and why none was ("" when one was): ``best``, the best answer phrase of each kind
    (``known``: the answer phrases, normalized); the best
    "yes" phrase must beat the best "no" phrase by ``settings.answer_margin_yes``, or the
    best "no" the best "yes" by ``settings.answer_margin``; the answers' grammar's best
    (``grammar_best``, "" when it is not asked) must not be the other answer; and what Whisper
    wrote (``whisper_best``, when given) must be the same answer, or else, when what it wrote
    is no answer at all, the grammar's best (``grammar_heard``) must be the very phrase
    chosen, scored within ``settings.answer_grammar_fit`` of the best of ``texts``. A "yes"
    that Whisper's free transcript (``whisper_free``, when given) does not write as a "yes"
    phrase must win by ``settings.answer_margin_yes_unwritten``, and one the grammar heard as
    a "no" (``grammar_heard``) by ``settings.answer_margin_yes_disputed``."""
    if not best:
        return "", "no answer phrase fits"
    yes, no = best.get("yes", (-math.inf, "")), best.get("no", (-math.inf, ""))
    kind, (score, text) = ("yes", yes) if yes[0] > no[0] else ("no", no)
    margin = settings.answer_margin_yes if kind == "yes" else settings.answer_margin
    if kind == "yes" and whisper_free is not None and not (
            answers.normalize(whisper_free) in known and answers.classify(whisper_free) == "yes"):
        margin = max(margin, settings.answer_margin_yes_unwritten)
    if kind == "yes" and answers.classify(grammar_heard) == "no":
        margin = max(margin, settings.answer_margin_yes_disputed)
    if abs(yes[0] - no[0]) < margin:
        return "", f"unsure between {yes[1]!r} ({yes[0]:.2f}) and {no[1]!r} ({no[0]:.2f})"
    if {kind, answers.classify(grammar_best)} == {"yes", "no"}:
        return "", f"whisper heard {text!r}, the answers' grammar {grammar_best!r}"
    if whisper_best is not None and answers.classify(whisper_best) != kind:
        stands_in = answers.classify(whisper_best) == "unclear" and \
            answers.normalize(grammar_heard) == answers.normalize(text) and \
            score >= max(scores) - settings.answer_grammar_fit
        if not stands_in:
            return "", f"whisper's scores say {text!r}, its transcript {whisper_best!r}"
    return text, ""


def which_accepted(which: Decoded, settings: DecoderSettings) -> bool:
    """Whether the grammar of answers to a which-question is taken: unless it heard nothing
    or (known with the best path only) is unsure."""
    return bool(which.text) and (not settings.bestpath
                                 or which.posterior >= settings.min_answer_posterior)


def decide_which(which: Decoded, instruction: Decoded | None, lm_per_word: float,
                 settings: DecoderSettings) -> Hearing:
    """What was heard in answer to a which-question: the grammar's answer when it is taken,
    else the trigram model's hypothesis with its rejection."""
    if which_accepted(which, settings) or instruction is None:
        return dataclasses.replace(_answer_hearing("which", which), search="which")
    return decide("which", None, instruction, lm_per_word, settings)


def _answer_hearing(expect: Expect, answer: Decoded) -> Hearing:
    return Hearing(text=answer.text, expect=expect, nbest=tuple(answer.nbest),
                   heard=answer.text, posterior=answer.posterior, search="answer")
