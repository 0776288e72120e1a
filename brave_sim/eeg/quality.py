"""Bad input, detected: every chunk is checked before the decoder sees it.

The contract for the decoder: `chunk.faults` non-empty means the data is bad (or the window
still holds bad samples); output idle until a chunk comes with empty `faults`. Each kind of
fault is named in one sentence (logged when it starts), and counted for the run log.

Kinds: `channels` (wrong channel count; data replaced by zeros of the right shape), `rate`
(nominal or measured rate off), `nonfinite` (NaN/inf samples, replaced by 0), `railed`
(a channel at the ADC's rail), `flat` (a channel that stopped changing), `gap` (samples
missing between chunks), `stalled` (no samples for a while: the stream disappeared),
`montage` (the source's labels lack expected electrodes), `source_error` (the source raised),
`recovering` (clean data again, but not yet for `hold_s`). A source that has sent nothing yet
gets `startup_s` before it counts as stalled.
"""
from __future__ import annotations

import bisect
import logging
from collections import Counter, deque

import numpy as np

from brave_sim.eeg.channels import normalise_name
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ, Chunk, SourceInfo

log = logging.getLogger(__name__)

#: 90 % of the Cyton's full scale at its default gain x24 (4.5 V / 24): OpenBCI GUI's "railed"
#: threshold. No EEG comes near it at any gain; a saturated ADC at any gain exceeds it.
RAIL_UV = 0.9 * 4.5 / 24 * 1e6


def describe(kind: str, value) -> str:
    """One sentence for one fault."""
    if kind == "channels":
        return f"the stream delivers {value[0]} channels where {value[1]} are expected"
    if kind == "rate":
        return f"the stream runs at {value[0]:.1f} Hz where {value[1]:g} Hz is expected"
    if kind == "nonfinite":
        return f"{value} samples are NaN or infinite"
    if kind == "railed":
        return f"electrode{'s' if len(value) > 1 else ''} {', '.join(value)} railed (at the ADC's limit)"
    if kind == "flat":
        return f"electrode{'s' if len(value) > 1 else ''} {', '.join(value)} stopped changing (flat line)"
    if kind == "montage":
        return f"the source has no electrode{'s' if len(value) > 1 else ''} {', '.join(value)} of the expected montage"
    if kind == "source_error":
        return f"the source failed: {value}"
    if kind == "gap":
        return f"{value:.2f} s of samples are missing"
    if kind == "stalled":
        return f"no samples for {value:.1f} s: the stream has gone"
    if kind == "recovering":
        return f"data is clean again; waiting {value:.2f} s more before trusting it"
    return f"{kind}: {value}"


