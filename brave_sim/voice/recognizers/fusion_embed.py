"""Back-end `fusion-embed`, the default: the embed head's probabilities and the kws fold nets',
weighed by a logistic ranker + verifier (recognizers._base.FusionModel) trained on out-of-fold
outputs of non-test speakers (research/voice/fusion_embed_cv.py). The two networks, one
pretrained on a large corpus and one learned from scratch on log-mels, err on different clips.

Evidence per candidate word (weights shared by all words): the embed head's log softmax of the
word, of its best rival, of `_unknown_` / `_silence_`, top-word flag, entropy; and the same five
numbers (no entropy) from each kws fold net. The classifier learned from ONE fold net's outputs
per clip; at run time the nets' feature rows are averaged, which (the ranker and verifier being
linear in the features) is the mean of one such classifier's logits per net. The embed evidence
comes from the shipped `models/embed` head; the nets' file and the head are hash-checked against
the ones the classifier was trained beside. Plain numbers in JSON and ONNX, no pickle.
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
from brave_sim.voice.recognizers._base import KWS_SPLIT, MODELS_DIR, FusedWordDecision, FusionModel
from brave_sim.voice.recognizers.embed_head import EMBED_DIR, WEIGHTS_FILE, EmbedSpotter

FUSION_EMBED_DIR = MODELS_DIR / "fusion_embed"
META_FILE = "fusion_embed.json"
NETS_FILE = "kws_fold_nets.onnx"
EMBED_FEATURE_NAMES = ("emb_logp", "emb_logp_rival", "emb_logp_unknown", "emb_logp_silence", "emb_is_top",
                       "emb_entropy")
KWS_FEATURE_NAMES = ("kws_logp", "kws_logp_rival", "kws_logp_unknown", "kws_logp_silence", "kws_is_top")
FEATURE_NAMES = EMBED_FEATURE_NAMES + KWS_FEATURE_NAMES


def network_candidate_features(proba: np.ndarray, classes: list[str], entropy: bool) -> np.ndarray:
    """(n_words, 5 or 6) one network's evidence for each command word in turn: log softmax of the
    word, of its best rival, of `_unknown_` and `_silence_`, is-top flag (and the entropy)."""
    words = [c for c in classes if c not in (UNKNOWN, SILENCE)]
    p = np.clip(np.asarray(proba, np.float64), 1e-6, 1.0)
    pw = p[[classes.index(w) for w in words]]
    top = int(np.argmax(pw))
    rows = []
    for j in range(len(words)):
        row = [np.log(pw[j]), np.log(np.max(np.delete(pw, j))), np.log(p[classes.index(UNKNOWN)]),
               np.log(p[classes.index(SILENCE)]), float(j == top)]
        if entropy:
            row.append(float(-(p * np.log(p)).sum()))
        rows.append(row)
    return np.asarray(rows)


def candidate_features(embed_p: np.ndarray, kws_ps: np.ndarray, classes: list[str]) -> tuple[list[str], np.ndarray]:
    """(words, (n_words, len(FEATURE_NAMES))): embed evidence beside the kws nets' evidence, the
    latter averaged over the nets given (one row of kws_ps per net)."""
    words = [c for c in classes if c not in (UNKNOWN, SILENCE)]
    kws = np.mean([network_candidate_features(p, classes, entropy=False) for p in np.atleast_2d(kws_ps)], axis=0)
    return words, np.column_stack([network_candidate_features(embed_p, classes, entropy=True), kws])


def fold_net_probabilities(session, samples: np.ndarray) -> np.ndarray:
    """(n_nets, classes): each kws fold net's softmax of the utterance centred in one second."""
    return session.run(None, {"logmel": log_mel(fit_to_clip(samples)[None])})[0][0]


class EmbedKwsFusion(FusedWordDecision):
    """Back-end `fusion-embed`: shipped embed head + kws fold nets (ONNX) + the fused classifier."""

    name = "fusion-embed"
    split_path = KWS_SPLIT
    meta_file = META_FILE
    recipe = "python -m research.voice.fusion_embed_cv --export"

    def __init__(self, words=None, model_dir: str | os.PathLike | None = None, threshold: float | None = None,
                 embed_dir: str | os.PathLike | None = None):
        model_dir = Path(model_dir) if model_dir else FUSION_EMBED_DIR
        meta_path = model_dir / self.meta_file
        if not meta_path.is_file():
            raise BraveError(f"no {self.name} model in {model_dir} (train one: {self.recipe}).")
        self.meta = json.loads(meta_path.read_text())
        network = self.meta.get("network", NETS_FILE)   # its hash key; the file, relative to the model folder
        nets = self.nets_path(model_dir, network)
        check_sha256(nets, self.meta["sha256"].get(network), f"the kws fold nets of {self.name}")
        embed_dir = Path(embed_dir) if embed_dir else EMBED_DIR
        check_sha256(embed_dir / WEIGHTS_FILE, self.meta["sha256"].get("embed_head"),
                     f"the embed head {self.name} was trained beside")
        if tuple(self.meta["classifier"]["feature_names"]) != FEATURE_NAMES:
            raise BraveError(f"the {self.name} model was trained on other features; retrain it.")
        self.classes: list[str] = list(self.meta["classes"])
        self.model = FusionModel.from_dict(self.meta["classifier"], FEATURE_NAMES)
        self.threshold = self.model.threshold if threshold is None else float(threshold)
        self.embed = EmbedSpotter(embed_dir)
        if list(self.embed.classes) != self.classes:
            raise BraveError(f"the embed head's classes differ from {self.name}'s; retrain {self.name}.")
        self._nets = cpu_session(nets)
        self._ignore = set(self.words) - set(words) if words is not None else set()

    def nets_path(self, model_dir: Path, network: str) -> Path:
        """Where the fold nets' file named `network` in the model JSON lies."""
        return model_dir / network

    def kws_probabilities(self, samples: np.ndarray) -> np.ndarray:
        """(n_nets, classes): each fold net's softmax of the utterance centred in one second."""
        return fold_net_probabilities(self._nets, samples)

    def candidates(self, samples: np.ndarray) -> tuple[list[str], np.ndarray]:
        """(words, (n_words, FEATURE_NAMES)): the embed head's and the kws nets' evidence."""
        return candidate_features(self.embed.probabilities(samples), self.kws_probabilities(samples),
                                  self.classes)
