"""Bad input is detected, named, counted, and flagged on the chunks until good data flows."""
import logging

import numpy as np
import pytest

from brave_sim.clock import SimClock
from brave_sim.eeg.artifacts import ArtifactConfig
from brave_sim.eeg.quality import MonitoredSource, QualityMonitor, describe
from brave_sim.eeg.replay import ReplaySource
from brave_sim.eeg.sources import make_source
from brave_sim.eeg.synthetic import SubjectParams, SyntheticEEG
from brave_sim.interfaces import Chunk, SourceInfo


def _chunk(t0, n=25, n_ch=16, sfreq=125.0, value=None, seed=0):
    rng = np.random.default_rng(seed + int(t0 * 1000))
    data = rng.normal(0, 10, (n_ch, n)).astype(np.float32) if value is None else np.full((n_ch, n), value, np.float32)
    return Chunk(data, t0 + np.arange(n) / sfreq, {})


def _stream(mon, t0, seconds, **kw):
    """Feed clean chunks for `seconds`; return their faults."""
    out = []
    for k in range(int(seconds * 5)):
        t = t0 + k * 0.2
        out.append(mon.check(_chunk(t, **kw), now=t + 0.2).faults)
    return out


def test_clean_data_has_no_faults():
    mon = QualityMonitor()
    assert all(f == {} for f in _stream(mon, 0.0, 5))
    assert not mon.counts


def test_nan_and_inf_are_replaced_flagged_and_held(caplog):
    mon = QualityMonitor(hold_s=1.0)
    _stream(mon, 0.0, 2)
    bad = _chunk(2.0)
    bad.data[3, 5] = np.nan
    bad.data[0, 7] = np.inf
    with caplog.at_level(logging.WARNING):
        out = mon.check(bad, now=2.2)
    assert out.faults == {"nonfinite": 2} and np.all(np.isfinite(out.data))
    assert "2 samples are NaN or infinite" in caplog.text
    after = _stream(mon, 2.2, 2)
    assert "recovering" in after[0] and after[-1] == {}
    assert mon.summary()["nonfinite"] == {"chunks": 1, "episodes": 1}


def test_wrong_channel_count():
    mon = QualityMonitor()
    out = mon.check(_chunk(0.0, n_ch=8), now=0.2)
    assert out.faults["channels"] == (8, 16) and out.data.shape == (16, 25)
    assert describe("channels", out.faults["channels"]) == "the stream delivers 8 channels where 16 are expected"


def test_wrong_rate_declared_and_measured(data_dir):
    from brave_sim.eeg.recordings import load_recording

    raw160 = load_recording(data_dir / "eeg" / "eegmmidb" / "S001" / "S001R04.edf", sfreq=None)
    clock = SimClock()
    src = MonitoredSource(ReplaySource(raw160, clock), clock, sfreq=125.0)
    clock.advance(0.5)
    assert src.read().faults["rate"] == pytest.approx((160.0, 125.0))
    mon = QualityMonitor()
    faults = _stream(mon, 0.0, 2, sfreq=250.0, n=50)
    assert "rate" in faults[-1] and abs(faults[-1]["rate"][0] - 250) < 1


def test_railed_and_flat_electrodes():
    clock = SimClock()
    art = ArtifactConfig(railed_channel="C3", railed_at_s=1.0)
    src = MonitoredSource(SyntheticEEG(SubjectParams(), clock, artifacts=art), clock)
    faults = []
    for _ in range(30):
        clock.advance(0.1)
        faults.append(src.read().faults)
    assert faults[0] == {} and faults[-1].get("railed") == ["C3"] and "flat" not in faults[-1]
    mon = QualityMonitor(flat_s=1.0)
    for k in range(10):
        c = _chunk(k * 0.2)
        c.data[5] = 3.0  # a disconnected electrode held at one value
        f = mon.check(c, now=k * 0.2 + 0.2).faults
    assert f.get("flat") == ["P8"]


def test_gap_and_stall_and_return():
    mon = QualityMonitor(stale_s=0.5, hold_s=0.5)
    _stream(mon, 0.0, 1)
    empty = Chunk(np.zeros((16, 0), np.float32), np.zeros(0), {})
    assert mon.check(empty, now=1.2).faults == {}
    stalled = mon.check(empty, now=2.0).faults
    assert "stalled" in stalled and stalled["stalled"] > 0.5
    back = mon.check(_chunk(3.0), now=3.2).faults
    assert back["gap"] == pytest.approx(3.0 - (1.0 - 1 / 125) - 1 / 125, abs=0.01)
    later = _stream(mon, 3.2, 1.5)
    assert "recovering" in later[0] and later[-1] == {}
    assert mon.episodes["stalled"] == 1 and mon.episodes["gap"] == 1


def test_failing_source_becomes_a_fault():
    class Broken:
        info = SourceInfo(("Fp1",) * 16, 125.0)

        def read(self):
            raise OSError("device unplugged")

        def close(self):
            pass

    src = MonitoredSource(Broken(), SimClock())
    assert src.read().faults["source_error"] == "device unplugged"


def test_make_source_monitors_by_default():
    clock = SimClock()
    src = make_source("synthetic", clock, subject=2, seed=1, artifacts="railed")
    src.set_intent("left")
    clock.advance(0.5)
    c = src.read()
    assert c.faults.get("railed") == ["T8"] and src.monitor.counts["railed"] == 1


def test_wrong_montage_labels_flagged():
    class OtherMontage:
        info = SourceInfo(("Fz", "C3", "Cz", "C4", "Pz", "PO7", "Oz", "PO8", "F5", "F7", "F3", "F1",
                           "F2", "F4", "F6", "F8"), 125.0)

        def read(self):
            return _chunk(0.0)

        def close(self):
            pass

    c = MonitoredSource(OtherMontage(), SimClock()).read()
    assert c.faults["montage"] == ["Fp1", "Fp2", "P7", "P8", "O1", "O2", "T7", "T8", "P3", "P4"]
    assert describe("montage", ["Fp1"]) == "the source has no electrode Fp1 of the expected montage"


def test_explicit_subject_params():
    clock = SimClock()
    src = make_source("synthetic", clock, params=SubjectParams(subject_id=7, mu_uv=2.0))
    assert src.subject.subject_id == 7


def test_measured_rate_is_the_median_of_the_last_intervals():
    """The sorted window the monitor keeps gives np.median's value exactly, evictions included."""
    from brave_sim.eeg.quality import QualityMonitor

    rng = np.random.default_rng(1)
    mon = QualityMonitor()
    t, seen = 0.0, []
    for n in rng.integers(0, 12, 80):
        ts = t + np.cumsum(rng.uniform(0.004, 0.012, n))
        if n:
            prev = [] if mon._last_ts is None else [mon._last_ts]
            d = np.diff(np.concatenate([prev, ts]))
            seen.extend(d[d > 0])
            t = float(ts[-1])
        rate = mon._measured_rate(ts)
        mon._last_ts = t if n else mon._last_ts
        window = seen[-250:]
        assert rate == (None if len(window) < 25 else 1.0 / float(np.median(window)))
    assert len(seen) > 250  # the window was full and evicted
