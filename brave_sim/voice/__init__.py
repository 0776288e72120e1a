"""Voice: audio in, VAD, offline ASR back-ends, the command vocabulary, the listener thread.

Names are imported on first use (PEP 562), so `brave_sim.voice.vocabulary` and a `brave run`
with the simulated voice model do not pay for onnxruntime and pocketsphinx at import.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "SAMPLE_RATE": "_audio", "as_int16_mono": "_audio", "espeak": "_audio",
    "read_wav": "_audio", "write_wav": "_audio",
    "BACKENDS": "backends", "KeywordSpotter": "backends", "PocketSphinx": "backends",
    "Whisper": "backends", "make_backend": "backends",
    "DEFAULT_BACKEND": "recognizer", "CommandRecognizer": "recognizer",
    "SileroVAD": "vad",
    "EmbedSpotter": "embed", "SpeechEmbedding": "speech_embedding", "EmbedKwsFusion": "fusion_embed",
    "WhisperFusion": "fusion_whisper", "WhisperScorer": "whisper_scores",
    "FusionRecognizer": "fusion", "SphinxScorer": "sphinx_scores",
    "DEFAULT": "vocabulary", "DEFAULT_VOCABULARY": "vocabulary", "Vocabulary": "vocabulary",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'brave_sim.voice' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"brave_sim.voice.{module}"), name)
    globals()[name] = value
    return value
