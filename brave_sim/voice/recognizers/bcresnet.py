"""Back-end `bcresnet`: one BC-ResNet (broadcasted residual network) trained end to end here on
log-mels of 2,000+ speakers, with `_unknown_` and `_silence_` classes, run with onnxruntime.

Why: a network of the field's small-KWS class, learnt from the audio itself rather than a head
over a pretrained embedding; it needs no embedding and no fusion. Rejection is built in: the top
class `_unknown_`/`_silence_`, or a softmax under the threshold calibrated on non-test speakers
(research/voice/train_bcresnet.py), means nothing was heard. The ONNX file is hash-checked
against bcresnet.json; plain JSON and ONNX, no pickle.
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
from brave_sim.voice.recognizers._base import KWS_SPLIT, MODELS_DIR

BCRESNET_DIR = MODELS_DIR / "bcresnet"
META_FILE = "bcresnet.json"
NET_FILE = "bcresnet.onnx"


class BCResNetSpotter:
    """VAD-trimmed utterance -> centred in one second -> log-mel -> BC-ResNet softmax -> top word."""

    name = "bcresnet"
    #: the development speakers it trained and tuned on (voice-eval leaves them out)
    split_path = KWS_SPLIT
    recipe = "python -m research.voice.train_bcresnet"

    def __init__(self, words=None, model_dir: str | os.PathLike | None = None, threshold: float | None = None):
        model_dir = Path(model_dir) if model_dir else BCRESNET_DIR
        meta_path = model_dir / META_FILE
        if not meta_path.is_file():
            raise BraveError(f"no {self.name} model in {model_dir} (train one: {self.recipe}).")
        self.meta = json.loads(meta_path.read_text())
        network = self.meta.get("network", NET_FILE)
        check_sha256(model_dir / network, self.meta.get("sha256", {}).get(network), f"the {self.name} network")
        self.classes: list[str] = list(self.meta["classes"])
        self.threshold = float(self.meta["threshold"] if threshold is None else threshold)
        self._session = cpu_session(model_dir / network)
        self._ignore = set(self.words) - set(words) if words is not None else set()

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(c for c in self.classes if c not in (UNKNOWN, SILENCE))

    def probabilities(self, samples: np.ndarray) -> np.ndarray:
        """(classes,) the network's softmax of the utterance centred in one second."""
        return self._session.run(None, {"logmel": log_mel(fit_to_clip(samples)[None])})[0][0]

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        p = self.probabilities(samples)
        order = [j for j in np.argsort(-p) if self.classes[j] not in self._ignore]
        best = order[0]
        if self.classes[best] in (UNKNOWN, SILENCE) or p[best] < self.threshold:
            return None, float(p[best])
        return self.classes[best], float(p[best])
