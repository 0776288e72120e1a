"""Voice: audio in, VAD, the command vocabulary, the listener thread; the offline recognisers
behind one registry are in `voice.recognizers`.

Names are imported on first use (PEP 562), so `brave_sim.voice.vocabulary` and a `brave run`
with the simulated voice model do not pay for onnxruntime and pocketsphinx at import.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "SAMPLE_RATE": "_audio", "as_int16_mono": "_audio", "espeak": "_audio",
    "read_wav": "_audio", "write_wav": "_audio",
    "BACKENDS": "recognizers", "make_backend": "recognizers",
    "PocketSphinx": "recognizers.sphinx", "Whisper": "recognizers.whisper",
    "DEFAULT_BACKEND": "recognizer", "CommandRecognizer": "recognizer",
    "SileroVAD": "vad",
    "EmbedSpotter": "recognizers.embed_head", "SpeechEmbedding": "speech_embedding",
    "EmbedKwsFusion": "recognizers.fusion_embed", "WhisperFusion": "recognizers.fusion_whisper",
    "WhisperScorer": "recognizers.whisper_scores",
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
