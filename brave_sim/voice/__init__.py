"""Voice: audio in, VAD, the command vocabulary, the listener thread; the offline recognisers
behind one registry are in `voice.recognizers`.

Names are imported on first use (PEP 562), so `brave_sim.voice.vocabulary` and a `brave run`
with the simulated voice model do not pay for onnxruntime and pocketsphinx at import.
"""
from __future__ import annotations

from brave_sim.lazy import lazy_exports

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


__getattr__ = lazy_exports(__name__, _EXPORTS, globals())
