"""One file hash for every model, bundle and cache check, so they all agree on what "the same file" means."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from brave_sim.errors import BraveError


def file_sha256(path: str | os.PathLike) -> str:
    """Hex sha256 of a file, read in 1 MiB blocks (model files run to ~75 MB)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def check_sha256(path: str | os.PathLike, want: str | None, what: str, fix: str = "restore it or retrain") -> None:
    """The one check of a file against the sha256 recorded for it: a file that is missing, or whose
    sha256 is not `want` (None: no hash was recorded), is refused with one BraveError sentence
    naming `what` it is, its path, and `fix`; a matching file returns quietly."""
    path = Path(path)
    if not path.is_file():
        raise BraveError(f"{what} ({path}) is missing; {fix}.")
    if want is None or file_sha256(path) != want:
        raise BraveError(f"{what} ({path}) was altered: it does not match the hash it was recorded with; {fix}.")
