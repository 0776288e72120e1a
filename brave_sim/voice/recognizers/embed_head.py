"""The pretrained-embedding head: Google's speech embedding + a small head trained here.

The embedding (voice/speech_embedding.py) carries what a large speech corpus taught it about
speech; the head (a model folder: embed.safetensors weights in float16, embed.json classes,
threshold, hashes) only learns the vocabulary. Rejection as a spotter: the top class is
`_unknown_` / `_silence_`, or its softmax is under the threshold in embed.json. The head's
forward pass is numpy, so inference needs no torch. fusion-embed and fusion-whisper read the
shipped head (models/embed/) as one source of their evidence.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.hashing import check_sha256
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.recognizers._base import KWS_SPLIT, MODELS_DIR, top_word
from brave_sim.voice.speech_embedding import SpeechEmbedding, shared_embedding

EMBED_DIR = MODELS_DIR / "embed"
WEIGHTS_FILE = "embed.safetensors"
META_FILE = "embed.json"


def _conv1d(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x (n, c_in, t), w (c_out, c_in, k) -> (n, c_out, t-k+1), valid padding (torch Conv1d)."""
    k = w.shape[2]
    t = x.shape[2] - k + 1
    cols = np.stack([x[:, :, i:i + t] for i in range(k)], axis=-1)   # (n, c_in, t, k)
    return np.einsum("nctk,ock->not", cols, w) + b[None, :, None]


def head_logits(kind: str, arrays: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    """The head's logits for standardised embeddings x (n, windows, 96); same maths as _embed_head."""
    if kind == "mlp":
        h = np.maximum(x.reshape(len(x), -1) @ arrays["w1"] + arrays["b1"], 0.0)
        return h @ arrays["w2"] + arrays["b2"]
    if kind == "conv":
        h = np.maximum(_conv1d(x.transpose(0, 2, 1), arrays["c1w"], arrays["c1b"]), 0.0)
        h = np.maximum(_conv1d(h, arrays["c2w"], arrays["c2b"]), 0.0)
        return h.max(axis=2) @ arrays["w2"] + arrays["b2"]
    raise BraveError(f"unknown embed head kind {kind!r} in {META_FILE}.")


def softmax(z: np.ndarray) -> np.ndarray:
    e = np.exp(z - z.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


class EmbedHead:
    """The trained head(s) as numpy arrays: an ensemble's members are averaged in probability."""

    def __init__(self, model_dir: str | os.PathLike | None = None):
        from safetensors.numpy import load_file

        model_dir = Path(model_dir) if model_dir else EMBED_DIR
        weights, meta_path = model_dir / WEIGHTS_FILE, model_dir / META_FILE
        if not weights.is_file() or not meta_path.is_file():
            raise BraveError(f"no embed head in {model_dir} (train one: python -m research.voice.train_embed).")
        self.meta = json.loads(meta_path.read_text())
        hashes = self.meta.get("sha256", {})
        for name in sorted({WEIGHTS_FILE, *hashes}):   # the weights always; any other file the JSON names
            check_sha256(model_dir / name, hashes.get(name), f"the embed head's {name}")
        state = load_file(str(weights))
        self.mean, self.std = state["mean"], state["std"]
        self.members = []
        for k in range(int(self.meta["n_heads"])):
            prefix = f"h{k}."
            self.members.append({n[len(prefix):]: v.astype(np.float32) for n, v in state.items()
                                 if n.startswith(prefix)})
        self.kind: str = self.meta["kind"]
        self.classes: list[str] = list(self.meta["classes"])

    def probabilities(self, embeddings: np.ndarray) -> np.ndarray:
        """(n, windows, 96) raw embeddings -> (n, classes) mean softmax of the members."""
        x = (np.asarray(embeddings, np.float32) - self.mean) / self.std
        return np.mean([softmax(head_logits(self.kind, m, x)) for m in self.members], axis=0)


class EmbedSpotter:
    """VAD-trimmed utterance -> centred in the head's utterance length -> speech embedding -> head.

    The embedding is the process's shared one for `embedding_dir` (speech_embedding.shared_embedding),
    so an enrolled-words route over the same utterance reuses its windows instead of computing them again.
    """

    name = "embed"

    def __init__(self, model_dir: str | os.PathLike | None = None, threshold: float | None = None,
                 embedding_dir: str | os.PathLike | None = None):
        self.head = EmbedHead(model_dir)
        self.embedding: SpeechEmbedding = shared_embedding(embedding_dir)
        self.classes = self.head.classes
        self.threshold = float(self.head.meta["threshold"] if threshold is None else threshold)
        self.utterance_samples = int(self.head.meta["utterance_samples"])
        #: the speakers and noise files it was trained and tuned on: its own split file when the
        #: JSON names one, else the development clips' split
        split_file = self.head.meta.get("split_file")
        self.split_path = Path(model_dir or EMBED_DIR) / split_file if split_file else KWS_SPLIT

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(c for c in self.classes if c not in (UNKNOWN, SILENCE))

    def probabilities(self, samples: np.ndarray) -> np.ndarray:
        return self.head.probabilities(self.embedding.embed_utterance(samples, self.utterance_samples)[None])[0]

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        return top_word(self.classes, self.probabilities(samples), self.threshold)
