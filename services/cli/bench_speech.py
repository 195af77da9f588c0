"""``specrepair bench speech``: choose the recognizer's decoder settings, then measure them.

1. Tuning, on the ``tune`` voices of ``speech_testset`` with every scene held out of the model
   in its fold (as below): starting from ``START``, each setting in turn (frame downsampling,
   phone lookahead, language weight, word insertion penalty, beams, silence padding, best path,
   cepstral mean normalisation) takes the
   value that scores best, then the rejection thresholds and the N-best margin are chosen on
   the recorded hypotheses. The score: instructions the dialog takes as said without a question
   + half those it reaches after a "Did you say ...?" + yes/no answers right + instructions said
   instead of an answer heard as instructions + off-domain speech rejected (each a rate), less the decode time per second of audio above the goal of 0.15.
   ``--save-settings`` writes the result to ``services/dialog/data/speech/decoder.json``.
   ``--thresholds`` keeps the packaged decoder settings and chooses only the thresholds and
   the margin, on the same voices: the language model's scores move when it is rebuilt
   differently (its classes, its ways of asking), and the bar for off-domain speech with them.
2. Measuring, on the ``eval`` voices (which neither the tuning nor the tests use; ``voices``
   and ``limit`` take a subset): every corpus scene is a fold whose instructions are decoded
   with a model built without them; reported per voice: exact utterances, word error rate,
   instructions whose best hypothesis grounds as their text (``services.grounder.core.ground``,
   same scopes, formulas and problems); what the dialog makes of the N best hypotheses, chosen
   by the dialog's own rule (``services.dialog.hypotheses.choose``): taken as said without a
   question ("N-best chosen"), asked "Did you say ...?" ("confirmed"), as said with or without
   that question ("reached"), acted on as something else ("wrong"), also by the list's length
   and margin; in-domain speech rejected, yes/no answers right, answers to which-questions
   right (the answer heard chooses through ``Choice`` what the answer said does), instructions
   said while a yes/no answer was expected heard as instructions ("instead"), off-domain
   speech rejected, decode CPU seconds per second of audio (CPU time of the decoding thread:
   the machine is shared); and the wall and CPU time of ``specrepair listen`` on 3-4 s
   utterances, process start included.
"""

from __future__ import annotations

import dataclasses
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from services.cli import speech_testset
from services.cli.speech_testset import (INSTEAD_OF_ANSWERS, NO_ANSWERS, OFF_DOMAIN,
                                         WHICH_ANSWERS, YES_ANSWERS,
                                         Voice)
from services.dialog import answers as answer_classes
from services.dialog import hypotheses, speech_in, speech_model
from services.dialog.audio import SAMPLE_RATE, pcm16k
from services.dialog.hearing import (SETTINGS_FILE, Decoded, DecoderSettings, Hearing,
                                     answer_accepted, decide, decide_which, which_accepted)
from services.dialog.speech_in import Recognizer
from services.dialog.speech_lm import words_of
from services.grounder.corpus import corpus_scene, load_corpus

DECODE_GOAL = 0.15        # decode seconds per second of audio
LISTEN_GOAL_S = 1.5       # `specrepair listen` wall time per 3-4 s utterance
TUNE_INSTRUCTIONS = 16
EVAL_INSTRUCTIONS = 40


def _emit(out, line: str) -> None:
    if callable(out):
        out(line)
    else:
        print(line, file=out, flush=True)


@dataclasses.dataclass
class Corpus:
    ids: list[str]
    scenes: list[str]
    texts: list[str]
    parses: list[list[str]]

    @classmethod
    def load(cls) -> "Corpus":
        entries = load_corpus()
        return cls([e.id for e in entries], [e.scene for e in entries],
                   [e.text for e in entries], [e.parse for e in entries])

    def sample(self, count: int) -> list[int]:
        """``count`` entries spread evenly over the corpus (every scene's among them)."""
        if count >= len(self.texts):
            return list(range(len(self.texts)))
        step = len(self.texts) / count
        return sorted({int(i * step) for i in range(count)})


# --- one utterance -----------------------------------------------------------------------------

