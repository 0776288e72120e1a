"""Enrolment: a wearer's clips of the words no public data set has -> a voice profile.

Each clip is checked before it is used (16 kHz, not silent, not clipped, long enough), trimmed
by the same VAD the recogniser runs, and kept as its speech-embedding windows (enrolled.py says
how they are matched). The clips themselves are only read, never changed or removed.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import soundfile

from brave_sim.errors import BraveError
from brave_sim.voice._audio import SAMPLE_RATE, as_int16_mono
from brave_sim.voice.profile import VoiceProfile
from brave_sim.voice.vocabulary import DEFAULT, Vocabulary

#: the words the default back-end learnt from thousands of real Speech Commands speakers:
#: enrolling them would only shadow a better model
REAL_SPEECH_WORDS = ("yes", "no", "up", "down", "left", "right", "stop", "go")
#: the fewest clips a word needs: one- and two-clip figures are far off the goal (docs/voice.md)
MIN_CLIPS = 3
AUDIO_SUFFIXES = (".wav", ".flac", ".ogg", ".opus")
MIN_FILE_S = 0.3
MIN_SPEECH_S = 0.15
#: a clip is clipped when more than this share of its samples sits at full scale
CLIPPED_SHARE = 0.002
FULL_SCALE = 32440   # 99 % of int16


def parse_words(spec: str, vocabulary: Vocabulary = DEFAULT) -> dict[str, tuple[str, object]]:
    """ "elbow,fingers,grab=grip" -> {word: (kind, value)}: a vocabulary word keeps its meaning,
    NEW=WORD gives a new word WORD's meaning."""
    meanings: dict[str, tuple[str, object]] = {}
    for item in filter(None, (p.strip().lower() for p in spec.split(","))):
        word, _, like = item.partition("=")
        word, like = word.strip(), (like.strip() or word.strip())
        if not re.fullmatch(r"[a-z][a-z'-]*", word):
            raise BraveError(f"{word!r} is not a word (letters only).")
        if word in meanings:
            raise BraveError(f"{word!r} is listed twice in --words.")
        if word in REAL_SPEECH_WORDS:
            raise BraveError(f"{word!r} is already recognised from real speech by the default back-end; "
                             "enrolment is for words no public data set has.")
        command = vocabulary.command(like)
        if command is None:
            raise BraveError(f"{like!r} is not a vocabulary word; give a new word a meaning as NEW=WORD "
                             f"(e.g. grab=grip), WORD one of {', '.join(vocabulary.words)}.")
        meanings[word] = (command.kind, command.value)
    if not meanings:
        raise BraveError("--words names no word (e.g. --words elbow,fingers,grip).")
    return meanings


def read_enrolment_clip(path: Path) -> np.ndarray:
    """A clip as 16 kHz mono int16, or a BraveError if it is at another rate, short or clipped."""
    try:
        data, rate = soundfile.read(str(path), dtype="int16", always_2d=False)
    except (RuntimeError, soundfile.LibsndfileError) as exc:
        raise BraveError(f"cannot read enrolment clip {path}: {exc}.") from None
    if rate != SAMPLE_RATE:
        raise BraveError(f"enrolment clip {path} is at {rate} Hz; record or convert it to {SAMPLE_RATE} Hz "
                         f"(e.g. sox IN -r {SAMPLE_RATE} OUT.wav).")
    x = as_int16_mono(data, rate)
    if len(x) < MIN_FILE_S * SAMPLE_RATE:
        raise BraveError(f"enrolment clip {path} is too short ({len(x) / SAMPLE_RATE:.2f} s; "
                         f"at least {MIN_FILE_S} s with the word in it).")
    if np.mean(np.abs(x.astype(np.int32)) >= FULL_SCALE) > CLIPPED_SHARE:
        raise BraveError(f"enrolment clip {path} is clipped (too loud); record it again further from the microphone.")
    return x


def speech_of(path: Path, samples: np.ndarray, vad) -> np.ndarray:
    """The VAD-trimmed word, or a BraveError if the clip holds no speech or too little."""
    speech = vad.trim(samples)
    if speech is None or len(speech) == 0:
        raise BraveError(f"enrolment clip {path} holds no speech (silent or noise only).")
    if len(speech) < MIN_SPEECH_S * SAMPLE_RATE:
        raise BraveError(f"enrolment clip {path} holds too little speech ({len(speech) / SAMPLE_RATE:.2f} s).")
    return speech


def clips_of(folder: Path, word: str) -> list[Path]:
    return sorted(p for p in (folder / word).glob("*") if p.suffix.lower() in AUDIO_SUFFIXES)


def enrol_folder(folder: str | Path, meanings: dict[str, tuple[str, object]], min_clips: int = MIN_CLIPS,
                 vad=None, embedding=None) -> VoiceProfile:
    """A profile from FOLDER/<word>/*.wav for each word of `meanings`; every clip must pass."""
    from brave_sim.voice.speech_embedding import SpeechEmbedding
    from brave_sim.voice.vad import SileroVAD

    folder = Path(folder)
    if not folder.is_dir():
        raise BraveError(f"{folder} is not a folder of word folders (FOLDER/elbow/*.wav, ...).")
    paths = {w: clips_of(folder, w) for w in meanings}
    for word, found in paths.items():
        if len(found) < min_clips:
            raise BraveError(f"{word!r} has {len(found)} clip{'s' * (len(found) != 1)} in {folder / word}; "
                             f"enrolment needs at least {min_clips} of each word.")
    vad = vad or SileroVAD()
    embedding = embedding or SpeechEmbedding()
    windows, clip_words, sources = [], [], []
    for word, found in paths.items():
        for path in found:
            speech = speech_of(path, read_enrolment_clip(path), vad)
            windows.append(embedding.embed_utterance(speech))
            clip_words.append(word)
            sources.append(str(path))
    return VoiceProfile(dict(meanings), np.stack(windows), clip_words, sources)
