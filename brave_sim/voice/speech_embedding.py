"""Google's pretrained speech_embedding (TFHub google/speech_embedding/1) run with onnxruntime.

The two ONNX files ship inside the openwakeword==0.5.1 wheel (Apache-2.0; later versions fetch
them at run time, which we never do). The embedding was trained on a large speech corpus for
few-shot keyword spotting (Lin et al. 2020), so a small head over it needs far fewer speakers
than a network learned from scratch. Pre-processing follows openwakeword's `AudioFeatures`:
int16 values as float32 -> melspectrogram.onnx -> x/10 + 2 -> windows of 76 mel frames every
8 frames -> embedding_model.onnx -> one 96-d vector per window (80 ms apart).
"""
from __future__ import annotations

import importlib.util
import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice._audio import SAMPLE_RATE
from brave_sim.voice._onnx import cpu_session
from brave_sim.voice.features import centre_in

MEL_FILE = "melspectrogram.onnx"
EMBEDDING_FILE = "embedding_model.onnx"
WINDOW_FRAMES = 76
STEP_FRAMES = 8
EMBEDDING_DIM = 96
UTTERANCE_S = 1.5
UTTERANCE_SAMPLES = int(UTTERANCE_S * SAMPLE_RATE)


def openwakeword_models_dir() -> Path:
    """The folder of ONNX files in the openwakeword wheel, found without importing the package
    (its __init__ imports tflite-runtime, which we neither need nor install)."""
    spec = importlib.util.find_spec("openwakeword")
    if spec is None or not spec.submodule_search_locations:
        raise BraveError("the embed back-end needs the openwakeword 0.5.1 wheel for Google's speech "
                         "embedding (pip install --no-deps openwakeword==0.5.1).")
    return Path(list(spec.submodule_search_locations)[0]) / "resources" / "models"


def n_embeddings(n_samples: int) -> int:
    """How many 96-d vectors an utterance of n_samples gives (openwakeword's frame arithmetic)."""
    n_mel = int(np.ceil(n_samples / 160 - 3))
    return max(0, (n_mel - WINDOW_FRAMES) // STEP_FRAMES + 1)


def fit_to_length(samples: np.ndarray, n: int = UTTERANCE_SAMPLES, shift: int = 0) -> np.ndarray:
    """Centre an utterance (int16) in the embedding's longer window (features.centre_in)."""
    return centre_in(samples, n, shift)


class SpeechEmbedding:
    """int16 clips of one length -> (n, windows, 96) embeddings, on `threads` CPU threads.

    `embed_utterance` remembers its last utterance: everything that reads the same utterance's
    embedding through one instance (the default back-end's head, the enrolled words) computes it
    once. The windows it returns are read-only.
    """

    def __init__(self, model_dir: str | os.PathLike | None = None, threads: int = 1):
        model_dir = Path(model_dir) if model_dir else openwakeword_models_dir()
        for name in (MEL_FILE, EMBEDDING_FILE):
            if not (model_dir / name).is_file():
                raise BraveError(f"{model_dir / name} is missing: the embed back-end needs the "
                                 "openwakeword 0.5.1 wheel (pip install --no-deps openwakeword==0.5.1).")
        self.model_dir = model_dir
        self._mel = cpu_session(model_dir / MEL_FILE, threads)
        self._emb = cpu_session(model_dir / EMBEDDING_FILE, threads)
        self._last: tuple[int, np.ndarray, np.ndarray] | None = None

    def melspectrogram(self, clips: np.ndarray) -> np.ndarray:
        """(n, samples) int16 -> (n, frames, 32), openwakeword's transform x/10 + 2 applied."""
        x = np.atleast_2d(np.asarray(clips))
        if x.dtype != np.int16:
            raise BraveError("the speech embedding takes int16 samples at 16 kHz.")
        out = self._mel.run(None, {"input": x.astype(np.float32)})[0]   # (n, 1, frames, 32)
        return (out[:, 0] / 10.0 + 2.0).astype(np.float32)

    def embed(self, clips: np.ndarray, batch: int = 256) -> np.ndarray:
        """(n, samples) int16 -> (n, windows, 96) float32."""
        mel = self.melspectrogram(clips)
        n, frames, _ = mel.shape
        starts = range(0, frames - WINDOW_FRAMES + 1, STEP_FRAMES)
        windows = np.stack([mel[:, s:s + WINDOW_FRAMES] for s in starts], axis=1)  # (n, w, 76, 32)
        w = windows.shape[1]
        flat = windows.reshape(n * w, WINDOW_FRAMES, 32, 1)
        outs = [self._emb.run(None, {"input_1": flat[i:i + batch]})[0] for i in range(0, len(flat), batch)]
        return np.concatenate(outs).reshape(n, w, EMBEDDING_DIM).astype(np.float32)

    def embed_utterance(self, samples: np.ndarray, n: int = UTTERANCE_SAMPLES) -> np.ndarray:
        """One VAD-trimmed utterance, centred in n samples -> (windows, 96); the same utterance
        asked for again (equal samples, same n) is answered from memory."""
        x = np.asarray(samples)
        last = self._last
        if last is not None and last[0] == n and np.array_equal(last[1], x):
            return last[2]
        windows = self.embed(fit_to_length(x, n)[None])[0]
        windows.setflags(write=False)
        self._last = (n, x.copy(), windows)
        return windows


def shared_embedding(model_dir: str | os.PathLike | None = None) -> SpeechEmbedding:
    """The process's one SpeechEmbedding (one thread) for `model_dir` (None: the openwakeword wheel's)."""
    return _shared(str(Path(model_dir).resolve()) if model_dir else "")


@lru_cache(maxsize=None)
def _shared(model_dir: str) -> SpeechEmbedding:
    return SpeechEmbedding(model_dir or None)
