"""The cues as an LSL marker stream (received by a pylsl inlet, in order, stamped with the
recording's cue times on LSL's clock) and as terminal lines."""
import uuid

import pylsl
import pytest

from brave_sim.session.calibration import record_calibration
from brave_sim.session.clock_link import ClockLink
from brave_sim.session.markers import END, REST, START, LslMarkerOutlet, TerminalCues

SAMPLE_S = 1 / 125  # one sample of the Cyton+Daisy: a marker closer than that marks the same sample


class Events:
    """Each event's recording time, and the recording clock's offset to LSL's, as seen here."""

    def __init__(self):
        self.events, self.link = [], ClockLink(pylsl.local_clock)

    def _at(self, name, t):
        self.link.seen(t)
        self.events.append((name, t))

    def on_start(self, *, t_start, **_):
        self._at(START, t_start)

    def on_cue(self, t, label, duration_s):
        self._at(label, t)

    def on_rest(self, t):
        self._at(REST, t)

    def on_end(self, t):
        self._at(END, t)


def test_an_inlet_receives_the_markers_in_order_at_the_cue_times():
    outlet = LslMarkerOutlet(name=f"brave-cues-test-{uuid.uuid4().hex[:8]}")
    found = pylsl.resolve_byprop("name", outlet.name, 1, 10.0)
    assert found, "the marker stream was not found on the network"
    info = found[0]
    assert (info.type(), info.channel_count(), info.nominal_srate(), info.source_id()) == \
        ("Markers", 1, pylsl.IRREGULAR_RATE, outlet.source_id)
    inlet = pylsl.StreamInlet(info)
    inlet.open_stream(timeout=10.0)
    events, lines = Events(), []
    record_calibration("synthetic", 2, seed=4, trial_s=0.3, rest_s=0.2, classes=("left", "right"),
                       observers=[outlet, events, TerminalCues(lines.append)], wall_clock=True)
    received, stamps = [], []
    for _ in range(100):
        samples, ts = inlet.pull_chunk(timeout=0.1)
        received += [s[0] for s in samples]
        stamps += ts
        if received and received[-1] == END:
            break
    inlet.close_stream()
    outlet.close()
    assert received == [name for name, _ in events.events]
    assert received[0] == START and received[1:3] == [events.events[1][0], REST]
    for stamp, (_, t) in zip(stamps, events.events):
        assert stamp == pytest.approx(events.link.to_ref(t), abs=SAMPLE_S)
    cues = [name for name, _ in events.events if name not in (START, REST, END)]
    assert lines == [line for c in cues for line in (f"cue: imagine {c}", "cue: rest")]


def test_cue_options_default_to_terminal_on_wall_time_and_none_on_simulated_time():
    from types import SimpleNamespace

    from brave_sim.session.calibrate_cli import _cues

    assert _cues(SimpleNamespace(source="synthetic", cues=None, markers=False)) == ("none", False)
    assert _cues(SimpleNamespace(source="lsl:cyton", cues=None, markers=False)) == ("terminal", True)
    assert _cues(SimpleNamespace(source="synthetic", cues="web", markers=False)) == ("web", True)
    assert _cues(SimpleNamespace(source="synthetic", cues=None, markers=True)) == ("none", True)
