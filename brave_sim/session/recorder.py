"""Nothing recorded is lost: a cue-based recording written to disk as it arrives, read back as
an annotated MNE Raw, and saved as FIF and as BIDS for MNE, MOABB or EEGLAB users.

`StreamRecorder(folder)` is a CalibrationObserver that keeps `folder/stream/`:

    header.json    channels, rate, units, schedule, start time (written once, atomically)
    samples.f64    append-only frames of little-endian float64: timestamp, then one value per
                   channel in µV (8 * (1 + n_channels) bytes a frame)
    markers.tsv    append-only lines `time  kind  label  duration` (kind: cue, rest, end)

Every chunk and marker is handed to the operating system as it arrives (a `kill -9` loses at
most the chunk being written), and both files are fsync'ed at least once a second of wall time
(a power cut loses at most the last second). A reader drops a torn last frame or line. The
format is described in docs/recording_format.md.
"""
from __future__ import annotations

import datetime as _dt
import errno
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

from brave_sim.atomic import write_json_atomic
from brave_sim.errors import BraveError

FORMAT = "brave-stream"
VERSION = 1
STREAM_DIR = "stream"
HEADER_FILE = "header.json"
SAMPLES_FILE = "samples.f64"
MARKERS_FILE = "markers.tsv"
MARKER_COLUMNS = ("time", "kind", "label", "duration")
#: Most wall seconds between two fsyncs while data arrive.
SYNC_EVERY_S = 1.0
_FULL = (errno.ENOSPC, errno.EDQUOT)