@dataclasses.dataclass
class Record:
    kind: str                     # instruction, answer, instead (of an answer), which, off
    voice: str
    reference: str
    audio_s: float
    answer: Decoded | None   # the grammar's (answers' or which-answers')
    answer_s: float
    instruction: Decoded
    instruction_s: float
    lm_per_word: float
    scene: str = ""
    asked: str = ""               # which: the instruction whose phrase was asked about


def _decode_both(recognizer: Recognizer, wav: bytes, kind: str, voice: str, reference: str,
                 scene: str = "", asked: str = "") -> Record:
    audio = pcm16k(wav)
    answer, answer_s = None, 0.0
    if kind in ("answer", "instead", "which"):
        started = time.thread_time()
        answer = recognizer.decode(audio, "answer" if kind == "instead" else kind)
        answer_s = time.thread_time() - started
    started = time.thread_time()
    instruction = recognizer.decode(audio, "instruction")
    instruction_s = time.thread_time() - started
    return Record(kind, voice, reference, len(audio) / 2 / SAMPLE_RATE, answer,
                  answer_s, instruction, instruction_s,
                  recognizer.lm_per_word(instruction.text), scene, asked)


def _heard(record: Record, settings: DecoderSettings) -> tuple[Hearing, float]:
    """What the recognizer would say with ``settings``, and its decode time."""
    if record.kind == "which":
        hearing = decide_which(record.answer, record.instruction, record.lm_per_word, settings)
        seconds = record.answer_s
        if not which_accepted(record.answer, settings):
            seconds += record.instruction_s
        return hearing, seconds
    expect = "answer" if record.kind in ("answer", "instead") else "instruction"
    hearing = decide(expect, record.answer, record.instruction, record.lm_per_word, settings)
    seconds = record.answer_s
    if record.answer is None or not answer_accepted(record.answer, settings):
        seconds += record.instruction_s
    return hearing, seconds


# --- scoring -----------------------------------------------------------------------------------

# What the dialog makes of a spoken instruction's hypotheses (``hypotheses.choose``), for the
# user whose words were ``written``: taken without a question, as said or otherwise; confirmed
# ("Did you say: ...?") and one of those confirmed is what was said (the user says yes), or none
# is (the user says no to each and is asked again); none grounds (asked again).
OUTCOMES = ("taken_same", "taken_other", "confirmed_same", "confirmed_none", "not_heard")


