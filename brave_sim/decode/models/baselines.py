"""The two reference decoders the ensemble has to beat, and per-subject unsupervised alignment.

CSP + LDA (MNE's CSP) and tangent space + logistic regression (pyRiemann) are the standard
motor-imagery baselines (MOABB reports both). Alignment re-centres each subject's covariances
from that subject's unlabelled windows only, so it may be applied to test subjects without
touching their labels.
"""
from __future__ import annotations

import numpy as np
from mne.decoding import CSP
from pyriemann.estimation import Covariances
from pyriemann.tangentspace import TangentSpace
from pyriemann.geometry.base import invsqrtm
from pyriemann.geometry.covariance import covariances
from pyriemann.geometry.mean import mean_euclid, mean_riemann
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline

from brave_sim.errors import BraveError

ALIGN_METHODS = ("none", "euclidean", "riemann")


def make_csp_lda(n_components: int = 6, **_ignored):
    """CSP log-variance features (Ledoit-Wolf regularised) into linear discriminant analysis."""
    return make_pipeline(CSP(n_components=n_components, reg="ledoit_wolf", log=True),
                         LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto"))


class CSPLDAClassifier(ClassifierMixin, BaseEstimator):
    """The CSP+LDA baseline as an ensemble member: its `transform` gives the CSP log-variances.

    A bundle holds it as three arrays (`arrays()`: the CSP filters in use, the LDA's weights and
    intercept); `restore_csp_lda` rebuilds a member from them that computes the same
    probabilities without MNE's or sklearn's fitted objects (and the ONNX graph computes them
    from the same arrays)."""

    def __init__(self, n_components: int = 6):
        self.n_components = n_components

    def fit(self, X, y):
        self.pipeline_ = make_csp_lda(self.n_components).fit(np.asarray(X, dtype=np.float64), y)
        self.classes_ = self.pipeline_.classes_
        return self

    def arrays(self) -> dict[str, np.ndarray]:
        """{filters (n_components, C), coef (1 or K, n_components), intercept}: all it computes with."""
        if hasattr(self, "pipeline_"):
            csp, lda = self.pipeline_
            return {"filters": np.asarray(csp.filters_[:csp.n_components], np.float64),
                    "coef": np.asarray(lda.coef_, np.float64),
                    "intercept": np.asarray(lda.intercept_, np.float64)}
        check_is_fitted(self, "filters_")
        return {"filters": self.filters_, "coef": self.coef_, "intercept": self.intercept_}

    def predict_proba(self, X) -> np.ndarray:
        if hasattr(self, "pipeline_"):
            return self.pipeline_.predict_proba(np.asarray(X, dtype=np.float64))
        z = self.transform(X) @ self.coef_.T + self.intercept_
        if self.coef_.shape[0] == 1:  # binary LDA: P(class 1) = sigmoid(z), as sklearn's
            p1 = 1.0 / (1.0 + np.exp(-z[:, 0]))
            return np.stack([1.0 - p1, p1], axis=1)
        z = np.exp(z - z.max(axis=1, keepdims=True))
        return z / z.sum(axis=1, keepdims=True)

    def predict(self, X) -> np.ndarray:
        return self.classes_[self.predict_proba(X).argmax(axis=1)]

    def transform(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if hasattr(self, "pipeline_"):
            return self.pipeline_[0].transform(X)
        check_is_fitted(self, "filters_")
        s = np.einsum("kc,nct->nkt", self.filters_, X)
        return np.log((s * s).mean(axis=2))  # MNE CSP's average power, log=True


def restore_csp_lda(member: CSPLDAClassifier, arrays: dict, classes) -> CSPLDAClassifier:
    """A fitted CSP+LDA member from `CSPLDAClassifier.arrays()` (a bundle's "csp.*")."""
    member.filters_ = np.asarray(arrays["filters"], np.float64)
    member.coef_ = np.atleast_2d(np.asarray(arrays["coef"], np.float64))
    member.intercept_ = np.atleast_1d(np.asarray(arrays["intercept"], np.float64))
    member.classes_ = np.asarray(classes)
    return member


def make_ts_lr(C: float = 1.0, seed: int = 0, **_ignored):
    """OAS covariances mapped to the Riemannian tangent space, then logistic regression."""
    return make_pipeline(Covariances(estimator="oas"), TangentSpace(metric="riemann"),
                         LogisticRegression(C=C, max_iter=2000, random_state=seed))


def alignment_matrix(X: np.ndarray, method: str = "euclidean") -> np.ndarray:
    """R^{-1/2} for the mean covariance R of the windows X (n, ch, t): the re-centring filter."""
    covs = covariances(X.astype(np.float64), estimator="scm")
    # mean_euclid/mean_riemann directly: pyriemann 0.12's mean_covariance ignores `metric`
    mean = mean_euclid(covs) if method == "euclidean" else mean_riemann(covs)
    return invsqrtm(mean)


def align_per_subject(X: np.ndarray, subject_ids: np.ndarray, method: str = "euclidean") -> np.ndarray:
    """Whiten each subject's windows by its own mean covariance (no labels are read).

    After it every subject's mean covariance is the identity, which removes much of the
    between-subject shift that makes cross-subject decoding hard (He & Wu 2019; Zanini 2018).
    """
    if method not in ALIGN_METHODS:
        raise BraveError(f"alignment {method!r} is unknown; use one of {', '.join(ALIGN_METHODS)}.")
    if method == "none":
        return X
    out = np.empty_like(X)
    for subject in np.unique(subject_ids):
        rows = subject_ids == subject
        W = alignment_matrix(X[rows], method).astype(X.dtype)
        out[rows] = np.einsum("ij,njt->nit", W, X[rows])
    return out