class StreamRecorder:
    """Writes a recording to `folder/stream/` as it arrives (a CalibrationObserver).

    A stream already in the folder (an earlier, maybe interrupted, try) is moved aside to
    `stream.1`, `stream.2`, ... rather than overwritten. A write that fails (a full disk) is
    one sentence (BraveError); what was written before stays readable with `read_stream`.
    """

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.kept = self.folder / STREAM_DIR  # where the recording is (named in error messages)
        self._fds: dict[str, int] = {}
        self._n_channels = 0
        self._last_sync = 0.0
        self._failed = False

    # -- the observer --------------------------------------------------------------------
    def on_start(self, *, ch_names, sfreq, trials, trial_s, rest_s, t_start) -> None:
        self.close()
        self._failed = False
        self._n_channels = len(ch_names)
        header = {"format": FORMAT, "version": VERSION, "ch_names": [str(c) for c in ch_names],
                  "sfreq": float(sfreq), "units": "uV",
                  "frame": {"dtype": "<f8", "columns": ["timestamp", *map(str, ch_names)]},
                  "samples_file": SAMPLES_FILE, "markers_file": MARKERS_FILE,
                  "clock": "seconds of the recording's clock (simulated or wall)",
                  "t_start": float(t_start),
                  "start_time": _dt.datetime.now(_dt.timezone.utc).isoformat(),
                  "schedule": {"trials": [[float(o), str(lab)] for o, lab in trials],
                               "trial_s": float(trial_s), "rest_s": float(rest_s)}}
        self._guard(self._begin, header)

    def on_chunk(self, data, timestamps) -> None:
        data = np.asarray(data, dtype=np.float64)
        ts = np.asarray(timestamps, dtype=np.float64)
        if not ts.size or self._failed or not self._fds:
            return
        if data.shape != (self._n_channels, ts.size):
            raise BraveError(f"a chunk of shape {data.shape} does not fit a recording of "
                             f"{self._n_channels} channels ({ts.size} timestamps).")
        frames = np.column_stack([ts, data.T]).astype("<f8", copy=False)
        self._guard(self._append, SAMPLES_FILE, frames.tobytes())

    def on_cue(self, t, label, duration_s) -> None:
        self._marker(t, "cue", label, duration_s)

    def on_rest(self, t) -> None:
        self._marker(t, "rest")

    def on_end(self, t) -> None:
        self._marker(t, "end")
        self.close()

    def close(self) -> None:
        """Flush, fsync and close (idempotent; after a failed write, closes quietly)."""
        fds, self._fds = self._fds, {}
        if fds and not self._failed:
            self._guard(self._sync, fds)
        for fd in fds.values():
            try:
                os.close(fd)
            except OSError:
                pass

    # -- writing -------------------------------------------------------------------------
    def _begin(self, header: dict) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        if self.kept.exists() and any(self.kept.iterdir()):
            k = 1
            while (self.folder / f"{STREAM_DIR}.{k}").exists():
                k += 1
            os.replace(self.kept, self.folder / f"{STREAM_DIR}.{k}")
        self.kept.mkdir(exist_ok=True)
        write_json_atomic(self.kept / HEADER_FILE, header)
        flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND
        for name in (SAMPLES_FILE, MARKERS_FILE):
            self._fds[name] = os.open(self.kept / name, flags, 0o644)
        self._append(MARKERS_FILE, ("\t".join(MARKER_COLUMNS) + "\n").encode())
        self._sync(self._fds)
        _fsync_dir(self.kept)
        _fsync_dir(self.folder)

    def _marker(self, t, kind: str, label="", duration=None) -> None:
        if self._failed or not self._fds:
            return
        label = " ".join(str(label).split())  # no tab or newline inside a field
        fields = (repr(float(t)), kind, label, "" if duration is None else repr(float(duration)))
        self._guard(self._append, MARKERS_FILE, ("\t".join(fields) + "\n").encode())

    def _append(self, name: str, payload: bytes) -> None:
        fd, view = self._fds[name], memoryview(payload)
        try:
            while view:
                view = view[os.write(fd, view):]
        except OSError as exc:
            exc.filename = exc.filename or str(self.kept / name)
            raise
        if time.monotonic() - self._last_sync >= SYNC_EVERY_S:
            self._sync(self._fds)

    def _sync(self, fds: dict) -> None:
        for fd in fds.values():
            try:
                os.fsync(fd)
            except OSError as exc:
                if exc.errno != errno.EINVAL:  # a special file (a pipe, /dev/...) has no fsync
                    raise
        self._last_sync = time.monotonic()

    def _guard(self, fn, *args) -> None:
        try:
            fn(*args)
        except OSError as exc:
            self._failed = True
            where = exc.filename or self.kept
            what = ("the disk is full" if exc.errno in _FULL
                    else f"the recording could not be written ({exc.strerror or exc})")
            raise BraveError(f"{what}: writing {where} failed; what was written before is kept "
                             f"in {self.kept}.") from None


# -- reading -----------------------------------------------------------------------------
def read_header(folder: Path) -> dict:
    """The header of the stream in `folder` (the folder holding stream/, or stream/ itself)."""
    d = _stream_dir(folder)
    try:
        header = json.loads((d / HEADER_FILE).read_text())
        if header.get("format") != FORMAT:
            raise ValueError
        header["ch_names"], header["sfreq"]
    except (OSError, ValueError, KeyError, TypeError):
        raise BraveError(f"{folder} holds no recording this version wrote "
                         f"(no readable {STREAM_DIR}/{HEADER_FILE}).") from None
    return header


def read_markers(folder: Path) -> list[dict]:
    """The markers on record, in order (a torn last line dropped): dicts of time, kind, label,
    duration (None for rest and end)."""
    d = _stream_dir(folder)
    read_header(folder)
    try:
        text = (d / MARKERS_FILE).read_bytes().decode("utf-8", errors="replace")
    except FileNotFoundError:
        return []
    lines = text.split("\n")[:-1]  # the piece after the last newline is torn (or empty)
    out = []
    for line in lines[1:]:
        fields = line.split("\t")
        if len(fields) != len(MARKER_COLUMNS):
            continue
        t, kind, label, duration = fields
        out.append({"time": float(t), "kind": kind, "label": label,
                    "duration": float(duration) if duration else None})
    return out