class Grounding:
    """Whether a recognized text grounds as the written one does (cached per scene and text)."""

    def __init__(self):
        from services.grounder.core import ground
        self._ground = ground
        self._scenes: dict[str, object] = {}
        self._replies: dict[tuple, object] = {}
        self._keys: dict[tuple[str, str], tuple] = {}

    def reply(self, scene: str, text: str, choice: tuple = ()):
        """The grounder's reply to ``text`` in ``scene`` (with the answer ``choice`` to its
        first which-question: (start, end, answer, candidates))."""
        if (scene, text, choice) not in self._replies:
            if scene not in self._scenes:
                self._scenes[scene] = corpus_scene(scene)
            from common.messages import Choice
            choices = [Choice(start=choice[0], end=choice[1], answer=choice[2],
                              candidates=list(choice[3]))] if choice else []
            self._replies[(scene, text, choice)] = self._ground(text, self._scenes[scene],
                                                                choices=choices)
        return self._replies[(scene, text, choice)]

    def key(self, scene: str, text: str) -> tuple:
        if (scene, text) not in self._keys:
            reply = self.reply(scene, text)
            self._keys[(scene, text)] = (
                tuple((s.action, s.gripper, s.object) for s in reply.scopes),
                tuple(c.formula for c in reply.formulas), bool(reply.problems),
                len(getattr(reply, "clarifications", ()) or ()))
        return self._keys[(scene, text)]

    def same(self, scene: str, written: str, heard: str) -> bool:
        return bool(heard) and self.key(scene, heard) == self.key(scene, written)

    def outcome(self, scene: str, written: str, heard: Sequence[str], agree: bool = False,
                read_back: bool = False, refused: Sequence[tuple] = ()) -> str:
        """What the dialog makes of the hypotheses ``heard`` (best first; none when nothing
        was heard or it was rejected; ``agree``: the best taken only when the next means the
        same; ``read_back``: nothing taken unconfirmed; ``refused``: readings the person said
        no to before): one of ``OUTCOMES``."""
        step = self._chosen(scene, heard, agree, read_back, refused)
        if step.step == "take":
            return "taken_same" if self.same(scene, written, heard[step.index]) else "taken_other"
        if step.step == "confirm":
            if any(self.same(scene, written, heard[i]) for i in step.confirm):
                return "confirmed_same"
            return "confirmed_none"
        return "not_heard"

    def refusals(self, scene: str, written: str, heard: Sequence[str], agree: bool = False,
                 read_back: bool = False, refused: Sequence[tuple] = ()) -> tuple:
        """The readings (``hypotheses.reading``) the person says "no" to when the dialog asks
        about ``heard`` ("Did you say ...?"): those asked about before the one that was said,
        all of them when none was."""
        step = self._chosen(scene, heard, agree, read_back, refused)
        said_no = []
        for i in step.confirm if step.step == "confirm" else ():
            if self.same(scene, written, heard[i]):
                break
            said_no.append(hypotheses.reading(self.reply(scene, heard[i])))
        return tuple(said_no)

    def _chosen(self, scene: str, heard: Sequence[str], agree: bool, read_back: bool,
                refused: Sequence[tuple]) -> hypotheses.Weighing:
        step, _ = hypotheses.choose(list(heard), lambda text: self.reply(scene, text), agree,
                                    read_back, refused)
        return step

    def which_key(self, scene: str, instruction: str, answer: str) -> tuple | str:
        """What the answer to the instruction's first which-question chooses: "cancelled", or
        the steps and the questions still asked."""
        if answer_classes.cancels(answer):
            return "cancelled"
        asked = self.reply(scene, instruction)
        if not asked.clarifications:
            raise ValueError(f"{instruction!r} asks nothing in {scene}")
        c = asked.clarifications[0]
        reply = self.reply(scene, instruction, (c.span.start, c.span.end, answer,
                                                tuple(k.object for k in c.candidates)))
        return (tuple((s.action, s.gripper, s.object) for s in reply.scopes),
                tuple(k.reason for k in reply.clarifications), bool(reply.problems))

    def which_same(self, scene: str, instruction: str, written: str, heard: str) -> bool:
        return bool(heard) and (self.which_key(scene, instruction, heard)
                                == self.which_key(scene, instruction, written))


def _word_errors(reference: Sequence[str], hypothesis: Sequence[str]) -> int:
    previous = list(range(len(hypothesis) + 1))
    for i, ref in enumerate(reference, 1):
        current = [i]
        for j, hyp in enumerate(hypothesis, 1):
            current.append(min(previous[j] + 1, current[j - 1] + 1,
                               previous[j - 1] + (ref != hyp)))
        previous = current
    return previous[-1]


