"""One reading of annotations into trial spans: each caller's stop rule cuts real recordings
exactly as its own code did before they shared `trial_spans`."""
import mne
import numpy as np
import pytest

from brave_sim.decode.evaluation.datasets import trials_from_raw
from brave_sim.decode.train import TrainSettings, trial_windows
from brave_sim.eeg.recordings import DEFAULT_LABEL_MAP, labelled_trials, load_recording
from brave_sim.eeg.trials import label_of, trial_spans, window_starts

pytestmark = pytest.mark.filterwarnings("ignore:pkg_resources is deprecated")

EVENTS = {"T0": "idle", "T1": "left", "T2": "right"}


@pytest.fixture(scope="module", params=["eegmmidb/S001/S001R04.edf", "eegmmidb16/S002/S002R04.edf"])
def raw(request, data_dir):
    return load_recording(data_dir / "eeg" / request.param)


def _annotations(raw):
    return [(on - raw.first_time, dur, str(d)) for on, dur, d in
            zip(raw.annotations.onset, raw.annotations.duration, raw.annotations.description)]


def test_training_rule_is_the_old_training_cut(raw):
    # train.trial_windows before: the end time's own sample, cut at the recording's end
    sf, n = raw.info["sfreq"], raw.n_times
    old = [(int(round((on + 0.5) * sf)), min(int(round((on + dur) * sf)), n), EVENTS[d])
           for on, dur, d in _annotations(raw) if d in EVENTS]
    got = [(t.start, t.stop, t.label) for t in trial_spans(raw, EVENTS, 0.5, stop="end")]
    assert got == old and len(got) == 30


def test_replay_rule_is_the_old_labelled_trials(raw):
    # recordings.labelled_trials before: the span rounded after the start, >= 0.5 s kept
    sf, n = raw.info["sfreq"], raw.n_times
    old = []
    for on, dur, d in _annotations(raw):
        start = int(round(on * sf))
        stop = min(int(round(start + dur * sf)), n)
        if d in DEFAULT_LABEL_MAP and start >= 0 and stop - start >= 0.5 * sf:
            old.append((start, stop, DEFAULT_LABEL_MAP[d]))
    assert [(t.start, t.stop, t.label) for t in labelled_trials(raw)] == old
    # the training rule ends at most one sample away from this one
    end_rule = [t.stop for t in trial_spans(raw, DEFAULT_LABEL_MAP, stop="end")]
    diffs = np.array(end_rule) - np.array([s for _, s, _ in old])
    assert np.abs(diffs).max() <= 1


def test_fixed_rule_is_the_old_data_set_cut(raw):
    # datasets.trials_from_raw before: one length for all, trials past the end dropped
    sf = raw.info["sfreq"]
    probe = raw.copy().load_data()
    probe._data[:] = np.arange(raw.n_times)[None, :] * 1e-6      # each sample holds its index (µV)
    n_samples = int(round((3.0 - 0.5) * sf))
    old = [(int(round((on + 0.5) * sf)), EVENTS[d]) for on, _, d in _annotations(raw) if d in EVENTS]
    old = [(s, lab) for s, lab in old if s + n_samples <= raw.n_times]
    data, labels = trials_from_raw(probe, EVENTS, 0.5, 3.0)
    assert data.shape[2] == n_samples
    assert [(int(round(row[0, 0])), lab) for row, lab in zip(data, labels)] == old
    assert np.all(np.diff(data[:, 0, :], axis=1) == 1)               # contiguous samples


def test_training_windows_slide_inside_each_span(raw):
    settings = TrainSettings(tmin=0.5, window=150, step=25)
    index = np.tile(np.arange(raw.n_times, dtype=float), (len(raw.ch_names), 1))
    X, y, trials = trial_windows(index, raw, EVENTS, settings, trial_offset=3)
    spans = trial_spans(raw, EVENTS, 0.5, stop="end")
    want = [(s, t.label, 3 + i) for i, t in enumerate(spans) for s in range(t.start, t.stop - 150 + 1, 25)]
    assert [(int(x[0, 0]), lab, int(k)) for x, lab, k in zip(X, y, trials)] == want


def test_onsets_are_read_from_the_first_sample_whatever_the_meas_date():
    # a recording that starts 2.5 s into its acquisition, with and without a measurement date:
    # MNE stores onsets from the acquisition start either way, and puts the event at sample 100
    info = mne.create_info(2, 100.0, "eeg")
    for dated in (False, True):
        raw = mne.io.RawArray(np.zeros((2, 1000)), info.copy(), first_samp=250, verbose="error")
        if dated:
            raw.set_meas_date(0)
        raw.set_annotations(mne.Annotations([1.0], [2.0], ["T1"]))
        events, _ = mne.events_from_annotations(raw, verbose="error")
        (span,) = trial_spans(raw, EVENTS)
        assert span.start == events[0, 0] - raw.first_samp == 100 and span.stop == 300


def test_labels_also_after_a_type_prefix_and_windows_fit():
    assert label_of("Comment/T2", EVENTS) == "right" and label_of("T9", EVENTS) is None
    assert window_starts(10, 60, 20, 15).tolist() == [10, 25, 40]
    assert window_starts(10, 29, 20, 15).size == 0
