"""A noise front end for speech in: the noise's spectrum estimated from the recording's quiet
parts, and suppressed (a Wiener-like gain per frequency, with a floor) before the recognizer
hears it. Pure NumPy: audio in, audio out.

- The noise estimate: per frequency bin, the mean power of the quietest ``QUIET_SHARE`` of the
  frames (by their total power). A recording from a microphone or the web page starts before
  the speech and ends after it (the voice activity detector keeps ``preroll_s`` and some of the
  pause), and a steady noise (a fan, a hum) is there in the pauses between words too.
- The gain: the decision-directed a-priori SNR of Ephraim and Malah, G = xi / (1 + xi),
  floored at ``FLOOR`` so that no frequency is cut to nothing (the recognizer's features are
  log energies: an empty band is a loud artefact to them).
- Only a noisy recording goes through it (``audio.estimate_snr_db`` below
  ``DecoderSettings.noisy_db``): a quiet one is heard as it always was.
"""

from __future__ import annotations

import numpy as np

from services.dialog.audio import SAMPLE_RATE

FRAME = 512          # 32 ms at 16 kHz
HOP = 128            # 75 % overlap: a sqrt-Hann analysis and synthesis pair sums to one
QUIET_SHARE = 0.2
FLOOR = 0.12         # the least gain, -18 dB
SPREAD_SHARE = 1 / 3   # the noise's spread over time (``noise_spread_db``): the quietest third
SPREAD_BANDS = 12
SMOOTH = 0.96        # the decision-directed estimate's weight on the last frame's clean power
OVERSUBTRACT = 1.5   # the noise estimate is taken this much louder (the quietest frames are
                     # quieter than the noise's mean)


def _frames(x: np.ndarray) -> np.ndarray:
    pad = FRAME - HOP
    x = np.concatenate([np.zeros(pad), x, np.zeros(pad + (-len(x)) % HOP)])
    count = (len(x) - FRAME) // HOP + 1
    index = np.arange(FRAME)[None, :] + HOP * np.arange(count)[:, None]
    return x[index]


_WINDOW = np.sqrt(np.hanning(FRAME + 1)[:FRAME])
# the sqrt-Hann pair at 75 % overlap sums to 2 (Hann at hop N/4): scaled back to one
_SCALE = 1.0 / (np.sum(_WINDOW ** 2) / HOP)


def _spectra(x: np.ndarray) -> np.ndarray:
    return np.fft.rfft(_frames(x) * _WINDOW, axis=1)


def noise_power(power: np.ndarray) -> np.ndarray:
    """The noise's power per bin: the mean over the quietest frames."""
    totals = power.sum(axis=1)
    count = max(3, int(len(totals) * QUIET_SHARE))
    quiet = np.argsort(totals)[:count]
    return power[quiet].mean(axis=0) + 1e-9


def suppress(samples: np.ndarray) -> np.ndarray:
    """``samples`` (floats at 16 kHz) with the noise of their quiet parts suppressed; as long
    as they were."""
    n = len(samples)
    if n < FRAME * 4:
        return samples
    spectra = _spectra(samples)
    power = np.abs(spectra) ** 2
    noise = noise_power(power) * OVERSUBTRACT
    gains = np.empty_like(power)
    clean_last = np.zeros(power.shape[1])
    for t in range(len(power)):
        posterior = power[t] / noise
        prior = SMOOTH * clean_last / noise + (1 - SMOOTH) * np.maximum(posterior - 1, 0)
        gain = np.maximum(prior / (1 + prior), FLOOR)
        gains[t] = gain
        clean_last = (gain ** 2) * power[t]
    frames = np.fft.irfft(spectra * gains, FRAME, axis=1) * _WINDOW * _SCALE
    out = np.zeros(HOP * (len(frames) - 1) + FRAME)
    for t, frame in enumerate(frames):
        out[t * HOP:t * HOP + FRAME] += frame
    start = FRAME - HOP
    return out[start:start + n]


def noise_spread_db(samples: np.ndarray) -> float:
    """How much the noise around and between the words varies from frame to frame, in dB:
    over the quietest ``SPREAD_SHARE`` of the frames, the standard deviation of the log power
    in each of ``SPREAD_BANDS`` bands from 200 Hz to 4 kHz, averaged over the bands. A steady
    noise (a fan, pink noise) spreads about 2 dB; other people talking, 5 dB or more (their
    syllables and pauses); 0 when the recording is too short to tell."""
    if len(samples) < FRAME * 4:
        return 0.0
    edge = FRAME // HOP - 1      # the frames padded with zeros at either end
    power = (np.abs(_spectra(samples)) ** 2)[edge:-edge]
    hz = np.fft.rfftfreq(FRAME, 1 / SAMPLE_RATE)
    edges = np.geomspace(200.0, 4000.0, SPREAD_BANDS + 1)
    bands = np.stack([power[:, (hz >= low) & (hz < high)].sum(axis=1)
                      for low, high in zip(edges[:-1], edges[1:])], axis=1) + 1e-9
    quiet = np.argsort(bands.sum(axis=1))[:max(5, int(len(bands) * SPREAD_SHARE))]
    return float(np.mean(np.std(10 * np.log10(bands[quiet]), axis=0)))


def noise_spread_db_pcm(pcm: bytes) -> float:
    """``noise_spread_db`` of 16 kHz 16-bit PCM."""
    return noise_spread_db(np.frombuffer(pcm, dtype=np.int16).astype(np.float64))


def steady_noise(pcm: bytes, below_db: float) -> bool:
    """Whether the noise in ``pcm`` (16 kHz 16-bit) is steady, a fan and not people talking:
    it spreads less than ``below_db`` (``noise_spread_db``)."""
    return noise_spread_db_pcm(pcm) < below_db


def clean_pcm(pcm: bytes) -> bytes:
    """16 kHz 16-bit PCM with its noise suppressed."""
    samples = np.frombuffer(pcm, dtype=np.int16).astype(np.float64)
    cleaned = suppress(samples)
    return np.clip(np.round(cleaned), -32768, 32767).astype(np.int16).tobytes()
