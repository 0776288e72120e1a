"""Back-end `fusion` (research): the keyword spotter's probabilities and pocketsphinx's acoustic scores,
weighed by a small classifier trained on voices neither had been tuned on.

For every command word w of the network, `candidate_features` describes the evidence that w was
said (its softmax, the best rival's, the network's `_unknown_`/`_silence_` mass; pocketsphinx's
score of w relative to the best word, whether the garbage grammar lets
another English word win). Two logistic regressions with weights shared by all words (so they also apply to words with
no real recordings): a ranker picks the most likely word, a verifier gives P(that word is right);
the recogniser accepts it when P >= the threshold chosen on cross-validated non-test speakers.
Both are stored as plain numbers in JSON (no pickle).
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.hashing import check_sha256
from brave_sim.voice._onnx import cpu_session
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.features import fit_to_clip, log_mel
from brave_sim.voice.recognizers._base import KWS_SPLIT, FusionModel, LogisticModel  # noqa: F401 (re-exported)
from brave_sim.voice.recognizers.fusion_embed import FUSION_EMBED_DIR, NETS_FILE
from research.voice.sphinx_scores import SphinxEvidence, SphinxScorer

FUSION_DIR = Path(__file__).resolve().parent / "models" / "fusion"
#: how the model JSON names fusion-embed's fold nets (its network and hash key)
NETS_PATH = f"../fusion_embed/{NETS_FILE}"
#: relative pocketsphinx scores (per frame) are clipped to this range
GAP_FLOOR = -40.0

FEATURE_NAMES = (
    "kws_logp", "kws_logp_rival", "kws_logp_unknown", "kws_logp_silence", "kws_is_top",
    "ps_rel_score", "ps_missing", "ps_is_best", "ps_best_posterior", "ps_garbage_says_word",
    "ps_garbage_wins", "ps_garbage_posterior", "ps_garbage_vs_vocab", "duration_s",
)


def candidate_features(proba: np.ndarray, classes: list[str], ev: SphinxEvidence) -> tuple[list[str], np.ndarray]:
    """(words, (n_words, len(FEATURE_NAMES)) features): the evidence for each word in turn."""
    words = [c for c in classes if c not in (UNKNOWN, SILENCE)]
    p = np.clip(np.asarray(proba, np.float64), 1e-6, 1.0)
    idx = [classes.index(w) for w in words]
    pw = p[idx]
    top = int(np.argmax(pw))
    best_ps = max(ev.word_scores.values()) if ev.word_scores else None
    garbage_wins = ev.garbage_best is not None and ev.garbage_best not in words
    garbage_vs_vocab = (np.clip(ev.garbage_score - ev.vocab_score, GAP_FLOOR, -GAP_FLOOR)
                        if np.isfinite(ev.garbage_score) and np.isfinite(ev.vocab_score) else 0.0)
    rows = []
    for j, w in enumerate(words):
        rival = np.max(np.delete(pw, j))
        s = ev.word_scores.get(w)
        rel = GAP_FLOOR if s is None or best_ps is None else max(GAP_FLOOR, s - best_ps)
        is_best = float(ev.vocab_best == w)
        rows.append([
            np.log(pw[j]), np.log(rival), np.log(p[classes.index(UNKNOWN)]), np.log(p[classes.index(SILENCE)]),
            float(j == top), rel, float(s is None), is_best, is_best * ev.vocab_posterior,
            float(ev.garbage_best == w), float(garbage_wins), float(garbage_wins) * ev.garbage_posterior,
            garbage_vs_vocab, ev.n_frames / 100.0,
        ])
    return words, np.asarray(rows, np.float64)


def _network_file(model_dir: Path, name: str) -> Path:
    """A file the model JSON names, relative to `model_dir`; NETS_PATH, where no fusion_embed folder
    lies beside the model folder (the research models folder), is fusion-embed's shipped file."""
    beside = model_dir / name
    return beside if beside.exists() or name != NETS_PATH else FUSION_EMBED_DIR / NETS_FILE


class FusionRecognizer:
    """Back-end `fusion`: keyword-spotter ensemble (ONNX) + pocketsphinx scores + the classifier."""

    name = "fusion"
    split_path = KWS_SPLIT

    def __init__(self, words=None, model_dir: str | os.PathLike | None = None, threshold: float | None = None):
        model_dir = Path(model_dir) if model_dir else FUSION_DIR
        meta_path = model_dir / "fusion.json"
        if not meta_path.is_file():
            raise BraveError(f"no fusion model in {model_dir} (train one: python -m research.voice.train_fusion).")
        self.meta = json.loads(meta_path.read_text())
        for name, want in self.meta.get("sha256", {}).items():
            check_sha256(_network_file(model_dir, name), want, "a file of the fusion model")
        self.classes: list[str] = list(self.meta["classes"])
        self.model = FusionModel.from_dict(self.meta["classifier"], FEATURE_NAMES)
        self.threshold = self.model.threshold if threshold is None else float(threshold)
        self._session = cpu_session(_network_file(model_dir, self.meta["network"]))
        self._sphinx = SphinxScorer(self.words)
        if words is not None:
            unknown = sorted(set(self.words) - set(words))
            self._ignore = set(unknown)
        else:
            self._ignore = set()

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(c for c in self.classes if c not in (UNKNOWN, SILENCE))

    def network_probabilities(self, samples: np.ndarray) -> np.ndarray:
        """The fold nets' mean softmax; a network that gives each fold net's (folds, classes) is
        averaged here (the shipped one: fusion-embed's kws_fold_nets.onnx, one file for both)."""
        p = self._session.run(None, {"logmel": log_mel(fit_to_clip(samples)[None])})[0][0]
        return p.mean(axis=0) if p.ndim == 2 else p

    def decide(self, samples: np.ndarray) -> tuple[str, float]:
        """The best word and P(it is right), from the fused evidence (before the threshold)."""
        words, feats = candidate_features(self.network_probabilities(samples), self.classes,
                                          self._sphinx.score(samples))
        keep = [i for i, w in enumerate(words) if w not in self._ignore]
        j, p = self.model.best(feats[keep])
        return words[keep[j]], p

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        word, p = self.decide(samples)
        if p < self.threshold:
            return None, p
        return word, p
