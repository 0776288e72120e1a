"""The two neural members of the ensemble (torch), each wrapped as a scikit-learn classifier.

Both take windows (n_windows, n_channels, n_samples) in µV. They are small on purpose: the
decoder runs on one CPU thread inside a 15 Hz loop and must later fit a low-power board.
"""
from __future__ import annotations

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted
from torch import nn

from brave_sim.errors import InputError, WindowTooShort

#: What early stopping watches on the validation units.
VAL_METRICS = ("loss", "balanced_accuracy")


# ---------------------------------------------------------------- modules
class ShallowCNN(nn.Module):
    """Temporal conv -> spatial conv -> square -> average pool -> log -> dropout -> linear.

    The ShallowConvNet shape (Schirrmeister 2017): the learned filters act like a filter-bank
    CSP, which is what motor imagery needs, at a few thousand weights.
    """

    def __init__(self, n_channels: int, n_samples: int, n_classes: int, n_filters: int = 16,
                 kernel: int = 13, pool: int = 35, stride: int = 7, dropout: float = 0.5):
        super().__init__()
        self.register_buffer("scale", torch.ones(()))
        self.temporal = nn.Conv2d(1, n_filters, (1, kernel), bias=False)
        self.spatial = nn.Conv2d(n_filters, n_filters, (n_channels, 1), bias=False)
        self.norm = nn.BatchNorm2d(n_filters)
        self.pool = nn.AvgPool2d((1, pool), (1, stride))
        self.dropout = nn.Dropout(dropout)
        n_out = (n_samples - kernel + 1 - pool) // stride + 1
        if n_out < 1:
            raise WindowTooShort(f"windows of {n_samples} samples are too short for the CNN; use a longer --window.")
        self.head = nn.Linear(n_filters * n_out, n_classes)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        x = (x * self.scale).unsqueeze(1)
        x = self.norm(self.spatial(self.temporal(x)))
        x = self.pool(x * x)
        return torch.log(torch.clamp(x, min=1e-6)).flatten(1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.dropout(self.features(x)))


class PowerLSTM(nn.Module):
    """Learned spatio-temporal filters -> log-power envelope sequence -> LSTM -> linear.

    An LSTM on 150 raw samples learns slowly and overfits; a short conv front-end turns the
    window into a sequence of band-power vectors, whose evolution the LSTM (64 units) reads.
    """

    def __init__(self, n_channels: int, n_classes: int, hidden: int = 64, n_filters: int = 16,
                 kernel: int = 13, pool: int = 10, stride: int = 5, dropout: float = 0.3):
        super().__init__()
        self.register_buffer("scale", torch.ones(()))
        self.frontend = nn.Conv1d(n_channels, n_filters, kernel, bias=False)
        self.norm = nn.BatchNorm1d(n_filters)
        self.pool = nn.AvgPool1d(pool, stride)
        self.lstm = nn.LSTM(n_filters, hidden, batch_first=True)
        self.dropout = nn.Dropout(dropout)
        self.head = nn.Linear(hidden, n_classes)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        x = self.norm(self.frontend(x * self.scale))
        x = torch.log(torch.clamp(self.pool(x * x), min=1e-6))
        out, _ = self.lstm(x.transpose(1, 2))
        return out[:, -1, :]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.dropout(self.features(x)))