def score(records: Sequence[Record], settings: DecoderSettings, grounding: Grounding,
          corrected: dict[str, str], nbest: int = speech_in.NBEST) -> dict:
    """The measures of ``records`` decided with ``settings``, the dialog choosing among the
    first ``nbest`` hypotheses."""
    instructions = [r for r in records if r.kind == "instruction"]
    answer_records = [r for r in records if r.kind == "answer"]
    which_records = [r for r in records if r.kind == "which"]
    off = [r for r in records if r.kind == "off"]
    exact = same = rejected = errors = words = 0
    outcomes = dict.fromkeys(OUTCOMES, 0)
    groundable = 0   # instructions whose text grounds without problems: the only ones a
    decode_s = audio_s = 0.0  # spoken instruction can be taken as
    for record in instructions:
        hearing, seconds = _heard(record, settings)
        reference = [corrected.get(w, w) for w in words_of(record.reference)]
        heard = hearing.text.split()
        exact += heard == reference
        errors += _word_errors(reference, heard)
        words += len(reference)
        rejected += hearing.rejected
        same += grounding.same(record.scene, record.reference, hearing.text)
        spoken = list(hearing.nbest[:nbest]) if hearing.text else []
        outcomes[grounding.outcome(record.scene, record.reference, spoken,
                                   hearing.needs_agreement, hearing.read_back)] += 1
        groundable += hypotheses.grounds(grounding.reply(record.scene, record.reference))
        decode_s += seconds
        audio_s += record.audio_s
    which_right = 0
    which_decode_s = which_audio_s = 0.0
    for record in which_records:
        hearing, seconds = _heard(record, settings)
        which_right += grounding.which_same(record.scene, record.asked, record.reference,
                                            hearing.text)
        which_decode_s += seconds
        which_audio_s += record.audio_s
    right = 0
    answer_decode_s = answer_audio_s = 0.0
    for record in answer_records:
        hearing, seconds = _heard(record, settings)
        right += answer_classes.classify(hearing.text) == answer_classes.classify(
            record.reference)
        answer_decode_s += seconds
        answer_audio_s += record.audio_s
    off_rejected = sum(not _heard(r, settings)[0].text for r in off)
    # an instruction said instead of an answer: heard as an instruction (grammar or not)
    instead = [r for r in records if r.kind == "instead"]
    instead_heard = 0
    for record in instead:
        hearing, _ = _heard(record, settings)
        instead_heard += bool(hearing.text) and \
            answer_classes.classify(hearing.text) == "unclear"
    n = max(len(instructions), 1)
    return {
        "instructions": len(instructions), "exact": round(exact / n, 4),
        "wer": round(errors / max(words, 1), 4), "grounds_same": round(same / n, 4),
        # the dialog's choice among the N best: taken without a question and as said; asked
        # "Did you say ...?"; as said, with or without that question; acted on otherwise
        "nbest_same": round(outcomes["taken_same"] / n, 4),
        "confirmed": round((outcomes["confirmed_same"] + outcomes["confirmed_none"]) / n, 4),
        "reached": round((outcomes["taken_same"] + outcomes["confirmed_same"]) / n, 4),
        "taken_wrong": round(outcomes["taken_other"] / n, 4),
        "outcomes": outcomes, "nbest": nbest, "groundable": groundable,
        "nbest_same_of_groundable": round(outcomes["taken_same"] / max(groundable, 1), 4),
        "reached_of_groundable": round((outcomes["taken_same"] + outcomes["confirmed_same"])
                                       / max(groundable, 1), 4),
        "rejected_in_domain": round(rejected / n, 4),
        "answers": len(answer_records), "answers_right": right,
        "which": len(which_records), "which_right": which_right,
        "instead": len(instead), "instead_heard": instead_heard,
        "off_domain": len(off), "off_domain_rejected": off_rejected,
        "decode_per_audio_s": round(decode_s / audio_s, 4) if audio_s else None,
        "answer_decode_per_audio_s": round(answer_decode_s / answer_audio_s, 4)
        if answer_audio_s else None,
        "which_decode_per_audio_s": round(which_decode_s / which_audio_s, 4)
        if which_audio_s else None,
    }


def objective(measured: dict) -> float:
    """The tuning score (see the module's docstring)."""
    value = measured["nbest_same"] + 0.5 * (measured["reached"] - measured["nbest_same"])
    value += measured["answers_right"] / max(measured["answers"], 1)
    value += measured["which_right"] / max(measured["which"], 1)
    value += measured.get("instead_heard", 0) / max(measured.get("instead", 0), 1)
    value += measured["off_domain_rejected"] / max(measured["off_domain"], 1)
    return value - max(0.0, (measured["decode_per_audio_s"] or 0.0) - DECODE_GOAL)


# --- the test set ------------------------------------------------------------------------------

def _available(role: str, out) -> list[Voice]:
    voices = []
    for voice in speech_testset.VOICES:
        if voice.role != role:
            continue
        if voice.available():
            voices.append(voice)
        else:
            _emit(out, f"voice {voice.name} ({voice.kind}) is not installed: skipped")
    return voices


