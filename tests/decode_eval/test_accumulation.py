"""Per window, and accumulated: accuracy and bits against decision time, on synthetic probabilities."""
import json
import math

import numpy as np
import pytest

from brave_sim.decode.evaluation.accumulation import (accumulation_curve, best_operating_point, sprt_curve,
                                           summarise_accumulation, window_positions)
from brave_sim.errors import BraveError

TIMING = dict(window=150, step=25, sfreq=125.0)   # a 1.2 s window, a decision every 0.2 s


def _synthetic(n_trials=1500, n_windows=12, n_classes=2, p_right=0.6, seed=0, conf=(0.55, 0.9)):
    """Each window independently right with probability p_right: its top class is the truth then,
    else another class; the top class gets a random confidence in `conf`."""
    rng = np.random.default_rng(seed)
    classes = np.array(["left", "right", "idle"][:n_classes])
    truth = rng.integers(n_classes, size=n_trials)
    n = n_trials * n_windows
    true_w = np.repeat(truth, n_windows)
    right = rng.random(n) < p_right
    other = (true_w + rng.integers(1, n_classes, size=n)) % n_classes
    top = np.where(right, true_w, other)
    c = rng.uniform(*conf, size=n)
    proba = np.tile(((1 - c) / (n_classes - 1))[:, None], (1, n_classes))
    proba[np.arange(n), top] = c
    return proba, classes, classes[true_w], np.repeat(np.arange(n_trials), n_windows)


def test_window_positions_rank_windows_inside_their_trial():
    assert window_positions([5, 5, 7, 5, 7, 9]).tolist() == [0, 1, 0, 2, 1, 0]
    assert window_positions(np.repeat(["a", "b"], 3)).tolist() == [0, 1, 2, 0, 1, 2]


def test_accumulation_rises_while_one_window_stays_near_its_own_accuracy():
    proba, classes, y, trial = _synthetic(n_windows=20)
    curve = accumulation_curve(proba, classes, y, trial, **TIMING)
    assert abs(curve[0]["accuracy"] - 0.6) < 0.04          # "accuracy per window"
    # two classes: a majority of 10 (20) windows right at 0.6 each is right ~0.73 (~0.81) of the time
    assert curve[9]["accuracy"] > 0.70 and curve[19]["accuracy"] > 0.75
    assert curve[19]["accuracy"] > curve[9]["accuracy"] > curve[4]["accuracy"] > curve[0]["accuracy"]
    assert curve[9]["bits_per_decision"] > 3 * curve[0]["bits_per_decision"]
    alone = accumulation_curve(proba, classes, y, trial, leak=0.0, **TIMING)
    assert all(abs(r["accuracy"] - 0.6) < 0.04 for r in alone)   # no accumulation, no gain


def test_three_classes_accumulate_too():
    proba, classes, y, trial = _synthetic(n_trials=600, n_classes=3, seed=1)
    curve = accumulation_curve(proba, classes, y, trial, **TIMING)
    assert abs(curve[0]["accuracy"] - 0.6) < 0.06 and curve[9]["accuracy"] > 0.85
    assert 0.0 < curve[0]["bits_per_decision"] < curve[9]["bits_per_decision"] <= math.log2(3)


@pytest.mark.parametrize("kind", ["flat", "random"])
def test_uninformative_probabilities_carry_no_bits(kind):
    rng = np.random.default_rng(2)
    n_trials, n_windows = 1000, 8
    trial = np.repeat(np.arange(n_trials), n_windows)
    y = np.array(["left", "right"])[np.repeat(rng.integers(2, size=n_trials), n_windows)]
    proba = np.full((len(y), 2), 0.5) if kind == "flat" else rng.dirichlet([1, 1], size=len(y))
    for leak in (None, 0.5):
        curve = accumulation_curve(proba, ["left", "right"], y, trial, leak=leak, **TIMING)
        assert len(curve) == n_windows
        assert all(r["bits_per_decision"] < 0.05 for r in curve)
        assert all(r["bits_per_min"] < 2.5 for r in curve)
    for row in sprt_curve(proba, ["left", "right"], y, trial, **TIMING):
        assert row["bits_per_decision"] < 0.05


def test_decision_time_is_tmin_plus_the_end_of_window_k():
    proba, classes, y, trial = _synthetic(n_trials=20, n_windows=6)
    curve = accumulation_curve(proba, classes, y, trial, tmin=0.5, **TIMING)
    assert [r["k"] for r in curve] == list(range(6))
    for r in curve:
        assert r["t_s"] == pytest.approx(0.5 + (r["k"] * 25 + 150) / 125.0)
        assert r["n_windows"] == r["k"] + 1