# ---------------------------------------------------------------- estimators
class _TorchWindowClassifier(ClassifierMixin, BaseEstimator):
    """Shared fit/predict for the torch members; subclasses only say how to build the module."""

    def _build(self, n_channels: int, n_samples: int, n_classes: int) -> nn.Module:
        raise NotImplementedError

    def _keep(self, params: dict) -> None:
        """Store __init__'s arguments unchanged (scikit-learn's rule): `self._keep(locals())`."""
        for name, value in params.items():
            if name not in ("self", "__class__"):
                setattr(self, name, value)

    def fit(self, X, y, groups=None, subject_ids=None):
        """Train for `epochs` epochs, or, with `val_fraction` > 0, early-stop on held-out units.

        Early stopping holds out about `val_fraction` of the training SUBJECTS (`subject_ids`,
        when there are at least 3), else of the trials (`groups`), else of contiguous blocks
        of windows; trains up to `epochs` epochs and keeps the weights of the best validation
        epoch (`val_metric`: "loss" or "balanced_accuracy"), stopping after `patience` epochs
        without improvement. Nothing is refitted on the held-out units afterwards.
        """
        X = _as_windows(X)
        self.classes_, y_idx = np.unique(np.asarray(y), return_inverse=True)
        self.n_channels_, self.n_samples_ = X.shape[1], X.shape[2]
        if self.val_metric not in VAL_METRICS:
            raise ValueError(f"val_metric must be one of {VAL_METRICS}, not {self.val_metric!r}")
        if not 0.0 <= float(self.val_fraction) < 1.0:
            raise ValueError(f"val_fraction must be in [0, 1), not {self.val_fraction!r}")
        val = None
        if self.val_fraction > 0:
            val, self.val_by_, self.val_units_ = validation_split(
                y_idx, groups, subject_ids, self.val_fraction, self.random_state)
        threads = torch.get_num_threads()
        torch.set_num_threads(self.n_threads)
        try:
            torch.manual_seed(self.random_state)
            module = self._build(X.shape[1], X.shape[2], len(self.classes_))
            module.scale.fill_(1.0 / max(float((X if val is None else X[~val]).std()), 1e-12))
            jitter = (float(self.jitter_scale), float(self.jitter_noise))
            if val is None:
                self.module_ = _train(module, X, y_idx, self.epochs, self.batch_size, self.lr,
                                      self.weight_decay, self.random_state, jitter=jitter)
                self.best_epoch_ = self.epochs_run_ = int(self.epochs)
            else:
                self.module_, self.val_curve_ = _train(
                    module, X[~val], y_idx[~val], self.epochs, self.batch_size, self.lr,
                    self.weight_decay, self.random_state, val=(X[val], y_idx[val]),
                    patience=self.patience, val_metric=self.val_metric, jitter=jitter)
                self.epochs_run_ = len(self.val_curve_)
                self.best_epoch_ = _best_epoch(self.val_curve_, self.val_metric)
        finally:
            torch.set_num_threads(threads)
        return self

    def training_report(self) -> dict:
        """What training chose (for results.json): epochs run, best epoch, validation units."""
        check_is_fitted(self, "module_")
        report = {"best_epoch": int(self.best_epoch_), "epochs_run": int(self.epochs_run_),
                  "max_epochs": int(self.epochs)}
        if getattr(self, "val_curve_", None) is not None and self.val_fraction > 0:
            report.update(val_by=self.val_by_, val_units=[str(u) for u in self.val_units_],
                          val_metric=self.val_metric,
                          best_val=self.val_curve_[self.best_epoch_ - 1][self.val_metric])
        return report

    def _run(self, X, fn):
        check_is_fitted(self, "module_")
        X = _as_windows(X)
        threads = torch.get_num_threads()
        torch.set_num_threads(self.n_threads)
        try:
            self.module_.eval()
            with torch.inference_mode():
                out = _batched(fn, X)
        finally:
            torch.set_num_threads(threads)
        return out.numpy().astype(np.float64)

    def predict_proba(self, X) -> np.ndarray:
        return self._run(X, lambda x: torch.softmax(self.module_(x), dim=1))

    def predict(self, X) -> np.ndarray:
        return self.classes_[self.predict_proba(X).argmax(axis=1)]

    def transform(self, X) -> np.ndarray:
        """Penultimate-layer features (for t-SNE plots)."""
        return self._run(X, self.module_.features)


