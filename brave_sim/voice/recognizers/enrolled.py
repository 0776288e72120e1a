"""Words a wearer enrolled: nearest-centroid on the pretrained speech embedding, and the route
between them and the default back-end.

The method (chosen on tuning words only by research/voice/enrol_eval.py; docs/voice.md tells
what was tried): the VAD-trimmed utterance centred in 1.5 s, its embedding windows standardised
by fixed speech statistics and averaged, cosine to each word's mean of its enrolment clips. A
word is heard when its score reaches the threshold set for its number of enrolment clips
(enrol_method.json).

Routing: the enrolled words belong to the profile; what the default back-end says of them is
ignored. Otherwise the better of the two calibrated probabilities of being right wins: the
default back-end's own P(right), the profile's from a logistic fit on the tuning trials. Both
read the utterance's embedding through the process's shared SpeechEmbedding, so it is computed
once per utterance.
"""
from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice.speech_embedding import SpeechEmbedding, shared_embedding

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


def cohort_norm(centroids: np.ndarray, words: list[str], cohort: np.ndarray, cohort_words: np.ndarray,
                exclude=()) -> tuple[np.ndarray, np.ndarray]:
    """Per word, the mean and sd of its centroid's cosines to a background cohort of other speech
    (z-norm): how close speech that is no such word comes to it. The cohort's clips of the word
    itself and of `exclude` are left out (none at run time: enrolled words are new words)."""
    mu, sd = np.zeros(len(words)), np.ones(len(words))
    for j, w in enumerate(words):
        keep = ~np.isin(cohort_words, [w, *exclude])
        c = cohort[keep] @ centroids[j]
        mu[j], sd[j] = float(c.mean()), float(max(c.std(), 1e-3))
    return mu, sd


def leave_one_out(vectors: np.ndarray, labels: np.ndarray, words: list[str]) -> np.ndarray:
    """Per word, the mean cosine of each enrolment clip to the centroid of its other clips (1 for
    a word with one clip): how tightly the wearer's takes agree. Dividing by it raises the bar
    for a tight word (a new take should land close) and lowers it for a spread one."""
    out = np.ones(len(words))
    for j, w in enumerate(words):
        v = vectors[labels == w]
        if len(v) < 2:
            continue
        rest = (v.sum(axis=0)[None] - v)
        rest /= np.maximum(np.linalg.norm(rest, axis=1, keepdims=True), 1e-9)
        out[j] = max(float(np.mean(np.sum(v * rest, axis=1))), 1e-3)
    return out


class EnrolledWords:
    """Nearest centroid over the enrolled words' clips; `decide(windows)` -> (word, score, P).
    With a cohort in the settings (`score: znorm`), a word's score is its cosine z-normalised by
    cohort_norm, so each word's threshold follows how near other speech comes to it (`cmean`:
    less the cohort's mean cosine only; `loo`: divided by the word's leave_one_out agreement)."""

    def __init__(self, words: list[str], clip_windows: np.ndarray, clip_words: list[str],
                 settings: dict | None = None, cohort_exclude=()):
        self.settings = settings or method_settings()
        self.words = list(words)
        vectors = pooled(clip_windows, self.settings)
        labels = np.asarray(clip_words)
        self.k = {w: int((labels == w).sum()) for w in self.words}
        if min(self.k.values(), default=0) < 1:
            raise BraveError("every enrolled word needs at least one clip.")
        c = np.stack([vectors[labels == w].mean(axis=0) for w in self.words])
        self.centroids = c / np.linalg.norm(c, axis=1, keepdims=True)
        self.mu, self.sd = np.zeros(len(self.words)), np.ones(len(self.words))
        if self.settings.get("score") in ("znorm", "cmean"):
            cohort = np.asarray(self.settings["cohort"], np.float32)
            cohort = cohort / np.maximum(np.linalg.norm(cohort, axis=1, keepdims=True), 1e-9)
            self.mu, self.sd = cohort_norm(self.centroids, self.words, cohort,
                                           np.asarray(self.settings["cohort_words"]), cohort_exclude)
            if self.settings["score"] == "cmean":   # the cohort's mean only: sd from 3-5 words is noisy
                self.sd = np.ones(len(self.words))
        if self.settings.get("score") == "loo":
            self.sd = leave_one_out(vectors, labels, self.words)
        self.thresholds = np.array([per_k(self.settings["threshold_by_k"], self.k[w]) for w in self.words])
        self.calibration = [per_k(self.settings["calibration_by_k"], self.k[w]) for w in self.words]

    def scores(self, windows: np.ndarray) -> np.ndarray:
        """Each word's score of one utterance's embedding (windows, 96): the cosine to its centroid
        (z-normalised when the settings carry a cohort)."""
        return (self.centroids @ pooled(windows, self.settings) - self.mu) / self.sd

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
        self.embedding = embedding or shared_embedding()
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
