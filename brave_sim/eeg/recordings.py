"""Real recordings in: any MNE-readable file, BrainFlow CSV and OpenBCI GUI text, mapped onto
the Cyton+Daisy montage by channel name and resampled to the target rate.

Everything comes back as an MNE Raw in volts with the file's annotations, so the rest of the
code (replay, trial cutting, training) sees one kind of object whatever the file was.
"""
from __future__ import annotations

import logging
import re
import warnings
from pathlib import Path

import mne
import numpy as np

from brave_sim.eeg.channels import match_channels, normalise_name, standard_montage
from brave_sim.eeg.trials import Trial, trial_spans  # noqa: F401  (Trial: re-exported)
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS

log = logging.getLogger(__name__)

#: Annotation names of the data sets used here, and the class each means.
#: EEGMMIDB: T0 rest, T1 left fist, T2 right fist (imagery runs R04/R08/R12 and movement runs
#: R03/R07/R11; in R05/R09/R13 T1/T2 mean both fists/feet, pass your own map for those).
#: MI-OpenBCI: MI_right_hand_grasp and rest.
DEFAULT_LABEL_MAP: dict[str, str] = {
    "T0": "idle", "T1": "left", "T2": "right",
    "left": "left", "right": "right", "idle": "idle", "rest": "idle",
    "MI_right_hand_grasp": "right", "MI_left_hand_grasp": "left",
}

#: The MI-OpenBCI channels (old 10-20 names) that map onto Cyton+Daisy positions.
MI_OPENBCI_CYTON_SUBSET: tuple[str, ...] = ("C3", "C4", "P7", "P8", "F7", "F8", "F3", "F4",
                                            "T7", "T8", "P3", "P4")

_MNE_SUFFIXES = (".edf", ".bdf", ".gdf", ".fif", ".fif.gz", ".vhdr", ".set", ".cnt", ".eeg")


