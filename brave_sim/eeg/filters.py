"""The causal filters the online decoder sees: band-pass and mains notch, stateful across chunks.

Second-order sections (scipy `sosfilt` with carried `zi`) keep a 6th-order Butterworth stable
at 125 Hz; the notch is scipy's `iirnotch` converted to a section. Chunked output equals one-pass
output, so the decoder sees the same signal whatever the packet sizes.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

try:  # the C routine behind signal.sosfilt; called directly, the per-chunk checks are paid once
    from scipy.signal._sosfilt import _sosfilt
except ImportError:  # pragma: no cover - another scipy layout: the public function
    _sosfilt = None


def design_sos(sfreq: float, band=(0.5, 45.0), order: int = 6, notch: float | None = 50.0,
               notch_q: float = 30.0) -> np.ndarray:
    """The sections: Butterworth band-pass of `order` (the band's edges are its -3 dB points)
    then a notch at `notch` Hz (None: no notch)."""
    nyq = sfreq / 2.0
    lo, hi = band
    if not 0 < lo < hi < nyq:
        raise ValueError(f"band {band} does not fit below the Nyquist frequency {nyq:g} Hz")
    # `order` as scipy.signal.butter takes it (and as BCI papers mean "6th-order"): N poles per
    # band edge, 2N in all.
    sos = signal.butter(order, [lo, hi], "bandpass", fs=sfreq, output="sos")
    if notch is not None and notch < nyq:
        b, a = signal.iirnotch(notch, notch_q, fs=sfreq)
        sos = np.vstack([sos, signal.tf2sos(b, a)])
    return sos


def filter_options(spec: dict) -> dict:
    """StreamingFilter keywords from a decoder bundle's "filters" block (band, notch, order as
    training wrote them; order left at the filter's default when the block has none)."""
    options = {"band": tuple(float(f) for f in spec["band"]), "notch": spec.get("notch")}
    if spec.get("order"):
        options["order"] = int(spec["order"])
    return options


class StreamingFilter:
    """Band-pass + notch for (n_channels, n) chunks; state carries over between calls.

    Non-finite samples are replaced by 0 before filtering (and so flagged upstream by the
    quality monitor) so one NaN never poisons the filter state for good.
    """

    def __init__(self, sfreq: float, n_channels: int, band=(0.5, 45.0), order: int = 6,
                 notch: float | None = 50.0):
        self.sfreq, self.n_channels, self.band, self.order, self.notch = sfreq, n_channels, band, order, notch
        self.sos = design_sos(sfreq, band, order, notch)
        self.reset()

    def reset(self) -> None:
        # the state as sosfilt's C routine keeps it: (n_channels, n_sections, 2), C order
        self._state = np.zeros((self.n_channels, self.sos.shape[0], 2))

    @property
    def _zi(self) -> np.ndarray:
        """The state as `signal.sosfilt(..., axis=1, zi=)` takes it: (n_sections, n_channels, 2)."""
        return np.moveaxis(self._state, 1, 0)

    def process(self, data: np.ndarray) -> np.ndarray:
        x = np.asarray(data, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] != self.n_channels:
            raise ValueError(f"expected ({self.n_channels}, n) samples, got {x.shape}")
        if x.shape[1] == 0:
            return x.copy()
        if not np.isfinite(x).all():
            x = np.where(np.isfinite(x), x, 0.0)
        if _sosfilt is None:
            y, zi = signal.sosfilt(self.sos, x, axis=1, zi=self._zi)
            self._state = np.ascontiguousarray(np.moveaxis(zi, 0, 1))
            return y
        y = np.array(x, np.float64, order="C")  # filtered in place, as sosfilt does on its copy
        _sosfilt(self.sos, y, self._state)  # same routine, sections and state: the same floats
        return y

    def frequency_response(self, freqs) -> np.ndarray:
        """|H(f)| of the whole cascade at `freqs` (Hz)."""
        _, h = signal.sosfreqz(self.sos, worN=np.asarray(freqs, float), fs=self.sfreq)
        return np.abs(h)
