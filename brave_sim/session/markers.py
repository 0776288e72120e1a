"""Cues as text: an LSL marker stream (recorded beside the EEG by LabRecorder or the OpenBCI
GUI) and the terminal lines `brave calibrate` has always printed. Both are CalibrationObservers.

Marker timestamps are on LSL's clock (`pylsl.local_clock()`), the clock every LSL outlet on
this machine stamps its samples with, the EEG stream's included; LabRecorder maps other
machines' clocks onto it. The recording clock (`clock.now()` in record_calibration) is another
clock (monotonic seconds since the recording started), and the observer is not handed it: the
offset between the two is learnt from the calls (brave_sim.session.clock_link: the smallest
`local_clock() - t` seen, which only leaves the few microseconds between `clock.now()` and this
observer's call). A marker's timestamp is therefore the recording's own cue time (the one the
annotations of the recorded Raw use), not the moment it was pushed.
"""
from __future__ import annotations

import pylsl

from brave_sim.session.clock_link import ClockLink

START, REST, END = "calibration_start", "rest", "calibration_end"


class LslMarkerOutlet:
    """An LSL "Markers" stream (one string channel, irregular rate) of the calibration's events:
    `calibration_start`, each cue's class label (`left`, `right`, `idle`...: the recorded
    annotations' names), `rest` when a cue's imagery ends, `calibration_end`.

    The outlet opens at construction, so a recorder can subscribe before the session starts;
    `source_id` is stable (`brave-sim-<name>`) so LabRecorder finds it again after a restart.
    """

    def __init__(self, name: str = "brave-cues", source_id: str | None = None):
        self.name = name
        self.source_id = source_id or f"brave-sim-{name}"
        info = pylsl.StreamInfo(name, "Markers", 1, pylsl.IRREGULAR_RATE, pylsl.cf_string,
                                self.source_id)
        desc = info.desc()
        desc.append_child_value("manufacturer", "brave-sim")
        desc.append_child_value("clock", "pylsl.local_clock, the recording's cue times")
        desc.append_child_value("events", f"{START}, <class label>, {REST}, {END}")
        self.outlet = pylsl.StreamOutlet(info)
        self.link = ClockLink(pylsl.local_clock)
        self.pushed: list[tuple[str, float]] = []   # (marker, LSL timestamp), for the log

    def _push(self, marker: str, t: float) -> None:
        self.link.seen(t)
        stamp = self.link.to_ref(t)
        self.outlet.push_sample([marker], stamp)
        self.pushed.append((marker, stamp))

    def on_start(self, *, t_start: float, **_) -> None:
        self._push(START, t_start)

    def on_cue(self, t: float, label: str, duration_s: float) -> None:
        self._push(str(label), t)

    def on_rest(self, t: float) -> None:
        self._push(REST, t)

    def on_end(self, t: float) -> None:
        self._push(END, t)

    def close(self) -> None:
        if self.outlet is not None:
            self.outlet = None   # pylsl closes the outlet when the last reference goes


class TerminalCues:
    """The cues as lines for a person at a terminal ("cue: imagine left", "cue: rest")."""

    def __init__(self, log=print):
        self.log = log

    def on_cue(self, t: float, label: str, duration_s: float) -> None:
        self.log(f"cue: imagine {label}")

    def on_rest(self, t: float) -> None:
        self.log("cue: rest")
