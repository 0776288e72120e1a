"""Back-end `whisper`: faster-whisper from a local model folder; the transcript counts only
when it is exactly one of the words."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError


class Whisper:
    """faster-whisper (CTranslate2) from a local model folder; optional, imported only here.

    The transcript counts only when it is exactly one of the words (punctuation and case aside),
    so a sentence or an unknown word is a rejection, not the nearest command.
    """

    name = "whisper"

    def __init__(self, words, model_dir: str | os.PathLike | None = None, min_logprob: float = -1.0):
        model_dir = model_dir or os.environ.get("BRAVE_WHISPER_MODEL")
        if not model_dir or not Path(model_dir).is_dir():
            raise BraveError("the whisper back-end needs a local faster-whisper model folder "
                             "(--model-dir DIR or $BRAVE_WHISPER_MODEL); nothing is downloaded.")
        try:
            from faster_whisper import WhisperModel
        except ImportError:
            raise BraveError("the whisper back-end needs faster-whisper (pip install faster-whisper).") from None
        self._words = tuple(words)
        self.min_logprob = min_logprob
        self._model = WhisperModel(str(model_dir), device="cpu", compute_type="int8",
                                   cpu_threads=1, local_files_only=True)

    @property
    def words(self) -> tuple[str, ...]:
        return self._words

    def transcribe(self, samples: np.ndarray) -> tuple[str | None, float]:
        audio = np.asarray(samples, np.float32) / 32768.0
        segments, _ = self._model.transcribe(audio, language="en", beam_size=1, vad_filter=False,
                                             initial_prompt=", ".join(self._words))
        segments = list(segments)
        text = "".join(s.text for s in segments).lower()
        word = "".join(ch for ch in text if ch.isalpha() or ch == " ").strip()
        if not segments or word not in self._words:
            return None, 0.0
        logprob = float(np.mean([s.avg_logprob for s in segments]))
        if logprob < self.min_logprob:
            return None, float(np.exp(logprob))
        return word, float(np.exp(logprob))
