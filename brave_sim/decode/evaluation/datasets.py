"""Labelled EEG windows from recordings, cut so that evaluation can group them by trial.

A trial is one annotated cue (e.g. EEGMMIDB `T1`, MI-OpenBCI `MI_right_hand_grasp`, a synthetic
`left`). Every window carries the id of the trial it was cut from and the subject it belongs to,
so that cross-validation can keep all windows of a trial (or of a subject) on one side of a split.
Samples leave this module as float32 microvolts, as the decoder gets them online.
"""
from __future__ import annotations

import glob
import re
from dataclasses import dataclass, field
from pathlib import Path

import mne
import numpy as np

from brave_sim.eeg.trials import label_of, trial_spans, window_starts
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ

#: File types `load_windows` accepts when it is given a folder.
RECORDING_SUFFIXES = (".edf", ".bdf", ".gdf", ".fif", ".fif.gz")
DEFAULT_WINDOW = 150
DEFAULT_STEP = 25
_V_TO_UV = 1e6


# ----------------------------------------------------------------------------- parsing
def parse_event_map(text: str) -> dict[str, str]:
    """`"T1=left,T2=right,T0=rest"` -> {"T1": "left", ...}; a bare name maps to itself."""
    if not isinstance(text, str) or not text.strip():
        raise BraveError("--events is empty; give it like T1=left,T2=right[,T0=rest].")
    mapping: dict[str, str] = {}
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise BraveError(f"--events {text!r} has an empty entry; give it like T1=left,T2=right.")
        key, sep, label = item.partition("=")
        key, label = key.strip(), (label.strip() if sep else key.strip())
        if not key or not label or "=" in label:
            raise BraveError(f"--events entry {item!r} is not ANNOTATION=label, e.g. T1=left.")
        if key in mapping:
            raise BraveError(f"--events names the annotation {key!r} twice.")
        mapping[key] = label
    if len(set(mapping.values())) < 2:
        raise BraveError(f"--events {text!r} needs at least two different classes.")
    return mapping


def expand_paths(patterns) -> list[Path]:
    """Files, folders (searched recursively for recordings) and glob patterns -> sorted files."""
    if isinstance(patterns, (str, Path)):
        patterns = [patterns]
    def in_folder(folder: Path) -> list[Path]:
        hits = sorted(p for p in folder.rglob("*") if p.name.lower().endswith(RECORDING_SUFFIXES))
        if not hits:
            raise BraveError(f"the folder {folder} holds no EEG recording ({', '.join(RECORDING_SUFFIXES)}).")
        return hits

    found: list[Path] = []
    for pattern in patterns:
        pattern = str(pattern)
        path = Path(pattern)
        if path.is_dir():
            hits = in_folder(path)
        elif path.is_file():
            hits = [path]
        elif glob.has_magic(pattern):
            matches = sorted(Path(p) for p in glob.glob(pattern, recursive=True))
            hits = [f for m in matches for f in (in_folder(m) if m.is_dir() else [m])]
            if not hits:
                raise BraveError(f"no file matches {pattern}.")
        else:
            raise BraveError(f"the file {pattern} does not exist.")
        found.extend(hits)
    unique = list(dict.fromkeys(p.resolve() for p in found))
    if not unique:
        raise BraveError("no EEG file was given.")
    return unique


_SUBJECT_PATTERN = re.compile(r"(?:^|[^a-z])(?:s|sub|subject)[-_]?(\d+)", re.IGNORECASE)


def subject_of(path: Path) -> str:
    """Subject id from a file name (`S002R04.edf`, `S02_R0_raw.fif`, `subject_3.fif`) or its folder."""
    for text in (path.name, path.parent.name):
        match = _SUBJECT_PATTERN.search(text)
        if match:
            return f"S{int(match.group(1)):03d}"
    return path.stem


# ----------------------------------------------------------------------------- loading
def _canonical(name: str) -> str:
    return name.strip().rstrip(".").lower()


