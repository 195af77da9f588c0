"""Where a spoken utterance starts and ends, from a stream of 16 kHz mono 16-bit audio.

``UtteranceDetector`` takes audio as it comes (from a microphone, or a WAV file streamed as if
it did) in any block size and says when the utterance is over: after ``end_silence_s`` of
silence that follows speech, after ``max_s`` in all, or, when nobody spoke, after
``no_speech_s``. A frame (30 ms) is speech when pocketsphinx's voice activity detector (WebRTC's)
says so *and* it stands out of the noise floor: ``start_db`` above it to start an utterance,
``keep_db`` above it to go on. WebRTC's detector alone calls a fan's hum or other people
talking speech; the floor is what makes it work in steady noise. The floor is the median level
of the frames before the utterance that were not speech (the last three seconds of them), but
never more than ``floor_spread_db`` above the quietest fifth of all of them (someone who speaks
at once, before any noise was heard); it holds while the utterance goes on. The first ``calibrate_s`` only listen to the noise. An utterance
ends when no more than ``end_blips`` frames of the last ``end_silence_s`` (and that many frames
more) were speech (a word from the people behind does not keep it open). The utterance kept starts ``preroll_s`` before
the first speech, so the first consonant is not cut. Pure: no devices, no threads.

In ``common`` because both sides use it: the dialog to hear a recording, a front end to end a
microphone recording (``specrepair chat --mic``); ``wav_bytes`` makes the WAV either sends.
"""

from __future__ import annotations

import collections
import io
import math
import sys
import wave
from array import array
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

SAMPLE_RATE = 16_000
FRAME_S = 0.03
FRAME_BYTES = int(SAMPLE_RATE * FRAME_S) * 2


@dataclass(frozen=True)
class VadSettings:
    end_silence_s: float = 0.8     # a pause this long after speech ends the utterance
    start_speech_s: float = 0.09   # this much speech within start_window_s starts it
    start_window_s: float = 0.3
    preroll_s: float = 0.3
    max_s: float = 15.0
    no_speech_s: float = 8.0
    min_rms: float = 120.0         # never speech below this (of 32768)
    start_db: float = 9.0          # a frame this far above the noise floor can start speech
    keep_db: float = 6.0           # and this far above it, goes on being speech
    floor_spread_db: float = 6.0
    calibrate_s: float = 0.15
    end_blips: int = 2
    aggressiveness: int = 1        # WebRTC's mode, 0 (loose) to 3 (strict)


