"""The shipped BC-ResNet's penultimate layer as a space for enrolled words (issue 24, item 4).

`BCResNetFeatures(samples)` -> (48,) float32: the network's `/net/ReduceMean_output_0`, the tail's
last ReLU averaged over frequency and time (`BCResNet.features`), the input of the 1 x 1
classifier. The shipped ONNX file is hash-checked and loaded unchanged; the tensor is added as a
second graph output in memory only. The front end is the `bcresnet` back-end's: the (VAD-trimmed)
utterance centred in one second, then `log_mel`. `both(samples)` also returns the softmax, which
equals `BCResNetSpotter.probabilities`.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

PENULTIMATE = "/net/ReduceMean_output_0"
PROBS = "probs"


class BCResNetFeatures:
    """The penultimate features of the shipped (or `model_dir`'s) BC-ResNet for one utterance."""

    def __init__(self, model_dir: str | os.PathLike | None = None, threads: int = 1):
        import onnx
        import onnxruntime
        from onnx import TensorProto, helper

        from brave_sim.hashing import check_sha256
        from brave_sim.voice.recognizers.bcresnet import BCRESNET_DIR, META_FILE, NET_FILE

        model_dir = Path(model_dir) if model_dir else BCRESNET_DIR
        meta = json.loads((model_dir / META_FILE).read_text())
        network = meta.get("network", NET_FILE)
        check_sha256(model_dir / network, meta.get("sha256", {}).get(network), "the bcresnet network")
        model = onnx.load(str(model_dir / network))
        if PENULTIMATE not in {o for n in model.graph.node for o in n.output}:
            raise ValueError(f"{model_dir / network} has no tensor {PENULTIMATE}")
        model.graph.output.append(helper.make_tensor_value_info(PENULTIMATE, TensorProto.FLOAT, None))
        opts = onnxruntime.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        self._session = onnxruntime.InferenceSession(model.SerializeToString(), sess_options=opts,
                                                     providers=["CPUExecutionProvider"])
        self.classes = list(meta["classes"])

    def both(self, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((classes,) softmax, (48,) penultimate features) of the utterance centred in one second."""
        from brave_sim.voice.features import fit_to_clip, log_mel

        probs, feats = self._session.run([PROBS, PENULTIMATE], {"logmel": log_mel(fit_to_clip(samples)[None])})
        return probs[0], feats[0].astype(np.float32)

    def __call__(self, samples: np.ndarray) -> np.ndarray:
        return self.both(samples)[1]
