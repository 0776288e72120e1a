"""An LSTM over a sequence of log band powers (mu 8-13 Hz, beta 13-30 Hz per channel).

The paper's LSTM member reads a learned conv front end and stays at chance across subjects
(0.512 on 50 unseen EEGMMIDB subjects). Motor imagery shows as mu/beta desynchronisation over
sensorimotor cortex, so this member gives the LSTM (64 units, as in the paper) that directly:
each 0.5 s Hann frame, every 0.25 s, becomes one log band-power vector per channel and band.
The front end is fixed (short-time Fourier power at 1 Hz steps, summed per band) and built of
convolution, square, matrix product and log, so it lives inside the ONNX graph.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from brave_sim.decode.models.nets import _TorchWindowClassifier
from brave_sim.errors import WindowTooShort

#: The bands (Hz, [lo, hi)) whose log power the LSTM reads, per channel.
MU_BETA = ((8.0, 13.0), (13.0, 30.0))


class BandPowerFrontEnd(nn.Module):
    """(N, C, T) windows -> (N, C * n_bands, n_frames) log band powers (fixed, not learned)."""

    def __init__(self, sfreq: float, bands=MU_BETA, frame_s: float = 0.5, hop_s: float = 0.25):
        super().__init__()
        self.frame = max(8, int(round(frame_s * sfreq)))
        self.hop = max(1, int(round(hop_s * sfreq)))
        freqs = np.concatenate([np.arange(lo, hi, 1.0) for lo, hi in bands])
        t = np.arange(self.frame) / sfreq
        window = np.hanning(self.frame)
        window = window / window.sum()
        kernels = np.concatenate([window * np.cos(2 * np.pi * freqs[:, None] * t),
                                  window * np.sin(2 * np.pi * freqs[:, None] * t)])
        member = np.stack([(freqs >= lo) & (freqs < hi) for lo, hi in bands]).astype(np.float32)
        self.register_buffer("kernels", torch.tensor(kernels[:, None, :], dtype=torch.float32))
        self.register_buffer("band_sum", torch.tensor(member))
        self.n_freqs, self.n_bands = len(freqs), len(bands)

    def n_frames(self, n_samples: int) -> int:
        return (n_samples - self.frame) // self.hop + 1

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n_channels, n_samples = x.shape[1], x.shape[2]
        z = nn.functional.conv1d(x.reshape(-1, 1, n_samples), self.kernels, stride=self.hop)
        power = z[:, :self.n_freqs] ** 2 + z[:, self.n_freqs:] ** 2    # (N*C, F, frames)
        bands = torch.matmul(self.band_sum, power)                       # (N*C, bands, frames)
        bands = torch.log(torch.clamp(bands, min=1e-12))
        return bands.reshape(-1, n_channels * self.n_bands, bands.shape[-1])


class BandPowerLSTM(nn.Module):
    """Log band-power sequence -> batch norm -> LSTM (64 units) -> last state -> linear."""

    def __init__(self, n_channels: int, n_samples: int, n_classes: int, sfreq: float,
                 hidden: int = 64, frame_s: float = 0.5, hop_s: float = 0.25, dropout: float = 0.3):
        super().__init__()
        self.register_buffer("scale", torch.ones(()))
        self.frontend = BandPowerFrontEnd(sfreq, MU_BETA, frame_s, hop_s)
        if self.frontend.n_frames(n_samples) < 1:
            raise WindowTooShort(f"windows of {n_samples} samples are shorter than one "
                                 f"{self.frontend.frame}-sample band-power frame of bplstm; use a longer --window.")
        n_features = n_channels * self.frontend.n_bands
        self.norm = nn.BatchNorm1d(n_features)
        self.lstm = nn.LSTM(n_features, hidden, batch_first=True)
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(hidden, n_classes)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        seq = self.norm(self.frontend(x * self.scale))
        out, _ = self.lstm(seq.transpose(1, 2))
        return out[:, -1, :]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.dropout(self.features(x)))


class BandPowerLSTMClassifier(_TorchWindowClassifier):
    """The band-power LSTM as a scikit-learn classifier (trained like the other nets)."""

    def __init__(self, sfreq=125.0, hidden=64, frame_s=0.5, hop_s=0.25, dropout=0.3, epochs=30,
                 batch_size=64, lr=2e-3, weight_decay=1e-3, random_state=0, n_threads=1,
                 val_fraction=0.0, patience=None, val_metric="loss", jitter_scale=0.0,
                 jitter_noise=0.0):
        self._keep(locals())

    def _build(self, n_channels, n_samples, n_classes):
        return BandPowerLSTM(n_channels, n_samples, n_classes, float(self.sfreq), self.hidden,
                             self.frame_s, self.hop_s, self.dropout)
