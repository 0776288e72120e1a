import math

import numpy as np
import pytest

from brave_sim.metrics.episode import (bootstrap_interval, cumulative_accuracy, independent_decisions,
                                     information_transfer_rate, overshoot, path_efficiency,
                                     resample_curve, wilson_interval, wolpaw_bits)


def test_wilson_interval_matches_the_closed_form():
    k, n, z = 18, 20, 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low, high = wilson_interval(k, n)
    assert low == pytest.approx(centre - half, abs=1e-9)
    assert high == pytest.approx(centre + half, abs=1e-9)
    # all successes: the interval still leaves room below 1
    low, high = wilson_interval(20, 20)
    assert high == pytest.approx(1.0) and low < 0.9
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_interval_brackets_the_median():
    rng = np.random.default_rng(0)
    data = rng.normal(10.0, 2.0, size=60)
    low, high = bootstrap_interval(data, np.median, n_resamples=500)
    assert low < np.median(data) < high
    assert high - low < 3.0
    assert bootstrap_interval([5.0, 5.0, 5.0]) == (5.0, 5.0)
    assert all(math.isnan(v) for v in bootstrap_interval([1.0]))


def test_wolpaw_bits_known_values():
    assert wolpaw_bits(1.0, 3) == pytest.approx(math.log2(3))
    assert wolpaw_bits(1 / 3, 3) == 0.0
    assert wolpaw_bits(0.1, 3) == 0.0          # below chance carries no information
    assert wolpaw_bits(0.8, 2) == pytest.approx(1 + 0.8 * math.log2(0.8) + 0.2 * math.log2(0.2))


def test_itr_counts_independent_decisions_only():
    # 15 Hz decisions on 1 s windows for 60 s, all correct
    t = np.arange(0, 60, 1 / 15)
    labels = np.array(["left"] * t.size)
    idx = independent_decisions(t, 1.0)
    assert np.all(np.diff(t[idx]) >= 1.0 - 1e-9)
    assert idx.size == 60
    itr = information_transfer_rate(t, labels, labels, window_s=1.0, n_classes=3)
    assert itr["n_independent"] == 60
    assert itr["decisions_per_min"] == pytest.approx(60.0, rel=0.02)
    assert itr["bits_per_min"] == pytest.approx(60 * math.log2(3), rel=0.02)
    # counting every overlapping window would claim 15x more
    naive = 15 * 60 * math.log2(3)
    assert itr["bits_per_min"] < naive / 10


def test_path_efficiency_and_overshoot():
    straight = np.linspace(0.0, 1.0, 50)
    assert path_efficiency(straight) == pytest.approx(1.0)
    back_and_forth = np.concatenate([np.linspace(0, 1.2, 30), np.linspace(1.2, 1.0, 10)])
    assert path_efficiency(back_and_forth) == pytest.approx(1.0 / 1.4)
    assert math.isnan(path_efficiency(np.zeros(10)))
    assert overshoot(back_and_forth, 1.0) == pytest.approx(0.2)
    assert overshoot(straight, 1.0) == 0.0
    # moving down towards a lower target: overshoot is below it
    assert overshoot(np.array([1.0, 0.2, -0.1, 0.0]), 0.0) == pytest.approx(0.1)


def test_cumulative_accuracy_and_resampling():
    curve = cumulative_accuracy([1, 0, 1, 1])
    assert curve.tolist() == [1.0, 0.5, pytest.approx(2 / 3), 0.75]
    grid = np.array([-1.0, 0.0, 0.5, 3.0, 10.0])
    out = resample_curve([0.0, 1.0, 2.0, 3.0], curve, grid)
    assert math.isnan(out[0])
    assert out[1:].tolist() == [1.0, 1.0, 0.75, 0.75]
