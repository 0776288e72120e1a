"""Per window, and accumulated: what the closed loop will see, computed offline.

From the test-window class probabilities that `evaluate()` collects per model (`proba`,
`classes_`, true labels `y`, trial ids `trial`, windows of a trial in time order), this gives:

* the accuracy of one window (k = 0: the trial's first window, ending `window / sfreq` after
  the start of the cut),
* the accuracy reached by accumulating the trial's windows 0..k against the decision time
  (summed log-probabilities, or leaky integration), and
* a sequential probability ratio test (SPRT) that stops as soon as the accumulated evidence is
  clear enough, one row per threshold,

each with bits per decision (mutual information of truth vs decision over trials: one
independent decision per trial) and bits per minute.

Overlapping windows share most of their EEG and are not independent, and the probabilities are
posteriors, not likelihoods (summing them counts the class prior once per window): the summed
log-probabilities are a heuristic evidence score, not a calibrated posterior. The accuracy and
the bits against time are honest all the same: each trial gives one decision, scored against
its truth.
"""
from __future__ import annotations

import math

import numpy as np

from brave_sim.errors import BraveError
from brave_sim.metrics.decisions import miller_madow_bias_bits, mutual_information_bits
from brave_sim.metrics.episode import wolpaw_bits

#: SPRT thresholds on the accumulated log-likelihood ratio (nats) swept by default.
DEFAULT_THRESHOLDS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)
#: Leaks summarised by default: None is plain cumulative summation.
DEFAULT_LEAKS = (None, 0.5, 0.8)
#: Probabilities are clipped to this before the log (a hard 0 would be -inf evidence forever).
_EPS = 1e-12


# ----------------------------------------------------------------------------- helpers
def window_positions(trial_ids) -> np.ndarray:
    """The rank k of each window inside its trial (0, 1, 2, ... in the given order).

    Windows must be given in time order within each trial (as `windows_from_trials` cuts them);
    a trial's windows need not be contiguous. Window k of a trial then ends
    (k * step + window) / sfreq seconds after the start of the trial's cut."""
    ids = np.asarray(trial_ids)
    if ids.ndim != 1:
        raise BraveError("trial ids must be a one-dimensional sequence.")
    if ids.size == 0:
        return np.zeros(0, dtype=int)
    _, inv = np.unique(ids, return_inverse=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    sorted_inv = inv[order]
    group_start = np.r_[0, np.flatnonzero(np.diff(sorted_inv)) + 1]
    start_of = np.repeat(group_start, np.diff(np.r_[group_start, sorted_inv.size]))
    ranks = np.empty(ids.size, dtype=int)
    ranks[order] = np.arange(ids.size) - start_of
    return ranks


def _check_timing(window, step, sfreq, tmin, trial_interval_s):
    for name, value in (("window", window), ("step", step), ("sfreq", sfreq)):
        if not (isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value) and value > 0):
            raise BraveError(f"{name} must be a positive number, not {value!r}.")
    if not math.isfinite(float(tmin)):
        raise BraveError(f"tmin must be a finite number of seconds, not {tmin!r}.")
    if not (math.isfinite(float(trial_interval_s)) and trial_interval_s >= 0):
        raise BraveError(f"trial_interval_s must be a non-negative number of seconds, not {trial_interval_s!r}.")


def _check_leak(leak):
    if leak is None:
        return
    if not (isinstance(leak, (int, float, np.integer, np.floating)) and 0.0 <= float(leak) < 1.0):
        raise BraveError(f"a leak must lie in [0, 1) (or be None for plain summation), not {leak!r}.")


