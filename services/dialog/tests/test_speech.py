"""Speech out (pyttsx3 + espeak-ng to WAV, nothing on stdout) and speech in (pocketsphinx with
the packaged speech model), each checked on real audio."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap
import wave

import pytest

from services.dialog import speech_in
from services.dialog.speech_in import Recognizer, pcm16k
from services.dialog.speech_out import SpeechError, synthesize


def frames(data: bytes) -> int:
    with wave.open(io.BytesIO(data)) as w:
        assert (w.getnchannels(), w.getsampwidth()) == (1, 2)
        return w.getnframes()


def test_speech_out_is_a_real_wav_and_every_utterance_is_its_own():
    long = synthesize("Will the blue block remain within reach?")
    short = synthesize("Yes.")
    again = synthesize("Will the blue block remain within reach?")
    assert frames(long) > 22050 // 2 and frames(short) > 1000
    assert frames(long) > 2 * frames(short)
    assert abs(frames(again) - frames(long)) < frames(long) // 10  # not the short one's file
    with pytest.raises(SpeechError, match="empty"):
        synthesize("   ")


def test_speech_out_prints_nothing_on_stdout():
    # pyttsx3 prints "Audio saved to ..." after every file; the fd-level redirect must eat it.
    program = textwrap.dedent("""
        from services.dialog.speech_out import synthesize
        import sys
        data = synthesize("I can't reach the planner, trying again.")
        sys.stderr.write(f"bytes={len(data)}\\n")
        synthesize("Done.")
    """)
    run = subprocess.run([sys.executable, "-c", program], capture_output=True, timeout=60,
                         cwd=os.getcwd())
    assert run.returncode == 0, run.stderr
    assert run.stdout == b""
    assert int(run.stderr.decode().split("bytes=")[1].split()[0]) > 10_000


def test_pcm16k_resamples_and_rejects_what_is_not_a_wav():
    audio = pcm16k(synthesize("yes"))
    assert len(audio) % 2 == 0 and len(audio) > 16000 * 2 * 0.5
    with pytest.raises(speech_in.RecognitionError, match="not a PCM WAV"):
        pcm16k(b"RIFF garbage")


@pytest.fixture(scope="module")
def recognizer() -> Recognizer:
    return Recognizer(vosk_model="")


@pytest.mark.parametrize("said", ["yes", "no"])
def test_spoken_answers_are_recognized(recognizer, said):
    assert recognizer.transcribe(synthesize(said)) == said


def test_a_spoken_instruction_is_recognized(recognizer):
    heard = recognizer.transcribe(synthesize("take the red cube"))
    assert heard.split()[-3:] == ["the", "red", "cube"], heard


@pytest.mark.skipif(not os.environ.get("VOSK_MODEL"), reason="VOSK_MODEL names no Vosk model")
def test_vosk_when_a_model_is_given():
    heard = Recognizer().transcribe(synthesize("yes"))
    assert heard == "yes"
