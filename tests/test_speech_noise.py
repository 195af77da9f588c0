"""The noise of ``bench speech --noise``: pink noise shaped as 1/f, babble of other voices, mixed
under speech at the signal-to-noise ratio asked for; bad options refused in one line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from common.vad import wav_bytes
from services.cli import speech_noise
from services.dialog.audio import SAMPLE_RATE, pcm16k


def _tone_speech(seconds: float = 1.5) -> bytes:
    """A 'voice': a tone that comes and goes (syllables), with pauses."""
    t = np.arange(int(seconds * SAMPLE_RATE)) / SAMPLE_RATE
    envelope = (np.sin(2 * np.pi * 3 * t) > 0).astype(float)
    x = 6000 * envelope * np.sin(2 * np.pi * 220 * t)
    return wav_bytes(x.astype(np.int16).tobytes())


def _floats(wav: bytes) -> np.ndarray:
    return np.frombuffer(pcm16k(wav), dtype=np.int16).astype(np.float64)


def test_pink_noise_falls_as_one_over_f_and_is_the_same_for_the_same_key():
    x = speech_noise.pink(SAMPLE_RATE * 4, seed=7)
    power = np.abs(np.fft.rfft(x)) ** 2
    freqs = np.fft.rfftfreq(len(x), 1 / SAMPLE_RATE)

    def band(lo, hi):
        return power[(freqs >= lo) & (freqs < hi)].mean()

    # an octave up, half the power: 3 dB per octave
    for lo in (200, 800, 3200):
        ratio_db = 10 * np.log10(band(lo, 1.2 * lo) / band(2 * lo, 2.4 * lo))
        assert 2.0 < ratio_db < 4.0
    assert np.sqrt(np.mean(x ** 2)) == pytest.approx(1.0)
    assert np.array_equal(x, speech_noise.pink(SAMPLE_RATE * 4, seed=7))
    assert not np.array_equal(x, speech_noise.pink(SAMPLE_RATE * 4, seed=8))


@pytest.mark.parametrize("snr", [20.0, 10.0, 5.0])
def test_noise_goes_under_the_speech_at_the_snr_asked_for(snr):
    speech = _tone_speech()
    mixed = _floats(speech_noise.mix(speech, "pink", snr, "k"))
    clean = _floats(speech)
    lead = int(speech_noise.LEAD_S * SAMPLE_RATE)
    assert len(mixed) == len(clean) + 2 * lead      # the noise before and after the speech
    noise = mixed - np.concatenate([np.zeros(lead), clean, np.zeros(lead)])
    measured = 20 * np.log10(speech_noise._active_rms(clean) / np.sqrt(np.mean(noise ** 2)))
    assert measured == pytest.approx(snr, abs=0.3)
    assert speech_noise.mix(speech, "pink", snr, "k") == speech_noise.mix(speech, "pink", snr, "k")


def test_babble_is_the_other_voices_talking_at_once():
    talked = []

    def talk(k, sentence):
        talked.append((k, sentence))
        return _tone_speech(1.0 + 0.1 * k)

    x = speech_noise.babble(SAMPLE_RATE * 3, seed=1, talk=talk)
    assert {k for k, _ in talked} == set(range(speech_noise.BABBLE_TALKERS))
    assert {s for _, s in talked} <= set(speech_noise.BABBLE_SENTENCES)
    assert np.sqrt(np.mean(x ** 2)) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="babble needs voices"):
        speech_noise.mix(_tone_speech(), "babble", 10, "k")
    assert speech_noise.babble_talkers(["a", "b", "c"], "b") == ["a", "c"]


def test_the_babble_says_nothing_for_the_robot():
    from services.dialog.hypotheses import grounds
    from services.grounder.core import ground
    from services.grounder.corpus import corpus_scene
    scene = corpus_scene("sorting-01")
    for sentence in speech_noise.BABBLE_SENTENCES:
        assert not grounds(ground(sentence, scene)), sentence


def test_noises_and_snrs_are_read_or_refused():
    assert speech_noise.parse_noises("pink, babble") == ["pink", "babble"]
    assert speech_noise.parse_snrs("20,10,5") == [20.0, 10.0, 5.0]
    for bad in ("", "fan", "pink,fan"):
        with pytest.raises(ValueError, match="--noise"):
            speech_noise.parse_noises(bad)
    for bad in ("", "loud", "100"):
        with pytest.raises(ValueError, match="--snr"):
            speech_noise.parse_snrs(bad)


@pytest.mark.parametrize("args, says", [(["--noise", "fan"], "--noise"),
                                        (["--snr", "10"], "--snr"),
                                        (["--noise", "pink", "--snr", "x"], "--snr")])
def test_the_bench_refuses_bad_noise_options_in_one_line(args, says):
    run = subprocess.run([sys.executable, "-m", "services.cli", "bench", "speech", *args],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and says in run.stderr


# Not for the robot, said in a noisy room: never steps, whoever hears them.
OFF_DOMAIN_IN_NOISE = ("turn off the radio in the kitchen", "what did you have for lunch",
                       "put the kettle on please", "pick up the kids from school at three")


@pytest.mark.parametrize("kind", ["pink", "babble"])
def test_speech_not_for_the_robot_never_grounds_to_steps_in_noise(kind):
    from services.dialog.hypotheses import choose
    from services.grounder.core import ground
    from services.grounder.corpus import corpus_scene
    scene = corpus_scene("sorting-01")
    from services.cli.speech_testset import Voice, say
    from services.dialog.speech_in import Recognizer
    talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+klatt2")]
    voice = Voice("en-us", "test", "espeak-ng")
    recognizer = Recognizer(vosk_model="")
    for text in OFF_DOMAIN_IN_NOISE:
        wav = speech_noise.mix(say(voice, text), kind, 10, text,
                               lambda k, s: say(talkers[k % 3], s))
        hearing = recognizer.recognize(wav)
        step, _ = choose(list(hearing.nbest) if hearing.text else [],
                         lambda t: ground(t, scene), hearing.needs_agreement)
        assert step.step != "take", (text, hearing)


def test_the_bench_asks_again_for_an_answer_it_was_not_sure_of():
    """An answer rejected is said again under another stretch of the noise, at most
    ANSWER_ATTEMPTS times in all, and what is taken in the end is counted: here a recognizer
    that takes every other recording and hears "yes" in each."""
    from services.cli import bench_speech_noise
    from services.cli.speech_testset import NO_ANSWERS, OFF_DOMAIN, YES_ANSWERS, Voice
    from services.dialog.hearing import Hearing

    heard: list[bytes] = []

    class EveryOther:
        def recognize(self, wav, expect):
            heard.append(wav)
            text = "yes" if expect == "answer" and len(heard) % 2 == 0 else ""
            return Hearing(text=text, expect=expect, nbest=(text,) if text else ())

    voice = Voice("en-us", "test", "espeak-ng")
    row = bench_speech_noise._measure(lambda scene: EveryOther(), None, None, [], [voice],
                                      [voice, Voice("en-us+m3", "test", "espeak-ng")],
                                      ("pink", 10.0))
    answers = len(YES_ANSWERS + NO_ANSWERS)
    assert row["answers"] == answers and row["answers_right"] == 0
    assert row["answers_asked_again"] == answers
    assert row["answers_right_within_3"] == len(YES_ANSWERS)
    assert row["answers_opposite_within_3"] == len(NO_ANSWERS)
    assert row["acted_wrongly"] == len(NO_ANSWERS)
    assert len(heard) == 2 * answers + len(OFF_DOMAIN)
    assert heard[0] != heard[1]          # said again: the same words, other noise


@pytest.mark.parametrize("heard, final, asked_again", [
    (["yes"], "yes", 0),
    (["", "", "no"], "no", 2),
    (["", "", ""], "unclear", 2),
    # a reply that is no answer is asked again once, and the second is taken as "no"
    (["yes it won't", "yes"], "yes", 1),
    (["yes it won't", "", "maybe"], "no", 2),
    (["maybe", "maybe"], "no", 1),
])
def test_the_bench_takes_an_answer_as_the_dialog_does(heard, final, asked_again):
    """What the bench counts as the answer taken in the end is what ``Session._on_answer``
    would take: nothing heard is asked again; an unclear reply once, then taken as no."""
    from services.cli import bench_speech_noise
    from services.dialog.hearing import Hearing

    said = iter(heard)
    hear = lambda attempt=0: Hearing(text=next(said), expect="answer")  # noqa: E731
    row = bench_speech_noise._Row()
    taken, _ = bench_speech_noise._answered(hear(), lambda attempt: hear(attempt), row)
    assert (taken, row.answers_asked_again) == (final, asked_again)


def test_the_bench_has_an_instruction_not_reached_said_again_without_the_readings_refused():
    """An instruction said back wrong is refused ("no") and said again under another stretch
    of the noise, and the one said is reached on the second try; one never heard right is
    tried three times. Heard the same way again, the refused reading is not asked about (so
    not refused) again."""
    from types import SimpleNamespace

    from services.cli import bench_speech_noise
    from services.cli.bench_speech import Grounding
    from services.cli.speech_testset import Voice
    from services.dialog.hearing import Hearing
    from services.dialog.hypotheses import reading

    said = "pick up the blue block with your right hand"
    wrong = "pick up the blue block with your left hand"

    class Mishears:
        def __init__(self, second):
            self.heard, self.second, self.answered = [], second, False

        def recognize(self, wav, expect):
            self.answered |= expect == "answer"   # the answers, then off-domain speech
            if self.answered:
                return Hearing(text="", expect=expect)
            self.heard.append(wav)
            nbest = (wrong,) if len(self.heard) == 1 else (wrong, *self.second)
            return Hearing(text=wrong, expect=expect, nbest=nbest, needs_agreement=True,
                           read_back=True)

    voice = Voice("en-us", "test", "espeak-ng")
    corpus = SimpleNamespace(scenes=["sorting-01"], texts=[said])
    for second, reached in (((said,), 1), ((), 0)):
        recognizer = Mishears(second)
        row = bench_speech_noise._measure(lambda scene: recognizer, corpus, Grounding(), [0],
                                          [voice], [voice, Voice("en-us+m3", "test",
                                                                 "espeak-ng")], ("pink", 10.0))
        assert row["reached"] == 0 and row["reached_within_3"] == reached
        assert row["instructions_acted_wrongly"] == 0
        assert len(recognizer.heard) == (2 if reached else 3)
        assert len(set(recognizer.heard)) == len(recognizer.heard)   # other noise each time
    grounding = Grounding()
    no = grounding.refusals("sorting-01", said, [wrong], True, True)
    assert no == (reading(grounding.reply("sorting-01", wrong)),)
    assert grounding.refusals("sorting-01", said, [wrong, said], True, True) == no
    assert grounding.refusals("sorting-01", said, [wrong, said], True, True, no) == ()
    assert grounding.outcome("sorting-01", said, [wrong], True, True, no) == "not_heard"
