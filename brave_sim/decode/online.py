"""The decoder inside the loop: chunks in, one Decision per decision tick out.

Chunks arrive band-pass/notch filtered in µV; the ICA cleaning matrix is applied per chunk and
the result kept in a ring buffer of one window. At the decision rate (15 Hz by default, up to
one per new sample) the window goes through the ensemble (onnxruntime or the Python path), and
a Schmitt trigger on the probabilities picks the action: entering a movement class needs
p >= threshold + hysteresis, keeping it needs p >= threshold - hysteresis, so the arm does not
chatter around the threshold. A chunk with faults (NaN, railed channels...) makes the output
idle until a whole window of good samples has flowed in again.

Optional evidence accumulation (`smoothing_s`, 0 = off): the class probabilities the trigger
sees are the average of the last `smoothing_s` seconds of decisions (boxcar, or exponential
with that time constant; causal), so a single window that looks like a movement at rest does
not move the arm, while sustained imagery still does (a little later). It sits before the
threshold / hysteresis, so every caller gets the same; a fault restarts the average.
"""
from __future__ import annotations

import time
from collections import deque
from pathlib import Path

import numpy as np

from brave_sim.decode.adaptation import SessionAdapter
from brave_sim.decode.models.features import inverse_sqrt, window_covariances
from brave_sim.interfaces import ACTION_OF_CLASS, Chunk, Decision


def _softmax(x: np.ndarray, axis=None) -> np.ndarray:
    """scipy.special.softmax's arithmetic, step for step (same bits), without its array-API dispatch."""
    x = np.asarray(x)
    shifted = np.exp(x - np.max(x, axis=axis, keepdims=True))
    return shifted / np.sum(shifted, axis=axis, keepdims=True)


IDLE_CLASSES = ("idle", "rest")
ADAPTATIONS = (None, "meta", "recentre", "session")
SMOOTHINGS = ("boxcar", "exponential")


def schmitt_label(proba, classes: list, current: str, threshold: float, hysteresis: float) -> str:
    """The trigger on the class probabilities: enter a movement class at p >= threshold +
    hysteresis, keep the current one while its p >= threshold - hysteresis, else idle."""
    best = int(np.argmax(proba))
    if classes[best] not in IDLE_CLASSES and proba[best] >= threshold + hysteresis:
        return classes[best]
    if current in classes and current not in IDLE_CLASSES \
            and proba[classes.index(current)] >= threshold - hysteresis:
        return current  # hold the current movement
    return "idle"