def read_frames(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """(timestamps (n,), data (n_channels, n) µV) of every whole frame on record."""
    header = read_header(folder)
    n_ch = len(header["ch_names"])
    try:
        flat = np.fromfile(_stream_dir(folder) / SAMPLES_FILE, dtype="<f8")
    except FileNotFoundError:
        flat = np.zeros(0)
    n = flat.size // (1 + n_ch)
    frames = flat[: n * (1 + n_ch)].reshape(n, 1 + n_ch)
    return frames[:, 0].astype(np.float64), frames[:, 1:].T.astype(np.float64)


def read_stream(folder: Path):
    """The recording in `folder` as an MNE Raw in volts, annotated with its cues.

    Same data and cue onsets as `record_calibration` returns for the same session; a torn last
    frame is dropped, and a cue after the last sample on record is left out (no data follow it).
    """
    import mne

    header = read_header(folder)
    ts, data = read_frames(folder)
    if not ts.size:
        raise BraveError(f"the recording in {_stream_dir(folder)} holds no complete sample yet.")
    sfreq = float(header["sfreq"])
    info = mne.create_info(list(header["ch_names"]), sfreq, "eeg")
    raw = mne.io.RawArray(np.nan_to_num(data) * 1e-6, info, verbose="error")
    try:
        raw.set_meas_date(_dt.datetime.fromisoformat(header["start_time"]))
    except (KeyError, ValueError, TypeError):
        pass
    cues = [m for m in read_markers(folder) if m["kind"] == "cue"]
    idx = [int(ts.searchsorted(m["time"])) for m in cues]
    kept = [(i, m) for i, m in zip(idx, cues) if i < ts.size]
    with warnings.catch_warnings():  # a cue the recording stopped in is cut at its end
        warnings.filterwarnings("ignore", "Limited", RuntimeWarning)
        raw.set_annotations(mne.Annotations([i / sfreq for i, _ in kept],
                                            [m["duration"] for _, m in kept],
                                            [m["label"] for _, m in kept]))
    return raw


def _stream_dir(folder: Path) -> Path:
    folder = Path(folder)
    return folder if (folder / HEADER_FILE).exists() else folder / STREAM_DIR


# -- saving a finished recording ---------------------------------------------------------
def save_fif(raw, path: Path) -> Path:
    """`raw` as FIF at `path`, in double precision like the stream (nothing rounded away);
    written to a temporary name, then renamed, so a crash never leaves half a file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial.fif")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        raw.save(tmp, fmt="double", overwrite=True, verbose="error")
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise BraveError(f"could not save {path}: {exc.strerror or exc}.") from None
    return path


def bids_label(text: str) -> str:
    """`text` as a BIDS label (letters and digits only), e.g. a session name as the subject."""
    label = "".join(c for c in str(text) if c.isascii() and c.isalnum())
    if not label:
        raise BraveError(f"{text!r} has no letter or digit to make a BIDS label of.")
    return label


def save_bids(raw, bids_root: Path, subject: str, session: str, task: str,
              line_freq: float | None = None) -> Path:
    """`raw` as BIDS EEG under `bids_root` (mne-bids: BrainVision data, events.tsv from the
    annotations, the sidecars); returns the data file's path. `line_freq` (50 or 60 Hz) goes
    into the sidecar when known."""
    import mne_bids

    try:
        bids_path = mne_bids.BIDSPath(subject=subject, session=session, task=task,
                                      datatype="eeg", root=Path(bids_root))
    except ValueError as exc:
        raise BraveError(f"not a BIDS label: {exc} (use letters and digits; see bids_label).") from None
    if line_freq is not None:
        raw = raw.copy()
        raw.info["line_freq"] = float(line_freq)
    try:
        out = mne_bids.write_raw_bids(raw, bids_path, format="BrainVision", allow_preload=True,
                                      overwrite=True, verbose="error")
    except OSError as exc:
        raise BraveError(f"could not write BIDS under {bids_root}: {exc.strerror or exc}.") from None
    return Path(out.fpath)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
