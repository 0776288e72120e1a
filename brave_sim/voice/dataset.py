"""A folder of labelled clips in the Speech Commands layout, and its split by speaker.

DIR/<word>/<speaker>_nohash_<n>.wav, DIR/_unknown_/<word>_<speaker>_nohash_<n>.wav and
DIR/_silence_/*.wav (noise; long files are cut into 1 s segments). Splitting by speaker keeps
every clip of a person on one side, so a trained model is measured only on voices it never heard.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brave_sim.errors import BraveError

UNKNOWN = "_unknown_"
SILENCE = "_silence_"
_SPEAKER = re.compile(r"(?:^|_)([0-9a-f]{8})_nohash_\d+$")


@dataclass(frozen=True)
class Clip:
    path: Path
    folder: str            # the folder it sits in: a word, _unknown_ or _silence_
    word: str              # the word spoken (for _unknown_ the file-name prefix), "" for noise
    speaker: str | None    # Speech Commands speaker id, None when the name carries none


def speaker_of(path: Path) -> str | None:
    m = _SPEAKER.search(path.stem)
    return m.group(1) if m else None


def list_clips(root: str | Path) -> list[Clip]:
    """Every WAV under DIR's word folders, sorted, with its folder, word and speaker."""
    root = Path(root)
    if not root.is_dir():
        raise BraveError(f"{root} is not a folder of word folders.")
    clips = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        for wav in sorted(folder.glob("*.wav")):
            if folder.name == SILENCE:
                word = ""
            elif folder.name == UNKNOWN:
                word = wav.stem.split("_")[0] if speaker_of(wav) else ""
            else:
                word = folder.name
            clips.append(Clip(wav, folder.name, word, speaker_of(wav)))
    if not clips:
        raise BraveError(f"{root} holds no WAV files in word folders.")
    return clips


def split_speakers(speakers, fractions=(0.6, 0.15, 0.25), seed: int = 0) -> dict[str, list[str]]:
    """Assign each speaker to train / val / test once, with a fixed seed."""
    ordered = sorted(set(speakers))
    order = np.random.default_rng(seed).permutation(len(ordered))
    n_train = int(round(fractions[0] * len(ordered)))
    n_val = int(round(fractions[1] * len(ordered)))
    picked = [ordered[i] for i in order]
    return {"train": sorted(picked[:n_train]), "val": sorted(picked[n_train:n_train + n_val]),
            "test": sorted(picked[n_train + n_val:])}


def noise_part(path: Path, seed: int = 0) -> str:
    """Noise files have no speaker: a stable hash of the name puts each in train / val / test."""
    h = int.from_bytes(path.name.encode(), "little") * 2654435761 + seed
    r = (h % 1000) / 1000.0
    return "train" if r < 0.6 else ("val" if r < 0.75 else "test")


def tuning_pieces(root: str | Path, speakers):
    """(clip, one-second-or-shorter audio) for the clips of `speakers` and the validation noise
    segments: what settings may be chosen on, never the test speakers."""
    from brave_sim.voice._audio import read_wav, segments_of

    speakers = set(speakers)
    for c in list_clips(root):
        if c.folder == SILENCE:
            if noise_part(c.path, 0) != "val":
                continue
            pieces = segments_of(read_wav(c.path), 1.0)
        elif c.speaker in speakers:
            pieces = [read_wav(c.path)]
        else:
            continue
        for piece in pieces:
            yield c, piece


def load_split(path: Path) -> dict:
    return json.loads(Path(path).read_text())
