"""The measured-rates voice model: rates, durations and latency from a `brave voice-eval` file."""
import json
from pathlib import Path

import numpy as np
import pytest

from brave_sim.sim.voice_model import MeasuredVoiceChannel, load_voice_rates

ROOT = Path(__file__).resolve().parents[2]
EVAL = ROOT / "docs/results/voice/kws_test/voice_eval.json"
DURATIONS = ROOT / "docs/results/voice/word_durations.json"


def _toy_eval(tmp_path):
    result = {"backend": "toy", "n_clips": {"command": 30}, "latency_ms": {"p50": 20.0},
              "confusion": {"true": ["go", "stop", "_unknown_"], "predicted": ["go", "stop", "(none)"],
                            "matrix": [[4, 2, 4], [0, 10, 0], [1, 0, 9]]}}
    path = tmp_path / "voice_eval.json"
    path.write_text(json.dumps(result))
    return path


def test_real_words_take_their_confusion_row_and_others_the_mean(tmp_path):
    rates = load_voice_rates(_toy_eval(tmp_path), hangover_s=0.3)
    assert rates.p_right("go") == pytest.approx(0.4) and rates.p_right("stop") == pytest.approx(1.0)
    heard, probs = rates.outcomes["go"]
    assert dict(zip(heard, probs))[None] == pytest.approx(0.4)
    assert dict(zip(heard, probs))["stop"] == pytest.approx(0.2)
    # "elbow" has no real clips: the mean of go and stop (0.7 right, 0.2 not heard)
    assert rates.p_right("elbow") == pytest.approx(0.7)
    assert rates.fallback["p_none"] == pytest.approx(0.2)
    assert rates.measured == ("go", "stop")
    assert rates.latency_s == pytest.approx(0.32)  # hangover + compute p50


def test_channel_hears_at_the_measured_rates_after_duration_and_latency(tmp_path):
    rates = load_voice_rates(_toy_eval(tmp_path), hangover_s=0.3)
    voice = MeasuredVoiceChannel(rates, rng=np.random.default_rng(0))
    kinds = []
    for i in range(3000):
        done = voice.say("go", 10.0 * i)
        assert done - 10.0 * i >= 0.2
        kinds += [c.kind for c in voice.poll(10.0 * i + 5.0)]
    assert kinds.count("go") / 3000 == pytest.approx(0.4, abs=0.03)
    assert kinds.count("stop") / 3000 == pytest.approx(0.2, abs=0.03)
    assert voice.dropped / 3000 == pytest.approx(0.4, abs=0.03)
    voice.say("stop", 0.0)
    assert voice.poll(0.2) == []  # not before the word ended and the latency passed


def test_the_committed_evaluation_loads():
    rates = load_voice_rates(EVAL, DURATIONS)
    result = json.loads(EVAL.read_text())
    for word, accuracy in result["per_word"].items():
        assert rates.p_right(word) == pytest.approx(accuracy, abs=1e-9)
    assert set(rates.measured) == set(result["per_word"])
    assert 0.2 < rates.durations["up"][0] < rates.durations["fingers"][0] < 1.0
    assert 0.3 <= rates.latency_s < 0.5
