"""Words a wearer enrolled: nearest-centroid on the pretrained speech embedding, and the route
between them and the default back-end.

Why this method (research/voice/enrol_eval.py, docs/voice.md "Issue 16: enrolment"): of the
few-shot rules tried on the tuning words only (yes/no/up/down/bed, half of the speech_train
speakers) the plain one did best: the VAD-trimmed utterance centred in 1.5 s, its nine 96-d
embedding windows standardised by fixed speech statistics and averaged, cosine to each word's
mean of its enrolment clips. DTW over the windows, the flattened windows, max over templates and
cohort normalisation all did worse. A word is heard when its cosine reaches the threshold set
for its number of enrolment clips (a 2 % false-accept point on the tuning words' other speech).

Routing: the enrolled words belong to the profile; what the default back-end says of them is
ignored (it learnt the mode and pose words only from espeak-ng). Otherwise the better of the two
calibrated probabilities of being right wins: the default back-end's own P(right), the
profile's from a logistic fit on the tuning trials.
"""
from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice.speech_embedding import SpeechEmbedding

METHOD_FILE = Path(__file__).resolve().parent / "enrol_method.json"


@lru_cache(maxsize=1)
def method_settings(path: Path = METHOD_FILE) -> dict:
    """The method's fixed numbers (speech statistics, thresholds and calibration per k), chosen
    on the tuning words by `python -m research.voice.enrol_eval --export-method`."""
    try:
        meta = json.loads(Path(path).read_text())
        meta["mean"], meta["std"] = np.asarray(meta["mean"], np.float32), np.asarray(meta["std"], np.float32)
    except (OSError, ValueError, KeyError) as exc:
        raise BraveError(f"the enrolment method file {path} is missing or damaged ({exc}).") from None
    return meta


def pooled(windows: np.ndarray, settings: dict | None = None) -> np.ndarray:
    """(..., windows, 96) raw embeddings -> (..., 96) unit vectors: standardised, averaged, normed."""
    s = settings or method_settings()
    v = ((np.asarray(windows, np.float32) - s["mean"]) / s["std"]).mean(axis=-2)
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def per_k(table: dict, k: int):
    """The entry for k enrolment clips: the largest measured k not above it."""
    keys = sorted(int(x) for x in table)
    usable = [x for x in keys if x <= k] or keys[:1]
    return table[str(usable[-1])]


class EnrolledWords:
    """Nearest centroid over the enrolled words' clips; `decide(windows)` -> (word, score, P)."""

    def __init__(self, words: list[str], clip_windows: np.ndarray, clip_words: list[str],
                 settings: dict | None = None):
        self.settings = settings or method_settings()
        self.words = list(words)
        vectors = pooled(clip_windows, self.settings)
        labels = np.asarray(clip_words)
        self.k = {w: int((labels == w).sum()) for w in self.words}
        if min(self.k.values(), default=0) < 1:
            raise BraveError("every enrolled word needs at least one clip.")
        c = np.stack([vectors[labels == w].mean(axis=0) for w in self.words])
        self.centroids = c / np.linalg.norm(c, axis=1, keepdims=True)
        self.thresholds = np.array([per_k(self.settings["threshold_by_k"], self.k[w]) for w in self.words])
        self.calibration = [per_k(self.settings["calibration_by_k"], self.k[w]) for w in self.words]

    def scores(self, windows: np.ndarray) -> np.ndarray:
        """Cosine of one utterance's embedding (windows, 96) to each word's centroid."""
        return self.centroids @ pooled(windows, self.settings)

    def decide(self, windows: np.ndarray) -> tuple[str | None, float, float]:
        """(word or None under its threshold, cosine, calibrated P(right)) of the nearest word."""
        s = self.scores(windows)
        j = int(np.argmax(s))
        a, b = self.calibration[j]
        p = float(1.0 / (1.0 + np.exp(-(a * s[j] + b))))
        return (self.words[j] if s[j] >= self.thresholds[j] else None), float(s[j]), p


class EnrolledRouter:
    """A back-end answering for the profile's words and the default back-end's other words."""

    def __init__(self, base, enrolled: EnrolledWords, embedding: SpeechEmbedding | None = None):
        self.base = base
        self.enrolled = enrolled
        self.embedding = embedding or SpeechEmbedding()
        self.name = f"{getattr(base, 'name', 'backend')}+profile"
        self.last_route: str | None = None

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(list(self.base.words) + self.enrolled.words))

    @property
    def split_path(self):
        """The base back-end's speaker split, so voice-eval still leaves out the speakers it saw."""
        return getattr(self.base, "split_path", None)

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        word_e, _, p_e = self.enrolled.decide(self.embedding.embed_utterance(samples))
        word_d, p_d = self.base.transcribe(samples)
        if word_d in self.enrolled.words:
            word_d = None  # the profile owns the words it enrolled
        word, p, self.last_route = route(word_e, p_e, word_d, p_d)
        return word, p


def route(word_e: str | None, p_e: float, word_d: str | None, p_d: float) -> tuple[str | None, float, str]:
    """The routing rule, fixed before any measurement: the accepted one, or if both accepted the
    one with the higher calibrated P(right); (word, P, "profile" | "default" | "none")."""
    if word_e is not None and (word_d is None or p_e > p_d):
        return word_e, p_e, "profile"
    if word_d is not None:
        return word_d, p_d, "default"
    return None, max(p_e, p_d), "none"