def read_recording(path: Path, ch_names=CYTON_DAISY_CHANNELS, sfreq: float | None = CYTON_DAISY_SFREQ) -> mne.io.BaseRaw:
    """Read one file as an MNE Raw (volts) with `ch_names` picked by name and resampled to `sfreq`.

    Uses the EEG package's `load_recording` when it is installed; MNE directly otherwise.
    `ch_names=None` keeps the file's own EEG channels (e.g. MI-OpenBCI's 15).
    """
    try:
        from brave_sim.eeg.recordings import load_recording  # the shared loader, when present
    except ImportError:
        load_recording = None
    if load_recording is not None:
        return load_recording(path, ch_names=ch_names, sfreq=sfreq)
    path = Path(path)
    try:
        if path.name.lower().endswith((".fif", ".fif.gz")):
            raw = mne.io.read_raw_fif(path, preload=True, verbose="error")
        else:
            raw = mne.io.read_raw(path, preload=True, verbose="error")
    except Exception as exc:  # MNE raises many types for unreadable files
        raise BraveError(f"cannot read {path} as EEG ({type(exc).__name__}: {exc}).") from None
    if ch_names is None:
        raw.pick("eeg")
    else:
        by_name = {_canonical(n): n for n in raw.ch_names}
        missing = [n for n in ch_names if _canonical(n) not in by_name]
        if missing:
            raise BraveError(f"{path.name} lacks the channels {', '.join(missing)}.")
        raw.pick([by_name[_canonical(n)] for n in ch_names])
        raw.rename_channels({by_name[_canonical(n)]: n for n in ch_names})
    if sfreq is not None and abs(raw.info["sfreq"] - sfreq) > 1e-6:
        raw.resample(sfreq, verbose="error")
    return raw


def band_pass(raw: mne.io.BaseRaw, band: tuple[float, float] | None) -> mne.io.BaseRaw:
    """Causal Butterworth band-pass over the continuous recording, like the online filters."""
    if band is None:
        return raw
    lo, hi = band
    raw.filter(lo, hi, method="iir", phase="forward", verbose="error",
               iir_params=dict(order=4, ftype="butter", output="sos"))
    return raw


# ----------------------------------------------------------------------------- cutting
@dataclass
class TrialSet:
    """Whole trials (n_trials, n_channels, n_samples) µV with one label and subject per trial."""

    data: np.ndarray
    labels: np.ndarray
    subjects: np.ndarray
    sources: np.ndarray
    ch_names: tuple[str, ...]
    sfreq: float
    classes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.labels)


