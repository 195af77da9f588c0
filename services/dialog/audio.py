"""Audio checks for speech in: any WAV to the 16 kHz mono 16-bit PCM the recognizers expect,
whether there is speech in it at all, and PCM back to a WAV.

numpy is imported only when a recording must be converted: a 16 kHz mono 16-bit WAV passes as it
is, and the command line's start does not pay for numpy's import.
"""

from __future__ import annotations

import io
import math
import wave
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

SAMPLE_RATE = 16_000
MAX_SECONDS = 60.0


class RecognitionError(RuntimeError):
    """Audio that cannot be recognized (bad WAV, no recognizer); the message says why."""


def resample(samples: np.ndarray, rate: int, to_rate: int = SAMPLE_RATE) -> np.ndarray:
    """``samples`` at ``rate`` resampled to ``to_rate``: a windowed-sinc low-pass below the
    new Nyquist frequency when going down, then linear interpolation. numpy only: scipy's
    import alone would cost the command line a second."""
    import numpy as np

    if rate == to_rate or len(samples) == 0:
        return samples
    if to_rate < rate:
        cutoff = 0.46 * to_rate / rate          # cycles per input sample, below Nyquist/2
        taps = np.arange(-48, 49)
        kernel = 2 * cutoff * np.sinc(2 * cutoff * taps) * np.hamming(len(taps))
        samples = np.convolve(samples, kernel / kernel.sum(), mode="same")
    count = int(len(samples) * to_rate / rate)
    return np.interp(np.arange(count) * (rate / to_rate), np.arange(len(samples)), samples)


def pcm16k(wav_bytes: bytes) -> bytes:
    """16 kHz mono 16-bit PCM of a WAV (any rate, mono or stereo, 8/16/32-bit)."""
    try:
        with wave.open(io.BytesIO(wav_bytes)) as w:
            rate, channels, width = w.getframerate(), w.getnchannels(), w.getsampwidth()
            frames = w.readframes(w.getnframes())
    except (wave.Error, EOFError) as exc:
        raise RecognitionError(f"not a PCM WAV file ({exc or type(exc).__name__})") from None
    if width not in (1, 2, 4):
        raise RecognitionError(f"unsupported sample width {width * 8} bits")
    if rate < 8000 or rate > 192_000:
        raise RecognitionError(f"unsupported sample rate {rate} Hz")
    if (rate, channels, width) == (SAMPLE_RATE, 1, 2):  # as it is (numpy not even imported)
        if len(frames) > MAX_SECONDS * rate * 2:
            raise RecognitionError(f"the recording is longer than {MAX_SECONDS:g} s")
        return frames[:len(frames) - len(frames) % 2]
    import numpy as np

    dtype = {1: np.uint8, 2: np.int16, 4: np.int32}[width]
    samples = np.frombuffer(frames[:len(frames) - len(frames) % (width * channels)],
                            dtype=dtype).astype(np.float64)
    if width == 1:
        samples = (samples - 128.0) * 256.0
    elif width == 4:
        samples /= 65536.0
    if channels > 1:
        samples = samples.reshape(-1, channels).mean(axis=1)
    if len(samples) > MAX_SECONDS * rate:
        raise RecognitionError(f"the recording is longer than {MAX_SECONDS:g} s")
    samples = resample(samples, rate)
    return np.clip(samples, -32768, 32767).astype(np.int16).tobytes()


def has_speech(pcm: bytes) -> bool:
    """Whether voice activity detection finds any speech (a tenth of a second) in the audio,
    standing out of the recording's own noise floor."""
    from common.vad import FRAME_BYTES, UtteranceDetector, VadSettings, recording_floor_db
    # the whole recording is there: its floor is known before the first frame
    detector = UtteranceDetector(VadSettings(no_speech_s=1e9, max_s=1e9),
                                 floor_db=recording_floor_db(pcm))
    detector.feed(pcm)
    return detector.started or len(pcm) < FRAME_BYTES


def estimate_snr_db(pcm: bytes) -> float:
    """About how far a recording's speech is above its noise, in dB: the mean power of its
    loudest tenth of 30 ms frames against that of its quietest fifth (digital silence: 99).
    A recording from a microphone or the web page has its noise in the pauses and before and
    after the speech. No numpy: a quiet recording is told apart without importing it."""
    from common.vad import frame_powers
    powers = sorted(frame_powers(pcm))
    if len(powers) < 10:
        return 99.0
    quiet = sum(powers[:max(1, len(powers) // 5)]) / max(1, len(powers) // 5)
    loud = sum(powers[-max(1, len(powers) // 10):]) / max(1, len(powers) // 10)
    if quiet <= 1.0:       # digital silence, or nearly (below one unit of 16 bits)
        return 99.0
    return min(99.0, 10 * math.log10(max(loud, 1.0) / quiet))
