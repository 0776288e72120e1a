"""The temporal decoder model (brave_sim/sim/temporal_decoder.py): fitted on a real decoder's
decisions it reproduces their statistics, its accuracy knob gives the accuracy it says, it is
deterministic for a seed, and the scenario keys that choose it are validated."""
import json
from pathlib import Path

import numpy as np
import pytest

from brave_sim.errors import BraveError
from brave_sim.scenario import load_scenario
from brave_sim.sim.temporal_decoder import (TemporalDecoderModel, TemporalParams, load_fit,
                                            quality_for_accuracy, reference_accuracy, simulate,
                                            statistics)
from research.study.temporal_fit import count, fit

ROOT = Path(__file__).resolve().parents[2]
LABELS = ROOT / "docs/results/study/decoder_model_fit/labels.json"
RATE = 15.0


def _real(subject: str):
    """(cue, decoded) per run of one subject's replayed R04 bundle (the fit script's labels)."""
    data = json.loads(LABELS.read_text())
    back = {v: k for k, v in data["code"].items()}
    return [(np.array([back[c] for c in r["cue"]], dtype=object),
             np.array([back[c] for c in r["decoded"]], dtype=object))
            for r in data["subjects"][subject].values()]


def test_the_walk_accepts_every_transition_of_a_three_label_decoder():
    rng = np.random.default_rng(0)
    labels = np.array(["left", "right", "idle"], dtype=object)
    cue = np.repeat(rng.choice(labels, 40), 20)
    counts = count(cue, rng.choice(labels, cue.size))  # raises if the model could not say it
    assert sum(v[1] for v in counts["rest_onset"].values()) > 0


@pytest.mark.parametrize("subject", ["S003", "S005"])
def test_a_small_fit_reproduces_the_real_decoders_statistics(subject):
    sequences = _real(subject)
    f = fit(sequences, RATE, 1.2)
    cue = np.concatenate([c for c, _ in sequences])
    real = statistics(np.concatenate([d for _, d in sequences]), cue, RATE)
    rng = np.random.default_rng(1)
    params = TemporalParams(f)
    sims = [statistics(np.concatenate([simulate(params, c, rng) for c, _ in sequences]), cue, RATE)
            for _ in range(60)]
    for key in ("recall_left", "recall_right", "recall_idle", "mean_latency_s",
                "false_movements_per_min"):
        values = np.array([s[key] for s in sims], float)
        values = values[np.isfinite(values)]
        if not np.isfinite(real[key]):
            continue
        lo, hi = np.percentile(values, [1, 99])  # within the model's own sampling spread
        assert lo - 1e-9 <= real[key] <= hi + 1e-9, (key, real[key], lo, hi)


def test_a_fit_recovers_the_hazards_of_a_known_model():
    truth = load_fit(subject="pooled")
    params = TemporalParams(truth, 0.5)  # a decoder that follows often enough to measure
    rng = np.random.default_rng(2)
    cue = np.repeat(np.array(["idle", "left", "idle", "right"] * 150, dtype=object), 60)
    f = fit([(cue, simulate(params, cue, rng))], RATE, 1.2)
    for side in ("left", "right"):
        assert f["follow_share"][side] == pytest.approx(params.follow_share[side], abs=0.08)
    assert np.mean(f["latency_decisions"]) == pytest.approx(np.mean(params.latencies), rel=0.2)
    assert f["hazards"]["rest_onset"]["tail"] == pytest.approx(params.rest_onset, rel=0.35)


def test_the_accuracy_knob_gives_the_accuracy_it_says():
    f = load_fit(subject="pooled")
    qualities = [quality_for_accuracy(f, a) for a in (0.55, 0.75, 0.95)]
    assert qualities == sorted(qualities) and 0 < qualities[0] < qualities[-1] <= 1
    for target, q in zip((0.55, 0.75, 0.95), qualities):  # a protocol seed the knob never saw
        assert reference_accuracy(f, q, seed=4242) == pytest.approx(target, abs=0.03)
    with pytest.raises(ValueError, match="not above the fitted"):
        quality_for_accuracy(f, 0.2)


def test_perfect_quality_follows_every_intent_and_never_moves_at_rest():
    params = TemporalParams(load_fit(subject="pooled"), 1.0)
    cue = np.repeat(np.array(["idle", "left", "idle", "right"] * 10, dtype=object), 30)
    decoded = simulate(params, cue, np.random.default_rng(0))
    s = statistics(decoded, cue, RATE)
    assert s["false_movements_per_min"] == 0 and s["followed_share"] == 1
    assert s["mean_latency_s"] <= 1 / RATE


def test_same_seed_same_decisions_and_the_model_is_named():
    def run(seed):
        m = TemporalDecoderModel.from_fit(subject="pooled", accuracy=0.8,
                                          rng=np.random.default_rng(seed))
        out = []
        for k in range(600):
            m.observe_intent(("idle", "left", "idle", "right")[(k // 60) % 4], k / RATE)
            out.append(m.decide(k / RATE).label)
        return out, m.name
    (a, name), (b, _), (c, _) = run(5), run(5), run(6)
    assert a == b and a != c
    assert name.startswith("simulated (temporal model") and "0.8" in name


def _scenario(tmp_path, decoder: str):
    path = tmp_path / "s.toml"
    path.write_text(f"[eeg]\nsource = 'none'\n[decoder]\nkind = 'simulated'\n{decoder}\n")
    return path


def test_scenario_keys_of_the_temporal_model_are_checked(tmp_path):
    from brave_sim.loop.parts import make_decoder

    from brave_sim.study.cli import decoder_label

    sc = load_scenario(_scenario(tmp_path, "model = 'temporal'\ntemporal_accuracy = 0.7"))
    assert isinstance(make_decoder(sc, np.random.default_rng(0)), TemporalDecoderModel)
    assert decoder_label(sc) == "simulated (temporal model, fit pooled, balanced accuracy 0.7)"
    for bad in ("temporal_accuracy = 0.7",  # the confusion model has no such knob
                "model = 'temporal'\ntemporal_accuracy = 1.5",
                "model = 'hmm'",
                "model = 'temporal'\nconfusion = [[1,0,0],[0,1,0],[0,0,1]]"):
        with pytest.raises(BraveError):
            load_scenario(_scenario(tmp_path, bad))
    sc = load_scenario(_scenario(tmp_path, "model = 'temporal'\nfit_subject = 'S999'"))
    with pytest.raises(BraveError, match="no fit 'S999'"):
        make_decoder(sc, np.random.default_rng(0))
