"""BraveEnsemble: LSTM + CNN + Random Forest stacked by a logistic regression on out-of-fold output.

The meta-classifier never sees a member's in-sample probabilities: they come from
out-of-fold prediction with folds grouped by trial (`groups=`), or by contiguous blocks of windows
when no groups are given (windows of one trial are contiguous, so at most the trials at a
block edge straddle two folds). With `stack_cv="subject"` the folds are whole subjects
(`subject_ids=`), so the meta-classifier learns how far to trust each member on subjects it
never saw, which is what a cross-subject decoder faces.
Optional members "ts" (tangent space + LR) and "csp" (CSP + LDA) put the two baselines inside
the stack, so that the ensemble has their decision to fall back on.
"""
from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GroupKFold, KFold, StratifiedGroupKFold
from sklearn.utils.validation import check_is_fitted

from brave_sim.decode.models.features import apply_spatial, euclidean_alignment_matrix
from brave_sim.decode.models.forest import RFClassifier
from brave_sim.decode.models.members import KNOWN_MEMBERS, MEMBER_NAMES
from brave_sim.decode.models.nets import CNNClassifier, LSTMClassifier
from brave_sim.progress import tasks_of

STACK_CV = ("trial", "subject")


class BraveEnsemble(ClassifierMixin, BaseEstimator):
    """The BRAVE decoder on windows (n_windows, n_channels, n_samples) in µV.

    members: any subset of brave_sim.decode.models.members.KNOWN_MEMBERS; one member alone is that
        model, unstacked. "ts": OAS covariance -> tangent space -> LR (the TS+LR baseline);
        "csp": CSP (6 components) -> shrinkage LDA (the CSP+LDA baseline); "eegnet": EEGNet-8,2
        (kernel 0.5 s, dropout 0.25); "bplstm": the LSTM on mu/beta log band powers.
    stack_cv: "trial" (default) makes the stacking folds of whole trials (`groups=`);
        "subject" makes them of whole subjects (`subject_ids=`, at least 2), falling back to
        trials when fit gets fewer than two subjects.
    align: "euclidean" re-centres each subject's windows by the inverse square root of its mean
        covariance (no labels needed). Training subjects come from `subject_ids=` in fit
        (else all windows are one subject). At prediction, `align_predict="batch"` estimates
        the matrix from the windows being predicted (one subject per call, or per
        `subject_ids=`), "fitted" reuses the training matrix `alignment_matrix_`.
    augment: "mirror" adds every training window mirrored across the midline (left and right
        hemisphere electrodes swapped, "left" <-> "right" labels swapped; needs ch_names).
        Only training folds are augmented; out-of-fold probabilities come from real windows.
    val_fraction, patience, val_metric: early stopping of the deep members (off at 0.0). Each
        deep member fit (every stacking fold and the final fit) holds out about val_fraction
        of ITS training subjects (`subject_ids=`; trials when fewer than 3 subjects), trains up
        to `epochs` epochs, keeps the best validation epoch's weights ("loss" or
        "balanced_accuracy"), stopping after `patience` epochs without improvement.
        `fit_report_` records the epochs chosen.
    jitter_scale, jitter_noise: training-time augmentation of the deep members' batches
        (off at 0.0): amplitude times U(1 - s, 1 + s) per window, white noise of n times the
        training data's standard deviation.
    """

    def __init__(self, sfreq=125.0, ch_names=None, members=MEMBER_NAMES, align=None,
                 align_predict="batch", augment=None, cv=4, epochs=30, batch_size=64, lstm_hidden=64,
                 cnn_filters=16, dropout=0.5, n_estimators=100, n_csp=4, meta_C=1.0,
                 random_state=0, n_threads=1, stack_cv="trial", val_fraction=0.0, patience=None,
                 val_metric="loss", jitter_scale=0.0, jitter_noise=0.0):
        self.sfreq = sfreq
        self.ch_names = ch_names
        self.members = members
        self.align = align
        self.align_predict = align_predict
        self.augment = augment
        self.cv = cv
        self.epochs = epochs
        self.batch_size = batch_size
        self.lstm_hidden = lstm_hidden
        self.cnn_filters = cnn_filters
        self.dropout = dropout
        self.n_estimators = n_estimators
        self.n_csp = n_csp
        self.meta_C = meta_C
        self.random_state = random_state
        self.n_threads = n_threads
        self.stack_cv = stack_cv
        self.val_fraction = val_fraction
        self.patience = patience
        self.val_metric = val_metric
        self.jitter_scale = jitter_scale
        self.jitter_noise = jitter_noise

    # ------------------------------------------------------------ building blocks
    def make_member(self, name: str):
        """A fresh, unfitted member estimator configured from this ensemble's parameters."""
        kernel = _odd(0.1 * self.sfreq)
        if name == "lstm":
            return LSTMClassifier(hidden=self.lstm_hidden, kernel=kernel,
                                  pool=_odd(0.08 * self.sfreq), stride=max(1, round(0.04 * self.sfreq)),
                                  dropout=min(self.dropout, 0.3), epochs=self.epochs,
                                  batch_size=self.batch_size, random_state=self.random_state,
                                  n_threads=self.n_threads, **self._stopping())
        if name == "cnn":
            return CNNClassifier(n_filters=self.cnn_filters, kernel=kernel,
                                 pool=_odd(0.28 * self.sfreq), stride=max(1, round(0.056 * self.sfreq)),
                                 dropout=self.dropout, epochs=self.epochs,
                                 batch_size=self.batch_size, random_state=self.random_state,
                                 n_threads=self.n_threads, **self._stopping())
        if name == "eegnet":
            from brave_sim.decode.models.eegnet import EEGNetClassifier
            return EEGNetClassifier(kernel_length=2 * max(4, round(0.256 * self.sfreq)),
                                    epochs=self.epochs, batch_size=self.batch_size,
                                    random_state=self.random_state, n_threads=self.n_threads,
                                    **self._stopping())
        if name == "bplstm":
            from brave_sim.decode.models.bandpower_lstm import BandPowerLSTMClassifier
            return BandPowerLSTMClassifier(sfreq=self.sfreq, hidden=self.lstm_hidden,
                                           dropout=min(self.dropout, 0.3), epochs=self.epochs,
                                           batch_size=self.batch_size,
                                           random_state=self.random_state,
                                           n_threads=self.n_threads, **self._stopping())
        if name == "rf":
            return RFClassifier(n_estimators=self.n_estimators, n_csp=self.n_csp,
                                random_state=self.random_state, n_jobs=self.n_threads)
        if name == "ts":
            from brave_sim.decode.models.tangent import TangentSpaceClassifier
            return TangentSpaceClassifier(sfreq=self.sfreq, random_state=self.random_state)
        if name == "csp":
            from brave_sim.decode.models.baselines import CSPLDAClassifier
            return CSPLDAClassifier()
        raise ValueError(f"unknown ensemble member {name!r}; choose from {KNOWN_MEMBERS}")

    def _stopping(self) -> dict:
        return {"val_fraction": self.val_fraction, "patience": self.patience,
                "val_metric": self.val_metric, "jitter_scale": self.jitter_scale,
                "jitter_noise": self.jitter_noise}

    def _check_X(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 3:
            raise ValueError(f"expected windows shaped (n_windows, n_channels, n_samples), got {X.shape}")
        if self.ch_names is not None and X.shape[1] != len(self.ch_names):
            raise ValueError(f"windows have {X.shape[1]} channels but ch_names lists {len(self.ch_names)}")
        return X

    def _aligned(self, X: np.ndarray, subject_ids, matrix=None) -> np.ndarray:
        if self.align is None:
            return X
        if self.align != "euclidean":
            raise ValueError(f"align must be 'euclidean' or None, not {self.align!r}")
        if matrix is not None:
            return apply_spatial(matrix, X)
        ids = np.zeros(len(X)) if subject_ids is None else np.asarray(subject_ids)
        out = np.empty_like(X)
        for s in np.unique(ids):
            sel = ids == s
            out[sel] = apply_spatial(euclidean_alignment_matrix(X[sel]), X[sel])
        return out

    # ------------------------------------------------------------ sklearn API
    def fit(self, X, y, groups=None, subject_ids=None, progress=None):
        """Fit members on all windows and the meta-classifier on their out-of-fold output.

        groups: trial id of each window (windows of one trial stay in one stacking fold).
        subject_ids: subject of each window, for per-subject alignment.
        progress: a brave_sim.progress.Progress counting the member fits (None: silent).
        """
        X = self._check_X(X)
        y = np.asarray(y)
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError("training needs windows of at least two classes")
        names = tuple(self.members)
        for name in names:
            self.make_member(name)  # validates the names before any work
        self.n_channels_, self.n_samples_ = X.shape[1], X.shape[2]
        self.alignment_matrix_ = (euclidean_alignment_matrix(X) if self.align
                                  else np.eye(X.shape[1]))
        Xa = self._aligned(X, subject_ids)
        self.meta_ = None
        if self.stack_cv not in STACK_CV:
            raise ValueError(f"stack_cv must be one of {STACK_CV}, not {self.stack_cv!r}")
        if len(names) > 1:
            if (self.stack_cv == "subject" and subject_ids is not None
                    and len(np.unique(subject_ids)) >= 2):
                subjects = np.asarray(subject_ids)
                folds = list(GroupKFold(n_splits=min(self.cv, len(np.unique(subjects)))).split(
                    Xa, y, subjects))
                self.stack_groups_ = "subject"
            else:
                folds = list(self._splitter(groups, y).split(Xa, y, groups))
                self.stack_groups_ = "trial" if groups is not None else "blocks"
            self.stack_fold_ = np.full(len(y), -1)
            for k, (_, test) in enumerate(folds):
                self.stack_fold_[test] = k
            self.fit_report_ = {"out_of_fold": {}}
            task = tasks_of(progress).task(len(names) * (len(folds) + 1), "ensemble")
            oof = [self._out_of_fold(n, Xa, y, folds, groups, subject_ids, task) for n in names]
            self.oof_probabilities_ = np.concatenate(oof, axis=1)
            self.meta_ = LogisticRegression(C=self.meta_C, max_iter=2000).fit(
                self.oof_probabilities_, y)
        else:
            self.fit_report_ = {}
            task = tasks_of(progress).task(len(names), "ensemble")
        self.members_ = {}
        for n in names:
            task.update(f"fitting {n} on all training windows")
            self.members_[n] = self._fit_member(n, Xa, y, groups, subject_ids)
            task.advance()
        task.close()
        self.fit_report_["final"] = {n: m.training_report() for n, m in self.members_.items()
                                     if hasattr(m, "training_report")}
        return self

    def _fit_member(self, name, X, y, groups=None, subject_ids=None):
        """A fresh member fitted on (augmented) windows; deep members also get the trial and
        subject ids, which their early stopping needs to hold out whole units."""
        member = self.make_member(name)
        X, y, groups, subject_ids = self._augmented(X, y, groups, subject_ids)
        if hasattr(member, "training_report"):
            return member.fit(X, y, groups=groups, subject_ids=subject_ids)
        return member.fit(X, y)

    def _out_of_fold(self, name, X, y, folds, groups=None, subject_ids=None, task=None) -> np.ndarray:
        """Probabilities of each window from a member that never saw its trial."""
        out = np.zeros((len(y), len(self.classes_)))
        reports = []
        task = task or tasks_of(None).task()
        for i, (train, test) in enumerate(folds):
            task.update(f"fitting {name}, stacking fold {i + 1}/{len(folds)}")
            member = self._fit_member(name, X[train], y[train],
                                      None if groups is None else np.asarray(groups)[train],
                                      None if subject_ids is None else np.asarray(subject_ids)[train])
            cols = np.searchsorted(self.classes_, member.classes_)
            out[np.ix_(test, cols)] = member.predict_proba(X[test])
            if hasattr(member, "training_report"):
                rep = member.training_report()
                reports.append({k: rep[k] for k in ("best_epoch", "epochs_run") if k in rep})
            task.advance()
        if reports:
            self.fit_report_["out_of_fold"][name] = reports
        return out

    def _augmented(self, X, y, groups=None, subject_ids=None):
        """Training windows plus their mirror images (augment="mirror"); ids follow the copies."""
        if self.augment is None:
            return X, y, groups, subject_ids
        if self.augment != "mirror":
            raise ValueError(f"augment must be 'mirror' or None, not {self.augment!r}")
        if self.ch_names is None:
            raise ValueError("augment='mirror' needs ch_names to know which electrodes mirror")
        perm = mirror_permutation(self.ch_names)
        swap = {"left": "right", "right": "left"}
        y_m = np.asarray([swap.get(str(v), v) for v in y], dtype=y.dtype)
        twice = (lambda ids: None if ids is None else np.concatenate([ids, ids]))
        return np.concatenate([X, X[:, perm]]), np.concatenate([y, y_m]), twice(groups), twice(subject_ids)

    def _splitter(self, groups, y):
        if groups is not None:
            n_groups = len(np.unique(groups))
            return StratifiedGroupKFold(n_splits=min(self.cv, n_groups))
        return KFold(n_splits=min(self.cv, len(y)), shuffle=False)

    def member_probabilities(self, X_prepared: np.ndarray) -> np.ndarray:
        """Concatenated class probabilities of every member, on already aligned windows."""
        check_is_fitted(self, "members_")
        return np.concatenate([m.predict_proba(X_prepared) for m in self.members_.values()], axis=1)

    def combine(self, member_proba: np.ndarray) -> np.ndarray:
        """Meta-classifier output from member probabilities (identity for one member)."""
        if self.meta_ is None:
            return member_proba
        return self.meta_.predict_proba(member_proba)

    def predict_proba(self, X, subject_ids=None) -> np.ndarray:
        check_is_fitted(self, "members_")
        X = self._check_X(X)
        matrix = self.alignment_matrix_ if self.align_predict == "fitted" else None
        return self.combine(self.member_probabilities(self._aligned(X, subject_ids, matrix)))

    def predict(self, X, subject_ids=None) -> np.ndarray:
        return self.classes_[self.predict_proba(X, subject_ids).argmax(axis=1)]

    def transform(self, X, subject_ids=None) -> np.ndarray:
        """Each member's penultimate features side by side (see `member_features`)."""
        return np.concatenate(list(self.member_features(X, subject_ids).values()), axis=1)

    def member_features(self, X, subject_ids=None) -> dict[str, np.ndarray]:
        """{member: penultimate features}: LSTM last hidden state, CNN log-power map, RF inputs."""
        check_is_fitted(self, "members_")
        X = self._check_X(X)
        matrix = self.alignment_matrix_ if self.align_predict == "fitted" else None
        Xa = self._aligned(X, subject_ids, matrix)
        return {n: m.transform(Xa) for n, m in self.members_.items()}


def mirror_permutation(ch_names) -> np.ndarray:
    """Channel order of the midline mirror image: odd 10-20 numbers (left) <-> even (right)."""
    import re

    names = [str(c) for c in ch_names]
    lower = {n.lower(): i for i, n in enumerate(names)}
    perm = []
    for n in names:
        m = re.fullmatch(r"([A-Za-z]+)(\d+)", n)
        if m is None:  # midline (Cz, Fz...) maps to itself
            perm.append(lower[n.lower()])
            continue
        k = int(m.group(2))
        twin = f"{m.group(1)}{k + 1 if k % 2 else k - 1}".lower()
        if twin not in lower:
            raise ValueError(f"channel {n} has no mirror twin among {names}")
        perm.append(lower[twin])
    return np.asarray(perm)


def _odd(x: float) -> int:
    n = max(3, int(round(x)))
    return n if n % 2 else n + 1
