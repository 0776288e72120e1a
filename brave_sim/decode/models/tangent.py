"""Filter-bank tangent-space member: per-band covariances, re-centred per subject, then LR.

Cross-subject motor imagery decoders that work (Zanini et al. 2018, Rodrigues et al. 2019;
the MOABB tangent-space pipelines) share two steps: each subject's covariances are re-centred
to the identity by that subject's own (unlabelled) Riemannian mean, and the classifier works
in the tangent space at that common point. A filter bank splits the 8-30 Hz window into
sub-bands (mu, low beta, high beta) so that a subject's desynchronisation in one band is not
averaged away by another. Band-limited covariances come from the window's FFT (a band mask,
i.e. the band's real cross-spectrum summed over its bins), one fixed linear map per band.
The matrix logarithm has no ONNX operator, so in a bundle this member runs BESIDE the ONNX
graph: its few learned arrays (reference whitening, LR weights) are stored as safetensors
and JSON (`tangent_arrays` / `restore_tangent`, no pickle), numpy/pyRiemann compute its
probabilities, and the graph takes them as an extra input. Each band covariance is shrunk
towards its trace (a 1.2 s window holds only ~2*B*T degrees of freedom per band).
"""
from __future__ import annotations

import numpy as np
from pyriemann.geometry.base import invsqrtm, logm
from pyriemann.geometry.mean import mean_riemann
from pyriemann.geometry.tangentspace import upper
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import LogisticRegression
from sklearn.utils.validation import check_is_fitted

#: A filter bank over the 8-30 Hz pass band (broad band, mu, low beta, high beta).
FILTER_BANK: tuple[tuple[float, float], ...] = ((8.0, 30.0), (8.0, 13.0), (13.0, 20.0), (20.0, 30.0))


def band_covariances(X: np.ndarray, sfreq: float, bands, shrinkage: float = 0.1) -> np.ndarray:
    """(n, n_bands, ch, ch) covariances of each window's band-limited signal (Hann taper)."""
    X = np.asarray(X, dtype=np.float64)
    n_t = X.shape[-1]
    F = np.fft.rfft(X * np.hanning(n_t), axis=-1)
    freqs = np.fft.rfftfreq(n_t, 1.0 / sfreq)
    n_ch = X.shape[1]
    out = np.empty((len(X), len(bands), n_ch, n_ch))
    for b, (lo, hi) in enumerate(bands):
        Fb = F[..., (freqs >= lo) & (freqs < hi)]
        C = np.einsum("ncf,ndf->ncd", Fb, Fb.conj()).real
        trace = np.trace(C, axis1=1, axis2=2)[:, None, None] / n_ch
        out[:, b] = (1 - shrinkage) * C + shrinkage * trace * np.eye(n_ch)
    return out


def tangent_vectors(covs: np.ndarray) -> np.ndarray:
    """Upper triangle of logm(C) (off-diagonal weighted by sqrt 2): the tangent space at I."""
    return upper(logm(covs))


def oas_covariances(X: np.ndarray) -> np.ndarray:
    """(n, 1, ch, ch) OAS-shrunk covariances of the whole (already band-passed) window."""
    from pyriemann.geometry.covariance import covariances

    return covariances(np.asarray(X, dtype=np.float64), estimator="oas")[:, None]