def trials_from_raw(raw: mne.io.BaseRaw, event_map: dict[str, str], tmin: float = 0.0,
                    tmax: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Cut every annotation named in `event_map` from tmin to tmax s after its onset.

    tmax=None takes the shortest duration of the selected annotations. Trials that would run past
    the end of the recording are dropped. Returns (data µV float32, labels).
    """
    ann = raw.annotations
    wanted = [i for i, d in enumerate(ann.description) if label_of(str(d), event_map) is not None]
    if not wanted:
        present = sorted(set(ann.description)) or ["none"]
        raise BraveError(f"none of the events {', '.join(event_map)} appears in "
                         f"{Path(raw.filenames[0]).name if raw.filenames and raw.filenames[0] else 'the recording'}"
                         f" (it has: {', '.join(present)}).")
    if tmax is None:
        tmax = float(min(ann.duration[i] for i in wanted))
    n_samples = int(round((tmax - tmin) * raw.info["sfreq"]))
    if n_samples <= 0:
        raise BraveError(f"the trial span {tmin}..{tmax} s is empty.")
    signal = raw.get_data() * _V_TO_UV
    spans = trial_spans(raw, event_map, tmin, tmax, stop="fixed", whole=True)
    if not spans:
        return np.empty((0, signal.shape[0], n_samples), np.float32), np.empty(0, dtype=object)
    return (np.asarray([signal[:, t.start:t.stop] for t in spans], dtype=np.float32),
            np.asarray([t.label for t in spans], dtype=object))


def windows_from_trials(trials: np.ndarray, window: int = DEFAULT_WINDOW, step: int = DEFAULT_STEP):
    """(n_trials, n_ch, n_samples) -> windows (n_windows, n_ch, window) and the trial index of each."""
    if window > trials.shape[2]:
        raise BraveError(f"a window of {window} samples is longer than the trial ({trials.shape[2]} samples).")
    starts = window_starts(0, trials.shape[2], window, step)
    idx = starts[:, None] + np.arange(window)[None, :]
    windows = trials[:, :, idx]                       # (n_trials, n_ch, n_starts, window)
    windows = windows.transpose(0, 2, 1, 3).reshape(-1, trials.shape[1], window)
    trial_index = np.repeat(np.arange(len(trials)), len(starts))
    return np.ascontiguousarray(windows, dtype=np.float32), trial_index


def windows_from_raw(raw: mne.io.BaseRaw, event_map: dict[str, str] | str, window: int = DEFAULT_WINDOW,
                     step: int = DEFAULT_STEP, tmin: float = 0.0, tmax: float | None = None):
    """Sliding windows inside each labelled trial of one recording.

    Returns (X float32 µV (n_windows, n_channels, window), y labels, trial_ids): every window of a
    trial shares its trial id (0..n_trials-1 in this recording), for grouped cross-validation.
    """
    if isinstance(event_map, str):
        event_map = parse_event_map(event_map)
    trials, labels = trials_from_raw(raw, event_map, tmin, tmax)
    X, trial_ids = windows_from_trials(trials, window, step)
    return X, labels[trial_ids], trial_ids


#: Ocular ICA per (file, channels, rate), fitted once per process (it reads neither band nor labels).
_OCULAR_ICA: dict = {}


def load_trials(paths, event_map: dict[str, str] | str, ch_names=CYTON_DAISY_CHANNELS,
                sfreq: float | None = CYTON_DAISY_SFREQ, band: tuple[float, float] | None = (8.0, 30.0),
                tmin: float = 0.0, tmax: float | None = None, progress=None, eog: str = "keep") -> TrialSet:
    """Read, pick, resample, band-pass (causal) and cut every file; trials of all files together.
    `eog="regress"` regresses the EOG derivations out of each recording after the band-pass
    (brave_sim.decode.evaluation.audit.regress_eog); `eog="ica"` removes its ocular ICA components
    before it (audit.remove_ocular_ica). `progress` (brave_sim.progress, None: silent) counts
    the files read."""
    from brave_sim.progress import tasks_of

    if eog not in ("keep", "regress", "ica"):
        raise BraveError(f"eog={eog!r} is none of 'keep', 'regress', 'ica'.")
    if isinstance(event_map, str):
        event_map = parse_event_map(event_map)
    files = expand_paths(paths)
    datas, labels, subjects, sources = [], [], [], []
    names, rate = None, None
    task = tasks_of(progress).task(len(files), "reading recordings")
    for path in files:
        task.update(f"reading {path.name}")
        raw = read_recording(path, ch_names=ch_names, sfreq=sfreq)
        if eog == "ica":
            from brave_sim.decode.evaluation.audit import ocular_ica, remove_ocular_ica
            key = (str(Path(path).resolve()), tuple(raw.ch_names), float(raw.info["sfreq"]))
            if key not in _OCULAR_ICA:
                try:
                    _OCULAR_ICA[key] = ocular_ica(raw)
                except BraveError as exc:
                    raise BraveError(f"{path.name}: {exc}") from None
            remove_ocular_ica(raw, _OCULAR_ICA[key])
        raw = band_pass(raw, band)
        if eog == "regress":
            from brave_sim.decode.evaluation.audit import regress_eog
            regress_eog(raw)
        if names is None:
            names, rate = tuple(raw.ch_names), float(raw.info["sfreq"])
        elif tuple(raw.ch_names) != names or abs(raw.info["sfreq"] - rate) > 1e-6:
            raise BraveError(f"{path.name} has other channels or another rate than {files[0].name}.")
        data, lab = trials_from_raw(raw, event_map, tmin, tmax)
        datas.append(data)
        labels.append(lab)
        subjects += [subject_of(path)] * len(lab)
        sources += [str(path)] * len(lab)
        task.advance()
    task.update("reading recordings")
    task.close()
    lengths = {d.shape[2] for d in datas if len(d)}
    if len(lengths) > 1:  # files with other annotation durations: cut all to the shortest
        n = min(lengths)
        datas = [d[:, :, :n] for d in datas]
    data = np.concatenate(datas)
    if len(data) == 0:
        raise BraveError("no complete trial could be cut from the given files.")
    labels = np.concatenate(labels)
    classes = tuple(dict.fromkeys(v for v in event_map.values() if v in set(labels)))
    return TrialSet(data, labels, np.asarray(subjects, dtype=object), np.asarray(sources, dtype=object),
                    names, rate, classes)


@dataclass
class WindowSet:
    """Windows with their labels, trial ids (unique across files) and subject ids."""

    X: np.ndarray
    y: np.ndarray
    trial_ids: np.ndarray
    subject_ids: np.ndarray
    ch_names: tuple[str, ...]
    sfreq: float
    classes: tuple[str, ...] = field(default=())


def window_set(trials: TrialSet, window: int = DEFAULT_WINDOW, step: int = DEFAULT_STEP) -> WindowSet:
    """Cut a TrialSet into windows; a window's trial id is its trial's index in the TrialSet."""
    X, trial_ids = windows_from_trials(trials.data, window, step)
    return WindowSet(X, trials.labels[trial_ids], trial_ids, trials.subjects[trial_ids],
                     trials.ch_names, trials.sfreq, trials.classes)


def load_windows(paths, event_map, window: int = DEFAULT_WINDOW, step: int = DEFAULT_STEP, **kw) -> WindowSet:
    """Shortcut: `load_trials(paths, event_map, **kw)` cut into windows."""
    return window_set(load_trials(paths, event_map, **kw), window, step)
