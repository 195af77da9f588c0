"""The loudest voice kept, the rest turned down: a comb filter that follows the pitch of whoever
speaks loudest, for an instruction heard in noise (Whisper hears it so, pocketsphinx through
the noise front end after it). Pure: NumPy and SciPy, no decoder.

Other people talking (babble) is speech too, so a noise estimate cannot take it away (the
spectral front end in ``denoise`` is for pocketsphinx, and RNNoise kept the babble and took the
talker). What tells the person speaking to the robot from the people behind is that they are
the louder voice: in each 64 ms frame the pitch with the most energy at its harmonics (Hermes'
subharmonic summation over 70-400 Hz, harmonics below 2 kHz, each weighed 0.84 times the one
before) is theirs, and every frequency between two of its harmonics is turned down, by
``floor_db`` at the midpoint. Above ``KEEP_ABOVE_HZ`` (fricatives: the "s" of "cubes") the sound
is at most halved. Frames with no voice in them are filtered the same way: the comb then
follows some voice of the babble, which keeps about what was there.

Measured on the tuning voices' instructions (180 recordings through each noise at 10 dB;
docs/benchmarks.md, the eleventh day): Whisper's best held to the robot's words grounded as
said 132 -> 139 through babble and 155 -> 159 through pink noise; the whole recognizer, with
pocketsphinx hearing it too, 129 -> 134 and 157 -> 164, none acted on as other steps. About
45 ms for a 5 s recording.
"""

from __future__ import annotations

import numpy as np

from services.dialog.audio import SAMPLE_RATE

FRAME = 1024               # 64 ms: harmonics 70 Hz apart are told apart
HOP = 160                  # 10 ms
PITCH_HZ = (70.0, 400.0)
PITCH_STEP_HZ = 1.0
HARMONICS_BELOW_HZ = 2000.0
MAX_HARMONICS = 20
HARMONIC_WEIGHT = 0.84     # each harmonic counts this much of the one below it
SMOOTH_FRAMES = 5          # the pitch track's median filter
WIDTH = 0.15               # a harmonic's pass band: this fraction of the pitch (one sigma)
KEEP_ABOVE_HZ = 4000.0
KEEP_ABOVE_GAIN = 0.5


def pitch_track(magnitude: np.ndarray) -> np.ndarray:
    """Each frame's pitch (Hz) from its magnitude spectrum (bins x frames, ``FRAME`` points):
    the candidate whose harmonics hold the most of the compressed magnitude."""
    from scipy.ndimage import median_filter

    compressed = np.sqrt(magnitude)
    bin_hz = SAMPLE_RATE / FRAME
    candidates = np.arange(PITCH_HZ[0], PITCH_HZ[1], PITCH_STEP_HZ)
    score = np.zeros((len(candidates), magnitude.shape[1]))
    for h in range(1, MAX_HARMONICS + 1):
        position = candidates * h / bin_hz
        inside = position < HARMONICS_BELOW_HZ / bin_hz
        if not inside.any():
            break
        low = np.clip(np.floor(position).astype(int), 0, magnitude.shape[0] - 2)
        frac = (position - np.floor(position))[:, None]
        value = compressed[low] * (1 - frac) + compressed[low + 1] * frac
        score += np.where(inside[:, None], value * HARMONIC_WEIGHT ** (h - 1), 0.0)
    return median_filter(candidates[np.argmax(score, axis=0)], size=SMOOTH_FRAMES)


def comb_gain(frequencies: np.ndarray, pitch: np.ndarray, floor_db: float) -> np.ndarray:
    """The gain of each bin (``frequencies``, Hz) in each frame (``pitch``, Hz): 1 at a
    harmonic, ``floor_db`` between two."""
    floor = 10.0 ** (floor_db / 20.0)
    f = frequencies[:, None]
    nearest = np.maximum(np.round(f / pitch[None, :]), 1.0)
    off = np.abs(f - nearest * pitch[None, :]) / pitch[None, :]
    gain = floor + (1.0 - floor) * np.exp(-0.5 * (off / WIDTH) ** 2)
    return np.where(f > KEEP_ABOVE_HZ, np.maximum(gain, KEEP_ABOVE_GAIN), gain)


def loudest_voice(samples: np.ndarray, floor_db: float) -> np.ndarray:
    """``samples`` (float, 16 kHz) with the sound between the loudest voice's harmonics turned
    down by ``floor_db`` (negative); the same length."""
    from scipy.signal import istft, stft

    if len(samples) < FRAME:
        return samples.copy()
    frequencies, _, spectrum = stft(samples, fs=SAMPLE_RATE, nperseg=FRAME,
                                    noverlap=FRAME - HOP, boundary="zeros", padded=True)
    gain = comb_gain(frequencies, pitch_track(np.abs(spectrum)), floor_db)
    _, filtered = istft(spectrum * gain, fs=SAMPLE_RATE, nperseg=FRAME, noverlap=FRAME - HOP,
                        boundary=True)
    return filtered[:len(samples)].astype(samples.dtype)


def loudest_voice_pcm(pcm: bytes, floor_db: float) -> bytes:
    """``loudest_voice`` for 16 kHz mono 16-bit PCM."""
    samples = np.frombuffer(pcm, dtype=np.int16).astype(np.float32) / 32768.0
    filtered = loudest_voice(samples, floor_db)
    return (np.clip(filtered, -1.0, 1.0) * 32767.0).astype(np.int16).tobytes()
