"""ICA artifact removal fitted on calibration data, applied online as one spatial matrix.

MNE's FastICA runs on the calibration recording filtered 1-40 Hz with as many components as the
data's rank. Ocular components correlate with the frontal channels (Fp1, Fp2, F7, F8 as EOG
proxies; a Cyton has no EOG electrode) and are peaky like eye movements; muscle components
have a flat high-frequency spectrum that comes in bursts. Because ICA cleaning is linear, all
of it collapses into one (n_ch x n_ch) matrix M with x_clean = M x, which the online decoder
applies per chunk at the cost of one matrix product.
"""
from __future__ import annotations

import mne
import numpy as np
from mne.preprocessing import ICA
from scipy import signal, stats
from mne.utils import use_log_level
from sklearn.base import BaseEstimator, TransformerMixin

EOG_PROXIES: tuple[str, ...] = ("Fp1", "Fp2", "F7", "F8")


class ArtifactICA(TransformerMixin, BaseEstimator):
    """Fit on continuous calibration EEG (Raw in volts, or (n_ch, n_times) µV with ch_names).

    Learned: `matrix_` (the cleaning matrix), `exclude_` (component indices), `reasons_`
    ({index: "eog"|"muscle"}), `ica_` (the MNE ICA, for plots; not stored in bundles).
    """

    def __init__(self, sfreq=125.0, ch_names=None, n_components=None, eog_channels=EOG_PROXIES,
                 eog_threshold=0.5, eog_kurtosis=3.0, muscle=True, muscle_ratio=0.6, band=(1.0, 40.0),
                 max_iter=400, random_state=0):
        self.sfreq = sfreq
        self.ch_names = ch_names
        self.n_components = n_components
        self.eog_channels = eog_channels
        self.eog_threshold = eog_threshold
        self.eog_kurtosis = eog_kurtosis
        self.muscle = muscle
        self.muscle_ratio = muscle_ratio
        self.band = band
        self.max_iter = max_iter
        self.random_state = random_state

    def _raw(self, data) -> mne.io.BaseRaw:
        if isinstance(data, mne.io.BaseRaw):
            return data.copy().pick("eeg").load_data()
        data = np.asarray(data, dtype=np.float64)
        if data.ndim == 3:  # windows: concatenate in time
            data = np.concatenate(list(data), axis=1)
        if self.ch_names is None or len(self.ch_names) != data.shape[0]:
            raise ValueError("array input needs ch_names naming each of its rows")
        info = mne.create_info(list(self.ch_names), self.sfreq, "eeg")
        return mne.io.RawArray(data * 1e-6, info, verbose="error")

    def fit(self, X, y=None):
        raw = self._raw(X)
        with use_log_level("error"):
            if self.band is not None:
                raw.filter(*self.band, verbose="error")
            rank = mne.compute_rank(raw, rank="info" if raw.info["projs"] else None)["eeg"]
            n = self.n_components or int(rank)
            ica = ICA(n_components=n, method="fastica", random_state=self.random_state,
                      max_iter=self.max_iter)
            # ~40k samples pin 16 components down well; more only costs time
            ica.fit(raw, decim=max(1, raw.n_times // 40_000))
            reasons: dict[int, str] = {}
            proxies = [c for c in self.eog_channels if c in raw.ch_names]
            if proxies:
                reasons.update({i: "eog" for i in _ocular_components(
                    ica, raw, proxies, self.eog_threshold, self.eog_kurtosis)})
            if self.muscle:
                reasons.update({int(i): "muscle" for i in _muscle_components(ica, raw, self.muscle_ratio)
                                if int(i) not in reasons})
            ica.exclude = sorted(reasons)
        self.ica_ = ica
        self.exclude_ = sorted(reasons)
        self.reasons_ = reasons
        self.ch_names_ = tuple(raw.ch_names)
        self.matrix_ = cleaning_matrix(ica, raw.info)
        return self

    def transform(self, X):
        """Clean (n_ch, n_times) or (n_windows, n_ch, n_times) arrays with `matrix_`."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 2:
            return self.matrix_ @ X
        return np.einsum("cd,ndt->nct", self.matrix_, X)


def cleaning_matrix(ica: ICA, info: mne.Info) -> np.ndarray:
    """The linear map of `ica.apply` (excluded components removed), read off MNE itself.

    ica.apply computes M (x - m) + m for the PCA mean m; applying it to the identity and to zeros
    and subtracting gives M exactly. Online data are band-passed (zero mean), so M is enough.
    """
    n = len(info["ch_names"])
    with use_log_level("error"):
        eye = mne.io.RawArray(np.eye(n, max(n, 2)), info, verbose="error")
        zero = mne.io.RawArray(np.zeros((n, max(n, 2))), info, verbose="error")
        a = ica.apply(eye.copy(), verbose="error").get_data()[:, :n]
        b = ica.apply(zero.copy(), verbose="error").get_data()[:, :n]
    return a - b


def _ocular_components(ica: ICA, raw: mne.io.BaseRaw, proxies, threshold: float,
                       min_kurtosis: float, certain: float = 0.9) -> list[int]:
    """Components that follow a frontal channel (MNE's correlation with the EOG proxies, 1-10 Hz)
    and are as peaky as eye movements are (excess kurtosis >= `min_kurtosis`); a correlation of
    `certain` or more suffices alone. Correlation alone flags frontal brain components: on clean
    synthetic EEG they reach 0.68 with kurtosis <= 1, blinks 0.98 / 23, saccades 0.65 / 11.
    """
    _, corr = ica.find_bads_eog(raw, ch_name=list(proxies), measure="correlation", threshold=certain)
    corr = np.abs(np.atleast_2d(corr)).max(axis=0)
    peaky = stats.kurtosis(ica.get_sources(raw).get_data(), axis=1)
    hit = (corr >= certain) | ((corr >= threshold) & (peaky >= min_kurtosis))
    return [int(i) for i in np.flatnonzero(hit)]


def _muscle_components(ica: ICA, raw: mne.io.BaseRaw, ratio_threshold: float = 0.6,
                       kurtosis_threshold: float = 5.0) -> list[int]:
    """Components with muscle's signature: flat-or-rising spectrum AND bursts.

    Mean PSD 20-40 Hz over 4-20 Hz above `ratio_threshold` (brain sources fall as 1/f) and an
    excess kurtosis of the 20-40 Hz envelope above `kurtosis_threshold` (EMG comes in bursts,
    sensor noise does not). MNE's `find_bads_muscle` scores slope over 7-45 Hz and, at 125 Hz
    with 16 channels, flagged 2-5 of 16 components of clean synthetic EEG, so it is not used.
    """
    sf = raw.info["sfreq"]
    hi_edge = min(40.0, sf / 2 - 2)
    if hi_edge <= 22:
        return []
    sources = ica.get_sources(raw).get_data()
    f, psd = signal.welch(sources, fs=sf, nperseg=min(256, sources.shape[1]))
    ratio = psd[:, (f >= 20) & (f <= hi_edge)].mean(1) / psd[:, (f >= 4) & (f < 20)].mean(1)
    sos = signal.butter(4, [20.0, hi_edge], "bandpass", fs=sf, output="sos")
    envelope = np.abs(signal.hilbert(signal.sosfiltfilt(sos, sources, axis=1), axis=1))
    burst = stats.kurtosis(envelope, axis=1)
    return [int(i) for i in np.flatnonzero((ratio > ratio_threshold) & (burst > kurtosis_threshold))]