class _Trials:
    """The windows' log-probabilities laid out per trial: logp (T, K, C), has (T, K), truth (T,)."""

    def __init__(self, proba, classes_, y, trial_ids):
        proba = np.asarray(proba, dtype=float)
        classes = np.asarray(classes_)
        y, ids = np.asarray(y), np.asarray(trial_ids)
        if proba.ndim != 2:
            raise BraveError("proba must be a (windows, classes) array.")
        if classes.ndim != 1 or classes.size < 2:
            raise BraveError("accumulation needs at least 2 classes.")
        if proba.shape[1] != classes.size:
            raise BraveError(f"proba has {proba.shape[1]} columns but there are {classes.size} classes.")
        if not (len(proba) == len(y) == len(ids)):
            raise BraveError(f"proba, y and trial ids differ in length ({len(proba)}, {len(y)}, {len(ids)}).")
        if len(proba) == 0:
            raise BraveError("there are no windows to accumulate.")
        if not np.all(np.isfinite(proba)) or np.any(proba < 0):
            raise BraveError("proba must hold finite, non-negative probabilities.")
        if len(np.unique(classes)) != classes.size:
            raise BraveError("the classes must be distinct.")
        pos = window_positions(ids)
        uniq, first, inv = np.unique(ids, return_index=True, return_inverse=True)
        inv = inv.ravel()
        truth = y[first]
        if np.any(y != truth[inv]):
            raise BraveError("the windows of one trial carry different labels.")
        n_trials, n_pos = len(uniq), int(pos.max()) + 1
        self.logp = np.zeros((n_trials, n_pos, classes.size))
        self.logp[inv, pos] = np.log(np.clip(proba, _EPS, None))
        self.has = np.zeros((n_trials, n_pos), dtype=bool)
        self.has[inv, pos] = True
        self.n_windows = self.has.sum(axis=1)            # windows of each trial
        self.truth = truth
        self.classes = classes
        # confusion labels: the model's classes, then any true label the model never learnt
        extra = [c for c in dict.fromkeys(truth.tolist()) if c not in set(classes.tolist())]
        self.labels = list(classes.tolist()) + extra
        self.pooled_accuracy = float(np.mean(classes[proba.argmax(1)] == y))


def _confusion(truth, decided, labels) -> np.ndarray:
    index = {c: i for i, c in enumerate(labels)}
    m = np.zeros((len(labels), len(labels)), dtype=int)
    np.add.at(m, (np.array([index[t] for t in truth.tolist()], dtype=int),
                  np.array([index[d] for d in decided.tolist()], dtype=int)), 1)
    return m


def _scores(truth, decided, labels, n_classes) -> dict:
    """Accuracy, balanced accuracy, MI bits per decision (with its Miller-Madow bias), Wolpaw bits."""
    hit = decided == truth
    accuracy = float(np.mean(hit))
    balanced = float(np.mean([np.mean(hit[truth == c]) for c in np.unique(truth)]))
    confusion = _confusion(truth, decided, labels)
    return dict(accuracy=accuracy, balanced_accuracy=balanced,
                bits_per_decision=mutual_information_bits(confusion),
                mi_bias_bits=miller_madow_bias_bits(confusion),
                wolpaw_bits_per_decision=wolpaw_bits(accuracy, n_classes))


def _per_min(bits, seconds) -> float:
    return bits * 60.0 / seconds if seconds > 0 else math.nan