def _records(recognizer_for: Callable[[str | None], Recognizer], voices: Sequence[Voice],
             corpus: Corpus, indices: Sequence[int], out, *, folds: bool,
             which: bool = True) -> list[Record]:
    """Decode the test set: instructions (by scene fold when ``folds``), answers, answers to
    which-questions (when ``which``), off-domain."""
    records = []
    by_scene: dict[str, list[int]] = {}
    for i in indices:
        by_scene.setdefault(corpus.scenes[i], []).append(i)
    for scene, members in sorted(by_scene.items()):
        recognizer = recognizer_for(scene if folds else None)
        for voice in voices:
            for i in members:
                wav = speech_testset.say(voice, corpus.texts[i])
                records.append(_decode_both(recognizer, wav, "instruction", voice.name,
                                            corpus.texts[i], scene))
    recognizer = recognizer_for(None)
    for voice in voices:
        for text in YES_ANSWERS + NO_ANSWERS:
            records.append(_decode_both(recognizer, speech_testset.say(voice, text), "answer",
                                        voice.name, text))
        for text in INSTEAD_OF_ANSWERS:
            records.append(_decode_both(recognizer, speech_testset.say(voice, text), "instead",
                                        voice.name, text))
        for scene, asked, text in WHICH_ANSWERS if which else ():
            records.append(_decode_both(recognizer, speech_testset.say(voice, text), "which",
                                        voice.name, text, scene, asked))
        for text in OFF_DOMAIN:
            records.append(_decode_both(recognizer, speech_testset.say(voice, text), "off",
                                        voice.name, text))
    return records


def _fold_dir() -> Path:
    """Where the fold models are kept between runs (each rebuilt when its inputs change)."""
    return speech_testset.cache_dir().parent / "speech-folds"


def _fold_recognizers(corpus: Corpus, settings: DecoderSettings
                      ) -> Callable[[str | None], Recognizer]:
    """Recognizers by held-out scene (None: the packaged model), one decoder at a time; each
    fold's model is built when it is not there yet for the corpus as it is."""
    folds: dict[str | None, Recognizer] = {}

    def recognizer_for(scene: str | None) -> Recognizer:
        if scene not in folds:
            folds.clear()
            model_dir = speech_model.MODEL_DIR
            if scene is not None:
                model_dir = _fold_dir() / scene
                keep = [t for t, s in zip(corpus.texts, corpus.scenes) if s != scene]
                # the which-words of the whole corpus, as the packaged model has them
                if not speech_model.model_is_current(keep, corpus.parses, model_dir):
                    speech_model.build_model(keep, corpus.parses, model_dir)
            folds[scene] = Recognizer(model_dir=model_dir, settings=settings)
        return folds[scene]

    return recognizer_for


# --- tuning ------------------------------------------------------------------------------------

SEARCH = (
    ("ds", (2,)),
    ("pl_window", (0,)),
    ("lw", (4.0, 6.5)),
    ("wip", (0.3, 1.5)),
    ("beam", ((1e-40, 1e-24),)),
    ("pad_s", (0.1,)),
    ("bestpath", (True,)),
    ("cmn_passes", (8, 1, 0)),
    ("cmn", ("batch",)),
)
# Where the search starts: what the runs of this search chose before (the runs and their numbers:
# docs/benchmarks.md, "Where the speech search starts"): the best path off, 0.3 s of padding,
# language weight 5, insertion penalty 1.5, pocketsphinx's beams; live CMN as after four passes
# over each utterance's own features (one pass and arithmetic: ``speech_in.cmn_after_passes``).
# The search then tries scoring every other frame (``ds`` 2) and no phone lookahead.
START = DecoderSettings(bestpath=False, pad_s=0.3, lw=5.0, wip=1.5, cmn="live", cmn_passes=4)
POSTERIOR_GRID = (0.0, 0.3, 0.4, 0.5, 0.6, 0.7)
LM_GRID = (-99.0, -2.0, -1.8, -1.6, -1.4, -1.2)
ANSWER_GRID = (0.0, 0.3, 0.5, 0.7, 0.9)
MARGIN_GRID = (0.0, 0.01, 0.02, 0.03, 0.05, 0.08, 99.0)


def _with(settings: DecoderSettings, name: str, value) -> DecoderSettings:
    if name == "beam":
        return dataclasses.replace(settings, beam=value[0], wbeam=value[1])
    return dataclasses.replace(settings, **{name: value})


