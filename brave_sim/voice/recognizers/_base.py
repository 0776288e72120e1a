"""What the recognisers share: where their models live, the spotters' rejection rule, and the
logistic ranker + verifier that every fused back-end decides with.

A fused back-end describes each command word of an utterance by a row of numbers (its
`candidates(samples)`); a ranker (logistic regression, weights shared by all words, so it also
applies to words without real recordings) picks the most likely word, and a verifier gives
P(that word is right) from the best word's row and the ranker's logit. The word is heard when P
reaches the threshold. Both regressions are stored as plain numbers in JSON (no pickle).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice.dataset import SILENCE, UNKNOWN

#: the shipped model files (brave_sim/voice/models)
MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
#: the development clips' speaker split the shipped networks were trained and tuned on
KWS_SPLIT = MODELS_DIR / "kws_split.json"


def top_word(classes, p: np.ndarray, threshold: float) -> tuple[str | None, float]:
    """The spotters' rejection rule: the top class, unless it is `_unknown_`/`_silence_` or under
    the threshold (then None), with its probability."""
    best = int(p.argmax())
    word = classes[best]
    if word in (UNKNOWN, SILENCE) or p[best] < threshold:
        return None, float(p[best])
    return word, float(p[best])


class LogisticModel:
    """Logistic regression over standardised features, stored as plain numbers."""

    def __init__(self, mean, scale, coef, intercept):
        self.mean = np.asarray(mean, np.float64)
        self.scale = np.asarray(scale, np.float64)
        self.coef = np.asarray(coef, np.float64)
        self.intercept = float(intercept)

    def probability(self, features: np.ndarray) -> np.ndarray:
        z = ((features - self.mean) / self.scale) @ self.coef + self.intercept
        return 1.0 / (1.0 + np.exp(-np.clip(z, -50, 50)))

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "scale": self.scale.tolist(), "coef": self.coef.tolist(),
                "intercept": self.intercept}

    @classmethod
    def from_dict(cls, d: dict) -> "LogisticModel":
        return cls(d["mean"], d["scale"], d["coef"], d["intercept"])


def _logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-6, 1 - 1e-6)
    return np.log(p / (1 - p))


class FusionModel:
    """Two logistic regressions with weights shared by all words, and the accept threshold.

    `ranker`: P(candidate word was said) from its features, to pick the best word of an utterance;
    `verifier`: P(that best word is right) from the best word's features and the ranker's logit,
    trained on the best candidates only, so it learns rejection (other speech, noise, misheard)."""

    def __init__(self, ranker: LogisticModel, verifier: LogisticModel, threshold: float, feature_names=()):
        self.ranker = ranker
        self.verifier = verifier
        self.threshold = float(threshold)
        self.feature_names = tuple(feature_names)

    @staticmethod
    def verifier_features(features: np.ndarray, rank_p: np.ndarray) -> np.ndarray:
        return np.column_stack([features, _logit(rank_p)])

    def best(self, features: np.ndarray) -> tuple[int, float]:
        """(index of the best candidate, P(it is right)) for one utterance's candidate rows."""
        rank_p = self.ranker.probability(features)
        j = int(np.argmax(rank_p))
        v = self.verifier.probability(self.verifier_features(features[j:j + 1], rank_p[j:j + 1]))
        return j, float(v[0])

    def to_dict(self) -> dict:
        return {"feature_names": list(self.feature_names), "ranker": self.ranker.to_dict(),
                "verifier": self.verifier.to_dict(), "threshold": self.threshold}

    @classmethod
    def from_dict(cls, d: dict, feature_names: tuple[str, ...]) -> "FusionModel":
        """The classifier of a model JSON, refused unless it was trained on `feature_names`."""
        if tuple(d["feature_names"]) != tuple(feature_names):
            raise BraveError("the fusion model was trained on other features; retrain it.")
        return cls(LogisticModel.from_dict(d["ranker"]), LogisticModel.from_dict(d["verifier"]),
                   d["threshold"], d["feature_names"])


class FusedWordDecision:
    """What every fused back-end does with its candidates: the classifier ranks the command
    words by the features `candidates(samples)` gives, and the best one passes the threshold or
    nothing is heard. Needs `classes`, `model`, `threshold` and `_ignore` (words left out)."""

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(c for c in self.classes if c not in (UNKNOWN, SILENCE))

    def decide(self, samples: np.ndarray) -> tuple[str, float]:
        """The best word and P(it is right), before the threshold."""
        words, feats = self.candidates(samples)
        keep = [i for i, w in enumerate(words) if w not in self._ignore]
        j, p = self.model.best(feats[keep])
        return words[keep[j]], p

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        word, p = self.decide(samples)
        return (None, p) if p < self.threshold else (word, p)