# ----------------------------------------------------------------------------- curves
def accumulation_curve(proba, classes_, y, trial_ids, *, window, step, sfreq, tmin: float = 0.0,
                       leak: float | None = None, trial_interval_s: float = 0.0) -> list[dict]:
    """One row per k: the trial's decision after its windows 0..k, scored over trials.

    Evidence per class: with `leak` None, the cumulative sum of the windows' log-probabilities
    (naive-Bayes accumulation; overlapping windows are not independent and the probabilities
    are posteriors, so this is a heuristic score, not a calibrated posterior); with `leak` in
    [0, 1), leaky integration e_k = leak * e_{k-1} + (1 - leak) * log p_k (leak 0: window k
    alone). The decision is the argmax. k = 0 is the single-window figure.

    Row keys: `k`, `n_windows` (k + 1), `t_s` (decision time after the cue: tmin +
    (k * step + window) / sfreq), `n_trials` (only trials that have a window k), `accuracy`,
    `balanced_accuracy`, `bits_per_decision` (mutual information of truth vs decision over
    those trials: one independent decision per trial), `mi_bias_bits` (its Miller-Madow bias),
    `bits_per_min` = bits_per_decision * 60 / (t_s - tmin + trial_interval_s): one decision per
    trial, a trial lasting the decision time plus `trial_interval_s` of rest, and Wolpaw's
    figures beside it (`wolpaw_bits_per_decision`, `wolpaw_bits_per_min`, same time base)."""
    _check_timing(window, step, sfreq, tmin, trial_interval_s)
    _check_leak(leak)
    tr = _Trials(proba, classes_, y, trial_ids)
    evidence = np.zeros(tr.logp.shape[::2])              # (T, C)
    rows = []
    for k in range(tr.logp.shape[1]):
        if leak is None:
            evidence = evidence + tr.logp[:, k]
        else:
            evidence = leak * evidence + (1.0 - leak) * tr.logp[:, k]
        alive = tr.has[:, k]
        decided = tr.classes[evidence[alive].argmax(1)]
        seconds = (k * step + window) / sfreq
        s = _scores(tr.truth[alive], decided, tr.labels, tr.classes.size)
        rows.append(dict(k=k, n_windows=k + 1, t_s=float(tmin + seconds), n_trials=int(alive.sum()),
                         accuracy=s["accuracy"], balanced_accuracy=s["balanced_accuracy"],
                         bits_per_decision=s["bits_per_decision"], mi_bias_bits=s["mi_bias_bits"],
                         bits_per_min=_per_min(s["bits_per_decision"], seconds + trial_interval_s),
                         wolpaw_bits_per_decision=s["wolpaw_bits_per_decision"],
                         wolpaw_bits_per_min=_per_min(s["wolpaw_bits_per_decision"], seconds + trial_interval_s)))
    return rows


def sprt_curve(proba, classes_, y, trial_ids, *, window, step, sfreq, tmin: float = 0.0,
               thresholds=DEFAULT_THRESHOLDS, trial_interval_s: float = 0.0) -> list[dict]:
    """One row per threshold: a sequential test on the cumulative evidence of each trial.

    Two classes: the cumulative log-likelihood ratio log p(a)/p(b) summed over the windows; the
    trial is decided at the first window where |LLR| >= threshold, by its sign. More classes: the
    margin between the top two accumulated log-probabilities stands for |LLR| (the same number
    for two classes). A trial that never crosses is decided at its last window by the argmax and
    counted as `forced`. Probabilities are posteriors of overlapping windows, so the LLR is a
    heuristic (flat priors assumed), and the thresholds are not error rates.

    Row keys: `threshold`, `n_trials`, `accuracy`, `balanced_accuracy`, `mean_time_s` and
    `median_time_s` (decision times after the cue, tmin + (k * step + window) / sfreq),
    `mean_windows`, `forced_share`, `bits_per_decision` (MI over trials), `mi_bias_bits`,
    `bits_per_min` = bits_per_decision * 60 / (mean_time_s - tmin + trial_interval_s), and
    Wolpaw's figures beside it on the same time base."""
    _check_timing(window, step, sfreq, tmin, trial_interval_s)
    thresholds = [float(t) for t in np.atleast_1d(np.asarray(thresholds, dtype=float))]
    if not thresholds or not all(math.isfinite(t) and t > 0 for t in thresholds):
        raise BraveError("SPRT thresholds must be positive numbers.")
    tr = _Trials(proba, classes_, y, trial_ids)
    evidence = np.cumsum(tr.logp, axis=1)                # (T, K, C); padded windows add 0
    top2 = np.sort(evidence, axis=2)[:, :, -2:]
    margin = np.where(tr.has, top2[:, :, 1] - top2[:, :, 0], -np.inf)
    last = tr.n_windows - 1
    trials = np.arange(len(last))
    rows = []
    for threshold in thresholds:
        crossed = margin >= threshold
        forced = ~crossed.any(axis=1)
        stop = np.where(forced, last, crossed.argmax(axis=1))
        decided = tr.classes[evidence[trials, stop].argmax(1)]
        seconds = (stop * step + window) / sfreq
        mean_s = float(np.mean(seconds))
        s = _scores(tr.truth, decided, tr.labels, tr.classes.size)
        rows.append(dict(threshold=threshold, n_trials=int(len(trials)), accuracy=s["accuracy"],
                         balanced_accuracy=s["balanced_accuracy"], mean_time_s=float(tmin + mean_s),
                         median_time_s=float(tmin + np.median(seconds)),
                         mean_windows=float(np.mean(stop + 1)), forced_share=float(np.mean(forced)),
                         bits_per_decision=s["bits_per_decision"], mi_bias_bits=s["mi_bias_bits"],
                         bits_per_min=_per_min(s["bits_per_decision"], mean_s + trial_interval_s),
                         wolpaw_bits_per_decision=s["wolpaw_bits_per_decision"],
                         wolpaw_bits_per_min=_per_min(s["wolpaw_bits_per_decision"], mean_s + trial_interval_s)))
    return rows