class QualityMonitor:
    """Checks chunks against the expected montage and rate; see the module text for the kinds.

    `check(chunk, now)` returns a chunk safe to filter (right shape, finite) with `faults` set.
    `counts` counts chunks per fault kind, `episodes` the times each kind started.
    """

    def __init__(self, ch_names=CYTON_DAISY_CHANNELS, sfreq: float = CYTON_DAISY_SFREQ,
                 rail_uv: float = RAIL_UV, flat_s: float = 1.0, stale_s: float = 0.5,
                 hold_s: float = 1.0, rate_tolerance: float = 0.05, startup_s: float = 2.0):
        self.ch_names, self.sfreq = tuple(ch_names), float(sfreq)
        self.rail_uv, self.flat_s, self.stale_s, self.hold_s = rail_uv, flat_s, stale_s, hold_s
        self.rate_tolerance, self.startup_s = rate_tolerance, startup_s
        self.counts: Counter = Counter()
        self.episodes: Counter = Counter()
        self._active: set[str] = set()
        self._last_ts: float | None = None
        self._diffs: deque = deque(maxlen=250)
        self._sorted_diffs: list[float] = []
        self._flat_run = np.zeros(len(self.ch_names), int)
        self._last_sample = np.full(len(self.ch_names), np.nan)
        self._bad_until: float | None = None
        self._nominal_rate: float | None = None
        self._first_now: float | None = None

    def check_info(self, info: SourceInfo) -> None:
        """Note the source's declared rate; a mismatch flags every chunk as `rate`."""
        self._nominal_rate = float(info.sfreq)

    def _measured_rate(self, ts: np.ndarray) -> float | None:
        """1 / the median of the last 250 sample intervals (None: fewer than 25 yet). The
        intervals are also kept sorted, so the median is read, not recomputed, per chunk."""
        diffs, ordered = self._diffs, self._sorted_diffs
        if ts.size:
            times = ts.tolist()  # a few samples: Python float differences, the same as np.diff's
            if self._last_ts is not None:
                times.insert(0, float(self._last_ts))
            for value in [b - a for a, b in zip(times, times[1:]) if b - a > 0]:
                if len(diffs) == diffs.maxlen:
                    del ordered[bisect.bisect_left(ordered, diffs[0])]
                diffs.append(value)
                bisect.insort(ordered, value)
        n = len(ordered)
        if n < 25:
            return None
        median = ordered[n // 2] if n % 2 else (ordered[n // 2 - 1] + ordered[n // 2]) / 2  # as np.median
        return 1.0 / median

    def check(self, chunk: Chunk, now: float | None = None) -> Chunk:
        faults = dict(chunk.faults)
        data, ts = np.asarray(chunk.data), np.asarray(chunk.timestamps, float)
        n_exp = len(self.ch_names)
        n = data.shape[1] if data.ndim == 2 else 0
        if data.ndim != 2 or data.shape[0] != n_exp:
            faults["channels"] = (data.shape[0] if data.ndim == 2 else 0, n_exp)
            data = np.zeros((n_exp, n), np.float32)
        else:
            data = data.astype(np.float32, copy=True)
        if n:
            bad = ~np.isfinite(data)
            if bad.any():
                faults["nonfinite"] = int(bad.sum())
                data[bad] = 0.0
            railed = np.flatnonzero((np.abs(data) >= self.rail_uv).any(1))
            if railed.size and "channels" not in faults:
                faults["railed"] = [self.ch_names[i] for i in railed]
            self._update_flat(data, faults)
        if self._nominal_rate is not None and abs(self._nominal_rate - self.sfreq) > 1e-6:
            faults["rate"] = (self._nominal_rate, self.sfreq)
        rate = self._measured_rate(ts)
        if rate is not None and abs(rate / self.sfreq - 1) > self.rate_tolerance:
            faults["rate"] = (rate, self.sfreq)
        if ts.size and self._last_ts is not None:
            gap = ts[0] - self._last_ts - 1.0 / self.sfreq
            if gap > max(3.0 / self.sfreq, 0.05):
                faults["gap"] = float(gap)
        if ts.size:
            self._last_ts = float(ts[-1])
        elif now is not None:
            since = self._last_ts if self._last_ts is not None else self._first_now
            if since is None:
                self._first_now = now
            elif now - since > (self.stale_s if self._last_ts is not None else self.startup_s):
                faults["stalled"] = float(now - since)
        t_now = float(ts[-1]) if ts.size else now
        faults = self._hold(faults, t_now)
        self._account(faults)
        return Chunk(data, ts, faults)

    def _update_flat(self, data: np.ndarray, faults: dict) -> None:
        if "channels" in faults:
            return
        prev = np.concatenate([self._last_sample[:, None], data[:, :-1]], 1)
        changed_rev = (data != prev)[:, ::-1]
        changed = changed_rev.any(1)
        # a channel that changed restarts its run at the samples after its last change
        self._flat_run = np.where(changed, changed_rev.argmax(1), self._flat_run + data.shape[1])
        self._last_sample = data[:, -1].astype(float)
        flat = np.flatnonzero(self._flat_run >= self.flat_s * self.sfreq)
        flat = [self.ch_names[i] for i in flat if self.ch_names[i] not in faults.get("railed", [])]
        if flat:
            faults["flat"] = flat

    def _hold(self, faults: dict, t: float | None) -> dict:
        """After bad data, keep flagging for `hold_s` of clean data (the decoder's window)."""
        if faults:
            self._bad_until = None if t is None else t + self.hold_s
            return faults
        if self._bad_until is not None and t is not None:
            left = self._bad_until - t
            if left > 0:
                return {"recovering": float(left)}
            self._bad_until = None
        return faults

    def _account(self, faults: dict) -> None:
        kinds = set(faults)
        for kind in kinds:
            self.counts[kind] += 1
            if kind not in self._active:
                self.episodes[kind] += 1
                if kind != "recovering":
                    log.warning("EEG fault: %s", describe(kind, faults[kind]))
        if self._active - {"recovering"} and not kinds:
            log.info("EEG data is clean again")
        self._active = kinds

    def summary(self) -> dict:
        """Counts for the run log: {kind: {"chunks": n, "episodes": m}}."""
        return {k: {"chunks": int(self.counts[k]), "episodes": int(self.episodes[k])} for k in self.counts}


class MonitoredSource:
    """A source whose chunks pass through a QualityMonitor; everything else is passed through.

    The monitor expects `ch_names` (default: the Cyton+Daisy montage) at `sfreq` (125 Hz)."""

    def __init__(self, source, clock=None, monitor: QualityMonitor | None = None,
                 ch_names=None, sfreq: float | None = None):
        self.source, self.clock = source, clock
        self.monitor = monitor or QualityMonitor(ch_names or CYTON_DAISY_CHANNELS,
                                                 sfreq or CYTON_DAISY_SFREQ)
        self.monitor.check_info(source.info)
        self.info = SourceInfo(self.monitor.ch_names, self.monitor.sfreq, "uV", source.info.name)
        have = {normalise_name(c) for c in source.info.ch_names}
        self._missing = [c for c in self.monitor.ch_names if normalise_name(c) not in have]
        if len(source.info.ch_names) != len(self.monitor.ch_names):
            self._missing = []  # the channel-count fault says it already

    def read(self) -> Chunk:
        now = self.clock.now() if self.clock is not None else None
        try:
            chunk = self.source.read()
        except Exception as exc:  # a source that breaks mid-run is a fault, not a crash
            log.warning("EEG source %s failed: %s", self.info.name, exc)
            chunk = Chunk(np.zeros((len(self.monitor.ch_names), 0), np.float32), np.zeros(0),
                          {"source_error": str(exc).splitlines()[0] if str(exc) else type(exc).__name__})
        if self._missing:
            chunk.faults = dict(chunk.faults, montage=list(self._missing))
        return self.monitor.check(chunk, now)

    def __getattr__(self, name):
        return getattr(self.source, name)

    def close(self) -> None:
        self.source.close()
