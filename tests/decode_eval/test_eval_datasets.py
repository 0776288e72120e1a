"""Windows are cut inside trials, labelled by the event map, and carry their trial and subject."""
import mne
import numpy as np
import pytest

from brave_sim.decode.evaluation.datasets import (expand_paths, load_trials, parse_event_map, subject_of, window_set,
                                       windows_from_raw)
from brave_sim.errors import BraveError


def _labelled_raw(n_trials=6, sfreq=125.0):
    """A recording whose samples inside trial k equal k+1 (and 0 between trials)."""
    n_ch, onset_gap, trial_s = 3, 6.0, 4.0
    data = np.zeros((n_ch, int((n_trials + 1) * onset_gap * sfreq)))
    onsets, names = [], []
    for k in range(n_trials):
        start = int((1 + k * onset_gap) * sfreq)
        data[:, start:start + int(trial_s * sfreq)] = (k + 1) * 1e-6  # volts -> k+1 µV
        onsets.append(start / sfreq)
        names.append("T1" if k % 2 == 0 else "T2")
    raw = mne.io.RawArray(data, mne.create_info(["C3", "Cz", "C4"], sfreq, "eeg"), verbose="error")
    raw.set_annotations(mne.Annotations(onsets, [trial_s] * n_trials, names))
    return raw


def test_windows_stay_inside_their_trial_and_carry_its_label():
    X, y, trial_ids = windows_from_raw(_labelled_raw(), "T1=left,T2=right", window=150, step=50)
    assert X.dtype == np.float32 and X.shape[1:] == (3, 150)
    assert len(np.unique(trial_ids)) == 6
    # every sample of a window belongs to its own trial: value == trial index + 1 µV
    np.testing.assert_allclose(X, (trial_ids + 1)[:, None, None].astype(np.float32) * np.ones_like(X), rtol=1e-5)
    assert list(y[trial_ids == 0]) == ["left"] * int(np.sum(trial_ids == 0))
    assert set(y[trial_ids == 1]) == {"right"}
    # 4 s trials, 150-sample windows every 50 samples: (500 - 150) / 50 + 1 = 8 per trial
    assert np.bincount(trial_ids).tolist() == [8] * 6


def test_tmin_tmax_limit_the_span():
    X, _, trial_ids = windows_from_raw(_labelled_raw(), {"T1": "left", "T2": "right"}, window=100, step=100,
                                       tmin=0.5, tmax=2.5)
    assert np.bincount(trial_ids).tolist() == [2] * 6  # 250 samples -> two 100-sample windows


def test_event_map_parsing():
    assert parse_event_map("T1=left, T2=right,T0=rest") == {"T1": "left", "T2": "right", "T0": "rest"}
    assert parse_event_map("left,right") == {"left": "left", "right": "right"}
    for bad in ("", "T1=left", "T1=left,,T2=right", "T1=left,T1=right", "=left,T2=right", "T1=a=b,T2=c"):
        with pytest.raises(BraveError):
            parse_event_map(bad)


def test_missing_events_are_one_sentence():
    with pytest.raises(BraveError, match="none of the events"):
        windows_from_raw(_labelled_raw(), "X1=left,X2=right")


def test_paths_folders_and_globs(data_dir, tmp_path):
    folder = data_dir / "eeg/eegmmidb16/S002"
    assert len(expand_paths([folder])) == 3
    assert len(expand_paths([str(data_dir / "eeg/eegmmidb16/S00[23]")])) == 6
    assert len(expand_paths([str(folder / "S002R0[48].edf")])) == 2
    with pytest.raises(BraveError, match="does not exist"):
        expand_paths([tmp_path / "nope.edf"])
    with pytest.raises(BraveError, match="no file matches"):
        expand_paths([str(tmp_path / "*.edf")])
    assert subject_of(folder / "S002R04.edf") == "S002"
    assert subject_of(data_dir / "eeg/mi_openbci/S03_R0_raw.fif") == "S003"
    assert subject_of(tmp_path / "sub-07_synthetic_raw.fif") == "S007"


def test_real_recordings_are_resampled_and_picked(two_subject_trials):
    trials = two_subject_trials
    assert trials.sfreq == 125.0 and len(trials.ch_names) == 16
    assert trials.data.shape[2] == 512  # 4.1 s at 125 Hz
    assert set(trials.subjects) == {"S002", "S003", "S004"}
    assert trials.classes == ("left", "right")
    ws = window_set(trials, 150, 50)
    assert ws.X.shape[1:] == (16, 150) and ws.X.dtype == np.float32
    assert 1.0 < float(ws.X.std()) < 200.0  # microvolts, not volts


def test_mi_openbci_keeps_its_own_channels(data_dir):
    trials = load_trials([data_dir / "eeg/mi_openbci/S02_R0_raw.fif"], "MI_right_hand_grasp=right,rest=rest",
                         ch_names=None)
    assert len(trials.ch_names) == 15 and len(trials) == 10
    assert sorted(trials.classes) == ["rest", "right"]
