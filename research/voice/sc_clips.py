"""The clips of `speech_train` a recipe may learn from, with each speaker's Speech Commands split.

speech_train (../shared/data/speech_train) holds Ogg/Opus clips of 2,272 speakers none of whom is
in the test folder: <word>/<speaker>_nohash_<n>.opus and _unknown_/<speaker>_nohash_<n>_<word>.opus.
Words RESERVED for the enrolment evaluation (`happy` and the rare `_unknown_` words other than
bed and cat) are never listed: no recipe here trains, tunes or sets a threshold on them.
The split is the data set's own rule (SHA-1 of the speaker id; 10 % validation, 10 % testing),
so "training" and "validation" speakers are the ones Speech Commands itself names.
"""
from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.voice.dataset import UNKNOWN

#: kept out of every fit and threshold: the enrolment evaluation's "new words" (issue 16)
RESERVED = frozenset({"happy", "bird", "house", "dog", "marvin", "eight", "two", "six", "one", "four", "five"})
#: the `_unknown_` words used as real speech that is no command
NEGATIVE_WORDS = ("bed", "cat")
_NAME = re.compile(r"^([0-9a-f]{8})_nohash_(\d+)(?:_([a-z]+))?$")
_MAX_PER_CLASS = 2 ** 27 - 1


@dataclass(frozen=True)
class TrainClip:
    path: Path
    label: str      # a command word, or _unknown_ for bed / cat
    word: str       # the word spoken
    speaker: str
    split: str      # "training" or "validation" (the data set's rule)


def speech_commands_split(speaker: str, validation_pct: float = 10.0, testing_pct: float = 10.0) -> str:
    """Speech Commands' `which_set`: the SHA-1 of the speaker id decides, so a speaker's clips
    all fall on one side."""
    h = int(hashlib.sha1(speaker.encode()).hexdigest(), 16)
    pct = (h % (_MAX_PER_CLASS + 1)) * (100.0 / _MAX_PER_CLASS)
    if pct < validation_pct:
        return "validation"
    if pct < validation_pct + testing_pct:
        return "testing"
    return "training"


def list_train_clips(root: str | Path, words) -> list[TrainClip]:
    """Every usable clip under root (sorted): the folders named in `words`, and the
    NEGATIVE_WORDS of `_unknown_` labelled `_unknown_`; reserved words are skipped."""
    root = Path(root)
    if not root.is_dir():
        raise BraveError(f"{root} is not a speech_train folder (word folders of .opus clips).")
    out = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        if folder.name != UNKNOWN and folder.name not in words:
            continue
        for f in sorted(folder.glob("*.opus")):
            m = _NAME.match(f.stem)
            if not m:
                continue
            speaker, word = m.group(1), (m.group(3) or folder.name)
            if folder.name == UNKNOWN and word not in NEGATIVE_WORDS:
                continue
            if word in RESERVED:
                continue
            label = UNKNOWN if folder.name == UNKNOWN else folder.name
            out.append(TrainClip(f, label, word, speaker, speech_commands_split(speaker)))
    if not out:
        raise BraveError(f"{root} holds no usable .opus clips.")
    return out


def read_opus(path: Path):
    """16 kHz mono int16 samples of one clip (soundfile decodes Ogg/Opus)."""
    import numpy as np
    import soundfile as sf

    x, rate = sf.read(str(path), dtype="int16")
    if rate != 16000:
        raise BraveError(f"{path} is at {rate} Hz, not 16 kHz.")
    return np.asarray(x if x.ndim == 1 else x[:, 0], np.int16)
