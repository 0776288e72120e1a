"""LSL out and in, on the loopback only (unique stream names: others may stream on this host)."""
import time
import uuid

import numpy as np
import pylsl
import pytest

from brave_sim.clock import WallClock
from brave_sim.eeg.lsl import LSLPublisher, LSLSource, unit_scale
from brave_sim.eeg.quality import MonitoredSource
from brave_sim.eeg.synthetic import SubjectParams, SyntheticEEG
from brave_sim.interfaces import CYTON_DAISY_CHANNELS


def _name(tag):
    return f"brave-test-{tag}-{uuid.uuid4().hex[:8]}"


def _pull(src, seconds, push=None, until=None):
    """Read for `seconds`; with `until`, read until until(chunks) holds, `seconds` being only a
    deadline, so that a busy host (a slow LSL connect) makes the test slower, not failed."""
    got, end = [], time.monotonic() + seconds
    while time.monotonic() < end and not (until and until(got)):
        if push:
            push()
        time.sleep(0.02)
        got.append(src.read())
    return got


def _samples(at_least):
    return lambda chunks: sum(c.n_samples for c in chunks) >= at_least


def test_unit_scale():
    assert unit_scale("microvolts") == 1 and unit_scale("uV") == 1 and unit_scale("µV") == 1
    assert unit_scale("V") == 1e6 and unit_scale("volts") == 1e6 and unit_scale("mV") == 1e3
    assert unit_scale("0") == 1e6 and unit_scale("-6") == pytest.approx(1.0)
    assert unit_scale("") is None and unit_scale("furlongs") is None


def test_publish_and_consume_roundtrip():
    clock = WallClock()
    gen = SyntheticEEG(SubjectParams(), clock, seed=1)
    name = _name("rt")
    pub = LSLPublisher(gen.info, name=name, clock=clock)
    src = LSLSource(name, clock, timeout=30)
    sent = []

    def push():
        c = gen.read()
        sent.append(c)
        pub.push(c)

    got = [c for c in _pull(src, 30, push, until=_samples(150)) if c.n_samples]
    got += [c for c in _pull(src, 0.3) if c.n_samples]
    x = np.concatenate([c.data for c in got], 1)
    s = np.concatenate([c.data for c in sent], 1)
    assert src.info.ch_names == CYTON_DAISY_CHANNELS and src.info.sfreq == 125.0
    # the inlet may join after the first samples: find where it starts
    start = int(np.argmin(np.abs(s[0] - x[0, 0])))
    n = min(x.shape[1], s.shape[1] - start)
    assert n > 100 and np.array_equal(x[:, :n], s[:, start:start + n])
    ts = np.concatenate([c.timestamps for c in got])
    assert np.allclose(np.diff(ts), 1 / 125, atol=2e-3)  # de-jittered
    sent_ts = np.concatenate([c.timestamps for c in sent])[start:start + n]
    assert np.max(np.abs(ts[:n] - sent_ts)) < 0.05  # on the run clock
    info = pylsl.resolve_byprop("name", name, 1, 2)[0]
    assert info.type() == "EEG" and info.channel_format() == pylsl.cf_float32
    src.close()


def test_volts_float64_shuffled_lowercase_type():
    """An MNE-style player: float64 volts, unit as a power of ten, other channel order."""
    clock = WallClock()
    name = _name("mne")
    order = list(reversed(CYTON_DAISY_CHANNELS))
    si = pylsl.StreamInfo(name, "eeg", 16, 125.0, pylsl.cf_double64, name)
    chans = si.desc().append_child("channels")
    for label in order:
        ch = chans.append_child("channel")
        ch.append_child_value("label", label.upper())
        ch.append_child_value("unit", "0")
        ch.append_child_value("type", "eeg")
    outlet = pylsl.StreamOutlet(si)
    src = LSLSource(name, clock, timeout=30)
    uv = np.arange(16, dtype=float) * 10.0  # channel i of the stream carries 10*i µV
    got = _pull(src, 30, lambda: outlet.push_chunk([list(uv * 1e-6)] * 5), until=_samples(50))
    x = np.concatenate([c.data for c in got if c.n_samples], 1)
    expect = np.array([uv[order.index(c)] for c in CYTON_DAISY_CHANNELS])
    assert np.allclose(x, expect[:, None], atol=1e-3)
    assert any("reordered" in a for a in src.assumptions)
    del outlet


def test_unlabelled_stream_is_assumed_and_logged():
    clock = WallClock()
    name = _name("bare")
    outlet = pylsl.StreamOutlet(pylsl.StreamInfo(name, "EEG", 16, 125.0, pylsl.cf_float32, name))
    src = LSLSource(name, clock, timeout=30)
    got = _pull(src, 30, lambda: outlet.push_chunk([[20.0] * 16] * 5), until=_samples(20))
    assert any(c.n_samples for c in got)
    assert any("Cyton+Daisy order" in a for a in src.assumptions)
    assert any("microvolts" in a for a in src.assumptions)  # unit guessed from the data
    del outlet


def test_wrong_channel_count_flagged():
    clock = WallClock()
    name = _name("8ch")
    outlet = pylsl.StreamOutlet(pylsl.StreamInfo(name, "EEG", 8, 125.0, pylsl.cf_float32, name))
    src = MonitoredSource(LSLSource(name, clock, timeout=30), clock)
    got = _pull(src, 30, lambda: outlet.push_chunk([[1.0 + np.random.rand()] * 8] * 3),
                until=_samples(12))
    flagged = [c for c in got if c.n_samples]
    assert flagged and all(c.faults.get("channels") == (8, 16) for c in flagged)
    assert all(c.data.shape[0] == 16 for c in got)
    del outlet


def test_stream_disappears_and_comes_back():
    clock = WallClock()
    name = _name("gone")
    gen = SyntheticEEG(SubjectParams(), clock, seed=2)
    pub = LSLPublisher(gen.info, name=name, clock=clock, source_id=name)
    src = MonitoredSource(LSLSource(name, clock, timeout=30), clock)
    src.monitor.stale_s, src.monitor.hold_s = 0.4, 0.3
    first = _pull(src, 30, lambda: pub.push(gen.read()), until=_samples(50))
    assert any(c.n_samples for c in first)
    pub.close()
    del pub
    gone = _pull(src, 1.2)
    assert "stalled" in gone[-1].faults
    pub = LSLPublisher(gen.info, name=name, clock=clock, source_id=name)
    # until data flows again and the monitor is past the gap: recovering, or healthy
    back = _pull(src, 60, lambda: pub.push(gen.read()),
                 until=lambda cs: any(c.n_samples for c in cs)
                 and (cs[-1].faults == {} or "recovering" in cs[-1].faults))
    data_back = [c for c in back if c.n_samples]
    assert data_back, "the inlet did not recover"
    assert back[-1].faults == {} or "recovering" in back[-1].faults
    assert src.monitor.episodes["stalled"] >= 1


def test_found_by_lower_case_type():
    """`lsl:` with no name takes the first stream of type EEG, or eeg as some players write it."""
    name = _name("type")
    outlet = pylsl.StreamOutlet(pylsl.StreamInfo(name, "eeg", 16, 125.0, pylsl.cf_float32, name))
    src = LSLSource(None, WallClock(), stream_type="eeg", timeout=30)
    assert src.stream_name.startswith("brave-test-type-") or src.stream_name == name
    del outlet
