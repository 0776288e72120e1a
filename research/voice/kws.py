"""Back-end `kws` (research): the keyword spotter trained from scratch on the development clips
(research/voice/train_kws.py), an ONNX ensemble over log-mel frames. Its model files live in
research/voice/models/ (kws.onnx, kws.json; kws.safetensors holds the torch weights)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice._onnx import cpu_session
from brave_sim.voice.dataset import SILENCE, UNKNOWN
from brave_sim.voice.features import fit_to_clip, log_mel
from brave_sim.voice.recognizers._base import KWS_SPLIT, top_word
from research.voice.backends import RESEARCH_MODELS_DIR


class KeywordSpotter:
    """The small trained network (ONNX, run by onnxruntime on one thread) over log-mel frames.

    Rejects when its top class is `_unknown_` / `_silence_` or its softmax confidence is under
    the threshold tuned on validation speakers (kws.json). Knows the words it was trained on.
    """

    name = "kws"

    def __init__(self, model_dir: str | os.PathLike | None = None, threshold: float | None = None):
        model_dir = Path(model_dir) if model_dir else RESEARCH_MODELS_DIR
        onnx_path, meta_path = model_dir / "kws.onnx", model_dir / "kws.json"
        if not onnx_path.is_file() or not meta_path.is_file():
            raise BraveError(f"no keyword-spotting model in {model_dir} "
                             "(train one: python -m research.voice.train_kws).")
        self.meta = json.loads(meta_path.read_text())
        self.classes: list[str] = list(self.meta["classes"])
        self.threshold = float(self.meta["threshold"] if threshold is None else threshold)
        own_split = model_dir / "kws_split.json"
        self.split_path = own_split if own_split.is_file() else KWS_SPLIT
        self._session = cpu_session(onnx_path)

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(c for c in self.classes if c not in (UNKNOWN, SILENCE))

    def probabilities(self, samples: np.ndarray) -> np.ndarray:
        out = self._session.run(None, {"logmel": log_mel(fit_to_clip(samples)[None])})[0][0]
        if self.meta.get("output") == "probs":  # an ensemble exports its mean softmax
            return out
        e = np.exp(out - out.max())
        return e / e.sum()

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        return top_word(self.classes, self.probabilities(samples), self.threshold)