class OnlineDecoder:
    """Stream decoder around a fitted BraveEnsemble (or an OnnxEnsemble engine).

    adaptation: None, "meta" (labelled corrections nudge the meta-classifier by one gradient
    step each), "recentre" (unsupervised: the alignment follows the running mean covariance
    of the decided windows; needs a model trained with align="euclidean") or "session"
    (brave_sim.decode.adaptation.SessionAdapter: band-power features re-centred on the
    session's own EEG, and a residual logistic correction of the output refitted on every
    confirmation / rejection; works with any bundle). `session_options` go to SessionAdapter.
    smoothing_s > 0: the trigger sees the probabilities averaged over the last smoothing_s
    seconds of decisions (`smoothing_kind` "boxcar" or "exponential", time constant
    smoothing_s); the Decision carries those averaged probabilities.
    """

    def __init__(self, model, ica_matrix=None, sfreq: float = 125.0, window: int = 150,
                 decision_rate_hz: float | None = 15.0, threshold: float = 0.5,
                 hysteresis: float = 0.1, adaptation: str | None = None, engine=None,
                 meta_learning_rate: float = 0.05, recentre_halflife: float = 150.0,
                 session_options: dict | None = None, smoothing_s: float = 0.0,
                 smoothing_kind: str = "boxcar"):
        if adaptation not in ADAPTATIONS:
            raise ValueError(f"adaptation must be one of {ADAPTATIONS}, not {adaptation!r}")
        if adaptation == "recentre" and getattr(model, "align", None) != "euclidean":
            raise ValueError("recentre adaptation needs a model trained with align='euclidean'")
        if not 0 <= hysteresis < threshold <= 1:
            raise ValueError("need 0 <= hysteresis < threshold <= 1")
        if not smoothing_s >= 0:
            raise ValueError("smoothing_s must be >= 0 (seconds)")
        if smoothing_kind not in SMOOTHINGS:
            raise ValueError(f"smoothing_kind must be one of {SMOOTHINGS}, not {smoothing_kind!r}")
        self.model = model
        self.engine = engine
        self.classes = [str(c) for c in model.classes_]
        n_ch = int(model.n_channels_)
        self.ica_matrix = np.eye(n_ch) if ica_matrix is None else np.asarray(ica_matrix, float)
        if self.ica_matrix.shape != (n_ch, n_ch):
            raise ValueError(f"ICA matrix {self.ica_matrix.shape} does not fit {n_ch} channels")
        self.sfreq = float(sfreq)
        self.window = int(window)
        rate = self.sfreq if decision_rate_hz is None else min(float(decision_rate_hz), self.sfreq)
        self.period = 1.0 / rate
        self.threshold = threshold
        self.hysteresis = hysteresis
        self.adaptation = adaptation
        self.meta_learning_rate = meta_learning_rate
        self.recentre_halflife = recentre_halflife
        self.session_options = dict(session_options or {})
        self.smoothing_s = float(smoothing_s)
        self.smoothing_kind = smoothing_kind
        self._alignment = np.asarray(getattr(model, "alignment_matrix_", np.eye(n_ch)), float)
        meta = getattr(model, "meta_", None)
        if meta is not None:
            from brave_sim.decode.onnx_export import meta_softmax_weights

            self.meta_W, self.meta_b = (a.copy() for a in meta_softmax_weights(meta))
        else:
            self.meta_W = self.meta_b = None
        self.reset()

    @classmethod
    def from_bundle(cls, path, engine: str = "onnx", **overrides) -> "OnlineDecoder":
        """Load a bundle (verified, no pickle) and build its decoder; engine "onnx" or "python"."""
        from brave_sim.decode.bundle import ONNX_FILE, load_bundle
        from brave_sim.decode.onnx_export import OnnxEnsemble

        model, manifest = load_bundle(path)
        runner = None
        if engine == "onnx":
            onnx_path = Path(path) / ONNX_FILE
            if onnx_path.is_file():
                runner = OnnxEnsemble(onnx_path, model.classes_)
        elif engine != "python":
            raise ValueError(f"engine must be 'onnx' or 'python', not {engine!r}")
        kwargs = dict(ica_matrix=np.asarray(manifest["ica_matrix"]), sfreq=manifest["sfreq"],
                      window=manifest["window"])
        kwargs.update(manifest.get("online", {}))
        kwargs.update(overrides)
        decoder = cls(model, engine=runner, **kwargs)
        decoder.manifest = manifest
        return decoder

    # ------------------------------------------------------------ streaming
    def reset(self) -> None:
        n_ch = len(self.ica_matrix)
        self._buffer = np.zeros((n_ch, self.window), dtype=np.float32)
        self._filled = 0
        self._clean_run = 0
        self._new_samples = 0
        self._next_t: float | None = None
        self._label = "idle"
        self._restart_smoothing()
        # recentring starts from the training data's mean covariance R (alignment = R^-1/2) and
        # follows the stream from there
        inv = np.linalg.inv(self._alignment)
        self._cov = inv @ inv.T
        self._recentre = self._alignment.copy()
        # a new object (never cleared in place): copies of a decoder share nothing of it
        self.session = (SessionAdapter(self.classes, **self.session_options)
                        if self.adaptation == "session" else None)

    def push(self, chunk: Chunk) -> None:
        """Add a chunk (filtered µV); faults or non-finite samples restart the clean-data count."""
        data = np.asarray(chunk.data, dtype=np.float64)
        if data.size == 0:
            return
        finite = bool(np.isfinite(data).all())
        bad = bool(chunk.faults) or not finite
        if not finite:
            data = np.nan_to_num(data, nan=0.0, posinf=0.0, neginf=0.0)
        cleaned = (self.ica_matrix @ data).astype(np.float32)
        n = cleaned.shape[1]
        if n >= self.window:
            self._buffer[:] = cleaned[:, -self.window:]
        else:  # a new buffer (as np.roll made): a window handed out earlier keeps its samples
            shifted = np.empty_like(self._buffer)
            shifted[:, :-n] = self._buffer[:, n:]
            shifted[:, -n:] = cleaned
            self._buffer = shifted
        self._filled = min(self.window, self._filled + n)
        self._new_samples += n
        self._clean_run = 0 if bad else self._clean_run + n

    @property
    def ready(self) -> bool:
        return self._filled >= self.window

    def decide(self, t: float) -> Decision | None:
        """A Decision when a decision tick is due and a full window exists, else None."""
        if not self.ready or self._new_samples == 0:
            return None
        if self._next_t is not None and t < self._next_t - 1e-9:
            return None
        # keep the schedule (no drift from chunk granularity), but never queue a burst
        self._next_t = t + self.period if self._next_t is None or t - self._next_t > self.period \
            else self._next_t + self.period
        self._new_samples = 0
        if self._clean_run < self.window:
            self._label = "idle"
            self._restart_smoothing()  # evidence from before the fault does not carry over
            return Decision(t=t, label="idle", action=0, confidence=0.0, probabilities={},
                            latency_s=0.0)
        start = time.perf_counter()
        window = self._buffer[None]
        if self.adaptation == "recentre":
            self._update_recentre(window)
        proba, _ = self._probabilities(window)
        if self.session is not None:
            features = self.session.features_of(window[0], proba)
            self.session.observe(features)
            self.session.observe_output(proba)
            proba = self.session.adjust(proba, features)
        if self.smoothing_s > 0:
            proba = self._smoothed(t, proba)
        label = self._choose(proba)
        if self.session is not None and label not in IDLE_CLASSES and self.session.veto(label, features):
            label = self._label = "idle"  # this session's verdicts say that movement is wrong here
        latency = time.perf_counter() - start
        probs = {c: float(p) for c, p in zip(self.classes, proba)}
        return Decision(t=t, label=label, action=ACTION_OF_CLASS.get(label, 0),
                        confidence=float(probs.get(label, max(probs.values()))
                                         if label != "idle" else max(probs.values())),
                        probabilities=probs, latency_s=latency)

    # ------------------------------------------------------------ internals
    def _restart_smoothing(self) -> None:
        # new objects (never cleared in place): copies of a decoder share nothing of them
        self._recent: deque = deque()
        self._average: np.ndarray | None = None
        self._average_t: float | None = None

    def _smoothed(self, t: float, proba: np.ndarray) -> np.ndarray:
        """The probabilities averaged over the last smoothing_s seconds (causal)."""
        proba = np.asarray(proba, float)
        if self.smoothing_kind == "boxcar":
            self._recent.append((t, proba))
            while self._recent[0][0] <= t - self.smoothing_s + 1e-9:
                self._recent.popleft()
            return np.mean([p for _, p in self._recent], axis=0)
        if self._average is None:
            self._average = proba
        else:
            weight = 1.0 - np.exp(-max(t - self._average_t, 0.0) / self.smoothing_s)
            self._average = self._average + weight * (proba - self._average)
        self._average_t = t
        return self._average

    def _prepared(self, window: np.ndarray) -> np.ndarray:
        """ICA-cleaned window -> the engine's input (recentring folded into a pre-matrix)."""
        if self.adaptation != "recentre":
            return window
        pre = np.linalg.solve(self._alignment, self._recentre)
        return np.einsum("cd,ndt->nct", pre, window).astype(np.float32)

    def _members(self, window: np.ndarray) -> np.ndarray:
        return self._members_of(window)[0]

    def _members_of(self, windows: np.ndarray) -> np.ndarray:
        """(N, members x classes): every member's probabilities for each ICA-cleaned window."""
        X = self._prepared(windows)
        if self.engine is not None:
            return self.engine.run(X)[1].astype(np.float64)
        aligned = np.einsum("cd,ndt->nct", self._alignment, np.asarray(X, np.float64))
        return np.asarray(self.model.member_probabilities(aligned), np.float64)

    def _probabilities(self, window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        members = self._members(window)
        if self.meta_W is None:
            return members, members
        return _softmax(self.meta_W @ members + self.meta_b), members

    def probabilities_of(self, windows: np.ndarray) -> np.ndarray:
        """Class probabilities of ICA-cleaned windows (N, C, T) as `decide` computes them, leaving
        the stream's state alone (no smoothing, recentring or session update): for running a
        recorded session offline (brave_sim.decode.operating_point)."""
        members = self._members_of(np.asarray(windows, np.float32))
        if self.meta_W is None:
            return members
        return _softmax(members @ self.meta_W.T + self.meta_b, axis=1)

    def _choose(self, proba: np.ndarray) -> str:
        self._label = schmitt_label(proba, self.classes, self._label, self.threshold, self.hysteresis)
        return self._label

    def _update_recentre(self, window: np.ndarray) -> None:
        a = 0.5 ** (1.0 / self.recentre_halflife)
        self._cov = a * self._cov + (1 - a) * window_covariances(window)[0]
        self._recentre = inverse_sqrt(self._cov)

    # ------------------------------------------------------------ adaptation
    def adapt(self, window: np.ndarray, label: str, accepted: bool = True) -> bool:
        """Learn from one labelled correction (window: (n_ch, n_samples) ICA-cleaned µV).

        accepted=True: the user confirmed that the window was `label`; False: the user rejected
        `label` for it (a partial label: "not this class"). Returns True when something was
        updated. "meta": one gradient step on the meta-classifier's weights (cross-entropy,
        or -log(1 - p) for a rejection); "recentre": the window joins the running covariance;
        "session": the window joins the session's labelled set and the correction is refitted
        (False until it has enough labels). A label that is not a class, or a window of the
        wrong shape, is a ValueError.
        """
        window = np.asarray(window, dtype=np.float32)
        if window.shape != self._buffer.shape:
            raise ValueError(f"window must be shaped {self._buffer.shape}, not {window.shape}")
        if not np.all(np.isfinite(window)):
            raise ValueError("window holds non-finite samples")
        label = "rest" if label == "idle" and "rest" in self.classes else str(label)
        if self.adaptation is not None and label not in self.classes:
            raise ValueError(f"label {label!r} is not one of {self.classes}")
        window = window[None]
        if self.adaptation == "recentre":
            self._update_recentre(window)
            return True
        if self.adaptation == "session":
            proba, _ = self._probabilities(window)
            return self.session.add(proba, self.session.features_of(window[0], proba), label, accepted)
        if self.adaptation != "meta" or self.meta_W is None:
            return False
        members = self._members(window)
        p = _softmax(self.meta_W @ members + self.meta_b)
        target = np.zeros_like(p)
        k = self.classes.index(label)
        target[k] = 1.0
        # accepted: d(-log p_k); rejected: d(-log(1 - p_k)) = p_k / (1 - p_k) * (target - p)
        grad = p - target if accepted else p[k] / max(1 - p[k], 1e-6) * (target - p)
        self.meta_W -= self.meta_learning_rate * np.outer(grad, members)
        self.meta_b -= self.meta_learning_rate * grad
        return True