def best_operating_point(curve, key: str = "bits_per_min") -> dict:
    """The row of `curve` with the largest finite `key` (the earliest such row on a tie)."""
    rows = [r for r in curve if isinstance(r.get(key), (int, float)) and math.isfinite(r[key])]
    if not rows:
        raise BraveError(f"no row of the curve has a finite {key!r}.")
    return dict(max(rows, key=lambda r: r[key]))        # max keeps the first of equal rows


def _leak_name(leak) -> str:
    return "cumulative" if leak is None else f"leak_{float(leak):g}"


def _jsonable(value):
    """Plain Python numbers; NaN and infinities as None (strict JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    return value


def summarise_accumulation(proba, classes_, y, trial_ids, *, window, step, sfreq, tmin: float = 0.0,
                           leaks=DEFAULT_LEAKS, thresholds=DEFAULT_THRESHOLDS,
                           trial_interval_s: float = 0.0) -> dict:
    """Everything above as one JSON-ready dict (NaN written as None).

    Keys: the timing (`window`, `step`, `sfreq`, `tmin`, `trial_interval_s`), `classes`,
    `n_trials`, `n_windows`; `per_window`: the k = 0 row (one window per trial, the trial's
    first) plus `pooled_accuracy` over every window; `window_alone`: window k on its own (leak 0)
    against time; `accumulation`: one curve per leak ("cumulative" for None, "leak_0.5", ...);
    `sprt`: the SPRT curve; `best`: the row with the most bits per minute of each curve
    (the accumulation keys, "window_alone" and "sprt")."""
    for leak in leaks:
        _check_leak(leak)
    common = dict(window=window, step=step, sfreq=sfreq, tmin=tmin, trial_interval_s=trial_interval_s)
    tr = _Trials(proba, classes_, y, trial_ids)
    curves = {_leak_name(leak): accumulation_curve(proba, classes_, y, trial_ids, leak=leak, **common)
              for leak in leaks}
    alone = accumulation_curve(proba, classes_, y, trial_ids, leak=0.0, **common)
    sprt = sprt_curve(proba, classes_, y, trial_ids, thresholds=thresholds, **common)
    best = {name: best_operating_point(curve) for name, curve in curves.items()}
    best["window_alone"] = best_operating_point(alone)
    best["sprt"] = best_operating_point(sprt)
    return _jsonable(dict(
        window=window, step=step, sfreq=sfreq, tmin=tmin, trial_interval_s=trial_interval_s,
        classes=list(tr.classes.tolist()), n_trials=int(len(tr.truth)), n_windows=int(tr.has.sum()),
        per_window={**alone[0], "pooled_accuracy": tr.pooled_accuracy},
        window_alone=alone, accumulation=curves, sprt=sprt, best=best))