def test_a_higher_sprt_threshold_is_more_accurate_and_later():
    proba, classes, y, trial = _synthetic(n_trials=1500, n_windows=20, seed=3)
    rows = sprt_curve(proba, classes, y, trial, thresholds=(0.5, 1, 1.5, 2, 3, 4, 6), **TIMING)
    acc = [r["accuracy"] for r in rows]
    times = [r["mean_time_s"] for r in rows]
    assert all(b > a for a, b in zip(acc, acc[1:])), acc
    assert all(b > a for a, b in zip(times, times[1:])), times
    assert rows[0]["mean_time_s"] >= 150 / 125.0 and rows[-1]["accuracy"] > 0.75
    assert rows[-1]["forced_share"] > rows[0]["forced_share"]
    assert all(r["median_time_s"] <= 0.0 + (19 * 25 + 150) / 125.0 for r in rows)


def test_sprt_decides_at_the_first_crossing_or_forced_at_the_last_window():
    classes = ["left", "right"]
    # trial 0: LLR log(0.6/0.4)=0.405 per window -> crosses 1.0 at window 2 (1.216);
    # trial 1: never crosses 5.0 over its 3 windows -> forced, decided by the sign
    proba = np.array([[0.6, 0.4]] * 3 + [[0.3, 0.7]] * 3)
    y = ["left"] * 3 + ["right"] * 3
    trial = [0] * 3 + [1] * 3
    (row,) = sprt_curve(proba, classes, y, trial, thresholds=(1.0,), **TIMING)
    assert row["forced_share"] == 0.0 and row["accuracy"] == 1.0
    t0, t1 = (2 * 25 + 150) / 125.0, (1 * 25 + 150) / 125.0  # trial 1: 0.847 per window, crosses at 1
    assert row["mean_time_s"] == pytest.approx((t0 + t1) / 2)
    (row,) = sprt_curve(proba, classes, y, trial, thresholds=(5.0,), **TIMING)
    assert row["forced_share"] == 1.0 and row["accuracy"] == 1.0
    assert row["mean_time_s"] == pytest.approx((2 * 25 + 150) / 125.0)


def test_leak_zero_is_the_last_window_alone_and_leaky_integration_is_the_recurrence():
    proba, classes, y, trial = _synthetic(n_trials=1000, n_windows=8, seed=4)
    alone = accumulation_curve(proba, classes, y, trial, leak=0.0, **TIMING)
    pos = window_positions(trial)
    for k, row in enumerate(alone):
        at_k = pos == k
        assert row["accuracy"] == pytest.approx(np.mean(classes[proba[at_k].argmax(1)] == y[at_k]))
    # leak 0.8 by hand on the same windows
    logp = np.log(proba).reshape(1000, 8, 2)
    truth = y.reshape(1000, 8)[:, 0]
    e = np.zeros((1000, 2))
    leaky = accumulation_curve(proba, classes, y, trial, leak=0.8, **TIMING)
    for k in range(8):
        e = 0.8 * e + 0.2 * logp[:, k]
        assert leaky[k]["accuracy"] == pytest.approx(np.mean(classes[e.argmax(1)] == truth))
    assert leaky[7]["accuracy"] > alone[7]["accuracy"] + 0.04   # the test above is not vacuous


def test_a_shorter_trial_counts_only_for_the_windows_it_has():
    classes = ["left", "right"]
    # trial "a" (3 windows) is always wrong, trial "b" (5 windows) always right
    proba = np.array([[0.2, 0.8]] * 3 + [[0.9, 0.1]] * 5)
    y = ["left"] * 8
    trial = ["a"] * 3 + ["b"] * 5
    curve = accumulation_curve(proba, classes, y, trial, **TIMING)
    assert [r["n_trials"] for r in curve] == [2, 2, 2, 1, 1]
    assert [r["accuracy"] for r in curve] == [0.5, 0.5, 0.5, 1.0, 1.0]
    (row,) = sprt_curve(proba, classes, y, trial, thresholds=(100.0,), **TIMING)
    assert row["forced_share"] == 1.0
    assert row["mean_time_s"] == pytest.approx(((2 * 25 + 150) + (4 * 25 + 150)) / 2 / 125.0)


def test_bits_per_minute_use_the_decision_time_plus_the_rest_between_trials():
    classes = ["left", "right"]
    n = 40
    truth = np.array(classes)[np.arange(n) % 2]
    y = np.repeat(truth, 4)
    proba = np.where((y == "left")[:, None], [0.99, 0.01], [0.01, 0.99])   # perfect: 1 bit a trial
    trial = np.repeat(np.arange(n), 4)
    curve = accumulation_curve(proba, classes, y, trial, tmin=0.5, trial_interval_s=2.0, **TIMING)
    for r in curve:
        assert r["bits_per_decision"] == pytest.approx(1.0)
        assert r["bits_per_min"] == pytest.approx(60.0 / (r["t_s"] - 0.5 + 2.0))
        assert r["wolpaw_bits_per_min"] == pytest.approx(r["bits_per_min"])
    assert best_operating_point(curve)["k"] == 0                       # more time, no more bits
    (row,) = sprt_curve(proba, classes, y, trial, tmin=0.5, trial_interval_s=2.0, thresholds=(1.0,), **TIMING)
    assert row["mean_time_s"] == pytest.approx(0.5 + 1.2)
    assert row["bits_per_min"] == pytest.approx(60.0 / (1.2 + 2.0))