class TangentSpaceClassifier(ClassifierMixin, BaseEstimator):
    """Covariances -> re-centring -> tangent space at the identity -> logistic regression.

    bands: None takes the OAS covariance of the whole window (the TS+LR baseline's features);
        a list of (lo, hi) Hz takes one FFT band covariance per band (a filter bank).
    recentre: "subject" whitens each subject's covariances by the inverse square root of that
        subject's Riemannian mean (no labels read; `subject_ids=` in fit/predict); None whitens
        everything by the training cohort's Riemannian mean (pyriemann's TangentSpace).
    recentre_predict: "batch" estimates a subject's reference from the windows being predicted
        (per `subject_ids=` when given, else the whole call is one subject); "fitted" uses the
        training cohort's reference `references_`, as a single online window must.
    subject_scale: with recentre="subject", also divide each subject's tangent vectors by
        their RMS length (the "stretch" of Riemannian Procrustes analysis, Rodrigues 2019):
        subjects whose covariances spread more are not louder to the classifier.
    """

    def __init__(self, sfreq=125.0, bands=None, shrinkage=0.1, recentre=None,
                 recentre_predict="batch", C=1.0, subject_scale=False, random_state=0):
        self.sfreq = sfreq
        self.bands = bands
        self.shrinkage = shrinkage
        self.recentre = recentre
        self.recentre_predict = recentre_predict
        self.C = C
        self.subject_scale = subject_scale
        self.random_state = random_state

    def _covs(self, X):
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 3:
            raise ValueError(f"expected windows shaped (n_windows, n_channels, n_samples), got {X.shape}")
        if self.bands is None:
            return oas_covariances(X)
        return band_covariances(X, self.sfreq, [tuple(b) for b in self.bands], self.shrinkage)

    def _references(self, covs):
        """Inverse square roots of each band's Riemannian mean: (n_bands, ch, ch)."""
        return np.stack([invsqrtm(mean_riemann(covs[:, b], maxiter=20)) for b in range(covs.shape[1])])

    def _recentred(self, covs, subject_ids, references=None):
        if self.recentre not in (None, "subject"):
            raise ValueError(f"recentre must be 'subject' or None, not {self.recentre!r}")
        if references is not None or self.recentre is None:
            refs = self.references_ if references is None else references
            return np.einsum("bij,nbjk,bkl->nbil", refs, covs, refs)
        out = np.empty_like(covs)
        ids = np.zeros(len(covs)) if subject_ids is None else np.asarray(subject_ids)
        for s in np.unique(ids):
            sel = ids == s
            W = self._references(covs[sel])
            out[sel] = np.einsum("bij,nbjk,bkl->nbil", W, covs[sel], W)
        return out

    def _features(self, covs, subject_ids=None, batch=True):
        Z = tangent_vectors(covs).reshape(len(covs), -1)
        if not (self.subject_scale and self.recentre == "subject" and batch):
            return Z
        ids = np.zeros(len(Z)) if subject_ids is None else np.asarray(subject_ids)
        for s in np.unique(ids):
            sel = ids == s
            Z[sel] /= np.sqrt(np.mean(np.sum(Z[sel] ** 2, axis=1))) + 1e-12
        return Z

    def fit(self, X, y, subject_ids=None):
        covs = self._covs(X)
        y = np.asarray(y)
        self.classes_ = np.unique(y)
        # the cohort's reference: the tangent point (recentre=None), or the re-centring of
        # single windows of an unknown subject (recentre_predict="fitted")
        self.references_ = self._references(covs)
        Z = self._features(self._recentred(covs, subject_ids), subject_ids)
        self.lr_ = LogisticRegression(C=self.C, max_iter=2000, random_state=self.random_state).fit(Z, y)
        return self

    def transform(self, X, subject_ids=None) -> np.ndarray:
        """Tangent vectors of all bands, side by side (the LR's input; also the t-SNE features)."""
        check_is_fitted(self, "lr_")
        covs = self._covs(X)
        refs = self.references_ if self.recentre_predict == "fitted" else None
        return self._features(self._recentred(covs, subject_ids, refs), subject_ids, refs is None)

    def predict_proba(self, X, subject_ids=None) -> np.ndarray:
        return self.lr_.predict_proba(self.transform(X, subject_ids))

    def predict(self, X, subject_ids=None) -> np.ndarray:
        return self.classes_[self.predict_proba(X, subject_ids).argmax(axis=1)]


# ---------------------------------------------------------------- storing without pickle
def tangent_arrays(clf: TangentSpaceClassifier) -> dict[str, np.ndarray]:
    """The learned arrays of a fitted classifier that predicts from its fitted reference:
    "references" (n_bands, ch, ch), "coef", "intercept" (the logistic regression)."""
    check_is_fitted(clf, "lr_")
    if clf.recentre == "subject" and clf.recentre_predict != "fitted":
        raise ValueError("a tangent-space member that re-centres each predicted batch cannot run "
                         "online; store one with recentre=None or recentre_predict='fitted'")
    return {"references": np.asarray(clf.references_, np.float64),
            "coef": np.asarray(clf.lr_.coef_, np.float64),
            "intercept": np.asarray(clf.lr_.intercept_, np.float64)}


def restore_tangent(clf: TangentSpaceClassifier, arrays: dict, classes) -> TangentSpaceClassifier:
    """Give an unfitted classifier (built with the saved parameters) its stored arrays."""
    lr = LogisticRegression(C=clf.C)
    lr.coef_ = np.ascontiguousarray(arrays["coef"], dtype=np.float64)
    lr.intercept_ = np.ascontiguousarray(arrays["intercept"], dtype=np.float64)
    lr.classes_ = np.asarray(classes)
    lr.n_features_in_ = lr.coef_.shape[1]
    clf.classes_ = np.asarray(classes)
    clf.references_ = np.ascontiguousarray(arrays["references"], dtype=np.float64)
    clf.lr_ = lr
    return clf
