"""The operating point: the same trigger as the loop, rest / imagery counted right, the pick."""
import numpy as np
import pytest

from brave_sim.cli import main
from brave_sim.session.calibration import record_calibration
from brave_sim.decode.online import OnlineDecoder
from brave_sim.decode.operating_point import (Streamed, decide_all, pick_threshold, pooled,
                                              stream_session, tradeoff)

CLASSES = ["idle", "left", "right"]
FAST = ["--epochs", "1", "--members", "rf,cnn", "--no-ica", "--step", "50"]


def test_decide_all_is_the_online_decoders_trigger(fitted_tiny):
    rng = np.random.default_rng(3)
    p_left = np.clip(rng.normal(0.6, 0.15, 300), 0, 1)
    probs = np.column_stack([p_left, 1 - p_left])  # fitted_tiny: classes left, right
    for th, hy in ((0.5, 0.0), (0.6, 0.05), (0.7, 0.1)):
        dec = OnlineDecoder(fitted_tiny, threshold=th, hysteresis=hy)
        online = [dec._choose(p) for p in probs]
        assert list(decide_all(probs, list(dec.classes), th, hy)) == online


def _streamed():
    """20 s at 15 Hz: rest, 8 s of left imagery, rest. The decoder says left with p 0.8 in the
    last 5 s of imagery, and p 0.6 in 30 of the rest decisions."""
    t = np.arange(300) / 15.0
    cue = np.where((t >= 6) & (t < 14), "left", "idle").astype(object)
    since_onset = np.where(cue == "left", t - 6, np.inf)
    since_end = np.where(t >= 14, t - 14, np.inf)
    probs = np.tile([0.9, 0.05, 0.05], (300, 1))
    probs[(t >= 9) & (t < 14)] = [0.1, 0.8, 0.1]
    rest_idx = np.flatnonzero((cue == "idle") & (since_end > 1.0))
    probs[rest_idx[::len(rest_idx) // 30][:30]] = [0.3, 0.6, 0.1]
    return Streamed(probs, CLASSES, cue, since_onset, since_end)


def test_tradeoff_counts_rest_moves_and_followed_imagery():
    rows = {r["threshold"]: r for r in tradeoff(_streamed(), thresholds=(0.45, 0.6, 0.8))}
    low, high = rows[0.45], rows[0.8]
    assert low["n_rest"] == 164 and low["n_imagery"] == 97  # imagery from 1.5 s into the cue
    assert low["rest_false_movement"] == pytest.approx(30 / 164, abs=1e-3)
    assert low["imagery_recall"] == pytest.approx(75 / 97, abs=1e-3)
    assert rows[0.6]["rest_false_movement"] == 0.0  # 0.6 < 0.6 + 0.05 never enters
    assert high["imagery_recall"] == 0.0 and high["hysteresis"] == pytest.approx(0.05)
    assert low["imagery_wrong_way"] == 0.0


def test_pick_is_the_lowest_threshold_within_the_budget():
    rows = tradeoff(_streamed(), thresholds=(0.45, 0.6, 0.8))
    assert pick_threshold(rows, 0.02)["threshold"] == 0.6
    assert pick_threshold(rows, 0.5)["threshold"] == 0.45
    rows[1]["rest_false_movement"] = rows[2]["rest_false_movement"] = 0.1
    none = pick_threshold(rows, 0.02)
    assert none["threshold"] == 0.8 and none["within_budget"] is False


def test_pooled_weighs_sessions_by_their_counts():
    a = tradeoff(_streamed(), thresholds=(0.45,))
    b = [dict(a[0], rest_false_movement=0.0, n_rest=36, imagery_recall=1.0, n_imagery=3)]
    both = pooled([a, b])[0]
    assert both["n_rest"] == 200 and both["n_imagery"] == 100
    assert both["rest_false_movement"] == pytest.approx(30 / 200, abs=1e-3)
    assert both["imagery_recall"] == pytest.approx(78 / 100, abs=1e-3)


def test_a_calibrated_subject_streams_like_the_loop(tmp_path):
    out = tmp_path / "cal"
    assert main(["calibrate", "--source", "synthetic", "--cohort-seed", "7", "--subject", "3",
                 "--seed", "1003", "--trials", "3", "--out", str(out), *FAST]) == 0
    decoder = OnlineDecoder.from_bundle(out)
    assert decoder.manifest["data"]["cohort_seed"] == 7 and decoder.manifest["data"]["subject"] == 3
    session = record_calibration("synthetic", 2, seed=2003, subject=3, cohort_seed=7,
                                 log=lambda *a: None)
    streamed = stream_session(decoder, session)
    n_expected = int((session.n_times - decoder.window) / (125.0 / 15.0)) + 1
    assert abs(len(streamed.cue) - n_expected) <= 1
    assert set(streamed.cue) == {"idle", "left", "right"}
    assert np.allclose(streamed.probabilities.sum(axis=1), 1.0, atol=1e-5)
    # the operating point written into the manifest is what the loop's decoder then uses
    import json
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["online"] = {"threshold": 0.8, "hysteresis": 0.05}
    (out / "manifest.json").write_text(json.dumps(manifest))
    placed = OnlineDecoder.from_bundle(out)
    assert (placed.threshold, placed.hysteresis) == (0.8, 0.05)
    assert OnlineDecoder.from_bundle(out, threshold=0.45).threshold == 0.45  # a scenario's own wins
    # a cohort member is not the seed's own subject: the cohort changes the session
    other = record_calibration("synthetic", 2, seed=2003, subject=3, log=lambda *a: None)
    assert not np.allclose(other.get_data(), session.get_data())


def test_cohort_seed_is_for_the_synthetic_source_only(capsys):
    assert main(["calibrate", "--source", "lsl:nothing", "--cohort-seed", "7", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert "--cohort-seed" in err and "Traceback" not in err


def test_calibrate_sets_the_operating_point_on_a_second_session(tmp_path):
    out = tmp_path / "op"
    assert main(["calibrate", "--source", "synthetic", "--cohort-seed", "7", "--subject", "3",
                 "--trials", "3", "--rest-false", "0.05", "--operating-trials", "2",
                 "--out", str(out), *FAST]) == 0
    decoder = OnlineDecoder.from_bundle(out)
    op = decoder.manifest["operating_point"]
    assert op["rest_false_budget"] == 0.05 and op["trials_per_class"] == 2
    assert decoder.threshold == op["picked"]["threshold"] == decoder.manifest["online"]["threshold"]
    within = [r for r in op["tradeoff"] if r["rest_false_movement"] <= 0.05]
    assert not within or decoder.threshold == min(r["threshold"] for r in within)


def test_a_bad_budget_is_one_sentence_before_any_session(capsys):
    assert main(["calibrate", "--source", "synthetic", "--rest-false", "1.5", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert "--rest-false" in err and "Traceback" not in err
