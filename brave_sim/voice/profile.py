"""A wearer's voice profile on disk: profile.json + one safetensors file of clip embeddings.

Why this shape: plain JSON and safetensors (no pickle) with the embeddings file's sha256 in the
JSON, so a damaged or swapped file is refused at load with one sentence. The embeddings file is
named by its content and profile.json is replaced by a rename, so a failed or interrupted
enrolment leaves the previous profile whole and loadable. The wearer's recordings (clips/) are
never written or removed here.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brave_sim.atomic import write_bytes_atomic, write_json_atomic
from brave_sim.errors import BraveError
from brave_sim.hashing import check_sha256

PROFILE_JSON = "profile.json"
FORMAT = "brave-voice-profile/1"


@dataclass
class VoiceProfile:
    """Enrolled words, what each means, and the raw embedding windows (n, windows, 96) of every clip."""

    meanings: dict[str, tuple[str, object]]
    windows: np.ndarray
    clip_words: list[str]
    sources: list[str] = field(default_factory=list)   # where each clip came from (for the wearer)

    @property
    def words(self) -> list[str]:
        return list(self.meanings)

    def matcher(self):
        from brave_sim.voice.recognizers.enrolled import EnrolledWords
        return EnrolledWords(self.words, self.windows, self.clip_words)


def save_profile(profile: VoiceProfile, folder: str | os.PathLike) -> Path:
    """Write the profile into `folder` (created); the old one stays until the new one is whole."""
    from safetensors.numpy import save

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    blob = save({"windows": np.ascontiguousarray(profile.windows, np.float32)})
    digest = hashlib.sha256(blob).hexdigest()
    name = f"embeddings-{digest[:16]}.safetensors"
    write_bytes_atomic(folder / name, blob)
    meta = {"format": FORMAT, "meanings": {w: list(m) for w, m in profile.meanings.items()},
            "clip_words": list(profile.clip_words), "sources": list(profile.sources),
            "embeddings_file": name, "sha256": {name: digest}}
    write_json_atomic(folder / PROFILE_JSON, meta)
    for old in folder.glob("embeddings-*.safetensors"):  # derived data only, never a recording
        if old.name != name:
            old.unlink()
    return folder / PROFILE_JSON


def load_profile(folder: str | os.PathLike) -> VoiceProfile:
    """The profile in `folder`, or a BraveError saying why it cannot be used."""
    from safetensors.numpy import load_file

    folder = Path(folder)
    path = folder / PROFILE_JSON
    if not path.is_file():
        raise BraveError(f"no voice profile at {folder} (make one: brave voice-enroll --profile {folder} ...).")
    try:
        meta = json.loads(path.read_text())
        if meta.get("format") != FORMAT:
            raise ValueError(f"format {meta.get('format')!r}, not {FORMAT}")
        name = meta["embeddings_file"]
        if Path(name).name != name:
            raise ValueError(f"{name} is not a file name")
        check_sha256(folder / name, meta["sha256"].get(name), "its embeddings file", fix="enrol again or restore it")
        windows = load_file(str(folder / name))["windows"]
        clip_words = [str(w) for w in meta["clip_words"]]
        meanings = {str(w): (str(m[0]), m[1]) for w, m in meta["meanings"].items()}
        if len(clip_words) != len(windows) or not meanings or not set(clip_words) <= set(meanings):
            raise ValueError("its clips and words disagree")
    except BraveError as exc:
        raise BraveError(f"the voice profile at {folder} is damaged: {exc}") from None
    except (OSError, ValueError, KeyError, TypeError, IndexError, AttributeError) as exc:
        raise BraveError(f"the voice profile at {folder} is damaged ({exc}); enrol again or restore it.") from None
    return VoiceProfile(meanings, windows, clip_words, [str(s) for s in meta.get("sources", [])])
