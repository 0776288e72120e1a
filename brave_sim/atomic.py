"""Files written whole or not at all: a reader (or a run after a crash) sees the old content or
the new, never half of one.

The data go to a temporary file beside the target, are fsync'ed, and the file is renamed over
the target (`os.replace`, atomic on one file system); the folder is fsync'ed too, so the rename
itself survives a power cut. On any error the temporary file is removed and the target is as it
was.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Replace `path` with `data` atomically; returns the path."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)
    return path


def write_json_atomic(path: str | os.PathLike, value, *, indent: int | None = 1,
                      sort_keys: bool = False, default=None) -> Path:
    """Replace `path` with `value` as JSON (one trailing newline) atomically; returns the path."""
    text = json.dumps(value, indent=indent, sort_keys=sort_keys, default=default) + "\n"
    return write_bytes_atomic(path, text.encode("utf-8"))


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass    # some file systems cannot fsync a folder
    finally:
        os.close(fd)