def _read_mne(path: Path) -> mne.io.BaseRaw:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            raw = mne.io.read_raw(path, preload=True, verbose="error")
    except Exception as exc:  # any reader failure is a bad file, in one sentence
        raise BraveError(f"cannot read {path.name}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from exc
    _check_edf_complete(path, raw)
    return raw


def _check_edf_complete(path: Path, raw: mne.io.BaseRaw) -> None:
    """EDF/BDF headers say how many data records follow; MNE quietly reads what is there."""
    if path.suffix.lower() not in (".edf", ".bdf"):
        return
    with open(path, "rb") as fh:
        head = fh.read(256)
    try:
        n_records, rec_s = int(head[236:244].strip()), float(head[244:252].strip())
    except ValueError:
        return
    if n_records > 0 and raw.times.size / raw.info["sfreq"] < n_records * rec_s - 1e-6:
        raise BraveError(f"{path.name} is truncated: its header promises {n_records * rec_s:g} s "
                         f"but only {raw.times.size / raw.info['sfreq']:.1f} s of samples are there")


def _read_brainflow_csv(path: Path, board: str) -> mne.io.RawArray:
    from brave_sim.eeg.board import board_id_of
    from brave_sim.eeg.brainflow_api import BoardShim, DataFilter

    board_id = board_id_of(board)
    rows = [line for line in path.read_text().splitlines() if line.strip()]
    width = {len(r.split("\t")) for r in rows}
    if len(width) > 1:
        raise BraveError(f"{path.name} is truncated or damaged: its rows have "
                         f"{sorted(width)} columns")
    descr = BoardShim.get_board_descr(board_id)
    try:
        data = DataFilter.read_file(str(path))
    except Exception as exc:
        raise BraveError(f"cannot read {path.name} as a BrainFlow CSV file: {exc}") from exc
    if data.shape[0] != descr["num_rows"]:
        raise BraveError(f"{path.name} has {data.shape[0]} rows per sample but a {board} "
                         f"BrainFlow file has {descr['num_rows']}; pass the right board")
    names = descr.get("eeg_names", "").split(",")
    eeg = data[descr["eeg_channels"]] * 1e-6
    if len(names) != eeg.shape[0]:
        names = [f"EEG{i + 1}" for i in range(eeg.shape[0])]
    raw = mne.io.RawArray(eeg, mne.create_info(names, float(descr["sampling_rate"]), "eeg"), verbose=False)
    marks = data[descr["marker_channel"]]
    hits = np.flatnonzero(marks != 0)
    if hits.size:
        raw.set_annotations(mne.Annotations(hits / raw.info["sfreq"], np.zeros(hits.size),
                                            [f"{marks[i]:g}" for i in hits]))
    return raw


def _read_openbci_txt(path: Path) -> mne.io.RawArray:
    """OpenBCI GUI raw files: `%` header lines (sample rate), a column header naming
    `EXG Channel N` (GUI v5+) or, in older files, channels right after the sample index."""
    lines = path.read_text(errors="replace").splitlines()
    header = [ln for ln in lines if ln.startswith("%")]
    body = [ln for ln in lines if ln.strip() and not ln.startswith("%")]
    rate = next((float(m.group(1)) for ln in header
                 if (m := re.search(r"Sample Rate\s*=\s*([\d.]+)", ln))), None)
    n_ch = next((int(m.group(1)) for ln in header
                 if (m := re.search(r"Number of channels\s*=\s*(\d+)", ln))), None)
    if rate is None:
        raise BraveError(f"{path.name} has no '%Sample Rate' line: it is not an OpenBCI GUI recording")
    cols: list[int]
    if body and body[0].lstrip().startswith("Sample Index"):
        names = [c.strip() for c in body[0].split(",")]
        cols = [i for i, c in enumerate(names) if c.startswith("EXG Channel")]
        body = body[1:]
    else:
        cols = list(range(1, 1 + (n_ch or 16)))
    if not cols:
        raise BraveError(f"{path.name} names no 'EXG Channel' columns")
    rows = [r.split(",") for r in body]
    width = max(len(r) for r in rows)
    if rows and len(rows[-1]) < width:
        raise BraveError(f"{path.name} is truncated: its last row has {len(rows[-1])} of {width} fields")
    try:
        data = np.array([[float(r[c]) for c in cols] for r in rows]).T * 1e-6
    except ValueError as exc:
        raise BraveError(f"{path.name} has a sample that is not a number ({exc})") from exc
    names = [f"EXG{i}" for i in range(len(cols))]
    if len(cols) == len(CYTON_DAISY_CHANNELS):  # the GUI does not store labels: Cyton+Daisy order
        names = list(CYTON_DAISY_CHANNELS)
    elif len(cols) == 8:
        names = list(CYTON_DAISY_CHANNELS[:8])
    return mne.io.RawArray(data, mne.create_info(names, rate, "eeg"), verbose=False)


def _is_openbci_txt(path: Path) -> bool:
    with open(path, "r", errors="replace") as fh:
        return fh.readline().startswith("%OpenBCI")


def read_any(path, board: str = "cyton_daisy") -> mne.io.BaseRaw:
    """The file as it is (own channels and rate), in volts, with its annotations."""
    path = Path(path)
    if not path.exists():
        raise BraveError(f"recording {path} does not exist")
    name = path.name.lower()
    if name.endswith((".txt", ".csv")) and _is_openbci_txt(path):
        return _read_openbci_txt(path)
    if name.endswith((".csv", ".tsv")):
        return _read_brainflow_csv(path, board)
    if name.endswith(_MNE_SUFFIXES):
        return _read_mne(path)
    raise BraveError(f"{path.name}: unknown recording format (use EDF/BDF/GDF, FIF, BrainVision, "
                     "EEGLAB, a BrainFlow CSV or an OpenBCI GUI .txt file)")


def load_recording(path, ch_names=CYTON_DAISY_CHANNELS, sfreq: float | None = 125.0,
                   board: str = "cyton_daisy") -> mne.io.BaseRaw:
    """Load a recording onto the target montage: channels picked by name (case, EEGMMIDB dots
    and old 10-20 names T3/T4/T5/T6 forgiven), in `ch_names` order, resampled to `sfreq`.

    `ch_names=None` keeps every EEG channel of the file (dots stripped); MI-OpenBCI needs that,
    its 15 channels lack Fp1, Fp2, O1 and O2 (MI_OPENBCI_CYTON_SUBSET lists the 12 that map).
    `sfreq=None` keeps the file's rate. A missing channel is a BraveError naming it.
    """
    raw = read_any(path, board)
    eeg = [raw.ch_names[i] for i in mne.pick_types(raw.info, eeg=True, exclude=[])]
    if not eeg:
        raise BraveError(f"{Path(path).name} has no EEG channels")
    if ch_names is None:
        canonical = {normalise_name(c, aliases=False): c for c in standard_montage().ch_names}
        raw.pick(eeg)
        raw.rename_channels({c: canonical.get(normalise_name(c, aliases=False), c.strip(". "))
                             for c in raw.ch_names})
    else:
        mapping = match_channels(eeg, list(ch_names))
        raw.pick([mapping[c] for c in ch_names])
        renamed = {mapping[c]: c for c in ch_names}
        if any(k != v for k, v in renamed.items()):
            raw.rename_channels(renamed)
        raw.reorder_channels(list(ch_names))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        raw.set_montage(standard_montage(), match_case=False, on_missing="ignore")
    if sfreq is not None and abs(raw.info["sfreq"] - float(sfreq)) > 1e-6:
        log.info("resampling %s from %g Hz to %g Hz", Path(path).name, raw.info["sfreq"], sfreq)
        raw.resample(float(sfreq), verbose=False)
    return raw


def labelled_trials(raw: mne.io.BaseRaw, label_map: dict[str, str] | None = None,
                    min_s: float = 0.5) -> list[Trial]:
    """Cut a recording into labelled trials from its annotations (names mapped by `label_map`,
    also after a BrainVision `Type/` prefix; unmapped annotations are ignored)."""
    return trial_spans(raw, DEFAULT_LABEL_MAP if label_map is None else label_map, stop="start",
                       min_s=min_s)
