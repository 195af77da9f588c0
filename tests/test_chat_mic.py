"""``chat --mic`` records until the speaker pauses: a WAV streamed in as if from a microphone."""

from __future__ import annotations

import io
import wave

from services.cli.chat_cmd import record
from services.dialog.audio import pcm16k
from services.dialog.speech_in import Recognizer
from services.dialog.speech_out import synthesize
from services.dialog.tests.test_vad import mixed, noise
from common.vad import blocks


def test_a_mic_recording_ends_after_the_pause_and_is_heard():
    first = pcm16k(synthesize("put the red cube in the left bin", voice="en-us+f2"))
    second = pcm16k(synthesize("and now something else", voice="en-us+f2"))
    stream = noise(1.0) + mixed(first) + noise(2.5, seed=7) + mixed(second) + noise(20.0)
    wav = record(15.0, source=blocks(stream))
    with wave.open(io.BytesIO(wav)) as w:
        seconds = w.getnframes() / w.getframerate()
    assert seconds < len(first) / 32000 + 1.3  # not the 15 s limit, nor the second utterance
    assert Recognizer().transcribe(wav) == "put the red cube in the left bin"


def test_a_silent_mic_gives_an_empty_recording():
    wav = record(15.0, source=blocks(noise(9.0)))
    with wave.open(io.BytesIO(wav)) as w:
        assert w.getnframes() == 0
