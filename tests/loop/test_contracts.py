"""The stages' typed contracts: each returns what the next takes, no stage probes its part."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from brave_sim.interfaces import ACTION_OF_CLASS, Answer, Chunk, Command, Correction, Decision
from brave_sim.loop.decision_stage import DecisionStage
from brave_sim.loop.eeg_stage import EEG, EEGStage
from brave_sim.record import EventLog


class _Source:
    def __init__(self, chunks):
        self.chunks = list(chunks)

    def read(self):
        return self.chunks.pop(0)


class _Halve:
    def process(self, data):
        return np.asarray(data, float) / 2


class _Decoder:
    """Always decides "left", remembers what it was pushed and taught."""

    window, ica_matrix = 2, np.eye(2)

    def __init__(self):
        self.pushed, self.taught = [], []

    def push(self, chunk):
        self.pushed.append(chunk)

    def decide(self, t):
        return Decision(t, "left", ACTION_OF_CLASS["left"], 0.9, {"left": 0.9, "right": 0.05, "idle": 0.05})

    def adapt(self, window, label, accepted=True):
        self.taught.append((window.shape, label, accepted))
        return True


def _chunk(n, faults=None):
    return Chunk(np.ones((2, n), np.float32), np.arange(n) / 125.0, faults or {})


def test_the_eeg_stage_returns_the_filtered_chunk_and_its_faults():
    events = EventLog()
    stage = EEGStage(_Source([_chunk(4), _chunk(4, {"railed": ["C3"]}), _chunk(0)]), _Halve(), events)
    clean = stage.read(0.0)
    assert isinstance(clean, EEG) and clean.faults == {}
    assert np.allclose(clean.chunk.data, 0.5) and clean.chunk.data.dtype == np.float32
    with pytest.raises(dataclasses.FrozenInstanceError):
        clean.faults = {"x": 1}
    bad = stage.read(0.1)
    assert bad.faults == {"railed": ["C3"]}
    assert stage.read(0.2).chunk.n_samples == 0
    assert [e["event"] for e in events.events] == ["eeg_fault", "eeg_ok"]
    assert stage.fault_counts == {"railed": 1}
    assert EEGStage(None, None, events).read(0.3) is None


def test_the_decision_stage_takes_the_eeg_holds_on_faults_and_learns_from_corrections():
    decoder, events = _Decoder(), EventLog()
    stage = DecisionStage(decoder, events, adapting=True, n_channels=2, sfreq=1.0)
    clean = EEG(_chunk(3))
    assert stage.decide(0.0, clean, "left", "base").label == "left"
    assert decoder.pushed == [clean.chunk]
    held = stage.decide(0.1, EEG(_chunk(3), {"flat": ["O1"]}), "left", "base")
    assert held.label == "idle" and stage.fault_decisions == 1
    assert events.events[-1]["eeg_fault"] == ["flat"]
    stage.learn_from(Answer({"event": "mode", "t": 0.2}), 0.2)  # not a correction: teaches nothing
    assert decoder.taught == []
    stage.learn_from(Correction({"event": "correction"}, decoded="left", accepted=False), 0.3)
    assert decoder.taught == [((2, 2), "left", False)] and stage.adaptations == 1


def test_a_heard_no_is_a_correction_and_a_mode_word_an_answer():
    from brave_sim.control import HITLController, JointLimits, TrajectorySmoother
    from brave_sim.loop.control_stage import ControlStage

    limits = JointLimits.default()
    start = np.zeros(7)
    stage = ControlStage(HITLController(0.05, 0.1, limits, start), TrajectorySmoother(limits, 0.01, start),
                         EventLog())
    answer = stage.handle(Command("mode", "elbow", "elbow", 0.9, t=0.0), 0.0)
    assert type(answer) is Answer and answer.kind == "mode" and answer.event["to"] == "elbow"
    stage.step(Decision(0.5, "right", 1, 0.9, {}), "right")
    no = stage.handle(Command("reject", None, "no", 0.9, t=2.0), 2.0)
    assert isinstance(no, Correction) and (no.decoded, no.accepted) == ("right", False)
    assert no.kind == "correction" and no.event["t"] == 2.0


def test_no_stage_probes_its_part_with_hasattr():
    loop = Path(__file__).resolve().parents[2] / "brave_sim" / "loop"
    for path in loop.glob("*.py"):
        assert "hasattr(" not in path.read_text(), path.name
