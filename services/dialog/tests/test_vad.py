"""Voice activity detection: a WAV streamed in as if from a microphone ends by itself after the
speech, not after a fixed time."""

from __future__ import annotations

import numpy as np
import pytest

from services.dialog.audio import pcm16k
from services.dialog.speech_out import synthesize
from common.vad import SAMPLE_RATE, VadSettings, blocks, capture


def noise(seconds: float, level: float = 40.0, seed: int = 0) -> bytes:
    rng = np.random.default_rng(seed)
    return (rng.normal(0, level, int(seconds * SAMPLE_RATE))).astype(np.int16).tobytes()


def mixed(speech: bytes, seed: int = 1) -> bytes:
    """Speech over the room's hiss."""
    samples = np.frombuffer(speech, dtype=np.int16).astype(np.float64)
    hiss = np.random.default_rng(seed).normal(0, 40, len(samples))
    return np.clip(samples + hiss, -32768, 32767).astype(np.int16).tobytes()


@pytest.fixture(scope="module")
def spoken() -> bytes:
    return pcm16k(synthesize("pick up the red cube and put it in the left bin", voice="en-us"))


def test_an_utterance_ends_after_the_silence_that_follows_it(spoken):
    later = pcm16k(synthesize("and then do something else entirely", voice="en-us"))
    stream = noise(1.0) + mixed(spoken) + noise(2.0, seed=2) + mixed(later, seed=3)
    audio, reason = capture(blocks(stream))
    assert reason == "silence after speech"
    seconds = len(audio) / 2 / SAMPLE_RATE
    spoken_s = len(spoken) / 2 / SAMPLE_RATE
    # All of the first utterance, none of the second: it ended in the 2 s pause.
    assert spoken_s - 0.2 <= seconds <= spoken_s + 0.3 + 0.8 + 0.1, (seconds, spoken_s)


def test_the_captured_utterance_is_recognized(spoken):
    from services.dialog.speech_in import Recognizer
    audio, _ = capture(blocks(noise(0.7) + mixed(spoken) + noise(3.0, seed=4)))
    heard = Recognizer().recognize_pcm(audio).text
    assert heard.endswith("in the left bin"), heard


def test_a_short_pause_inside_an_utterance_does_not_end_it(spoken):
    first = pcm16k(synthesize("pick up the red cube", voice="en-us"))
    stream = noise(0.5) + mixed(first) + noise(0.4, seed=5) + mixed(spoken) + noise(2.0)
    audio, reason = capture(blocks(stream))
    assert reason == "silence after speech"
    assert len(audio) / 2 / SAMPLE_RATE > (len(first) + len(spoken)) / 2 / SAMPLE_RATE


def test_nobody_speaking_gives_nothing_after_the_no_speech_limit():
    audio, reason = capture(blocks(noise(5.0)), VadSettings(no_speech_s=3.0))
    assert audio == b"" and reason == "nobody spoke"


def test_speech_that_never_stops_is_cut_at_the_limit(spoken):
    audio, reason = capture(blocks(mixed(spoken * 4)), VadSettings(max_s=2.0))
    assert reason == "2 s limit" and 1.9 <= len(audio) / 2 / SAMPLE_RATE <= 2.2


def _under_noise(speech: bytes, kind: str, snr_db: float, before_s: float = 2.0,
                 after_s: float = 3.0) -> tuple[bytes, float, float]:
    """``speech`` with ``before_s`` of noise before it and ``after_s`` after, the noise under
    all of it at ``snr_db``: the stream, and where the speech starts and ends (s)."""
    from services.cli import speech_noise
    from services.cli.speech_testset import Voice, say
    clean = np.frombuffer(speech, dtype=np.int16).astype(np.float64)
    x = np.concatenate([np.zeros(int(before_s * SAMPLE_RATE)), clean,
                        np.zeros(int(after_s * SAMPLE_RATE))])
    if kind == "pink":
        sound = speech_noise.pink(len(x), seed=11)
    else:
        talkers = [Voice(v, "test", "espeak-ng") for v in ("en-us+m3", "en-us+f2", "en-us+m1")]
        sound = speech_noise.babble(len(x), 11, lambda k, s: say(talkers[k % 3], s))
    x = x + sound * speech_noise._active_rms(clean) / 10 ** (snr_db / 20)
    stream = np.clip(x, -32768, 32767).astype(np.int16).tobytes()
    return stream, before_s, before_s + len(clean) / SAMPLE_RATE


@pytest.mark.parametrize("kind", ["pink", "babble"])
def test_in_steady_noise_the_utterance_is_found_against_the_noise_floor(spoken, kind):
    stream, start, end = _under_noise(spoken, kind, 10.0)
    fed = 0
    from common.vad import UtteranceDetector
    detector = UtteranceDetector()
    for block in blocks(stream):
        fed += len(block)
        if detector.feed(block):
            break
    audio = detector.finish()
    assert detector.reason == "silence after speech"
    ended = fed / 2 / SAMPLE_RATE
    # not at the noise's first frames, nor kept open by it: ended after the speech's end, within
    # the pause that ends it
    assert end - 0.4 <= ended <= end + 0.8 + 0.3, (ended, end)
    kept = len(audio) / 2 / SAMPLE_RATE
    assert (end - start) - 0.6 <= kept <= (end - start) + 0.3 + 0.3 + 0.1, (kept, end - start)


def test_noise_alone_is_no_speech_and_noisy_speech_is():
    from services.cli import speech_noise
    from services.dialog.audio import has_speech
    fan = (speech_noise.pink(SAMPLE_RATE * 3, seed=5) * 1500).astype(np.int16).tobytes()
    assert not has_speech(fan)
    audio, reason = capture(blocks(fan), VadSettings(no_speech_s=2.5))
    assert audio == b"" and reason == "nobody spoke"
    speech = pcm16k(synthesize("put the red cube in the left bin", voice="en-us"))
    assert has_speech(_under_noise(speech, "pink", 10.0, 0.5, 0.5)[0])
