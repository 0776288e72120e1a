"""Log-mel features for the keyword spotter, in numpy so inference needs neither torch nor librosa.

Training and inference call the same function, so the network always sees the same features.
Window: 25 ms Hann, hop 10 ms, 40 mel bands (HTK mel scale, 20 Hz - 7.6 kHz), log(power + 1e-6).
"""
from __future__ import annotations

import numpy as np

from brave_sim.voice._audio import SAMPLE_RATE, to_float

N_FFT = 512
WIN = 400
HOP = 160
N_MELS = 40
CLIP_SAMPLES = SAMPLE_RATE  # the network sees one second
N_FRAMES = 1 + (CLIP_SAMPLES - WIN) // HOP  # 98


def _hz_to_mel(f):
    return 2595.0 * np.log10(1.0 + np.asarray(f) / 700.0)


def _mel_to_hz(m):
    return 700.0 * (10.0 ** (np.asarray(m) / 2595.0) - 1.0)


def mel_filterbank(n_mels: int = N_MELS, n_fft: int = N_FFT, fmin: float = 20.0,
                   fmax: float = 7600.0, warp: float = 1.0) -> np.ndarray:
    """(n_mels, n_fft//2+1) triangular filters on the HTK mel scale.

    `warp` != 1 scales the frequency axis (vocal tract length perturbation), which makes one
    training speaker sound like a speaker with a longer or shorter vocal tract.
    """
    freqs = np.linspace(0, SAMPLE_RATE / 2, n_fft // 2 + 1) * warp
    edges = _mel_to_hz(np.linspace(_hz_to_mel(fmin), _hz_to_mel(fmax), n_mels + 2))
    lower, centre, upper = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    rising = (freqs[None] - lower) / (centre - lower)
    falling = (upper - freqs[None]) / (upper - centre)
    return np.maximum(0.0, np.minimum(rising, falling)).astype(np.float32)


_FILTERS = mel_filterbank()
_WINDOW = np.hanning(WIN + 1)[:-1].astype(np.float32)


def centre_in(samples: np.ndarray, n: int, shift: int = 0) -> np.ndarray:
    """Centre an utterance (int16) in n samples: crop around its energy centre or zero-pad.

    `shift` (samples) moves the utterance inside the window, for training augmentation.
    """
    x = np.asarray(samples, dtype=np.int16)
    if len(x) > n:
        energy = x.astype(np.float32) ** 2
        centre = int(np.sum(np.arange(len(x)) * energy) / max(float(energy.sum()), 1e-9))
        start = int(np.clip(centre - n // 2 - shift, 0, len(x) - n))
        return x[start:start + n]
    out = np.zeros(n, np.int16)
    start = int(np.clip((n - len(x)) // 2 + shift, 0, n - len(x)))
    out[start:start + len(x)] = x
    return out


def fit_to_clip(samples: np.ndarray, shift: int = 0) -> np.ndarray:
    """The keyword spotter's one-second input (`centre_in` with CLIP_SAMPLES)."""
    return centre_in(samples, CLIP_SAMPLES, shift)


def log_mel(clips: np.ndarray, warp: float = 1.0) -> np.ndarray:
    """(n, 16000) int16 clips -> (n, N_MELS, N_FRAMES) float32 log-mel energies."""
    x = to_float(np.atleast_2d(clips))
    idx = np.arange(N_FRAMES)[:, None] * HOP + np.arange(WIN)[None, :]
    frames = x[:, idx] * _WINDOW                          # (n, frames, win)
    power = np.abs(np.fft.rfft(frames, n=N_FFT, axis=-1)) ** 2
    filters = _FILTERS if warp == 1.0 else mel_filterbank(warp=warp)
    mel = power @ filters.T                              # (n, frames, mels)
    return np.log(mel + 1e-6).transpose(0, 2, 1).astype(np.float32)
