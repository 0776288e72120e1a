"""Honest decision metrics on hand-made decision sequences (values worked out by hand)."""
import math

import numpy as np
import pytest

from brave_sim.metrics.decisions import (balanced_accuracy, confusion_matrix, decision_metrics,
                                       false_movements_per_min, miller_madow_bias_bits,
                                       movement_recall, mutual_information_bits,
                                       mutual_information_itr, pooled_itr)
from brave_sim.metrics.episode import wolpaw_bits


def test_perfect_equiprobable_three_classes_is_log2_3_bits_per_decision():
    labels = np.array(["left", "right", "idle"] * 20, dtype=object)
    t = np.arange(labels.size, dtype=float)          # one decision a second, 1 s windows
    itr = mutual_information_itr(t, labels, labels, window_s=1.0)
    assert itr["n_independent"] == 60
    assert itr["bits_per_decision"] == pytest.approx(math.log2(3))
    assert itr["decisions_per_min"] == pytest.approx(60.0)
    assert itr["bits_per_min"] == pytest.approx(60 * math.log2(3))
    # 3 x 3 classes seen, 60 decisions: Miller-Madow bias (3-1)(3-1) / (2 * 60 * ln 2)
    assert itr["bias_bits_per_decision"] == pytest.approx(4 / (120 * math.log(2)))


def test_always_idle_at_90_percent_rest_scores_plain_accuracy_but_no_information():
    intended = np.array(["idle"] * 90 + ["left"] * 5 + ["right"] * 5, dtype=object)
    decoded = np.array(["idle"] * 100, dtype=object)
    t = np.arange(100, dtype=float)
    m = decision_metrics(t, decoded, intended, window_s=1.0)
    assert m["itr_accuracy"] == pytest.approx(0.9)
    assert m["itr_wolpaw_bits_per_min"] > 50            # what Wolpaw's formula made of it
    assert m["itr_wolpaw_bits_per_min"] == m["itr_bits_per_min"]
    assert wolpaw_bits(0.9, 3) > 0.9
    assert m["itr_mi_bits_per_decision"] == 0.0
    assert m["itr_mi_bits_per_min"] == 0.0
    assert m["balanced_online_accuracy"] == pytest.approx(1 / 3)
    assert m["movement_recall"] == 0.0
    assert m["false_movements_per_min"] == 0.0


def test_mutual_information_of_a_two_class_table():
    # intended L, L, R, R decoded L, R, R, R: H(decoded) - H(decoded | intended)
    # = H(1/4, 3/4) - (1/2 H(1/2, 1/2) + 1/2 * 0) = 0.811278 - 0.5 = 0.311278 bits
    c = confusion_matrix(["left", "left", "right", "right"], ["left", "right", "right", "right"])
    assert mutual_information_bits(c) == pytest.approx(0.25 + 0.25 * math.log2(2 / 3)
                                                       + 0.5 * math.log2(4 / 3))
    assert mutual_information_bits(c) == pytest.approx(0.311278, abs=1e-6)
    # classes seen: 2 intended x 2 decoded, N = 4
    assert miller_madow_bias_bits(c) == pytest.approx(1 / (8 * math.log(2)))


def test_rest_is_idle_and_unknown_labels_are_refused():
    c = confusion_matrix(["rest", "idle"], ["idle", "idle"])
    assert c[2, 2] == 2
    with pytest.raises(ValueError):
        confusion_matrix(["up"], ["idle"])


def test_false_movement_onsets_per_minute_of_rest():
    # rest intended throughout, decisions every 0.5 s: onsets at 1 (left), 4 (right), 5 (left)
    decoded = ["idle", "left", "left", "idle", "right", "left"]
    rate, onsets, minutes = false_movements_per_min(np.arange(6) * 0.5, decoded, ["idle"] * 6)
    assert onsets == 3
    assert minutes == pytest.approx(3.0 / 60)
    assert rate == pytest.approx(60.0)
    # a decoded movement while that movement is intended is no false movement
    rate, onsets, minutes = false_movements_per_min([0.0, 0.5, 1.0], ["left", "left", "idle"],
                                                    ["left", "left", "idle"])
    assert onsets == 0 and minutes == pytest.approx(0.5 / 60)
    assert math.isnan(false_movements_per_min([0.0], ["left"], ["left"])[0])


def test_recall_and_balanced_accuracy():
    intended = ["left", "left", "right", "right", "idle", "idle", "idle", "idle"]
    decoded = ["left", "idle", "right", "right", "idle", "idle", "left", "idle"]
    assert movement_recall(decoded, intended) == pytest.approx(3 / 4)
    assert balanced_accuracy(decoded, intended) == pytest.approx((0.5 + 1.0 + 0.75) / 3)
    assert math.isnan(movement_recall(["idle"], ["idle"]))


def test_pooling_episodes_sums_their_confusion_matrices():
    a = [[10, 0, 0], [0, 10, 0], [0, 0, 10]]
    b = [[0, 0, 10], [0, 0, 10], [0, 0, 10]]       # decodes idle whatever is intended
    pooled = pooled_itr([a, b], [1.0, 1.0])
    expected = mutual_information_bits(np.add(a, b))
    assert pooled["bits_per_decision"] == pytest.approx(expected)
    assert pooled["bits_per_min"] == pytest.approx(expected * 60 / 2.0)
    assert 0 < expected < math.log2(3)
