"""Noisy versions of the spoken test set, for ``specrepair bench speech --noise``: the noise is
made here, never recorded or downloaded.

- ``pink``: Gaussian noise shaped to 1/f power (a fan, air conditioning, a laptop's hum), from a
  seeded generator.
- ``babble``: other people talking, from the test voices themselves saying other sentences
  (``BABBLE_SENTENCES``, none of them an instruction for the robot), ``BABBLE_TALKERS`` at a
  time, each a different voice from the one being heard, at staggered starts.

``mix`` puts the noise under an utterance at a signal-to-noise ratio, the speech's level taken
over its active part (the frames within 30 dB of its loudest, as ITU-T P.56's active level
leaves pauses out) and the noise's over all of it. The noise runs ``LEAD_S`` before the speech
and after it, as a microphone records it: the noise floor is there before anyone speaks.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence

import numpy as np

from common.vad import wav_bytes
from services.dialog.audio import SAMPLE_RATE, pcm16k

NOISES = ("pink", "babble")
LEAD_S = 0.5
BABBLE_TALKERS = 4
# What the people in the room say to each other (the babble): nothing the robot is meant to act on.
BABBLE_SENTENCES = (
    "did you see the game last night it went on forever",
    "i will send you the slides after lunch",
    "the printer on the second floor is jammed again",
    "we should order more coffee for the kitchen",
    "my train was twenty minutes late this morning",
    "have you read the paper they sent around",
    "the seminar has been moved to thursday afternoon",
    "can somebody water the plants while i am away",
    "i think the results look better than last week",
    "let us meet at the entrance at half past six",
    "she said the budget will be approved next month",
    "the wifi in this room keeps dropping out",
)


def _seed(*parts: object) -> int:
    return int.from_bytes(hashlib.sha256("|".join(map(str, parts)).encode()).digest()[:8],
                          "little")


def pink(samples: int, seed: int) -> np.ndarray:
    """``samples`` of pink noise (power falling as 1/f above 20 Hz), unit RMS."""
    rng = np.random.default_rng(seed)
    spectrum = np.fft.rfft(rng.standard_normal(samples))
    freqs = np.fft.rfftfreq(samples, 1 / SAMPLE_RATE)
    spectrum /= np.sqrt(np.maximum(freqs, 20.0))
    noise = np.fft.irfft(spectrum, samples)
    return noise / (np.sqrt(np.mean(noise ** 2)) or 1.0)


def babble(samples: int, seed: int, talk: Callable[[int, str], bytes],
           talkers: int = BABBLE_TALKERS) -> np.ndarray:
    """``samples`` of ``talkers`` voices talking at once, unit RMS. ``talk(k, sentence)`` is the
    WAV of talker ``k`` saying ``sentence``; each talker says the sentences in an order of its
    own, one after the other, from a start of its own."""
    rng = np.random.default_rng(seed)
    total = np.zeros(samples)
    for k in range(talkers):
        order = rng.permutation(len(BABBLE_SENTENCES))
        stream: list[np.ndarray] = []
        length = 0
        for i in order:
            voice = _floats(pcm16k(talk(k, BABBLE_SENTENCES[i])))
            voice = voice / (_active_rms(voice) or 1.0)
            stream.append(voice)
            stream.append(np.zeros(int(rng.uniform(0.05, 0.3) * SAMPLE_RATE)))
            length += len(voice) + len(stream[-1])
            if length > samples + SAMPLE_RATE * 4:
                break
        joined = np.concatenate(stream)
        start = int(rng.uniform(0, max(1, len(joined) - samples)))
        piece = np.resize(joined[start:], samples) if len(joined) - start < samples \
            else joined[start:start + samples]
        total += piece
    return total / (np.sqrt(np.mean(total ** 2)) or 1.0)


def _floats(pcm: bytes) -> np.ndarray:
    return np.frombuffer(pcm, dtype=np.int16).astype(np.float64)


def _active_rms(x: np.ndarray, frame: int = 480) -> float:
    """The RMS over the frames within 30 dB of the loudest (pauses left out)."""
    n = len(x) // frame
    if n == 0:
        return float(np.sqrt(np.mean(x ** 2))) if len(x) else 0.0
    power = np.mean(x[:n * frame].reshape(n, frame) ** 2, axis=1)
    active = power[power >= power.max() * 1e-3]
    return float(np.sqrt(active.mean())) if len(active) else 0.0


def mix(wav: bytes, noise: str, snr_db: float, key: str,
        talk: Callable[[int, str], bytes] | None = None) -> bytes:
    """``wav`` with ``noise`` under it at ``snr_db`` (and ``LEAD_S`` of noise before and
    after), as a 16 kHz mono WAV. ``key`` seeds the noise (the same key, the same noise);
    ``talk`` gives the babble's voices."""
    if noise not in NOISES:
        raise ValueError(f"no noise {noise!r}; known: {', '.join(NOISES)}")
    speech = _floats(pcm16k(wav))
    level = _active_rms(speech)
    lead = np.zeros(int(LEAD_S * SAMPLE_RATE))
    speech = np.concatenate([lead, speech, lead])
    seed = _seed(noise, key)
    if noise == "pink":
        sound = pink(len(speech), seed)
    else:
        if talk is None:
            raise ValueError("babble needs voices to talk")
        sound = babble(len(speech), seed, talk)
    mixed = speech + sound * level / 10 ** (snr_db / 20)
    peak = np.max(np.abs(mixed))
    if peak > 32000:  # scaled down together, never clipped
        mixed *= 32000 / peak
    return wav_bytes(np.round(mixed).astype(np.int16).tobytes())


def parse_noises(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in NOISES]
    if unknown or not names:
        raise ValueError(f"--noise takes {', '.join(NOISES)} (comma-separated), not {text!r}")
    return names


def parse_snrs(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--snr takes numbers of dB (comma-separated), not {text!r}") from None
    if not values or any(not -10 <= v <= 60 for v in values):
        raise ValueError(f"--snr takes dB between -10 and 60, not {text!r}")
    return values


def babble_talkers(voices: Sequence, heard: object) -> list:
    """The voices that talk in the babble under ``heard``: all the others, in a fixed order."""
    return [v for v in voices if v != heard]