def test_best_operating_point_and_the_json_summary():
    proba, classes, y, trial = _synthetic(n_trials=400, n_windows=10, seed=5)
    out = summarise_accumulation(proba, classes, y, trial, trial_interval_s=1.0, **TIMING)
    text = json.dumps(out, allow_nan=False)
    assert json.loads(text) == out
    assert set(out["accumulation"]) == {"cumulative", "leak_0.5", "leak_0.8"}
    assert set(out["best"]) == {"cumulative", "leak_0.5", "leak_0.8", "window_alone", "sprt"}
    assert out["per_window"]["k"] == 0 and out["per_window"]["accuracy"] == out["accumulation"]["cumulative"][0]["accuracy"]
    assert abs(out["per_window"]["pooled_accuracy"] - 0.6) < 0.05
    for name, curve in list(out["accumulation"].items()) + [("sprt", out["sprt"])]:
        assert out["best"][name]["bits_per_min"] == max(r["bits_per_min"] for r in curve)
    assert out["n_trials"] == 400 and out["n_windows"] == 4000 and out["classes"] == ["left", "right"]


def _flip_one(y):
    """The same labels with the second window of the first trial changed: a trial of two labels."""
    y = np.array(y, dtype=object)
    y[1] = "right" if y[0] == "left" else "left"
    return y


@pytest.mark.parametrize("call, message", [
    (lambda p, c, y, t: accumulation_curve(p[:-1], c, y, t, **TIMING), "length"),
    (lambda p, c, y, t: accumulation_curve(p[:, :1], c[:1], y, t, **TIMING), "2 classes"),
    (lambda p, c, y, t: accumulation_curve(p, c, y, t, leak=1.0, **TIMING), "leak"),
    (lambda p, c, y, t: accumulation_curve(p, c, y, t, leak=-0.1, **TIMING), "leak"),
    (lambda p, c, y, t: summarise_accumulation(p, c, y, t, leaks=(None, 1.5), **TIMING), "leak"),
    (lambda p, c, y, t: accumulation_curve(p[:, ::-1][:, :1], c, y, t, **TIMING), "columns"),
    (lambda p, c, y, t: sprt_curve(p, c, y, t, thresholds=(0.0,), **TIMING), "threshold"),
    (lambda p, c, y, t: sprt_curve(p, c, _flip_one(y), t, **TIMING), "labels"),
    (lambda p, c, y, t: accumulation_curve(p, c, y, t, window=150, step=0, sfreq=125.0), "step"),
    (lambda p, c, y, t: best_operating_point([]), "finite"),
])
def test_bad_input_is_one_sentence(call, message):
    proba, classes, y, trial = _synthetic(n_trials=4, n_windows=3, seed=6)
    with pytest.raises(BraveError, match=message):
        call(proba, classes, y, trial)


def test_brave_eval_reports_the_curve_beside_each_model(data_dir, tmp_path, capsys):
    """Windows shorter than the trial: results.json holds each model's per-window and accumulated
    curve, from the first window to the trial's last, and the printout says it in one line."""
    from brave_sim.cli import main

    code = main(["eval", "--audit", "none", "--train", str(data_dir / "eeg/eegmmidb16/S002/S002R04.edf"),
                 "--events", "T1=left,T2=right", "--out", str(tmp_path), "--protocol", "within", "--folds", "2",
                 "--window", "150", "--step", "75", "--tmin", "0.5", "--models", "csp_lda", "--sweep", "none",
                 "--tsne-points", "0"])
    assert code == 0
    acc = json.loads((tmp_path / "results.json").read_text())["models"]["csp_lda"]["accumulation"]
    curve = acc["accumulation"]["cumulative"]
    assert acc["per_window"]["t_s"] == pytest.approx(0.5 + 150 / acc["sfreq"]) and acc["tmin"] == 0.5
    assert [row["k"] for row in curve] == list(range(len(curve))) and len(curve) >= 3
    assert all(later["t_s"] > earlier["t_s"] for earlier, later in zip(curve, curve[1:]))
    assert 0.0 <= acc["best"]["cumulative"]["accuracy"] <= 1.0
    assert "accumulated:" in capsys.readouterr().out
