"""Nothing recorded is lost: the stream on disk equals the session, survives a kill -9, a source
that stops and a full disk, and a finished session reads back from FIF and BIDS."""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import mne
import numpy as np
import pytest

from brave_sim.session.calibration import record_calibration
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS
from brave_sim.session.recorder import (MARKERS_FILE, SAMPLES_FILE, STREAM_DIR, StreamRecorder,
                                        read_frames, read_markers, read_stream, save_bids,
                                        save_fif)

REPO = Path(__file__).resolve().parents[2]
QUIET = dict(log=lambda *a: None)


def _session(folder, **kw):
    """A short simulated calibration (2 cues per class), recorded to `folder`."""
    kw = {"seed": 4, "trial_s": 1.0, "rest_s": 0.5, **QUIET, **kw}
    return record_calibration("synthetic", 2, observers=[StreamRecorder(folder), *kw.pop("also", ())],
                              **kw)


def _same(a, b, times_atol=0.0):
    np.testing.assert_array_equal(a.get_data(), b.get_data())
    np.testing.assert_allclose(a.annotations.onset, b.annotations.onset, rtol=0, atol=times_atol)
    np.testing.assert_allclose(a.annotations.duration, b.annotations.duration, rtol=0,
                               atol=times_atol)
    assert list(a.annotations.description) == list(b.annotations.description)
    assert a.ch_names == b.ch_names and a.info["sfreq"] == b.info["sfreq"]


def test_the_stream_on_disk_is_the_session_record_calibration_returns(tmp_path):
    raw = _session(tmp_path)
    back = read_stream(tmp_path)
    _same(raw, back)
    assert len(back.annotations) == 6 and back.info["meas_date"] is not None
    assert read_stream(tmp_path / STREAM_DIR).n_times == raw.n_times  # the stream folder itself
    # a second recording moves the first aside instead of overwriting it
    _session(tmp_path, seed=5)
    _same(raw, read_stream(tmp_path / f"{STREAM_DIR}.1"))


def test_a_torn_last_frame_and_line_are_dropped(tmp_path):
    raw = _session(tmp_path)
    d = tmp_path / STREAM_DIR
    with open(d / SAMPLES_FILE, "ab") as f:
        f.write(b"\x01" * 8 * 5)  # five of a frame's 17 values
    with open(d / MARKERS_FILE, "ab") as f:
        f.write(b"99.5\tcue\tle")
    _same(raw, read_stream(tmp_path))
    assert [m["kind"] for m in read_markers(tmp_path)][-1] == "end"


def test_a_folder_that_is_not_a_stream_is_one_sentence(tmp_path):
    with pytest.raises(BraveError, match="holds no recording"):
        read_stream(tmp_path)
    (tmp_path / STREAM_DIR).mkdir()
    (tmp_path / STREAM_DIR / "header.json").write_text("{not json")
    with pytest.raises(BraveError, match="holds no recording"):
        read_stream(tmp_path)


def test_fif_and_bids_read_back_with_the_same_data_and_cues(tmp_path):
    import mne_bids

    _session(tmp_path)
    raw = read_stream(tmp_path)
    fif = save_fif(raw, tmp_path / "calibration" / "raw.fif")
    # FIF keeps annotation times as float32: the same to far under a sample
    _same(raw, mne.io.read_raw_fif(fif, preload=True, verbose="error"),
          times_atol=0.01 / raw.info["sfreq"])
    vhdr = save_bids(raw, tmp_path / "bids", subject="w1", session="01", task="calibration",
                     line_freq=50)
    assert vhdr.suffix == ".vhdr" and vhdr.exists()
    path = mne_bids.get_bids_path_from_fname(vhdr)
    path.update(root=tmp_path / "bids")
    back = mne_bids.read_raw_bids(path, verbose="error")
    data = raw.get_data()
    # BrainVision stores float32: equal to its precision, far below any EEG amplitude
    np.testing.assert_allclose(back.get_data(), data, rtol=0, atol=1e-6 * np.abs(data).max())
    assert list(back.annotations.description) == list(raw.annotations.description)
    np.testing.assert_allclose(back.annotations.onset, raw.annotations.onset,
                               atol=1 / raw.info["sfreq"])
    np.testing.assert_allclose(back.annotations.duration, raw.annotations.duration)
    assert back.info["line_freq"] == 50
    with pytest.raises(BraveError, match="BIDS label"):
        save_bids(raw, tmp_path / "bids", subject="w_1", session="01", task="calibration")


class _DiskFillsUp:
    """After `after` chunks, the samples file's descriptor is pointed at /dev/full (a real
    kernel device whose writes fail with ENOSPC), found through /proc like any other process's."""

    def __init__(self, folder, after):
        self.target = (Path(folder) / STREAM_DIR / SAMPLES_FILE).resolve()
        self.after, self.n = after, 0

    def on_chunk(self, data, ts):
        self.n += 1
        if self.n != self.after:
            return
        for fd in os.listdir("/proc/self/fd"):
            try:
                if Path(os.readlink(f"/proc/self/fd/{fd}")) == self.target:
                    full = os.open("/dev/full", os.O_WRONLY)
                    os.dup2(full, int(fd))
                    os.close(full)
            except OSError:
                pass


@pytest.mark.skipif(not os.path.exists("/dev/full") or not os.path.isdir("/proc/self/fd"),
                    reason="needs Linux's /dev/full and /proc")