def _thresholds(records, settings, grounding, corrected) -> tuple[DecoderSettings, dict]:
    best = None
    for posterior in POSTERIOR_GRID if settings.bestpath else (0.0,):
        for lm in LM_GRID:
            for answer in ANSWER_GRID if settings.bestpath else (0.0,):
                for margin in MARGIN_GRID:
                    # (Whisper, held to the robot's words, keeps the lower bar: see
                    # whisper_min_lm_per_word)
                    candidate = dataclasses.replace(
                        settings, min_posterior=posterior, min_lm_per_word=lm,
                        min_answer_posterior=answer, nbest_margin=margin,
                        whisper_min_lm_per_word=min(settings.whisper_min_lm_per_word,
                                                    round(lm - 0.1, 2)))
                    measured = score(records, candidate, grounding, corrected)
                    value = objective(measured)
                    if best is None or value > best[0] + 1e-9:
                        best = (value, candidate, measured)
    return best[1], best[2]


def tune(out, corpus: Corpus, grounding: Grounding, corrected: dict[str, str],
         voices: Sequence[Voice], count: int = TUNE_INSTRUCTIONS,
         only_thresholds: DecoderSettings | None = None) -> tuple[DecoderSettings, dict]:
    """The settings that score best on ``voices`` (one setting at a time, then thresholds);
    with ``only_thresholds``, those decoder settings and the thresholds that score best."""
    indices = corpus.sample(count)
    current = only_thresholds or START
    cache: dict[DecoderSettings, tuple[float, DecoderSettings, dict]] = {}

    def evaluate(settings: DecoderSettings):
        decode_settings = dataclasses.replace(settings, min_posterior=0.0, min_lm_per_word=-99,
                                              min_answer_posterior=0.0, nbest_margin=99.0)
        if decode_settings not in cache:
            # Held-out folds here too: the rejection threshold must see instructions the
            # model has not been built from, as a user's are.
            # (not the answers to which-questions: their grammar has nothing to tune but the
            # decoder's, and it is slow to decode)
            records = _records(_fold_recognizers(corpus, decode_settings), voices, corpus,
                               indices, out, folds=True, which=False)
            chosen, measured = _thresholds(records, decode_settings, grounding, corrected)
            cache[decode_settings] = (objective(measured), chosen, measured)
            _emit(out, f"  {_describe(chosen)}: score {objective(measured):.3f} "
                       f"(grounds {measured['grounds_same']:.2f}, N-best chosen "
                       f"{measured['nbest_same']:.2f}, reached {measured['reached']:.2f}, "
                       f"answers {measured['answers_right']}/{measured['answers']}, instead "
                       f"{measured['instead_heard']}/{measured['instead']}, which "
                       f"{measured['which_right']}/{measured['which']}, off-domain rejected "
                       f"{measured['off_domain_rejected']}/{measured['off_domain']}, decode "
                       f"{measured['decode_per_audio_s']:.3f} s/s)")
        return cache[decode_settings]

    best = evaluate(current)
    for name, values in SEARCH if only_thresholds is None else ():
        for value in values:
            result = evaluate(_with(best[1], name, value))
            if result[0] > best[0] + 1e-9:
                best = result
    return best[1], best[2]


def _describe(s: DecoderSettings) -> str:
    return (f"ds={s.ds} pl_window={s.pl_window} "
            f"bestpath={s.bestpath} pad={s.pad_s:g}s lw={s.lw:g} wip={s.wip:g} "
            f"beam={s.beam:g}/{s.wbeam:g} cmn={s.cmn}{f'/{s.cmn_passes} passes' if s.cmn_passes else ''} "
            f"min_posterior={s.min_posterior:g} "
            f"min_lm={s.min_lm_per_word:g} min_answer={s.min_answer_posterior:g} "
            f"nbest_margin={s.nbest_margin:g}")


# --- measuring ---------------------------------------------------------------------------------

NBEST_SIZES = (1, 2, 3, 5, 10)