class CNNClassifier(_TorchWindowClassifier):
    """The ensemble's convolutional member (ShallowCNN) as a scikit-learn classifier."""

    def __init__(self, n_filters=16, kernel=13, pool=35, stride=7, dropout=0.5, epochs=30,
                 batch_size=64, lr=1e-3, weight_decay=1e-3, random_state=0, n_threads=1,
                 val_fraction=0.0, patience=None, val_metric="loss", jitter_scale=0.0,
                 jitter_noise=0.0):
        self.n_filters = n_filters
        self.kernel = kernel
        self.pool = pool
        self.stride = stride
        self.dropout = dropout
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.random_state = random_state
        self.n_threads = n_threads
        self.val_fraction = val_fraction
        self.patience = patience
        self.val_metric = val_metric
        self.jitter_scale = jitter_scale
        self.jitter_noise = jitter_noise

    def _build(self, n_channels, n_samples, n_classes):
        return ShallowCNN(n_channels, n_samples, n_classes, self.n_filters, self.kernel,
                          min(self.pool, n_samples - self.kernel + 1), self.stride, self.dropout)


class LSTMClassifier(_TorchWindowClassifier):
    """The ensemble's recurrent member (PowerLSTM, 64 hidden units) as a scikit-learn classifier."""

    def __init__(self, hidden=64, n_filters=16, kernel=13, pool=10, stride=5, dropout=0.3,
                 epochs=30, batch_size=64, lr=2e-3, weight_decay=1e-3, random_state=0,
                 n_threads=1, val_fraction=0.0, patience=None, val_metric="loss",
                 jitter_scale=0.0, jitter_noise=0.0):
        self.hidden = hidden
        self.n_filters = n_filters
        self.kernel = kernel
        self.pool = pool
        self.stride = stride
        self.dropout = dropout
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.random_state = random_state
        self.n_threads = n_threads
        self.val_fraction = val_fraction
        self.patience = patience
        self.val_metric = val_metric
        self.jitter_scale = jitter_scale
        self.jitter_noise = jitter_noise

    def _build(self, n_channels, n_samples, n_classes):
        return PowerLSTM(n_channels, n_classes, self.hidden, self.n_filters, self.kernel,
                         self.pool, self.stride, self.dropout)


# ---------------------------------------------------------------- helpers
def _as_windows(X) -> np.ndarray:
    X = np.asarray(X, dtype=np.float32)
    if X.ndim != 3:
        raise ValueError(f"expected windows shaped (n_windows, n_channels, n_samples), got {X.shape}")
    return np.ascontiguousarray(X)


def _batched(fn, X: np.ndarray, size: int = 512) -> torch.Tensor:
    """fn over X in batches of `size` windows (bounded memory for long evaluations), concatenated."""
    return torch.cat([fn(torch.from_numpy(X[i:i + size])) for i in range(0, len(X), size)])


def validation_split(y: np.ndarray, groups=None, subject_ids=None, fraction: float = 0.2,
                     seed: int = 0):
    """(mask of validation windows, "subject"|"trial"|"block", held-out unit ids).

    Whole units go to validation: subjects when at least 3 are given (a cross-subject
    decoder must stop on subjects it never trained on), else trials, else blocks of 20
    contiguous windows. The draw is seeded and retried until both sides hold every class.
    """
    n = len(y)
    if subject_ids is not None and len(np.unique(subject_ids)) >= 3:
        units, by = np.asarray(subject_ids), "subject"
    elif groups is not None and len(np.unique(groups)) >= 3:
        units, by = np.asarray(groups), "trial"
    else:
        units, by = np.arange(n) // 20, "block"
    unique = np.unique(units)
    if len(unique) < 2:
        raise InputError("early stopping needs at least two subjects, trials or window blocks to hold some out; "
                         "give more data or --val-fraction 0.")
    n_val = min(len(unique) - 1, max(1, int(round(fraction * len(unique)))))
    rng = np.random.default_rng(seed)
    n_classes = len(np.unique(y))
    for _ in range(50):
        held = rng.permutation(unique)[:n_val]
        val = np.isin(units, held)
        if len(np.unique(y[val])) == n_classes and len(np.unique(y[~val])) == n_classes:
            return val, by, np.sort(held)
    raise InputError("early stopping could not hold out validation data that contains every class; "
                     "give more data or --val-fraction 0.")


