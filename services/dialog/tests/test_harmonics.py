"""The loudest voice kept for Whisper's ear: its pitch found, the sound between its harmonics
turned down, the rest of the recording as it was."""

from __future__ import annotations

import numpy as np

from services.dialog import harmonics

RATE = harmonics.SAMPLE_RATE


def voice(pitch: float, seconds: float = 1.0, amplitude: float = 0.1) -> np.ndarray:
    """A steady vowel-like sound: the harmonics of ``pitch`` up to 4 kHz, falling off."""
    t = np.arange(int(seconds * RATE)) / RATE
    return amplitude * sum(np.sin(2 * np.pi * k * pitch * t) / k
                           for k in range(1, int(4000 // pitch) + 1))


def level_at(samples: np.ndarray, frequency: float) -> float:
    """The magnitude of ``samples``' spectrum at ``frequency`` (the middle half, windowed)."""
    middle = samples[len(samples) // 4: 3 * len(samples) // 4]
    spectrum = np.abs(np.fft.rfft(middle * np.hanning(len(middle))))
    return float(spectrum[int(round(frequency * len(middle) / RATE))])


def test_the_pitch_of_a_voice_is_found_frame_by_frame():
    from scipy.signal import stft

    for pitch in (110.0, 180.0, 240.0):
        _, _, spectrum = stft(voice(pitch), fs=RATE, nperseg=harmonics.FRAME,
                              noverlap=harmonics.FRAME - harmonics.HOP)
        track = harmonics.pitch_track(np.abs(spectrum))
        middle = track[len(track) // 4: 3 * len(track) // 4]
        assert np.all(np.abs(middle - pitch) <= 2.0), (pitch, middle)


def test_a_quieter_voice_behind_is_turned_down_and_the_louder_one_kept():
    # the person at 120 Hz, another 6 dB lower at 180 Hz: its odd harmonics lie midway
    # between the first voice's
    front, behind = voice(120.0), voice(180.0, amplitude=0.05)
    kept = harmonics.loudest_voice(front + behind, floor_db=-6.0)
    assert len(kept) == len(front)
    for k in (2, 3, 5):     # the front voice's harmonics: within 1.5 dB
        ratio = level_at(kept, 120.0 * k) / level_at(front + behind, 120.0 * k)
        assert 0.84 < ratio < 1.1, (k, ratio)
    for k in (1, 3, 5):     # the voice behind, midway: down by 5 dB or more
        ratio = level_at(kept, 180.0 * k) / level_at(front + behind, 180.0 * k)
        assert ratio < 0.56, (k, ratio)


def test_with_no_floor_the_recording_comes_back_as_it_was():
    samples = voice(150.0) + 0.01 * np.random.default_rng(1).standard_normal(RATE)
    back = harmonics.loudest_voice(samples, floor_db=0.0)
    assert np.max(np.abs(back - samples)) < 1e-4
    short = np.ones(100, dtype=np.float32)
    assert np.array_equal(harmonics.loudest_voice(short, floor_db=-6.0), short)


def test_pcm_in_pcm_out_of_the_same_length():
    pcm = (np.clip(voice(130.0, 0.5), -1, 1) * 32767).astype(np.int16).tobytes()
    out = harmonics.loudest_voice_pcm(pcm, floor_db=-6.0)
    assert len(out) == len(pcm) and out != pcm
    assert harmonics.loudest_voice_pcm(b"", floor_db=-6.0) == b""