def evaluate(out, corpus: Corpus, grounding: Grounding, corrected: dict[str, str],
             settings: DecoderSettings, voices: Sequence[Voice],
             count: int = EVAL_INSTRUCTIONS) -> dict:
    """Per voice and overall, with every corpus scene held out of the model in its fold."""
    indices = corpus.sample(count)
    records = _records(_fold_recognizers(corpus, settings), voices, corpus, indices, out,
                       folds=True)
    result = {"voices": {}}
    for voice in voices:
        mine = [r for r in records if r.voice == voice.name]
        result["voices"][voice.name] = dict(score(mine, settings, grounding, corrected),
                                            kind=voice.kind)
    result["all"] = score(records, settings, grounding, corrected)
    # how the dialog's choice depends on the N-best list's length
    result["by_nbest"] = {}
    for size in NBEST_SIZES:
        row = score(records, settings, grounding, corrected, nbest=size)
        result["by_nbest"][size] = {k: row[k] for k in ("nbest_same", "confirmed", "reached",
                                                         "taken_wrong")}
    result["by_margin"] = {}
    for margin in MARGIN_GRID:
        row = score(records, dataclasses.replace(settings, nbest_margin=margin), grounding,
                    corrected)
        result["by_margin"][margin] = {k: row[k] for k in ("nbest_same", "confirmed", "reached",
                                                            "taken_wrong")}
    result["misheard"] = []
    for record in records:
        hearing, _ = _heard(record, settings)
        if record.kind == "which":
            if not grounding.which_same(record.scene, record.asked, record.reference,
                                        hearing.text):
                result["misheard"].append({"voice": record.voice, "kind": "which",
                                           "said": record.reference, "heard": hearing.heard,
                                           "search": hearing.search})
            continue
        wanted = " ".join(corrected.get(w, w) for w in words_of(record.reference))
        if record.kind == "instruction" and hearing.text != wanted:
            spoken = list(hearing.nbest) if hearing.text else []
            result["misheard"].append({
                "voice": record.voice, "kind": "instruction", "said": wanted,
                "heard": hearing.heard, "rejected": hearing.rejected,
                "outcome": grounding.outcome(record.scene, record.reference, spoken,
                                             hearing.needs_agreement, hearing.read_back),
                "nbest": spoken})
    return result


def listen_wall_times(voices: Sequence[Voice], corpus: Corpus,
                      count: int = 7) -> list[tuple[float, float]]:
    """Wall and CPU seconds of ``specrepair listen F.wav`` (a new process each) on 3-4 s
    utterances."""
    workdir = Path(tempfile.mkdtemp(prefix="specrepair-listen-"))
    wavs = []
    for voice in voices:
        for text in corpus.texts:
            wav = speech_testset.say(voice, text)
            seconds = len(pcm16k(wav)) / 2 / SAMPLE_RATE
            if 3.0 <= seconds <= 4.0:
                path = workdir / f"{len(wavs)}.wav"
                path.write_bytes(wav)
                wavs.append(path)
                if len(wavs) % max(1, count // max(len(voices), 1)) == 0:
                    break
        if len(wavs) >= count:
            break
    times = []
    for path in wavs[:count]:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "services.cli", "listen", str(path)],
                       check=True, capture_output=True, timeout=120)
        wall = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        times.append((wall, cpu))
    return times


def _chosen_voices(role: str, names: Sequence[str] | None, out) -> list[Voice]:
    voices = _available(role, out)
    if names:
        known = {v.name for v in speech_testset.VOICES if v.role == role}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ValueError(f"no {role} voice {', '.join(unknown)}; {role} voices: "
                             f"{', '.join(sorted(known))}")
        voices = [v for v in voices if v.name in names]
    return voices


