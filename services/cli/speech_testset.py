"""The spoken test set of ``specrepair bench speech``: the corpus instructions, yes/no answers
and speech not meant for the robot, each said by several synthetic voices.

Voices have a role: ``tune`` voices choose the decoder settings, ``eval`` voices measure them
(the tests use espeak-ng's ``en-us`` through pyttsx3, which is neither). A voice that is not
installed (an mbrola voice without its Debian package, Piper without the ``voice`` extra) is
skipped with one line saying so. Audio is made once and kept in
``$SPECREPAIR_HOME/speech-testset/<voice>/``.
"""

from __future__ import annotations

import hashlib
import subprocess
from dataclasses import dataclass
from pathlib import Path

from common.paths import state_dir

RATE_WPM = 165


@dataclass(frozen=True)
class Voice:
    name: str        # "piper" or an espeak-ng voice ("en-us+f2", "mb-us1")
    role: str        # "tune" or "eval"
    kind: str        # what it is, for the report

    def available(self) -> bool:
        from services.dialog.speech_out import PIPER, espeak_voice_available, piper_available
        return piper_available() if self.name == PIPER else espeak_voice_available(self.name)


VOICES = (
    Voice("en-us+f2", "tune", "espeak-ng formant, female variant"),
    Voice("en-us+m3", "tune", "espeak-ng formant, male variant 3"),
    Voice("en-us+klatt2", "tune", "espeak-ng Klatt synthesis, variant 2"),
    Voice("en-us+klatt", "eval", "espeak-ng Klatt synthesis"),
    Voice("en-us+m1", "eval", "espeak-ng formant, male variant"),
    Voice("en-us+klatt4", "eval", "espeak-ng Klatt synthesis, variant 4"),
    Voice("mb-us1", "eval", "mbrola us1 (female) through espeak-ng"),
    Voice("mb-us2", "eval", "mbrola us2 (male) through espeak-ng"),
    Voice("mb-us3", "eval", "mbrola us3 (male) through espeak-ng"),
    Voice("piper", "eval", "Piper neural, en_US joe"),
)

# Twelve each way, as people answer "Will the blue cube remain within reach?".
YES_ANSWERS = ("yes", "yeah", "sure", "of course", "yes it will", "it will", "okay",
               "definitely", "yep", "correct", "absolutely", "yes please")
NO_ANSWERS = ("no", "nope", "no it won't", "it won't", "of course not", "definitely not",
              "no way", "never", "it will not", "not really", "nah", "no it will not")

# Answers to "Which blue cube do you mean: the one on my left or the one on my right?" and its
# like: (scene, instruction, answer); the instruction's phrase fits two objects of the scene.
_LEFT_RIGHT = ("stacking-06", "pick up the blue cube")       # on your left, on your right
_LEFT_MIDDLE = ("sorting-04", "pick up the red cube")        # on your left, in the middle
_NEAR_FAR = ("sorting-04", "pick up the blue cube")          # closest to you, farthest from you
WHICH_ANSWERS = tuple((*case, answer) for case, answer in (
    (_LEFT_RIGHT, "the one on your left"), (_LEFT_RIGHT, "the one on my left"),
    (_LEFT_RIGHT, "my left"), (_LEFT_RIGHT, "your left"), (_LEFT_RIGHT, "on the left"),
    (_LEFT_RIGHT, "the left one"), (_LEFT_RIGHT, "the one on your right"),
    (_LEFT_RIGHT, "on my right"), (_LEFT_RIGHT, "the right one"), (_LEFT_RIGHT, "the blue one"),
    (_LEFT_RIGHT, "never mind"), (_LEFT_RIGHT, "the first one"),
    (_LEFT_MIDDLE, "the one in the middle"), (_LEFT_MIDDLE, "the middle one"),
    (_LEFT_MIDDLE, "the one on the left"), (_LEFT_MIDDLE, "the one closest to you"),
    (_LEFT_MIDDLE, "my left"), (_LEFT_MIDDLE, "forget it"),
    (_NEAR_FAR, "the one farthest from you"), (_NEAR_FAR, "the far one"),
    (_NEAR_FAR, "the one nearest you"), (_NEAR_FAR, "the one closest to you"),
    (_NEAR_FAR, "the one in the middle"), (_NEAR_FAR, "neither of them"),
))

# Instructions said while a yes/no answer was expected (the user changes the task instead of
# answering): each must be heard as an instruction, never turned into an answer.
INSTEAD_OF_ANSWERS = (
    "pick up the red cube", "put the green cube in the left bin",
    "drop the blue block into the right bin", "stack the yellow cube on the red one",
    "take the blue cube with your left hand", "move the red block to the bin on your right",
)

# Speech that is not for the robot: other commands, chat, questions.
OFF_DOMAIN = (
    "go forward ten meters", "what time is it", "turn on the lights in the kitchen",
    "call my mother tomorrow morning", "how is the weather today", "play some music please",
    "i think we should leave now", "the meeting starts at nine", "where did you park the car",
    "can you send me the report", "set an alarm for seven", "my sister lives in boston",
)


def cache_dir() -> Path:
    return state_dir() / "speech-testset"


def say(voice: Voice, text: str) -> bytes:
    """The WAV of ``text`` in ``voice`` (made once, then read from the cache)."""
    key = hashlib.sha1(f"{RATE_WPM}|{text}".encode()).hexdigest()[:16]
    path = cache_dir() / voice.name / f"{key}.wav"
    if path.is_file() and path.stat().st_size > 44:
        return path.read_bytes()
    path.parent.mkdir(parents=True, exist_ok=True)
    if voice.name == "piper":
        from services.dialog.speech_out import synthesize
        data = synthesize(text, voice="piper")
        path.write_bytes(data)
    else:
        # espeak-ng itself, not pyttsx3: one process per voice and no shared engine.
        subprocess.run(["espeak-ng", "-v", voice.name, "-s", str(RATE_WPM), "-w", str(path),
                        text], check=True, capture_output=True, timeout=60)
    return path.read_bytes()
