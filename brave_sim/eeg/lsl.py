"""Lab Streaming Layer in and out (pylsl).

Out: an EEG outlet (type EEG, float32 µV, channel labels/units/types in the description as the
OpenBCI GUI and BrainFlow write them) and a marker outlet carrying intents and cues.
In: any EEG stream by name or type; LSL's clock synchronisation and de-jittering are on, and
timestamps are moved onto the run's clock. Streams differ in the wild, so channels are mapped
by label and samples scaled by the declared unit (names such as "microvolts" or "V", or a power
of ten as MNE-based players write it); what had to be assumed is logged and kept in
`assumptions`.

Instrumentation: `LSLSource.on_pull` (None by default, then nothing is timed) is called as
`on_pull(time.monotonic(), n_samples)` right after each pull that returned samples: the moment
they arrived in the program, where a latency measurement starts (benchmarks/
bench_end_to_end_latency.py). It sees the chunk's size only and changes nothing read.
"""
from __future__ import annotations

import logging
import time
from typing import Callable

import numpy as np
import pylsl

from brave_sim.eeg.channels import normalise_name
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ, Chunk, SourceInfo

log = logging.getLogger(__name__)

_UNIT_TO_UV = {"microvolts": 1.0, "microvolt": 1.0, "uv": 1.0, "µv": 1.0, "μv": 1.0,
               "volts": 1e6, "volt": 1e6, "v": 1e6, "millivolts": 1e3, "millivolt": 1e3, "mv": 1e3,
               "nanovolts": 1e-3, "nv": 1e-3}


def unit_scale(unit: str | None) -> float | None:
    """Factor from the declared unit to µV; None when the unit says nothing usable."""
    if unit is None:
        return None
    u = unit.strip().lower()
    if not u:
        return None
    if u in _UNIT_TO_UV:
        return _UNIT_TO_UV[u]
    try:
        power = int(float(u))          # MNE-LSL writes units as a power of ten of volts
    except ValueError:
        return None
    return 10.0 ** (power + 6)


class LSLPublisher:
    """Publishes a source's chunks on an LSL EEG outlet, and intents/cues on a marker outlet."""

    def __init__(self, info: SourceInfo, name: str = "brave-eeg", source_id: str | None = None,
                 clock=None, manufacturer: str = "brave-sim"):
        self.clock = clock
        sid = source_id or f"{name}-{info.name}"
        si = pylsl.StreamInfo(name, "EEG", len(info.ch_names), info.sfreq, pylsl.cf_float32, sid)
        desc = si.desc()
        desc.append_child_value("manufacturer", manufacturer)
        chans = desc.append_child("channels")
        for label in info.ch_names:
            ch = chans.append_child("channel")
            ch.append_child_value("label", label)
            ch.append_child_value("unit", "microvolts")
            ch.append_child_value("type", "EEG")
        self.outlet = pylsl.StreamOutlet(si, chunk_size=0, max_buffered=360)
        mi = pylsl.StreamInfo(f"{name}-markers", "Markers", 1, pylsl.IRREGULAR_RATE,
                              pylsl.cf_string, f"{sid}-markers")
        self.markers = pylsl.StreamOutlet(mi)
        # run-clock time -> LSL time
        self._offset = pylsl.local_clock() - (clock.now() if clock is not None else 0.0)
        self.n_pushed = 0

    def push(self, chunk: Chunk) -> None:
        if chunk.n_samples == 0:
            return
        data = np.ascontiguousarray(chunk.data.T, dtype=np.float32)
        stamps = (np.asarray(chunk.timestamps, float) + self._offset).tolist()
        self.outlet.push_chunk(data, stamps)
        self.n_pushed += chunk.n_samples

    def marker(self, label: str, t: float | None = None) -> None:
        if t is None:
            self.markers.push_sample([label])
        else:
            self.markers.push_sample([label], t + self._offset)

    def close(self) -> None:
        del self.outlet, self.markers


def _resolve(name: str | None, stream_type: str, timeout: float):
    if name:
        found = pylsl.resolve_byprop("name", name, 1, timeout)
        if not found:
            raise BraveError(f"no LSL stream named {name!r} appeared within {timeout:g} s")
        return found[0]
    for t in dict.fromkeys((stream_type, stream_type.upper(), stream_type.lower())):
        found = pylsl.resolve_byprop("type", t, 1, timeout / 2)
        if found:
            return found[0]
    raise BraveError(f"no LSL stream of type {stream_type} appeared within {timeout:g} s")


