"""The goal-selection rule's calibration (brave_sim/decode/selection.py) on a scripted stream."""
import numpy as np
import pytest

from brave_sim.decode.operating_point import Streamed
from brave_sim.decode.selection import cue_runs, offline_bits, pick_rule, selection_tradeoff

PLAIN = {"weightings": ("none",), "leaks": (0.0,)}

CLASSES = ["idle", "left", "right"]
RATE = 15.0


def _stream(p_right_cue=0.7, n_cues=10, rest_left=0.5):
    """Cues of 4 s (alternating left / right) with 4 s of rest between. In a cue the decoder
    gives its side p_right_cue against the other side's 1 - p - 0.05; at rest left vs right
    at rest_left : 1 - rest_left (of 0.9)."""
    cue, onset, end, probs = [], [], [], []
    t_end = -np.inf
    t = 0.0
    for k in range(n_cues):
        side = "left" if k % 2 == 0 else "right"
        for i in range(int(4 * RATE)):  # rest
            cue.append("idle"), onset.append(np.inf), end.append(t - t_end)
            probs.append([0.1, 0.9 * rest_left, 0.9 * (1 - rest_left)])
            t += 1 / RATE
        start = t
        for i in range(int(4 * RATE)):
            cue.append(side), onset.append(t - start), end.append(t - t_end if np.isfinite(t_end) else np.inf)
            hi, lo = p_right_cue, 1 - p_right_cue - 0.05
            probs.append([0.05, hi, lo] if side == "left" else [0.05, lo, hi])
            t += 1 / RATE
        t_end = t
    return Streamed(np.array(probs), CLASSES, np.array(cue, dtype=object), np.array(onset), np.array(end))


def test_cues_are_found_with_their_sides():
    runs = cue_runs(_stream(n_cues=4))
    assert [side for _, _, side in runs] == ["left", "right", "left", "right"]
    assert all(b - a == 60 for a, b, _ in runs)


def test_a_reliable_decoder_decides_right_and_a_higher_threshold_takes_longer():
    rows = {r["threshold"]: r for r in selection_tradeoff(_stream(0.7), thresholds=(2.0, 6.0), dead_s=0.5, **PLAIN)}
    for r in rows.values():
        assert r["accuracy"] == 1.0 and r["bits_per_decision"] == pytest.approx(1.0)
    # log(0.7/0.25) = 1.03 per decision: a crossing of 2.0 takes 2 decisions, of 6.0 takes 6,
    # over the chained 3.5 s of each cue after the dead time
    assert rows[2.0]["median_s"] == pytest.approx(0.5 + 2 / RATE, abs=1e-3)
    assert rows[6.0]["median_s"] == pytest.approx(0.5 + 6 / RATE, abs=1e-3)
    assert rows[2.0]["decisions"] > rows[6.0]["decisions"] > 0
    assert rows[2.0]["bits_per_min"] > rows[6.0]["bits_per_min"]
    assert rows[6.0]["bits_per_min"] == pytest.approx(60 / (0.5 + 6 / RATE), rel=1e-3)


def test_rest_evidence_that_leans_one_way_is_counted_as_false_selections():
    biased = {r["threshold"]: r for r in selection_tradeoff(_stream(0.7, rest_left=0.7), thresholds=(3.0, 30.0), **PLAIN)}
    fair = {r["threshold"]: r for r in selection_tradeoff(_stream(0.7, rest_left=0.5), thresholds=(3.0,), **PLAIN)}
    assert fair[3.0]["rest_false_per_min"] == 0.0
    # log(0.7/0.3) = 0.85 per decision: a crossing of 3.0 every 4 decisions of rest
    assert biased[3.0]["rest_false_per_min"] == pytest.approx(15 * 60 / 4, rel=0.05)
    assert biased[30.0]["rest_false_per_min"] < biased[3.0]["rest_false_per_min"] / 5


def test_a_decoder_without_information_carries_no_bits():
    rows = selection_tradeoff(_stream(0.475), thresholds=(2.0,), **PLAIN)  # p 0.475 vs 0.475
    assert rows[0]["decisions"] == 0 and rows[0]["bits_per_min"] == 0.0


def test_offline_bits_per_window_and_per_cue():
    out = offline_bits(_stream(0.7), window_s=1.2)
    assert out["per_cue"]["accuracy"] == 1.0 and out["per_cue"]["decisions"] == 10
    assert out["per_window"]["decisions"] == 10 * 3  # 3.5 s of each cue: windows at 0.5, 1.7, 2.9 s
    # one bit per 1.2 s window, one per 4 s cue
    assert out["per_window"]["bits_per_min"] == pytest.approx(50.0, rel=1e-3)
    assert out["per_cue"]["bits_per_min"] == pytest.approx(15.0, rel=1e-3)


def test_a_leak_or_the_idle_weighting_stops_a_rest_bias_from_firing_and_the_rule_takes_it():
    rows = selection_tradeoff(_stream(0.7, rest_left=0.55), thresholds=(3.0,), leaks=(0.0, 0.2))
    by = {(r["weighting"], r["leak"]): r for r in rows}
    # a plain sum of the rest's lean (log(0.55/0.45) = 0.2 a decision) crosses 3.0 every 15 decisions
    assert by[("none", 0.0)]["rest_false_per_min"] > 30
    # leaking 20 % a decision it settles at 0.2 / 0.2 = 1.0 < 3: never at rest; the cues' 1.03 a
    # decision settles at 5.1 and still decides
    assert by[("none", 0.2)]["rest_false_per_min"] == 0.0 and by[("none", 0.2)]["accuracy"] == 1.0
    # the rest's p_idle 0.1 (weight 0.9) and the cues' 0.05: the weighting alone does not stop it
    assert by[("not_idle", 0.0)]["rest_false_per_min"] > 30
    pick = pick_rule(rows, rest_budget=1.0)
    assert (pick["weighting"], pick["leak"], pick["within_budget"]) in (("none", 0.2, True), ("not_idle", 0.2, True))


def test_the_rule_gives_no_bits_to_a_decoder_that_is_right_less_than_half_the_time():
    rows = [{"weighting": "none", "leak": 0.0, "threshold": 2.0, "accuracy": 0.2, "bits_per_min": 9.0,
             "rest_false_per_min": 0.0},
            {"weighting": "none", "leak": 0.0, "threshold": 4.0, "accuracy": 0.7, "bits_per_min": 1.0,
             "rest_false_per_min": 0.5}]
    assert pick_rule(rows, 1.0)["threshold"] == 4.0
