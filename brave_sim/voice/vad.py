"""Silero VAD run directly with onnxruntime, so the recogniser only ever sees speech.

The silero-vad wheel bundles the ONNX model; we feed it 512-sample frames (32 ms at 16 kHz)
with its 64-sample context and recurrent state, as its own `OnnxWrapper` does, but in numpy
so that neither torch nor torchaudio is needed at run time.
"""
from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.voice._audio import SAMPLE_RATE, to_float
from brave_sim.voice._onnx import cpu_session

FRAME = 512
CONTEXT = 64


def silero_model_path() -> str:
    """The ONNX file inside the silero-vad wheel, found without importing it (that pulls in torch)."""
    spec = importlib.util.find_spec("silero_vad")
    if spec is None or not spec.submodule_search_locations:
        raise BraveError("silero-vad is not installed (pip install silero-vad).")
    return os.path.join(list(spec.submodule_search_locations)[0], "data", "silero_vad.onnx")


@dataclass(frozen=True)
class SpeechSegment:
    start: int  # sample index
    end: int


class SileroVAD:
    """Speech probability per 32 ms frame and the speech segments of an utterance.

    `threshold` is the speech probability a frame needs; `min_speech_s` drops blips shorter than
    that; `pad_s` keeps a little audio around each segment so word onsets are not clipped.
    """

    def __init__(self, threshold: float = 0.5, min_speech_s: float = 0.08, pad_s: float = 0.1,
                 min_silence_s: float = 0.15, model_path: str | None = None):
        self.threshold = threshold
        self.min_speech_s = min_speech_s
        self.pad_s = pad_s
        self.min_silence_s = min_silence_s
        self._session = cpu_session(model_path or silero_model_path())
        self._sr = np.array(SAMPLE_RATE, dtype=np.int64)

    def frame_probabilities(self, samples: np.ndarray) -> np.ndarray:
        """Speech probability of each 512-sample frame (the last frame zero-padded)."""
        x = to_float(samples)
        n_frames = max(1, -(-len(x) // FRAME))
        x = np.concatenate([np.zeros(CONTEXT, np.float32), x,
                            np.zeros(n_frames * FRAME - len(x), np.float32)])
        state = np.zeros((2, 1, 128), np.float32)
        probs = np.empty(n_frames, np.float32)
        for i in range(n_frames):
            chunk = x[i * FRAME:(i + 1) * FRAME + CONTEXT][None, :]
            out, state = self._session.run(None, {"input": chunk, "state": state, "sr": self._sr})
            probs[i] = out[0, 0]
        return probs

    def segments(self, samples: np.ndarray) -> list[SpeechSegment]:
        """Speech segments (sample ranges, padded), merged across gaps under `min_silence_s`."""
        speech = self.frame_probabilities(samples) >= self.threshold
        runs, start = [], None
        for i, s in enumerate(np.append(speech, False)):
            if s and start is None:
                start = i
            elif not s and start is not None:
                runs.append([start, i])
                start = None
        gap = self.min_silence_s * SAMPLE_RATE / FRAME
        merged: list[list[int]] = []
        for run in runs:
            if merged and run[0] - merged[-1][1] < gap:
                merged[-1][1] = run[1]
            else:
                merged.append(run)
        pad = int(self.pad_s * SAMPLE_RATE)
        keep = []
        for a, b in merged:
            if (b - a) * FRAME < self.min_speech_s * SAMPLE_RATE:
                continue
            keep.append(SpeechSegment(max(0, a * FRAME - pad), min(len(samples), b * FRAME + pad)))
        return keep

    def trim(self, samples: np.ndarray) -> np.ndarray | None:
        """The utterance from the first speech onset to the last offset, or None if no speech."""
        segs = self.segments(samples)
        if not segs:
            return None
        return samples[segs[0].start:segs[-1].end]
