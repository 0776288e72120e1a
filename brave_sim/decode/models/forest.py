"""The ensemble's tree member: a Random Forest on window statistics and CSP log-variances."""
from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.ensemble import RandomForestClassifier
from sklearn.utils.validation import check_is_fitted

from brave_sim.decode.models.features import csp_log_variance, fit_csp_filters, window_statistics


class RFClassifier(ClassifierMixin, BaseEstimator):
    """Random Forest on per-channel mean/variance/std/max/min, plus CSP log-variances.

    `n_csp=0` gives the paper's statistics-only forest; CSP features carry most of the motor
    imagery information, so they are on by default (one-versus-rest for > 2 classes).
    """

    def __init__(self, n_estimators=100, max_depth=10, min_samples_leaf=5, n_csp=4,
                 random_state=0, n_jobs=1):
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.n_csp = n_csp
        self.random_state = random_state
        self.n_jobs = n_jobs

    def fit(self, X, y):
        X = _check(X)
        y = np.asarray(y)
        self.classes_ = np.unique(y)
        self.csp_filters_ = (fit_csp_filters(X, y, self.classes_, self.n_csp) if self.n_csp
                             else np.zeros((0, X.shape[1])))
        self.forest_ = RandomForestClassifier(
            n_estimators=self.n_estimators, max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf, random_state=self.random_state,
            n_jobs=self.n_jobs).fit(self.transform(X), y)
        return self

    def transform(self, X) -> np.ndarray:
        """The forest's input features (float32, as the trees compare them)."""
        X = _check(X)
        feats = [window_statistics(X)]
        if len(getattr(self, "csp_filters_", ())):
            feats.append(csp_log_variance(self.csp_filters_, X))
        return np.concatenate(feats, axis=1).astype(np.float32)

    def predict_proba(self, X) -> np.ndarray:
        check_is_fitted(self, "forest_")
        return self.forest_.predict_proba(self.transform(X))

    def predict(self, X) -> np.ndarray:
        return self.classes_[self.predict_proba(X).argmax(axis=1)]


def _check(X) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 3:
        raise ValueError(f"expected windows shaped (n_windows, n_channels, n_samples), got {X.shape}")
    return X
