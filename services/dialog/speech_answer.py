"""Hearing a yes/no answer (quiet or not): the recognizer's answer path.

An answer accepts or refuses an assumption about the world, so it is taken only when it is
clearly "yes" or clearly "no": the answer phrase Whisper scores best among the answers'
grammar's hypotheses and its own transcripts, checked against what Whisper wrote (in noise)
or what the grammar heard (in quiet) by ``hearing.choose_answer``; anything else is asked
again. An instruction said instead of an answer is handed on as one. The rules and what they
were measured on are in SPEECH.md ("Yes/no answers, quiet or not").
"""

from __future__ import annotations

from typing import Protocol

from services.dialog import answers, speech_model, whisper
from services.dialog.denoise import steady_noise
from services.dialog.hearing import (DecoderSettings, Decoded, Expect, Hearing, Transcribed,
                                     choose_answer, decide)

# A "yes" Whisper wrote held to the robot's words, its free transcript no answer, stands in for
# what it wrote only this likely (mean natural log probability per token) or likelier: on the
# tuning voices every "yes" standing in was -1.34 or likelier (SPEECH.md).
YES_HELD_LOG_PROB = -2.0


class Decoders(Protocol):
    """What the answer path asks of the recognizer (``speech_in.Recognizer``)."""
    settings: DecoderSettings

    def decode(self, audio: bytes, search: str) -> Decoded: ...
    def lm_per_word(self, text: str) -> float: ...
    def whisper_texts(self, audio: bytes) -> Transcribed: ...
    def whisper_hearing(self, audio: bytes, expect: Expect,
                        transcribed: Transcribed | None = None) -> Hearing: ...


def hear_answer(recognizer: Decoders, audio: bytes, heard: bytes, noisy: bool) -> Hearing:
    """A yes/no answer in ``audio`` (16 kHz PCM as it came; ``heard``: through the noise
    front end when ``noisy``): an instruction said instead when pocketsphinx's trigram model
    (quiet) or Whisper (in noise) hears one; otherwise the answer phrase Whisper scores best
    among the grammar's hypotheses and its own transcripts, taken only when it is clearly
    "yes" or clearly "no" and (noisy) Whisper's transcript is the same answer (or, when the
    transcript is no answer at all, the grammar heard the very phrase chosen, and it fits the
    sound nearly as well; or, through steady noise, the grammar's answer when Whisper's scores
    lean its way) or (quiet) the grammar did not hear the other; asked again
    otherwise: a wrong answer accepts or refuses an assumption."""
    settings = recognizer.settings
    grammar = recognizer.decode(heard, "answer")
    instruction = recognizer.decode(heard, "instruction")
    first = decide("answer", grammar, instruction, recognizer.lm_per_word(instruction.text),
                   settings)
    if first.search == "instruction" and said_instead(first.text) and not noisy:
        return first
    transcribed = recognizer.whisper_texts(audio)
    free = recognizer.whisper_hearing(audio, "answer", transcribed)
    if noisy and said_instead(free.text):
        return free   # an instruction of three words or more, said instead of an answer
    texts = list(dict.fromkeys([*grammar.nbest, *(t for t, _, _ in transcribed.scored),
                                *(t for t in transcribed.free if t), "yes", "no"]))
    # A cough, or people talking behind: the grammar hears "fine". In quiet, not when
    # Whisper wrote the very answer the grammar heard (mbrola's short "yeah": 0.65).
    both_wrote = not noisy and bool(grammar.text) and bool(transcribed.free_best) and \
        answers.normalize(transcribed.free_best) == answers.normalize(grammar.text)
    if transcribed.no_speech > whisper.NO_SPEECH and not both_wrote:
        text, why = "", f"whisper's no-speech probability {transcribed.no_speech:.2f}"
    elif noisy:
        # Through noise the grammar turns the people behind into answers (through babble at
        # 10 dB it was the other answer 18 times in 72): Whisper's transcript must agree with
        # its scores instead, the grammar only standing in for a transcript that is no answer
        # at all.
        text, why = choose_answer(
            texts, whisper.scores(audio, texts), "", speech_model.answer_phrases(), settings,
            whisper_best=answer_written(transcribed, settings.whisper_lm_weight),
            grammar_heard=grammar.text, whisper_free=transcribed.free_best,
            steady=steady_noise(audio, settings.steady_spread_db))
    else:
        # In quiet the grammar is the better check (the transcript's agreement cost 4 answers
        # of 120 there, and caught none).
        text, why = choose_answer(texts, whisper.scores(audio, texts), grammar.text,
                                  speech_model.answer_phrases(), settings)
    return Hearing(text=text, expect="answer", nbest=(text,) if text else (),
                   heard=text or grammar.text, rejected=not text,
                   reason=f"not sure of the answer: {why}" if why else "",
                   search="answer", engine="whisper")


def said_instead(text: str) -> bool:
    """Whether what was heard for an answer is something else said instead (an instruction):
    no answer, and not made of answer words alone. Heard as "no it will" (the grammar's "no
    it will not", espeak in quiet) or "yes it won't" (Whisper, "yes it will" through babble)
    it is an answer misheard, to be weighed with the others and asked again when unsure, not
    an instruction for the dialog to ground."""
    return bool(text) and answers.classify(text) == "unclear" and \
        not answers.answer_words_only(text)


def answer_written(transcribed: Transcribed, lm_weight: float) -> str:
    """What Whisper wrote for an answer: its free best, or when that is no answer (espeak's
    "definitely not" through pink noise: "that's in a clean heart") its best in the robot's
    words, but not a "yes" less likely than ``YES_HELD_LOG_PROB`` per token: held to the
    robot's words, Whisper makes an answer of the people behind (mbrola us1's "nah" through
    babble, freely "i lone the guy", was "yeah" at -2.10), and a wrong "yes" accepts an
    assumption."""
    free = transcribed.free_best
    if answers.classify(free) != "unclear" or not transcribed.scored:
        return free
    text, score, lm = transcribed.scored[0]
    if answers.classify(text) == "yes" and score - lm_weight * lm < YES_HELD_LOG_PROB:
        return free
    return text
