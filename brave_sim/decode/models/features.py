"""Window features: per-subject Euclidean alignment, CSP log-variances and window statistics.

Everything here works on arrays of windows shaped (n_windows, n_channels, n_samples) in µV.
Fitted results are plain arrays so that the bundle, the ONNX graph and the online decoder all
apply the very same arithmetic.
"""
from __future__ import annotations

import numpy as np
from mne.decoding import CSP
from mne.utils import use_log_level


def window_covariances(X: np.ndarray) -> np.ndarray:
    """Per-window spatial covariance (windows are band-passed, so no mean is removed)."""
    X = np.asarray(X, dtype=np.float64)
    return np.einsum("nct,ndt->ncd", X, X) / X.shape[-1]


def euclidean_alignment_matrix(X: np.ndarray, shrinkage: float = 1e-3) -> np.ndarray:
    """R^{-1/2} of the mean window covariance (He & Wu 2019): whitens a subject's average.

    Needs no labels, so it can be estimated on an unseen subject's unlabelled data.
    """
    return inverse_sqrt(window_covariances(X).mean(axis=0), shrinkage)


def inverse_sqrt(R: np.ndarray, shrinkage: float = 1e-3) -> np.ndarray:
    """R^{-1/2} of a covariance, lightly shrunk towards its trace so that it always exists."""
    n = R.shape[0]
    R = (1 - shrinkage) * R + shrinkage * np.trace(R) / n * np.eye(n)
    vals, vecs = np.linalg.eigh(R)
    vals = np.clip(vals, vals.max() * 1e-10, None)
    return (vecs / np.sqrt(vals)) @ vecs.T


def apply_spatial(matrix: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Apply one (n_ch x n_ch) matrix to every window (alignment, ICA cleaning)."""
    return np.einsum("cd,ndt->nct", matrix, np.asarray(X, dtype=np.float64))


def window_statistics(X: np.ndarray) -> np.ndarray:
    """Mean, variance, standard deviation, max and min of each channel (the paper's RF features)."""
    X = np.asarray(X, dtype=np.float64)
    var = X.var(axis=-1)
    return np.concatenate(
        [X.mean(axis=-1), var, np.sqrt(var), X.max(axis=-1), X.min(axis=-1)], axis=1)


def fit_csp_filters(X: np.ndarray, y: np.ndarray, classes: np.ndarray,
                    n_components: int = 4, reg: str | float | None = "ledoit_wolf") -> np.ndarray:
    """CSP spatial filters (MNE), one-versus-rest for more than two classes, stacked as rows."""
    X = np.asarray(X, dtype=np.float64)
    pairs = [classes[1]] if len(classes) == 2 else list(classes)
    filters = []
    for positive in pairs:
        csp = CSP(n_components=n_components, reg=reg, log=True, component_order="alternate")
        with use_log_level("error"):
            csp.fit(X, (y == positive).astype(int))
        filters.append(csp.filters_[:n_components])
    return np.concatenate(filters, axis=0)


def csp_log_variance(filters: np.ndarray, X: np.ndarray) -> np.ndarray:
    """log(mean((W x)^2)): the CSP band-power feature (same formula as mne's CSP.transform)."""
    S = np.einsum("kc,nct->nkt", filters, np.asarray(X, dtype=np.float64))
    return np.log(np.maximum((S ** 2).mean(axis=-1), 1e-20))
