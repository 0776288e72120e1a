"""From the recording clock to another clock (LSL's, the cue server's), learnt from the calls.

A CalibrationObserver is told times on the recording clock (`clock.now()` of
`record_calibration`) but not the clock itself. Each call comes a little after the time it
carries (the caller, and any observer called before, take time; never less than zero), so
`reference() - t` over the calls is the offset plus a delay >= 0: its minimum is the best
estimate, and it only gets better. Meaningful on wall time only (on simulated time the offset
has no meaning: record_calibration then runs in a burst).
"""
from __future__ import annotations

import math


class ClockLink:
    """`seen(t)` at each call carrying recording time `t`; `to_ref(t)` maps it onto `reference`."""

    def __init__(self, reference):
        self.reference = reference
        self.offset = math.inf

    def seen(self, t: float) -> None:
        self.offset = min(self.offset, self.reference() - float(t))

    def to_ref(self, t: float) -> float:
        if not math.isfinite(self.offset):
            raise RuntimeError("ClockLink.to_ref before any call was seen")
        return float(t) + self.offset

    def from_ref(self, r: float) -> float:
        return float(r) - self.to_ref(0.0)