def _channel_desc(info: pylsl.StreamInfo) -> tuple[list[str], list[str | None]]:
    labels, units = [], []
    ch = info.desc().child("channels").child("channel")
    while not ch.empty():
        labels.append(ch.child_value("label"))
        units.append(ch.child_value("unit") or None)
        ch = ch.next_sibling("channel")
    return labels, units


class LSLSource:
    """EEG from any LSL stream, found by `name` or by type (EEG or eeg), in µV on the run clock."""

    #: instrumentation hook (module docstring): on_pull(time.monotonic(), n_samples) after a pull
    on_pull: Callable[[float, int], None] | None = None

    def __init__(self, name: str | None = None, clock=None, stream_type: str = "EEG",
                 ch_names=CYTON_DAISY_CHANNELS, timeout: float = 5.0, max_buflen: int = 30):
        self.clock = clock
        found = _resolve(name, stream_type, timeout)
        self.inlet = pylsl.StreamInlet(found, max_buflen=max_buflen, recover=True,
                                       processing_flags=pylsl.proc_clocksync | pylsl.proc_dejitter
                                       | pylsl.proc_monotonize)
        full = self.inlet.info(timeout)
        self.stream_name, n = full.name(), full.channel_count()
        labels, units = _channel_desc(full)
        self.assumptions: list[str] = []
        self._pick = None
        out_names: tuple[str, ...]
        if labels and len(labels) == n and ch_names is not None:
            keys = {normalise_name(lab): i for i, lab in enumerate(labels)}
            idx = [keys.get(normalise_name(c)) for c in ch_names]
            if all(i is not None for i in idx):
                self._pick = np.array(idx)
                out_names = tuple(ch_names)
                if list(idx) != list(range(len(ch_names))):
                    self._assume(f"channels reordered by label from {','.join(labels)}")
            else:
                out_names = tuple(labels)
                missing = [c for c, i in zip(ch_names, idx) if i is None]
                self._assume(f"stream labels lack {', '.join(missing)}; passing its own channels")
        elif ch_names is not None and n == len(ch_names):
            out_names = tuple(ch_names)
            self._assume("the stream labels no channels; taking them in Cyton+Daisy order")
        else:
            out_names = tuple(labels) if len(labels) == n else tuple(f"ch{i}" for i in range(n))
            self._assume(f"the stream has {n} channels and no usable labels")
        picked_units = [units[i] for i in self._pick] if self._pick is not None else units[:len(out_names)]
        scales = [unit_scale(u) for u in picked_units] if picked_units else []
        if scales and all(s is not None for s in scales):
            self._scale = np.array(scales, float)[:, None]
            self._assume(f"unit {picked_units[0]!r} read as x{scales[0]:g} to µV")
        else:
            self._scale = None  # decided on the first data
        sfreq = full.nominal_srate() or CYTON_DAISY_SFREQ
        if not full.nominal_srate():
            self._assume("the stream declares no rate; assuming 125 Hz")
        self.info = SourceInfo(out_names, float(sfreq), "uV", f"lsl:{self.stream_name}")
        self._offset = (clock.now() if clock is not None else 0.0) - pylsl.local_clock()
        self.closed = False

    def _assume(self, text: str) -> None:
        self.assumptions.append(text)
        log.info("LSL stream: %s", text)

    def read(self) -> Chunk:
        n_ch = len(self.info.ch_names)
        if self.closed:
            return Chunk(np.zeros((n_ch, 0), np.float32), np.zeros(0), {})
        samples, stamps = self.inlet.pull_chunk(timeout=0.0, max_samples=4096)
        if not stamps:
            return Chunk(np.zeros((n_ch, 0), np.float32), np.zeros(0), {})
        if self.on_pull is not None:
            self.on_pull(time.monotonic(), len(stamps))
        x = np.asarray(samples, dtype=np.float64).T
        if self._pick is not None:
            x = x[self._pick]
        if self._scale is None:
            volts = np.nanmedian(np.abs(x)) < 1e-2 if x.size else False
            self._scale = np.full((x.shape[0], 1), 1e6 if volts else 1.0)
            self._assume("no unit declared; samples look like " + ("volts" if volts else "microvolts"))
        return Chunk((x * self._scale).astype(np.float32), np.asarray(stamps) + self._offset, {})

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.inlet.close_stream()
