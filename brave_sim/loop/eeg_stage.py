"""The EEG stage, once per decision: source -> quality check -> streaming filter -> `EEG`.

Every sample since the last decision arrives as one chunk; its faults (stalled stream, railed
or flat electrodes, a gap...) are logged and counted, and returned with the filtered chunk for
the decision stage, which holds the arm while they last. No source: `read` returns None.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from brave_sim.interfaces import Chunk, IntentDriven
from brave_sim.record import jsonable


@dataclass(frozen=True)
class EEG:
    """What the EEG stage hands on: the filtered chunk (the raw one when there is no filter or
    no sample) and the faults of what the source gave (empty: clean)."""

    chunk: Chunk
    faults: dict = field(default_factory=dict)


class EEGStage:
    """Reads, checks and filters the EEG of one episode."""

    def __init__(self, source, filt, events, recorder=None, record_eeg: bool = False):
        self.source, self.filter, self.events = source, filt, events
        self.recorder = recorder if record_eeg else None
        self.fault_counts: dict = {}  # chunks with each kind of fault, for the summary
        self._last_faults: dict = {}
        self._intent_driven = source is not None and isinstance(source, IntentDriven)

    def read(self, t: float) -> EEG | None:
        """Every sample since the last decision, checked and filtered."""
        if self.source is None:
            return None
        chunk = self.source.read()
        faults = dict(chunk.faults) if chunk.faults else {}
        if faults or self._last_faults:
            for kind in faults:
                self.fault_counts[kind] = self.fault_counts.get(kind, 0) + 1
            if faults.keys() != self._last_faults.keys():
                if faults:
                    self.events.log({"event": "eeg_fault", "t": t, "faults": jsonable(faults)})
                else:
                    self.events.log({"event": "eeg_ok", "t": t})
            self._last_faults = faults
        filtered = chunk
        if self.filter is not None and chunk.n_samples:
            filtered = Chunk(np.asarray(self.filter.process(chunk.data), np.float32),
                             chunk.timestamps, chunk.faults)
        if self.recorder is not None and chunk.n_samples:
            self.recorder.eeg("raw", chunk.data, chunk.timestamps)
            self.recorder.eeg("filtered", filtered.data, filtered.timestamps)
        return EEG(filtered, faults)

    def follow_intent(self, intent: str) -> None:
        """A source that models the user's brain (synthetic, intent replay) imagines `intent`."""
        if self._intent_driven:
            self.source.set_intent(intent)