class UtteranceDetector:
    """Feed audio with ``feed``; ``done`` turns true when the utterance is over, and
    ``utterance()`` is its PCM (b"" when nobody spoke)."""

    def __init__(self, settings: VadSettings = VadSettings(), floor_db: float | None = None):
        """``floor_db``: the noise floor when it is known beforehand (a whole recording's:
        ``recording_floor_db``); then nothing is spent listening to the noise first."""
        import pocketsphinx

        self.settings = settings
        self._floor_db = floor_db
        self._vad = pocketsphinx.Vad(settings.aggressiveness, SAMPLE_RATE, FRAME_S)
        if self._vad.frame_bytes != FRAME_BYTES:
            raise RuntimeError(f"unexpected VAD frame size {self._vad.frame_bytes}")
        self._pending = b""
        self._preroll: collections.deque[bytes] = collections.deque(
            maxlen=max(1, round(settings.preroll_s / FRAME_S)))
        self._window: collections.deque[bool] = collections.deque(
            maxlen=max(1, round(settings.start_window_s / FRAME_S)))
        self._kept: list[bytes] = []
        self._levels: collections.deque[float] = collections.deque(maxlen=100)   # dB, all
        self._noise: collections.deque[float] = collections.deque(maxlen=100)    # dB, not speech
        self._recent: collections.deque[bool] = collections.deque(
            maxlen=max(1, round(settings.end_silence_s / FRAME_S) + settings.end_blips))
        self._frames = 0
        self._silent_run = 0
        self.started = False
        self.done = False
        self.reason = ""

    @property
    def seconds(self) -> float:
        """Audio seen so far."""
        return self._frames * FRAME_S

    def feed(self, pcm: bytes) -> bool:
        """Take more audio; whether the utterance is over."""
        if self.done:
            return True
        self._pending += pcm
        while len(self._pending) >= FRAME_BYTES and not self.done:
            frame, self._pending = self._pending[:FRAME_BYTES], self._pending[FRAME_BYTES:]
            self._frame(frame)
        return self.done

    def finish(self) -> bytes:
        """The stream ended: the utterance so far."""
        if not self.done:
            self.done, self.reason = True, self.reason or "end of audio"
        return self.utterance()

    def utterance(self) -> bytes:
        return b"".join(self._kept) if self.started else b""

    def _frame(self, frame: bytes) -> None:
        s = self.settings
        self._frames += 1
        speech = self._is_speech(frame)
        if not self.started:
            self._preroll.append(frame)
            self._window.append(speech)
            if sum(self._window) * FRAME_S >= s.start_speech_s:
                self.started = True
                self._kept = list(self._preroll)
                self._silent_run = 0
            elif self.seconds >= s.no_speech_s:
                self.done, self.reason = True, "nobody spoke"
            return
        self._kept.append(frame)
        self._recent.append(speech)
        self._silent_run = 0 if speech else self._silent_run + 1
        if len(self._recent) == self._recent.maxlen and sum(self._recent) <= s.end_blips:
            # Keep a little of the pause; the rest is silence the decoder does not need.
            drop = max(0, self._silent_run - round(0.3 / FRAME_S))
            if drop:
                del self._kept[-drop:]
            self.done, self.reason = True, "silence after speech"
        elif self.seconds >= s.max_s:
            self.done, self.reason = True, f"{s.max_s:g} s limit"

    def _is_speech(self, frame: bytes) -> bool:
        s = self.settings
        rms = _rms(frame)
        level = 20 * math.log10(max(rms, 1.0))
        floor = self.noise_floor_db()
        if not self.started:
            self._levels.append(level)
        if self._floor_db is None and self._frames * FRAME_S <= s.calibrate_s:
            self._noise.append(level)
            return False
        margin = s.keep_db if self.started else s.start_db
        loud = rms >= s.min_rms and level >= floor + margin
        speech = loud and bool(self._vad.is_speech(frame))
        if not speech and not self.started:   # the floor is the one heard before the speech
            self._noise.append(level)
        return speech

    def noise_floor_db(self) -> float:
        """The noise floor in dB (of 16-bit units; 0 before any frame)."""
        if self._floor_db is not None:
            return self._floor_db
        if not self._noise:
            return 0.0
        noise = _percentile(list(self._noise), 50)
        quietest = _percentile(list(self._levels), 20) if self._levels else noise
        return min(noise, quietest + self.settings.floor_spread_db)


# numpy is not imported here (nor for a 16 kHz WAV in audio.py): its import alone is a good part
# of what `specrepair listen` takes.

def _rms(frame: bytes) -> float:
    """The root mean square of 16-bit little-endian PCM."""
    samples = array("h", frame[:len(frame) - len(frame) % 2])
    if sys.byteorder != "little":
        samples.byteswap()
    if not samples:
        return 0.0
    return math.sqrt(math.fsum(x * x for x in samples) / len(samples))


def frame_powers(pcm: bytes) -> list[float]:
    """The mean square of each whole 30 ms frame of 16-bit PCM."""
    return [_rms(pcm[i:i + FRAME_BYTES]) ** 2
            for i in range(0, len(pcm) - FRAME_BYTES + 1, FRAME_BYTES)]


def recording_floor_db(pcm: bytes) -> float:
    """The noise floor of a whole recording: the level (dB) of its quietest fifth of frames."""
    levels = [10 * math.log10(max(p, 1.0)) for p in frame_powers(pcm)]
    return _percentile(levels, 20) if levels else 0.0


def _percentile(values: list[float], q: float) -> float:
    """The ``q``-th percentile, interpolated linearly between the nearest ranks (numpy's
    default)."""
    ordered = sorted(values)
    position = (len(ordered) - 1) * q / 100
    low = math.floor(position)
    high = min(low + 1, len(ordered) - 1)
    return ordered[low] + (ordered[high] - ordered[low]) * (position - low)


def blocks(pcm: bytes, block_s: float = 0.05) -> Iterator[bytes]:
    """``pcm`` in blocks of ``block_s``, as a microphone delivers it."""
    size = max(2, int(SAMPLE_RATE * block_s) * 2)
    for start in range(0, len(pcm), size):
        yield pcm[start:start + size]


def capture(source: Iterable[bytes], settings: VadSettings = VadSettings()) -> tuple[bytes, str]:
    """Read ``source`` (blocks of 16 kHz PCM) until the utterance is over: its PCM and why it
    ended."""
    detector = UtteranceDetector(settings)
    for block in source:
        if detector.feed(block):
            break
    audio = detector.finish()
    return audio, detector.reason


def wav_bytes(pcm: bytes, rate: int = SAMPLE_RATE) -> bytes:
    """A mono 16-bit WAV of raw PCM."""
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(pcm)
    return buffer.getvalue()