def _best_epoch(curve: list[dict], metric: str) -> int:
    """1-based epoch of the best validation score (lowest loss / highest balanced accuracy;
    the earliest on ties)."""
    values = np.array([c[metric] for c in curve])
    return int(np.argmin(values) if metric == "loss" else np.argmax(values)) + 1


def _validate(module: nn.Module, X: np.ndarray, y: np.ndarray, loss_fn) -> dict:
    from sklearn.metrics import balanced_accuracy_score

    module.eval()
    with torch.inference_mode():
        logits = _batched(module, X)
        loss = float(loss_fn(logits, torch.from_numpy(y.astype(np.int64))))
    module.train()
    pred = logits.argmax(1).numpy()
    return {"loss": loss, "balanced_accuracy": float(balanced_accuracy_score(y, pred))}


def _train(module: nn.Module, X: np.ndarray, y: np.ndarray, epochs: int, batch_size: int,
           lr: float, weight_decay: float, seed: int, val=None, patience=None,
           val_metric: str = "loss", jitter=(0.0, 0.0)):
    """Plain AdamW with a cosine schedule; class-balanced loss; deterministic for a seed.

    With `val=(X_val, y_val)`: scores every epoch on it, stops after `patience` epochs without
    improvement (None: never), restores the best epoch's weights and returns
    (module, per-epoch validation scores).
    `jitter=(scale, noise)`: training-time augmentation of each batch (0, 0: none, and no random
    draw): every window's amplitude times U(1 - scale, 1 + scale), plus white noise of `noise`
    times the training data's standard deviation. Validation windows are never jittered."""
    xt, yt = torch.from_numpy(X), torch.from_numpy(y.astype(np.int64))
    counts = np.bincount(y, minlength=int(y.max()) + 1).astype(np.float32)
    weight = torch.from_numpy(counts.sum() / np.maximum(counts, 1) / len(counts))
    loss_fn = nn.CrossEntropyLoss(weight=weight)
    opt = torch.optim.AdamW(module.parameters(), lr=lr, weight_decay=weight_decay)
    steps = max(1, epochs * int(np.ceil(len(X) / batch_size)))
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    gen = torch.Generator().manual_seed(int(seed))
    x_std = float(xt.std()) if jitter[1] > 0 else 0.0
    curve: list[dict] = []
    best_state, since_best = None, 0
    module.train()
    for _ in range(epochs):
        order = torch.randperm(len(X), generator=gen)
        for i in range(0, len(X), batch_size):
            idx = order[i:i + batch_size]
            if len(idx) < 2:  # batch norm needs two samples
                continue
            xb = xt[idx]
            if jitter[0] > 0:
                xb = xb * (1 + jitter[0] * (2 * torch.rand(len(idx), 1, 1, generator=gen) - 1))
            if jitter[1] > 0:
                xb = xb + jitter[1] * x_std * torch.randn(xb.shape, generator=gen)
            opt.zero_grad()
            loss_fn(module(xb), yt[idx]).backward()
            opt.step()
            sched.step()
        if val is None:
            continue
        curve.append(_validate(module, val[0], val[1], loss_fn))
        if _best_epoch(curve, val_metric) == len(curve):
            best_state = {k: v.detach().clone() for k, v in module.state_dict().items()}
            since_best = 0
        else:
            since_best += 1
            if patience is not None and since_best >= patience:
                break
    module.eval()
    if val is None:
        return module
    module.load_state_dict(best_state)
    return module, curve