def test_a_full_disk_is_one_sentence_and_what_was_written_stays(tmp_path):
    whole = _session(tmp_path / "ref")
    with pytest.raises(BraveError, match="the disk is full: writing .*samples.f64 failed; what was "
                                         "written before is kept in"):
        _session(tmp_path, also=[_DiskFillsUp(tmp_path, after=60)])
    kept = read_stream(tmp_path)
    assert 0 < kept.n_times < whole.n_times
    np.testing.assert_array_equal(kept.get_data(), whole.get_data()[:, :kept.n_times])


def test_a_source_that_stops_is_one_sentence_and_the_recording_stays(tmp_path):
    sfreq, n = 125.0, 300  # 2.4 s: the source stops just after the first cue (at 2 s)
    rng = np.random.default_rng(0)
    data = rng.normal(0, 20e-6, (len(CYTON_DAISY_CHANNELS), n))
    file = tmp_path / "short_raw.fif"
    mne.io.RawArray(data, mne.create_info(list(CYTON_DAISY_CHANNELS), sfreq, "eeg"),
                    verbose="error").save(file, verbose="error")
    with pytest.raises(BraveError, match=r"stopped sending for 1\.\d s at cue 1 of 6; what was "
                                         r"recorded is in .*stream"):
        # a long rest after cue 1: a late tick on a loaded machine still stalls before cue 2
        record_calibration(f"replay:{file}", 2, trial_s=1.0, rest_s=2.0, stall_s=1.0,
                           observers=[StreamRecorder(tmp_path / "rec")], **QUIET)
    kept = read_stream(tmp_path / "rec")
    assert kept.n_times == n  # every sample the source sent, as sent (float32 µV)
    np.testing.assert_allclose(kept.get_data(), data, rtol=1e-6, atol=0)
    assert list(kept.annotations.description) == [read_markers(tmp_path / "rec")[0]["label"]]


CHILD = """
import sys
from pathlib import Path
from brave_sim.session.calibration import record_calibration
from brave_sim.session.recorder import StreamRecorder

class Report:  # after the recorder: tells the parent what the recorder has been given
    n = 0
    def on_chunk(self, data, ts):
        self.n += len(ts)
        print("chunk", self.n, len(ts), repr(float(ts[-1])), flush=True)
    def on_cue(self, t, label, duration_s):
        print("cue", repr(float(t)), label, flush=True)

record_calibration("brainflow:synthetic", 10, trial_s=1.0, rest_s=0.5, log=lambda *a: None,
                   observers=[StreamRecorder(Path(sys.argv[1])), Report()])
print("finished", flush=True)
"""


def test_a_kill_9_mid_calibration_keeps_all_but_the_last_second(tmp_path):
    pytest.importorskip("brainflow")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    err = tmp_path / "child.err"
    with open(err, "w") as errors:
        child = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path / "rec")],
                                 stdout=subprocess.PIPE, stderr=errors, text=True, env=env, cwd=REPO)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(child.stdout), daemon=True)
    reader.start()

    def past_first_cue():  # seconds of samples the recorder was given since the first cue
        done = [x.split() for x in list(lines) if x.endswith("\n")]
        cues = [float(x[1]) for x in done if x[0] == "cue"]
        given = [float(x[3]) for x in done if x[0] == "chunk"]
        return given[-1] - cues[0] if cues and given else -1.0

    deadline = time.monotonic() + 180  # a slow, loaded machine: wait for the data, not a time
    try:
        # kill once the recorder has had 1.5 s of samples after the first cue (at 2 s)
        while past_first_cue() < 1.5:
            assert child.poll() is None, f"the recording ended before the kill: {err.read_text()}"
            assert time.monotonic() < deadline, "the recording never got going"
            time.sleep(0.05)
        child.send_signal(signal.SIGKILL)
    finally:
        if child.poll() is None:
            child.kill()
        child.wait()
    reader.join(30)
    assert child.returncode == -signal.SIGKILL and not any(x.startswith("finished") for x in lines)

    lines = [line for line in lines if line.endswith("\n")]  # a line torn by the kill is no news
    chunks = [line.split() for line in lines if line.startswith("chunk")]
    n_given, last_ts = int(chunks[-1][1]), float(chunks[-1][3])
    biggest = max(int(c[2]) for c in chunks)
    kept = read_stream(tmp_path / "rec")
    sfreq = kept.info["sfreq"]
    print(f"kill -9: {n_given} samples given to the recorder, {kept.n_times} on disk")
    # every second but the last: at most 1 s of samples (and the chunk then in hand) missing
    assert kept.n_times >= n_given - (sfreq * 1.0 + biggest), f"{kept.n_times} of {n_given} kept"
    ts, _ = read_frames(tmp_path / "rec")
    assert np.all(np.diff(ts) > 0), ts  # whole frames, in order, nothing torn or doubled
    if kept.n_times >= n_given:
        assert ts[n_given - 1] == last_ts, (ts[n_given - 3:n_given + 1], last_ts)  # the very samples
    # every cue shown before that last second is on record, in order, with its label
    shown = [(float(c.split()[1]), c.split()[2]) for c in lines if c.startswith("cue")]
    due = [lab for t, lab in shown if t <= last_ts - 1.0]
    assert due and list(kept.annotations.description)[:len(due)] == due, (shown, last_ts)
