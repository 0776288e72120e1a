"""Metrics of a closed-loop episode and of a study: ITR, path quality, accuracy curves, CIs.

The statistics come from scipy (Wilson interval via `binomtest`, `bootstrap`); what is written
here is only the BCI-specific part: Wolpaw's bit rate over *independent* decisions, and the
joint-path measures. Wolpaw's formula assumes equiprobable classes and plain accuracy, which a
mostly-rest episode inflates (a decoder always saying "idle" scores it); it is kept under
`itr_wolpaw_bits_per_min` (and the older `itr_bits_per_min`) for older rows, while every
headline uses the mutual-information rate of brave_sim.metrics.decisions (`itr_mi_bits_per_min`).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats


# ---------------------------------------------------------------- confidence intervals
def finite_values(values) -> list[float]:
    """The finite numbers among `values` as floats (None, NaN, inf and non-numbers left out)."""
    out = []
    for v in values:
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(f):
            out.append(f)
    return out


def finite_median(values, empty=None):
    """The median of the finite numbers among `values` (finite_values); `empty` when there are none."""
    vals = finite_values(values)
    return float(np.median(vals)) if vals else empty


def wilson_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate; (nan, nan) for n == 0."""
    if n <= 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return (float(ci.low), float(ci.high))


def bootstrap_interval(values, statistic=np.median, level: float = 0.95,
                       n_resamples: int = 2000, seed: int = 0) -> tuple[float, float]:
    """Bootstrap CI of `statistic` (BCa, percentile where BCa is degenerate); nan below 2 values."""
    data = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if data.size < 2:
        return (math.nan, math.nan)
    if np.all(data == data[0]):
        return (float(data[0]), float(data[0]))
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = stats.bootstrap((data,), statistic, n_resamples=n_resamples, confidence_level=level,
                                  method=method, rng=np.random.default_rng(seed), vectorized=False)
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if np.isfinite(low) and np.isfinite(high):
            return (low, high)
    return (math.nan, math.nan)


# ---------------------------------------------------------------- information transfer rate
def wolpaw_bits(accuracy: float, n_classes: int) -> float:
    """Bits per selection (Wolpaw et al. 2002); 0 at or below chance, log2(N) when perfect."""
    n, p = int(n_classes), float(accuracy)
    if n < 2:
        raise ValueError("Wolpaw bits need at least two classes")
    if p <= 1.0 / n:
        return 0.0
    if p >= 1.0:
        return math.log2(n)
    return math.log2(n) + p * math.log2(p) + (1 - p) * math.log2((1 - p) / (n - 1))


def independent_decisions(times, window_s: float) -> np.ndarray:
    """Indices of decisions whose EEG windows do not overlap: each at least `window_s` after the last.

    A decoder deciding at 15 Hz on 1-2 s windows sees mostly the same EEG in consecutive
    decisions; counting each as a selection would inflate the bit rate many times over.
    """
    times = np.asarray(times, dtype=float)
    chosen: list[int] = []
    next_free = -math.inf
    for i, t in enumerate(times):
        if t >= next_free - 1e-9:
            chosen.append(i)
            next_free = t + window_s
    return np.asarray(chosen, dtype=int)


def information_transfer_rate(times, decoded, intended, window_s: float, n_classes: int = 3) -> dict:
    """Wolpaw ITR over independent decisions: bits/decision, decisions/min and bits/min."""
    times = np.asarray(times, dtype=float)
    decoded, intended = np.asarray(decoded), np.asarray(intended)
    if window_s <= 0:
        raise ValueError("window_s must be positive")
    idx = independent_decisions(times, window_s)
    if idx.size == 0:
        return dict(n_independent=0, accuracy=math.nan, bits_per_decision=0.0,
                    decisions_per_min=0.0, bits_per_min=0.0)
    accuracy = float(np.mean(decoded[idx] == intended[idx]))
    # each independent decision occupies one window of EEG
    span_s = float(times[idx[-1]] - times[idx[0]]) + window_s
    per_min = 60.0 * idx.size / span_s
    bits = wolpaw_bits(accuracy, n_classes)
    return dict(n_independent=int(idx.size), accuracy=accuracy, bits_per_decision=bits,
                decisions_per_min=per_min, bits_per_min=bits * per_min)


# ---------------------------------------------------------------- joint paths
def path_efficiency(trajectory) -> float:
    """Net displacement over distance travelled of one joint (1 = straight, no back-and-forth).

    nan when the joint hardly moved (nothing to judge).
    """
    x = np.asarray(trajectory, dtype=float)
    travelled = float(np.sum(np.abs(np.diff(x)))) if x.size > 1 else 0.0
    if travelled < 1e-6:
        return math.nan
    return min(1.0, abs(float(x[-1] - x[0])) / travelled)


def overshoot(trajectory, target: float) -> float:
    """How far (radians) the joint went past its target, in the direction it had to travel; >= 0."""
    x = np.asarray(trajectory, dtype=float)
    if x.size == 0 or not np.isfinite(target):
        return math.nan
    direction = np.sign(target - x[0])
    if direction == 0:
        return float(np.max(np.abs(x - target)))
    return max(0.0, float(np.max(direction * (x - target))))


# ---------------------------------------------------------------- accuracy over a session
def cumulative_accuracy(correct) -> np.ndarray:
    """Running accuracy after each decision: mean of the first k outcomes, k = 1..n."""
    c = np.asarray(correct, dtype=float)
    if c.size == 0:
        return c
    return np.cumsum(c) / np.arange(1, c.size + 1)


def resample_curve(times, values, grid, until: float | None = None) -> np.ndarray:
    """A step curve (value holds until the next sample) read on a common time grid; nan before
    it starts and, when `until` is given, after that time."""
    times, values, grid = (np.asarray(a, dtype=float) for a in (times, values, grid))
    out = np.full(grid.shape, np.nan)
    if times.size == 0:
        return out
    pos = np.searchsorted(times, grid, side="right") - 1
    ok = pos >= 0
    out[ok] = values[pos[ok]]
    if until is not None:
        out[grid > until + 1e-9] = np.nan
    return out