def run_bench(out=sys.stdout, save_settings: bool = False, tune_settings: bool = True,
              voices: Sequence[str] | None = None, limit: int | None = None,
              listen: bool = True, settings: DecoderSettings | None = None,
              thresholds: bool = False) -> dict:
    """Tune (unless ``tune_settings`` is off: the packaged settings, or ``settings``; with
    ``thresholds``, only the thresholds of the packaged settings), then measure on the eval
    voices (``voices``: some of them by name) with ``limit`` instructions each (default
    ``EVAL_INSTRUCTIONS``), then time ``specrepair listen``."""
    corpus = Corpus.load()
    grounding = Grounding()
    manifest = json.loads((speech_model.MODEL_DIR / speech_model.MANIFEST_NAME).read_text())
    corrected = manifest.get("corrected", {})
    result: dict = {}
    eval_voices = _chosen_voices("eval", voices, out)
    if tune_settings:
        tune_voices = _available("tune", out)
        _emit(out, f"tuning {'the thresholds ' if thresholds else ''}on "
                   f"{', '.join(v.name for v in tune_voices)} "
                   f"({TUNE_INSTRUCTIONS} instructions, {len(YES_ANSWERS + NO_ANSWERS)} answers, "
                   f"{len(OFF_DOMAIN)} off-domain each)")
        settings, measured = tune(out, corpus, grounding, corrected, tune_voices,
                                  only_thresholds=DecoderSettings.load() if thresholds else None)
        result["tuned"] = {"settings": dataclasses.asdict(settings), "measured": measured}
        _emit(out, f"chosen: {_describe(settings)}")
        if save_settings:
            settings.save(SETTINGS_FILE, {"tune_voices": [v.name for v in tune_voices],
                                                     "tuned": "thresholds" if thresholds
                                                     else "all", **measured})
            _emit(out, f"wrote {SETTINGS_FILE}")
    elif settings is None:
        settings = DecoderSettings.load()
    result["settings"] = dataclasses.asdict(settings)
    _emit(out, f"measuring {_describe(settings)} on {', '.join(v.name for v in eval_voices)}, "
               f"every scene held out of the model in its fold")
    measured = evaluate(out, corpus, grounding, corrected, settings, eval_voices,
                        count=limit or EVAL_INSTRUCTIONS)
    result["eval"] = measured
    for name, row in list(measured["voices"].items()) + [("all", measured["all"])]:
        _emit(out, f"  {name:13s} exact {row['exact']:.2f}  wer {row['wer']:.3f}  grounds same "
                   f"{row['grounds_same']:.2f} ({round(row['grounds_same'] * row['instructions'])}/"
                   f"{row['instructions']})  taken as said {row['nbest_same_of_groundable']:.2f}"
                   f" of {row['groundable']}  N-best chosen {row['nbest_same']:.2f} "
                   f"(confirmed {row['confirmed']:.2f}, reached {row['reached']:.2f}, wrong "
                   f"{row['taken_wrong']:.2f})  rejected {row['rejected_in_domain']:.2f}  "
                   f"answers {row['answers_right']}/{row['answers']}  instead "
                   f"{row['instead_heard']}/{row['instead']}  which "
                   f"{row['which_right']}/{row['which']}  off-domain rejected "
                   f"{row['off_domain_rejected']}/{row['off_domain']}  decode "
                   f"{row['decode_per_audio_s']:.3f} s/s")
    for size, row in measured["by_nbest"].items():
        _emit(out, f"  N={size:<3d} N-best chosen {row['nbest_same']:.2f}  confirmed "
                   f"{row['confirmed']:.2f}  reached {row['reached']:.2f}  wrong "
                   f"{row['taken_wrong']:.2f}")
    for margin, row in measured["by_margin"].items():
        _emit(out, f"  margin {margin:<5g} N-best chosen {row['nbest_same']:.2f}  confirmed "
                   f"{row['confirmed']:.2f}  reached {row['reached']:.2f}  wrong "
                   f"{row['taken_wrong']:.2f}")
    times = listen_wall_times(eval_voices, corpus) if listen else []
    if times:
        wall = statistics.median(t[0] for t in times)
        cpu = statistics.median(t[1] for t in times)
        result["listen"] = {"median_wall_s": round(wall, 3), "median_cpu_s": round(cpu, 3),
                            "runs": len(times), "wall_over_goal": round(wall / LISTEN_GOAL_S, 3)}
        _emit(out, f"specrepair listen on {len(times)} utterances of 3-4 s: median "
                   f"{wall:.2f} s wall, {cpu:.2f} s CPU (goal {LISTEN_GOAL_S} s wall)")
    return result
