"""Speech in through noise: the recording's SNR estimated, the noise front end, and the first
pass (pocketsphinx) handing what it is not sure of to Whisper."""

from __future__ import annotations

import numpy as np
import pytest

from services.cli import speech_noise
from services.cli.speech_testset import Voice
from services.cli.speech_testset import say as spoken
from services.dialog import denoise, whisper
from services.dialog.audio import SAMPLE_RATE, estimate_snr_db, pcm16k
from services.dialog.hearing import DecoderSettings
from services.dialog.speech_in import Recognizer

VOICE = Voice("en-us", "test", "espeak-ng")
SAID = "pick up the blue cube and drop it in the right bin"


def say(text: str) -> bytes:
    return spoken(VOICE, text)


def pink_under(wav: bytes, snr: float) -> bytes:
    return speech_noise.mix(wav, "pink", snr, "test")


def test_the_snr_is_estimated_from_the_recording_itself():
    quiet = estimate_snr_db(pcm16k(say(SAID)))
    assert quiet >= 30
    at_20, at_10, at_5 = (estimate_snr_db(pcm16k(pink_under(say(SAID), snr)))
                          for snr in (20, 10, 5))
    assert quiet > at_20 > at_10 > at_5
    assert at_10 < DecoderSettings().noisy_db <= at_20 + 5
    assert estimate_snr_db(b"\0\0" * SAMPLE_RATE) == 99.0


def test_the_front_end_suppresses_steady_noise_and_keeps_the_speech():
    t = np.arange(SAMPLE_RATE * 2) / SAMPLE_RATE
    tone = np.where((t > 0.6) & (t < 1.4), 4000 * np.sin(2 * np.pi * 440 * t), 0.0)
    noise = 400 * speech_noise.pink(len(t), seed=3)
    cleaned = denoise.suppress(tone + noise)
    assert len(cleaned) == len(t)
    pause = (t > 0.1) & (t < 0.5)
    speech = (t > 0.8) & (t < 1.2)
    before = np.sqrt(np.mean(noise[pause] ** 2))
    after = np.sqrt(np.mean(cleaned[pause] ** 2))
    assert 20 * np.log10(before / after) > 10          # the noise in the pause: -10 dB or more
    kept = np.sqrt(np.mean(cleaned[speech] ** 2)) / np.sqrt(np.mean(tone[speech] ** 2))
    assert 0.8 < kept < 1.2                             # the tone: within 2 dB
    short = np.ones(100)
    assert np.array_equal(denoise.suppress(short), short)


class FakeWhisper:
    def __init__(self, monkeypatch, texts, no_speech=0.0):
        self.calls = 0
        self.texts, self.no_speech = texts, no_speech
        monkeypatch.setattr(whisper, "available", lambda: True)
        monkeypatch.setattr(whisper, "transcripts", self)

    def __call__(self, pcm, **_options):
        self.calls += 1
        return [whisper.Transcript(t, -0.2 - 0.1 * k) for k, t in enumerate(self.texts)], \
            self.no_speech


@pytest.fixture(scope="module")
def recognizer() -> Recognizer:
    return Recognizer(vosk_model="", recognizer="pocketsphinx")


def test_a_quiet_instruction_is_heard_by_the_first_pass_alone(recognizer, monkeypatch):
    fake = FakeWhisper(monkeypatch, ["put the red cube in the left bin"])
    hearing = recognizer.recognize(say(SAID))
    assert (hearing.text, hearing.engine, hearing.denoised) == (SAID, "pocketsphinx", False)
    assert fake.calls == 0


def test_in_noise_whisper_hears_what_the_first_pass_is_not_sure_of(recognizer, monkeypatch):
    fake = FakeWhisper(monkeypatch, ["Pick up the blue cube and drop it in the right bin."])
    hearing = recognizer.recognize(pink_under(say(SAID), 5))
    assert fake.calls == 1 and hearing.denoised and hearing.snr_db < 25
    assert hearing.text == SAID and hearing.engine == "whisper"
    assert hearing.nbest[0] == SAID


def test_what_whisper_hears_that_is_not_for_the_robot_is_rejected(recognizer, monkeypatch):
    FakeWhisper(monkeypatch, ["What time is it?"])
    hearing = recognizer.recognize(pink_under(say("what time is it"), 10))
    assert hearing.text == "" and hearing.rejected and "whisper" in hearing.reason
    FakeWhisper(monkeypatch, ["Pick up the blue cube."], no_speech=0.9)
    assert recognizer.recognize(pink_under(say(SAID), 10)).text == ""


def test_an_answer_in_noise_is_whisper_s_and_never_the_grammar_s_guess(recognizer, monkeypatch):
    FakeWhisper(monkeypatch, ["No, it won't."])
    hearing = recognizer.recognize(pink_under(say("no it won't"), 10), "answer")
    assert hearing.text == "no it won't" and hearing.engine == "whisper"
    FakeWhisper(monkeypatch, ["Hmm."])
    assert recognizer.recognize(pink_under(say("no it won't"), 10), "answer").text == ""


def test_whisper_hears_an_instruction_through_pink_noise():
    heard = Recognizer(vosk_model="").recognize(pink_under(say(SAID), 10))
    assert heard.text == SAID and heard.engine == "whisper"



def test_whisper_running_on_is_said_once():
    assert whisper.once("Yes. Yes. Yes. Yes.") == "Yes."
    assert whisper.once("No it won't. No it won't. No it") == "No it won't."
    assert whisper.once("put it in the left bin and put it in the right bin") == \
        "put it in the left bin and put it in the right bin"
    assert whisper.once("Pick up the red cube.") == "Pick up the red cube."


def test_an_answer_over_people_talking_is_heard_by_whisper_and_a_quiet_one_is_not(
        recognizer, monkeypatch):
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    fake = FakeWhisper(monkeypatch, ["No."])
    assert recognizer.recognize(say("no"), "answer").engine == "pocketsphinx"
    assert fake.calls == 0
    over = speech_noise.mix(say("no"), "babble", 20, "no", lambda k, s: spoken(talkers[k % 3], s))
    hearing = recognizer.recognize(over, "answer")
    assert fake.calls == 1 and hearing.engine == "whisper" and hearing.text == "no"
