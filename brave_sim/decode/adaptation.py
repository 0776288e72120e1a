"""Session adaptation from the user's own corrections: the decoder learns during the session.

The bundle is a cross-subject model; a new user's EEG differs (anatomy, rhythm amplitudes), so
its output is biased per person. `SessionAdapter` corrects it with what the session itself
gives, and nothing else (never the true intent):

- unsupervised: a running mean and variance of each window's band-power features (the
  log-variance of every channel of the filtered, ICA-cleaned window), so the features are
  re-centred on this user's own EEG as it streams in (Euclidean re-centring in feature space);
- supervised: every "yes" labels the judged window with the decoded class, every "no" with
  "not the decoded class" (a partial label: a rejected "left" may have been rest or right). A
  residual logistic model on the re-centred features is refitted on all labels so far:
  logits = log p_bundle + W·z + b, with W, b pulled to 0 by an L2 prior, so with no labels the
  bundle's output is unchanged and its weight shrinks only as labels accumulate.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from scipy.special import softmax as _softmax

#: Floor of a probability before its log (the bundle may say 0 for a class).
_EPS = 1e-6


def band_power_features(window: np.ndarray) -> np.ndarray:
    """log-variance of each channel of one (n_channels, n_samples) band-passed window."""
    w = np.asarray(window, dtype=np.float64)
    return np.log(np.maximum(w.var(axis=-1), 1e-12))


FEATURE_KINDS = ("bandpower", "output", "both")
RULES = ("residual", "gate")


class SessionAdapter:
    """Per-session residual correction of a decoder's class probabilities (see module doc).

    classes: the decoder's class names; idle_classes: those that mean "no movement".
    l2: strength of the prior that keeps the correction at 0 (in units of labels).
    halflife: windows over which the running feature statistics forget (decisions).
    min_labels: labels needed before the first refit (fewer: the bundle alone).
    min_each: confirmations and rejections each needed before the first refit. Verdicts come
        only for windows the decoder called a movement, and rejections alone teach only
        "move less" (measured: the decoder then hardly moves at all, docs/results/adaptation).
    features: "bandpower", "output" (the bundle's log-probabilities) or "both".
    rule: "residual" (the correction above) or "gate" (a per-class model of P(yes) that holds
        a decoded movement still where this session's verdicts say it is likely wrong).
    balance: unsupervised prior re-centring of the output: the bundle's log-probabilities
        minus the log of their running session mean, so that on average over the session the
        classes are as balanced as in training (the bundles are trained on equal numbers of
        trials per class). A subject the bundle reads as always idle gets its movements back;
        the HITL corrections cancel the extra wrong ones.
    balance_strength: the fraction of that shift applied (1: all the way to balanced).
    """

    def __init__(self, classes, l2: float = 30.0, halflife: float = 600.0, min_labels: int = 3,
                 warmup: int = 30, features: str = "both", bias: bool = True,
                 rule: str = "residual", gate_threshold: float = 0.4, balance: bool = True,
                 min_each: int = 5, balance_strength: float = 1.0):
        if features not in FEATURE_KINDS:
            raise ValueError(f"features must be one of {FEATURE_KINDS}, not {features!r}")
        if rule not in RULES:
            raise ValueError(f"rule must be one of {RULES}, not {rule!r}")
        self.rule = rule
        self.balance = bool(balance)
        self.min_each = int(min_each)
        if not 0.0 <= balance_strength <= 1.0:
            raise ValueError(f"balance_strength must lie in [0, 1], not {balance_strength}")
        self.balance_strength = float(balance_strength)
        self._mean_proba: np.ndarray | None = None
        self.gate_threshold = float(gate_threshold)
        self._gates: dict[int, tuple[np.ndarray, float]] = {}
        self.classes = [str(c) for c in classes]
        self.features = features
        self.bias = bool(bias)
        self.l2 = float(l2)
        self.halflife = float(halflife)
        self.min_labels = int(min_labels)
        self.warmup = int(warmup)
        self.n_seen = 0
        self._mean: np.ndarray | None = None
        self._var: np.ndarray | None = None
        self._z: list[np.ndarray] = []      # re-centred features of the labelled windows
        self._base: list[np.ndarray] = []   # their bundle log-probabilities
        self._label: list[int] = []
        self._accepted: list[bool] = []
        self.W: np.ndarray | None = None    # (n_classes, n_features)
        self.b: np.ndarray | None = None

    @property
    def n_labels(self) -> int:
        return len(self._label)

    def features_of(self, window: np.ndarray, proba: np.ndarray) -> np.ndarray:
        """What the correction looks at: band powers, the bundle's log-probabilities, or both."""
        parts = []
        if self.features in ("bandpower", "both"):
            parts.append(band_power_features(window))
        if self.features in ("output", "both"):
            parts.append(np.log(np.maximum(np.asarray(proba, float), _EPS)))
        return np.concatenate(parts)

    # ------------------------------------------------------------ unsupervised
    def observe(self, features: np.ndarray) -> None:
        """A window the decoder decided on joins the running feature statistics."""
        f = np.asarray(features, float)
        if self._mean is None:
            self._mean, self._var = f.copy(), np.ones_like(f)
            self.n_seen = 1
            return
        self.n_seen += 1
        a = self._step()
        d = f - self._mean
        self._mean = self._mean + a * d
        self._var = (1 - a) * (self._var + a * d * d)

    def _step(self) -> float:
        """Weight of the newest window: a plain average until the half-life, then forgetting."""
        return max(1.0 / max(self.n_seen, 1), 1.0 - 0.5 ** (1.0 / self.halflife))

    def observe_output(self, proba: np.ndarray) -> None:
        """The bundle's output joins its running mean (for `balance`), at the features' pace."""
        p = np.asarray(proba, float)
        if self._mean_proba is None:
            self._mean_proba = p.copy()
            return
        a = self._step()
        self._mean_proba = self._mean_proba + a * (p - self._mean_proba)

    def balanced(self, proba: np.ndarray) -> np.ndarray:
        """balance=True: the output re-centred so that its session mean is uniform over the
        classes (an unsupervised prior shift: a subject the bundle reads as always idle, or
        always moving, gets its classes back), once `warmup` windows were seen."""
        p = np.asarray(proba, float)
        if not self.balance or self._mean_proba is None or self.n_seen < self.warmup:
            return p
        return _softmax(np.log(np.maximum(p, _EPS))
                        - self.balance_strength * np.log(np.maximum(self._mean_proba, _EPS)))

    def recentred(self, features: np.ndarray) -> np.ndarray:
        f = np.asarray(features, float)
        if self._mean is None:
            return np.zeros_like(f)
        return (f - self._mean) / np.sqrt(np.maximum(self._var, 1e-6))

    # ------------------------------------------------------------ output
    def adjust(self, proba: np.ndarray, features: np.ndarray) -> np.ndarray:
        """The bundle's probabilities with this session's correction applied."""
        proba = self.balanced(proba)
        if self.W is None or self.rule != "residual":
            return proba
        z = self.recentred(features)
        return _softmax(np.log(np.maximum(proba, _EPS)) + self.W @ z + self.b)

    # ------------------------------------------------------------ supervised
    def add(self, proba: np.ndarray, features: np.ndarray, label: str, accepted: bool) -> bool:
        """One labelled window: `label` confirmed (accepted) or rejected; refits. True: refitted."""
        if label not in self.classes:
            raise ValueError(f"label {label!r} is not one of {self.classes}")
        self._z.append(self.recentred(features))
        self._base.append(np.log(np.maximum(self.balanced(proba), _EPS)))
        self._label.append(self.classes.index(label))
        self._accepted.append(bool(accepted))
        if self.n_seen < self.warmup:
            return False
        if self.rule == "gate":
            return self._fit_gate(self.classes.index(label))
        n_yes = sum(self._accepted)
        if self.n_labels < self.min_labels or min(n_yes, self.n_labels - n_yes) < self.min_each:
            return False  # one kind of verdict alone only says "more idle" (or "less"): wait
        self._fit()
        return True

    # ------------------------------------------------------------ gate rule
    def veto(self, label: str, features: np.ndarray) -> bool:
        """Gate rule: True when this session's verdicts say a decoded `label` here is likely
        wrong (P(right) < gate_threshold), so the decoder holds still instead."""
        gate = self._gates.get(self.classes.index(label)) if label in self.classes else None
        if gate is None:
            return False
        w, a = gate
        return _sigmoid(float(w @ self.recentred(features)) + a) < self.gate_threshold

    def _fit_gate(self, k: int) -> bool:
        """P(the user says yes | decoded class k, features): L2 logistic on k's verdicts."""
        sel = [i for i, lab in enumerate(self._label) if lab == k]
        if len(sel) < self.min_labels:
            return False
        Z = np.asarray([self._z[i] for i in sel])
        t = np.asarray([float(self._accepted[i]) for i in sel])
        D = Z.shape[1]

        def loss(theta):
            w, a = theta[:D], theta[D]
            p = np.clip(_sigmoid(Z @ w + a), _EPS, 1 - _EPS)
            value = -np.sum(t * np.log(p) + (1 - t) * np.log(1 - p)) + 0.5 * self.l2 * (w @ w + a * a)
            g = p - t
            return value, np.concatenate([Z.T @ g + self.l2 * w, [g.sum() + self.l2 * a]])

        res = minimize(loss, np.zeros(D + 1), jac=True, method="L-BFGS-B", options={"maxiter": 100})
        self._gates[k] = (res.x[:D], float(res.x[D]))
        return True

    def _fit(self) -> None:
        Z = np.asarray(self._z)
        Z0 = np.asarray(self._base)
        y = np.asarray(self._label)
        acc = np.asarray(self._accepted)
        K, D = len(self.classes), Z.shape[1]
        rows = np.arange(len(y))
        onehot = np.zeros((len(y), K))
        onehot[rows, y] = 1.0

        def loss(theta):
            W, b = theta[:K * D].reshape(K, D), theta[K * D:]
            logits = Z0 + Z @ W.T + b
            logits -= logits.max(axis=1, keepdims=True)
            P = np.exp(logits)
            P /= P.sum(axis=1, keepdims=True)
            py = np.clip(P[rows, y], _EPS, 1 - _EPS)
            # yes: -log p_y; no: -log(1 - p_y)
            value = np.where(acc, -np.log(py), -np.log1p(-py)).sum()
            # d/dlogits: yes: P - onehot; no: (p_y / (1 - p_y)) * (onehot - P)... with P scaled
            r = py / (1 - py)
            G = np.where(acc[:, None], P - onehot, r[:, None] * (onehot - P))
            gW = G.T @ Z + self.l2 * W
            gb = (G.sum(axis=0) + self.l2 * b) if self.bias else np.zeros(K)
            value += 0.5 * self.l2 * (np.sum(W * W) + np.sum(b * b))
            return value, np.concatenate([gW.ravel(), gb])

        start = np.zeros(K * D + K) if self.W is None else np.concatenate([self.W.ravel(), self.b])
        res = minimize(loss, start, jac=True, method="L-BFGS-B", options={"maxiter": 100})
        self.W, self.b = res.x[:K * D].reshape(K, D), res.x[K * D:]


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-np.clip(x, -50, 50)))

