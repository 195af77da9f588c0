"""``specrepair bench speech --noise pink,babble --snr 20,10,5``: speech in through noise.

Over the ``eval`` voices of ``speech_testset`` (neither the tuning nor the tests use them), the
same test set as the quiet bench, said once quietly and then with each noise under it at each
signal-to-noise ratio (``speech_noise``: pink noise made here, babble from the other test voices
saying other sentences). Each utterance goes through the recognizer as the dialog hears it
(``Recognizer.recognize``, whatever the default recognizer does: front end, first pass,
second opinion), instructions decoded with a model built without their scene (held-out folds,
as in the quiet bench). Reported for each noise and SNR, the quiet case first, in one run:

- instructions grounding as their text (``services.grounder.core.ground``: the same steps,
  formulas and problems as the written text);
- what the dialog makes of them (``hypotheses.choose``): reached as said (with or without a
  "Did you say ...?"), rejected (nothing heard, asked again), acted on wrongly (taken as
  something else, without a question); and when it was not reached (the person said "no" to
  what was said back, or the robot heard nothing it could take), said again under another
  stretch of the noise, the readings refused not asked about again (at most
  ``INSTRUCTION_ATTEMPTS`` times in all): reached in the end, and any taken as other steps
  on the way (acted on wrongly);
- yes/no answers right (classified as the said answer is), and those heard as the other
  answer (acted on wrongly: an assumption accepted or refused against what was said); an
  answer the recognizer was not sure of is asked for again, as the dialog does, and said
  again under another stretch of the noise (at most ``ANSWER_ATTEMPTS`` times in all), and a
  reply heard that is no answer is asked again once and the second taken as "no", as the
  dialog does: the answers right in the end, and any heard as the other answer on the way
  (acted on wrongly);
- off-domain speech (``OFF_DOMAIN``) rejected, and any of it that grounds to steps (acted on
  wrongly too);
- decode wall time: median and p95 over the instructions of 3 to 5 s (the noise included:
  about 4 s), and per second of audio over all; the machine is shared, so the ratio against
  the quiet row of the same run is the fair number.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Sequence

from services.cli import speech_noise, speech_testset
from services.cli.bench_speech import Corpus, Grounding, _chosen_voices, _emit, _fold_recognizers
from services.cli.speech_testset import NO_ANSWERS, OFF_DOMAIN, YES_ANSWERS, Voice
from services.dialog import answers as answer_classes
from services.dialog import hypotheses
from services.dialog.hearing import DecoderSettings

NOISE_INSTRUCTIONS = 20   # per voice; --limit changes it
# An answer the recognizer was not sure of is asked for again: at most this many times in all.
ANSWER_ATTEMPTS = 3
# An instruction not reached is said again: at most this many times in all.
INSTRUCTION_ATTEMPTS = 3
QUIET = ("quiet", None)


def _p95(values: Sequence[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))]


class _Row:
    def __init__(self):
        self.instructions = self.same = self.reached = self.rejected = self.wrong = 0
        # said again when not reached (the readings refused not asked about again)
        self.reached_again = self.wrong_again = 0
        self.answers = self.answers_right = self.answers_opposite = 0
        # the same answers when the robot asks again after hearing nothing it could take
        self.answers_asked_again = self.answers_right_asked = self.answers_opposite_asked = 0
        self.off = self.off_rejected = self.off_steps = 0
        self.times_4s: list[float] = []
        self.decode_s = self.audio_s = 0.0
        self.misheard: list[dict] = []

    def result(self) -> dict:
        n = max(self.instructions, 1)
        return {
            "instructions": self.instructions, "grounds_same": round(self.same / n, 4),
            "grounds_same_count": self.same, "reached": round(self.reached / n, 4),
            f"reached_within_{INSTRUCTION_ATTEMPTS}": round(self.reached_again / n, 4),
            "rejected": self.rejected,
            # an instruction taken as other steps or an answer heard as the other one, first or
            # when said again
            "acted_wrongly": self.wrong + self.wrong_again + self.off_steps
            + self.answers_opposite_asked,
            "instructions_acted_wrongly": self.wrong + self.wrong_again,
            "answers": self.answers, "answers_right": self.answers_right,
            "answers_opposite": self.answers_opposite,
            "answers_asked_again": self.answers_asked_again,
            f"answers_right_within_{ANSWER_ATTEMPTS}": self.answers_right_asked,
            f"answers_opposite_within_{ANSWER_ATTEMPTS}": self.answers_opposite_asked,
            "off_domain": self.off, "off_domain_rejected": self.off_rejected,
            "off_domain_steps": self.off_steps,
            "decode_4s_median_s": round(statistics.median(self.times_4s), 3)
            if self.times_4s else None,
            "decode_4s_p95_s": round(_p95(self.times_4s), 3) if self.times_4s else None,
            "decode_4s_count": len(self.times_4s),
            "decode_per_audio_s": round(self.decode_s / self.audio_s, 4) if self.audio_s else None,
            "misheard": self.misheard,
        }


def _noisy(voice: Voice, text: str, condition: tuple[str, float | None],
           talkers: Sequence[Voice], attempt: int = 0) -> bytes:
    """``text`` in ``voice`` under the condition's noise; said again (``attempt`` 1, 2, ...),
    under another stretch of the noise."""
    wav = speech_testset.say(voice, text)
    noise, snr = condition
    if snr is None:
        return wav

    def talk(k: int, sentence: str) -> bytes:
        return speech_testset.say(talkers[k % len(talkers)], sentence)

    key = f"{voice.name}|{text}" + (f"|again {attempt}" if attempt else "")
    return speech_noise.mix(wav, noise, snr, key, talk)


def _measure(recognizer_for, corpus: Corpus, grounding: Grounding, indices: Sequence[int],
             voices: Sequence[Voice], all_voices: Sequence[Voice],
             condition: tuple[str, float | None]) -> dict:
    row = _Row()
    by_scene: dict[str, list[int]] = {}
    for i in indices:
        by_scene.setdefault(corpus.scenes[i], []).append(i)

    def hear(recognizer, voice, text, expect, attempt=0):
        wav = _noisy(voice, text, condition, speech_noise.babble_talkers(all_voices, voice),
                     attempt)
        started = time.perf_counter()
        hearing = recognizer.recognize(wav, expect)
        seconds = time.perf_counter() - started
        return hearing, seconds

    for scene, members in sorted(by_scene.items()):
        recognizer = recognizer_for(scene)
        for voice in voices:
            for i in members:
                text = corpus.texts[i]
                hearing, seconds = hear(recognizer, voice, text, "instruction")
                row.instructions += 1
                row.decode_s += seconds
                row.audio_s += hearing.audio_s
                if 3.0 <= hearing.audio_s <= 5.0:
                    row.times_4s.append(seconds)
                same = grounding.same(scene, text, hearing.text)
                row.same += same
                spoken = list(hearing.nbest) if hearing.text else []
                outcome = grounding.outcome(scene, text, spoken, hearing.needs_agreement,
                                            hearing.read_back)
                row.reached += outcome in ("taken_same", "confirmed_same")
                row.wrong += outcome == "taken_other"
                row.rejected += not hearing.text
                final, again, refused = outcome, hearing, ()
                for attempt in range(1, INSTRUCTION_ATTEMPTS):
                    if final not in ("confirmed_none", "not_heard"):
                        break
                    refused += grounding.refusals(scene, text, spoken, again.needs_agreement,
                                                  again.read_back, refused)
                    again, _ = hear(recognizer, voice, text, "instruction", attempt)
                    spoken = list(again.nbest) if again.text else []
                    final = grounding.outcome(scene, text, spoken, again.needs_agreement,
                                              again.read_back, refused)
                    row.wrong_again += final == "taken_other"
                row.reached_again += final in ("taken_same", "confirmed_same")
                if not same:
                    row.misheard.append({"voice": voice.name, "said": text,
                                         "heard": hearing.heard, "text": hearing.text,
                                         "engine": hearing.engine, "outcome": outcome,
                                         "reason": hearing.reason})
    recognizer = recognizer_for(None)
    for voice in voices:
        for text in YES_ANSWERS + NO_ANSWERS:
            hearing, _ = hear(recognizer, voice, text, "answer")
            row.answers += 1
            heard, said = answer_classes.classify(hearing.text), answer_classes.classify(text)
            right = heard == said
            row.answers_right += right
            # the other answer: an assumption taken or refused against what was said
            row.answers_opposite += {heard, said} == {"yes", "no"}
            final, hearing = _answered(hearing, lambda attempt: hear(
                recognizer, voice, text, "answer", attempt)[0], row)
            row.answers_right_asked += final == said
            row.answers_opposite_asked += {final, said} == {"yes", "no"}
            if not right:
                row.misheard.append({"voice": voice.name, "said": text, "heard": hearing.heard,
                                     "text": hearing.text, "engine": hearing.engine,
                                     "outcome": "answer"})
        for text in OFF_DOMAIN:
            hearing, _ = hear(recognizer, voice, text, "instruction")
            row.off += 1
            row.off_rejected += not hearing.text
            if hearing.text:
                # heard as something: acted on wrongly when any hypothesis would be taken
                step, _ = hypotheses.choose(list(hearing.nbest),
                                            lambda t: grounding.reply("sorting-01", t),
                                            hearing.needs_agreement, hearing.read_back)
                steps = step.step == "take"
                row.off_steps += steps
                row.misheard.append({"voice": voice.name, "said": text, "heard": hearing.heard,
                                     "text": hearing.text, "engine": hearing.engine,
                                     "outcome": "off-domain taken" if steps else "off-domain"})
    return row.result()


def _answered(hearing, again, row: _Row):
    """What the dialog takes an answer for in the end (``loop.Session._on_answer``), and the
    last hearing: nothing taken, the robot asks again and the person says it again (``again
    (attempt)``, at most ``ANSWER_ATTEMPTS`` times in all); a reply heard that is no answer
    is asked again once, and the second is taken as "no"."""
    attempt = unclear = 0
    while True:
        kind = answer_classes.classify(hearing.text)
        if hearing.text and kind != "unclear":
            return kind, hearing
        if hearing.text:
            unclear += 1
            if unclear == 2:
                return "no", hearing
        if attempt >= ANSWER_ATTEMPTS - 1:
            return "unclear", hearing
        attempt += 1
        row.answers_asked_again += 1
        hearing = again(attempt)


def _label(condition: tuple[str, float | None]) -> str:
    noise, snr = condition
    return "quiet" if snr is None else f"{noise} {snr:g} dB"


def run_noise_bench(out, noises: Sequence[str], snrs: Sequence[float],
                    voices: Sequence[str] | None = None, limit: int | None = None,
                    settings: DecoderSettings | None = None) -> dict:
    """The quiet row, then one row per noise and SNR (see the module's docstring)."""
    corpus = Corpus.load()
    grounding = Grounding()
    settings = settings or DecoderSettings.load()
    eval_voices = _chosen_voices("eval", voices, out)
    if not eval_voices:
        raise ValueError("no eval voice is installed (scripts/setup --voices)")
    all_voices = [v for v in speech_testset.VOICES if v.available()]
    count = limit or NOISE_INSTRUCTIONS
    indices = corpus.sample(count)
    load = os.getloadavg()[0]
    _emit(out, f"speech in noise on {', '.join(v.name for v in eval_voices)}: {len(indices)} "
               f"instructions, {len(YES_ANSWERS + NO_ANSWERS)} yes/no answers and "
               f"{len(OFF_DOMAIN)} off-domain a voice; babble of "
               f"{speech_noise.BABBLE_TALKERS} other voices; load average {load:.1f}")
    recognizer_for = _fold_recognizers(corpus, settings)
    conditions = [QUIET] + [(n, s) for n in noises for s in snrs]
    result: dict = {"voices": [v.name for v in eval_voices], "load_average_start": load,
                    "conditions": {}}
    quiet_median = None
    for condition in conditions:
        row = _measure(recognizer_for, corpus, grounding, indices, eval_voices, all_voices,
                       condition)
        result["conditions"][_label(condition)] = row
        median = row["decode_4s_median_s"]
        if condition == QUIET:
            quiet_median = median
        ratio = (median / quiet_median) if median and quiet_median else None
        row["decode_vs_quiet"] = round(ratio, 3) if ratio else None
        _emit(out, f"  {_label(condition):16s} grounds as said {row['grounds_same']:.2f} "
                   f"({row['grounds_same_count']}/{row['instructions']})  reached "
                   f"{row['reached']:.2f} (within {INSTRUCTION_ATTEMPTS}: "
                   f"{row[f'reached_within_{INSTRUCTION_ATTEMPTS}']:.2f})  "
                   f"yes/no {row['answers_right']}/{row['answers']} "
                   f"(asked again {row['answers_asked_again']}: "
                   f"{row[f'answers_right_within_{ANSWER_ATTEMPTS}']}/{row['answers']} within "
                   f"{ANSWER_ATTEMPTS}, {row[f'answers_opposite_within_{ANSWER_ATTEMPTS}']} "
                   f"the other answer)  "
                   f"rejected {row['rejected']}  acted on wrongly {row['acted_wrongly']}  "
                   f"off-domain rejected {row['off_domain_rejected']}/{row['off_domain']}  "
                   f"decode 4 s: median {median or 0:.2f} s, p95 "
                   f"{row['decode_4s_p95_s'] or 0:.2f} s (x{ratio or 0:.2f} quiet; "
                   f"{row['decode_4s_count']} utterances)  "
                   f"{row['decode_per_audio_s'] or 0:.3f} s/s")
    result["load_average_end"] = os.getloadavg()[0]
    _emit(out, f"load average at the end {result['load_average_end']:.1f}")
    return result
