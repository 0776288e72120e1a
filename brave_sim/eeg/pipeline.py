"""EEG in, once per decision: source -> quality check -> streaming filter -> decoder.

The loop's EEG stage. Every sample since the last decision arrives as one chunk; its faults
(stalled stream, railed or flat electrodes, a gap...) are logged and counted, and while they
last `bad` is non-empty so the decision stage holds the arm. The chunk goes to the decoder
anyway (its buffer stays in step with time). When the decoder adapts online, `history` keeps
the last seconds of filtered EEG so a correction heard later finds the window it judges.
"""
from __future__ import annotations

import numpy as np

from brave_sim.interfaces import Chunk, IntentDriven
from brave_sim.record import jsonable


class EEGPipeline:
    """Reads, checks, filters and hands on the EEG of one episode (no source: does nothing)."""

    def __init__(self, source, filt, decoder, events, recorder=None, record_eeg: bool = False,
                 keep_history: bool = False):
        self.source, self.filter, self.decoder, self.events = source, filt, decoder, events
        self.recorder = recorder if record_eeg else None
        self.history = None  # for an adapting decoder: the decoder's window and 3 s behind it
        if keep_history and source is not None:
            self.history = EEGHistory(len(source.info.ch_names), int(getattr(decoder, "window", 150)),
                                      int(3 * source.info.sfreq))
        self.bad: dict = {}  # the faults of the last chunk; non-empty: decisions are idle
        self.fault_counts: dict = {}  # chunks with each kind of fault, for the summary
        self._intent_driven = source is not None and isinstance(source, IntentDriven)

    def read(self, t: float) -> None:
        """Read, check, filter and pass on every sample since the last decision."""
        if self.source is None:
            return
        chunk = self.source.read()
        faults = dict(chunk.faults or {})
        for kind in faults:
            self.fault_counts[kind] = self.fault_counts.get(kind, 0) + 1
        if set(faults) != set(self.bad):
            if faults:
                self.events.log({"event": "eeg_fault", "t": t, "faults": jsonable(faults)})
            else:
                self.events.log({"event": "eeg_ok", "t": t})
        self.bad = faults
        filtered = chunk
        if self.filter is not None and chunk.n_samples:
            filtered = Chunk(np.asarray(self.filter.process(chunk.data), np.float32),
                             chunk.timestamps, chunk.faults)
        self.decoder.push(filtered)
        if self.history is not None and filtered.n_samples:
            self.history.add(filtered.data)
        if chunk.n_samples == 0:
            return
        if self.recorder is not None:
            self.recorder.eeg("raw", chunk.data, chunk.timestamps)
            self.recorder.eeg("filtered", filtered.data, filtered.timestamps)

    def follow_intent(self, intent: str) -> None:
        """A source that models the user's brain (synthetic, intent replay) imagines `intent`."""
        if self._intent_driven:
            self.source.set_intent(intent)

    def mark(self, label: str) -> None:
        """A decision for `label` was made on the EEG read so far (kept only when adapting)."""
        if self.history is not None:
            self.history.mark(label)

    def window_of(self, label: str) -> np.ndarray | None:
        """The filtered window behind the latest decision for `label` (None: not held)."""
        return None if self.history is None else self.history.window_of(label)


class EEGHistory:
    """The last few seconds of filtered EEG, and where each decision's window ended in it, so
    a correction heard a second later finds the window of the decision it judges."""

    def __init__(self, n_channels: int, window: int, keep: int):
        self.window = window
        self._data = np.zeros((n_channels, window + keep), np.float32)
        self._n = 0  # samples seen in all
        self._marks: list[tuple[str, int]] = []

    def add(self, data: np.ndarray) -> None:
        n, size = data.shape[1], self._data.shape[1]
        if n >= size:
            self._data[:] = data[:, -size:]
        else:
            self._data = np.roll(self._data, -n, axis=1)
            self._data[:, -n:] = data
        self._n += n

    def mark(self, label: str) -> None:
        self._marks.append((label, self._n))
        if len(self._marks) > 64:
            del self._marks[:32]

    def window_of(self, label: str) -> np.ndarray | None:
        """The window that ended at the latest decision for `label` (None: not held any more)."""
        for decided, end in reversed(self._marks):
            if decided == label:
                back = self._n - end  # samples that came after it
                size = self._data.shape[1]
                if end < self.window or back + self.window > size:
                    return None
                stop = size - back
                return self._data[:, stop - self.window:stop].astype(float)
        return None
