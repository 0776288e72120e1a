"""`CommandRecognizer`: one utterance of audio in, one command (or None) out.

VAD first (Silero), so noise never reaches the recogniser; then the back-end's word, mapped to a
command by the vocabulary. A word the back-end knows but the vocabulary lacks is no command.
"""
from __future__ import annotations

import time

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.interfaces import Command
from brave_sim.voice.recognizers import DEFAULT_BACKEND, make_backend
from brave_sim.voice.vad import SileroVAD
from brave_sim.voice.vocabulary import DEFAULT, Vocabulary

__all__ = ["DEFAULT_BACKEND", "CommandRecognizer"]


class CommandRecognizer:
    """Recognise one command word in 16 kHz mono int16 audio of one utterance.

    backend: a name of the recogniser registry (`voice.recognizers.BACKENDS`; default
    DEFAULT_BACKEND); `model_dir` overrides its model folder (`whisper` needs one: a local
    faster-whisper model). `vad=None` skips the VAD (the audio is then taken to be speech).
    `profile`: a voice profile folder (brave voice-enroll) whose words join the vocabulary,
    routed beside the back-end's (recognizers.enrolled.EnrolledRouter). `last_timing` holds the
    seconds each stage took.
    """

    def __init__(self, backend: str = DEFAULT_BACKEND, vocabulary: Vocabulary = DEFAULT,
                 vad: SileroVAD | None | bool = True, model_dir=None, profile=None):
        self.backend = make_backend(backend, vocabulary.words, model_dir)
        if profile is not None:
            from brave_sim.voice.profile import load_profile
            from brave_sim.voice.recognizers.enrolled import EnrolledRouter
            enrolled = load_profile(profile)
            vocabulary = vocabulary.extended(enrolled.meanings)
            self.backend = EnrolledRouter(self.backend, enrolled.matcher())
        self.vocabulary = vocabulary
        self.backend_name = backend
        self.vad = SileroVAD() if vad is True else (vad or None)
        self.last_timing: dict[str, float] = {}
        self.last_word: str | None = None

    def recognize(self, samples: np.ndarray, t: float = 0.0) -> Command | None:
        x = np.asarray(samples)
        if x.ndim != 1 or x.dtype != np.int16:
            raise BraveError("recognize() takes 1-D int16 samples at 16 kHz (see voice._audio.as_int16_mono).")
        t0 = time.perf_counter()
        speech = self.vad.trim(x) if self.vad is not None else x
        t1 = time.perf_counter()
        word, confidence = (None, 0.0) if speech is None or len(speech) == 0 else self.backend.transcribe(speech)
        t2 = time.perf_counter()
        self.last_timing = {"vad_s": t1 - t0, "asr_s": t2 - t1, "total_s": t2 - t0}
        self.last_word = word
        if word is None:
            return None
        return self.vocabulary.command(word, confidence, t=t, latency_s=t2 - t0)
