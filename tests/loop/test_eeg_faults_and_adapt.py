"""Bad EEG reaches the log and the decoder but never moves the arm; corrections reach adapt()."""
import json

import numpy as np
import pytest

pytest.importorskip("brave_sim.backends.mujoco_backend")

from brave_sim.loop import episode, parts  # noqa: E402
from brave_sim.interfaces import Chunk  # noqa: E402
from brave_sim.loop import run_episode  # noqa: E402
from brave_sim.paths import SCENARIOS  # noqa: E402
from brave_sim.scenario import load_scenario  # noqa: E402

SMOKE = SCENARIOS / "ci_smoke.toml"
STALL = (1.0, 2.5)  # s: the stream sends nothing in this span


class _Stalling:
    """A real synthetic source whose packets stop coming for a while (a cable pulled)."""

    def __init__(self, source, clock):
        self.source, self.clock, self.info = source, clock, source.info

    def read(self):
        chunk = self.source.read()  # keeps the source's sample clock where it would be
        if STALL[0] <= self.clock.now() < STALL[1]:
            return Chunk(np.zeros((len(self.info.ch_names), 0), np.float32), np.zeros(0), {})
        return chunk

    def set_intent(self, label):
        self.source.set_intent(label)

    def close(self):
        self.source.close()


@pytest.fixture
def stalling_source(monkeypatch):
    from brave_sim.eeg.quality import MonitoredSource
    from brave_sim.eeg.sources import make_source

    def make(scenario, clock, seed):
        bare = make_source("synthetic", clock=clock, seed=seed, monitor=False)
        return MonitoredSource(_Stalling(bare, clock), clock)

    monkeypatch.setattr(episode, "make_eeg_source", make)


def test_stalled_stream_is_logged_counted_and_holds_the_arm(tmp_path, stalling_source):
    scenario = load_scenario(SMOKE).with_overrides(eeg__source="synthetic", task__timeout_s=5.0,
                                                   decoder__accuracy=1.0, decoder__latency_ms=0.0)
    summary = run_episode(scenario, tmp_path, seed=0)
    assert summary["error"] is None
    assert summary["eeg_faults"].get("stalled", 0) >= 1
    assert summary["fault_decisions"] >= 1
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    faults = [e for e in events if e["event"] == "eeg_fault"]
    assert any("stalled" in e["faults"] for e in faults)
    assert any(e["event"] == "eeg_ok" for e in events)  # the stream came back and was trusted
    flagged = [e for e in events if e["event"] == "decision" and "eeg_fault" in e]
    assert flagged and all(e["label"] == "idle" for e in flagged)
    # while the data was bad, EEG moved nothing (the simulated decoder alone would have)
    moving = [e for e in events if e["event"] == "decision" and "eeg_fault" not in e
              and e["label"] != "idle"]
    assert moving, "the decoder drives the arm once the data is clean"


class _Adapting:
    """A decoder model that records what the loop hands to adapt()."""

    name = "simulated (confusion model) with an adapt() recorder"

    def __init__(self, inner):
        self.inner, self.calls, self.window = inner, [], 150
        self.ica_matrix = np.eye(16)

    def push(self, chunk):
        self.inner.push(chunk)

    def observe_intent(self, label, t):
        self.inner.observe_intent(label, t)

    def decide(self, t):
        return self.inner.decide(t)

    def adapt(self, window, label, accepted=True):
        self.calls.append((np.asarray(window).shape, label, accepted))
        return True


def test_corrections_reach_the_decoders_adapt(monkeypatch):
    made = {}
    real = episode.make_decoder

    def make(scenario, rng):
        made["decoder"] = _Adapting(real(scenario, rng))
        return made["decoder"]

    monkeypatch.setattr(episode, "make_decoder", make)
    # a poor decoder model makes the simulated user say "no"
    scenario = load_scenario(SMOKE).with_overrides(eeg__source="synthetic", task__timeout_s=20.0,
                                                   decoder__confusion=[[0.5, 0.45, 0.05], [0.45, 0.5, 0.05],
                                                                       [0.1, 0.1, 0.8]],
                                                   decoder__threshold=0.0, decoder__adapt=True)
    summary = run_episode(scenario, None, seed=3)
    calls = made["decoder"].calls
    assert summary["rejections"] >= 1
    assert summary["adaptations"] == len(calls) >= 1
    assert all(shape == (16, 150) for shape, _, _ in calls)
    assert {label for _, label, _ in calls} <= {"left", "right"}
    assert False in {accepted for _, _, accepted in calls}  # a "no" reaches adapt as a partial label
    off = run_episode(scenario.with_overrides(decoder__adapt=False), None, seed=3)
    assert off["adaptations"] == 0


def test_bundle_filters_follow_the_manifest():
    class Bundle:
        manifest = {"filters": {"band": [8.0, 30.0], "notch": 50.0, "order": 4}}

    scenario = load_scenario(SMOKE).with_overrides(eeg__source="synthetic", decoder__kind="bundle",
                                                   decoder__bundle="stand-in")
    assert parts.filter_settings(scenario, Bundle()) == {"band": (8.0, 30.0), "notch": 50.0, "order": 4}
    plain = scenario.with_overrides(decoder__bundle_filters=False)
    assert parts.filter_settings(plain, Bundle())["band"] == (0.5, 45.0)


def test_a_bundle_is_loaded_once_and_each_episode_starts_fresh():
    from brave_sim.paths import MODELS
    from brave_sim.report import comparable

    bundle = MODELS / "default"
    if not (bundle / "manifest.json").exists():
        pytest.skip("no shipped decoder bundle in models/default yet")
    scenario = load_scenario(SMOKE).with_overrides(
        eeg__source="synthetic", decoder__kind="bundle", decoder__bundle=str(bundle.resolve()),
        decoder__adapt=True, task__timeout_s=3.0)
    first = run_episode(scenario, None, seed=4)
    cached = list(parts._BUNDLE_CACHE.values())
    second = run_episode(scenario, None, seed=4)
    assert list(parts._BUNDLE_CACHE.values()) == cached and len(cached) == 1
    assert comparable(first) == comparable(second)
    assert first["decisions"] > 10
