"""Honest closed-loop decision metrics: what the decoder told the arm, with class imbalance counted.

A grasp episode is mostly rest: the user imagines a movement only for short bursts. Plain
accuracy and Wolpaw's bit rate (which assumes equiprobable classes and uses plain accuracy)
then reward a decoder that says "idle" almost always. These measures do not:

* `itr_mi_*`: the mutual information between intended and decoded class, from the empirical
  joint distribution of the independent decisions (windows that do not overlap,
  `episode.independent_decisions`), times independent decisions per minute. A decoder that
  always says "idle" carries 0 bits whatever the rest share. Plug-in estimate; beside it the
  Miller-Madow first-order bias of that estimate (Miller 1955; for MI, Panzeri & Treves 1996,
  Network 7:87-107): (R-1)(C-1) / (2 N ln 2) bits per decision, R x C the classes seen, N the
  decisions: what a decoder independent of the intent would score by chance at this N.
* `movement_recall`: of the decisions taken while a movement was intended, the share that
  decoded that movement.
* `false_movements_per_min`: onsets of decoded movement (a movement label after idle or after
  the other movement) at decisions taken while the user intended rest, per minute of
  intended rest (each decision stands for the time to the next one).
* `balanced_online_accuracy`: the mean over the intended classes present of each class's recall.

Recall, false movements and balanced accuracy count every decision (each one steps the arm);
the bit rate only the independent ones (consecutive decisions share most of their EEG).
"""
from __future__ import annotations

import math

import numpy as np

from brave_sim.interfaces import CLASSES

#: The decoded / intended label of rest (the other classes are movements).
REST = "idle"


def decisions_from_events(events: list[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, decoded labels, intended labels) of every `decision` event, in log order."""
    rows = [(float(e.get("t", 0.0)), str(e.get("label", REST)), str(e.get("intent", REST)))
            for e in events if e.get("event") == "decision"]
    if not rows:
        return np.zeros(0), np.zeros(0, dtype=object), np.zeros(0, dtype=object)
    t, decoded, intended = zip(*rows)
    return np.asarray(t, float), np.asarray(decoded, dtype=object), np.asarray(intended, dtype=object)


def trial_vote(proba, classes_, trial_ids) -> tuple[np.ndarray, np.ndarray]:
    """(trial ids, decisions): each trial decided by the sum of its windows' probabilities
    (columns in `classes_` order), as offline scoring and the calibration's choice both decide."""
    uniq, inv = np.unique(trial_ids, return_inverse=True)
    summed = np.zeros((len(uniq), np.shape(proba)[1]))
    np.add.at(summed, inv, proba)
    return uniq, np.asarray(classes_)[summed.argmax(1)]


def _rest(label) -> bool:
    return str(label) in (REST, "rest")


def confusion_matrix(intended, decoded, classes=CLASSES) -> np.ndarray:
    """Counts: rows the intended class, columns the decoded one, in `classes` order ("rest" = idle)."""
    index = {c: i for i, c in enumerate(classes)}
    if REST in index:
        index.setdefault("rest", index[REST])
    m = np.zeros((len(classes), len(classes)), dtype=int)
    for i, d in zip(intended, decoded):
        if str(i) not in index or str(d) not in index:
            raise ValueError(f"a decision's label is not one of {tuple(classes)}: {i!r} -> {d!r}")
        m[index[str(i)], index[str(d)]] += 1
    return m


def mutual_information_bits(confusion) -> float:
    """Plug-in mutual information (bits) of the joint distribution a count matrix describes."""
    m = np.asarray(confusion, dtype=float)
    n = m.sum()
    if n <= 0:
        return 0.0
    p = m / n
    row, col = p.sum(axis=1, keepdims=True), p.sum(axis=0, keepdims=True)
    nz = p > 0
    return max(0.0, float(np.sum(p[nz] * np.log2(p[nz] / (row @ col)[nz]))))


def miller_madow_bias_bits(confusion) -> float:
    """First-order upward bias (bits) of the plug-in MI at this many decisions (Miller-Madow):
    (R-1)(C-1) / (2 N ln 2), R and C the intended and decoded classes that occur."""
    m = np.asarray(confusion, dtype=float)
    n = m.sum()
    if n <= 0:
        return math.nan
    r, c = int(np.sum(m.sum(axis=1) > 0)), int(np.sum(m.sum(axis=0) > 0))
    return (r - 1) * (c - 1) / (2.0 * n * math.log(2))


def mutual_information_itr(times, decoded, intended, window_s: float, classes=CLASSES) -> dict:
    """The MI bit rate over independent decisions: bits/decision, its Miller-Madow bias,
    decisions/min, bits/min, the decision count and the confusion matrix behind them."""
    from brave_sim.metrics.episode import independent_decisions

    if window_s <= 0:
        raise ValueError("window_s must be positive")
    times = np.asarray(times, dtype=float)
    idx = independent_decisions(times, window_s)
    if idx.size == 0:
        return dict(n_independent=0, bits_per_decision=0.0, bias_bits_per_decision=math.nan,
                    decisions_per_min=0.0, bits_per_min=0.0, minutes=0.0,
                    confusion=np.zeros((len(classes),) * 2, int).tolist())
    confusion = confusion_matrix(np.asarray(intended)[idx], np.asarray(decoded)[idx], classes)
    minutes = (float(times[idx[-1]] - times[idx[0]]) + window_s) / 60.0  # one window each
    bits = mutual_information_bits(confusion)
    return dict(n_independent=int(idx.size), bits_per_decision=bits,
                bias_bits_per_decision=miller_madow_bias_bits(confusion),
                decisions_per_min=idx.size / minutes, bits_per_min=bits * idx.size / minutes,
                minutes=minutes, confusion=confusion.tolist())


def pooled_itr(confusions, minutes) -> dict:
    """The MI bit rate of several episodes' independent decisions pooled into one confusion
    matrix (a steadier estimate than the mean of per-episode rates; smaller bias)."""
    mats = [np.asarray(c, dtype=int) for c in confusions if c is not None]
    total_min = float(np.sum([m for m in minutes if m is not None and np.isfinite(m)]))
    if not mats or total_min <= 0:
        return dict(bits_per_decision=math.nan, bias_bits_per_decision=math.nan, bits_per_min=math.nan,
                    n_independent=0)
    pooled = np.sum(mats, axis=0)
    bits = mutual_information_bits(pooled)
    return dict(bits_per_decision=bits, bias_bits_per_decision=miller_madow_bias_bits(pooled),
                bits_per_min=bits * float(pooled.sum()) / total_min, n_independent=int(pooled.sum()))


def movement_recall(decoded, intended) -> float:
    """Share of the decisions taken during an intended movement that decoded that movement."""
    decoded, intended = np.asarray(decoded, dtype=object), np.asarray(intended, dtype=object)
    moving = np.array([not _rest(i) for i in intended], dtype=bool)
    if not moving.any():
        return math.nan
    return float(np.mean(decoded[moving] == intended[moving]))


def balanced_accuracy(decoded, intended) -> float:
    """Mean per-class recall over the intended classes present (chance: 1 / classes present)."""
    decoded = np.asarray([REST if _rest(d) else str(d) for d in decoded], dtype=object)
    intended = np.asarray([REST if _rest(i) else str(i) for i in intended], dtype=object)
    if intended.size == 0:
        return math.nan
    return float(np.mean([np.mean(decoded[intended == c] == c) for c in np.unique(intended)]))


def _durations(times) -> np.ndarray:
    """Seconds each decision stands for: the time to the next; the last one the median step."""
    t = np.asarray(times, dtype=float)
    if t.size == 0:
        return t
    steps = np.diff(t)
    last = float(np.median(steps)) if steps.size else 0.0
    return np.append(steps, last)


def false_movements_per_min(times, decoded, intended) -> tuple[float, int, float]:
    """(onsets per minute of intended rest, onsets, minutes of intended rest).

    An onset is a decision decoding a movement that the previous decision did not decode (after
    idle, or the other movement), taken while the user intended rest; nan without rest time."""
    decoded = np.asarray(decoded, dtype=object)
    rest = np.array([_rest(i) for i in intended], dtype=bool)
    minutes = float(np.sum(_durations(times)[rest])) / 60.0 if rest.size else 0.0
    onsets = 0
    previous = REST
    for label, at_rest in zip(decoded, rest):
        if at_rest and not _rest(label) and label != previous:
            onsets += 1
        previous = REST if _rest(label) else label
    return (onsets / minutes if minutes > 0 else math.nan, onsets, minutes)


def decision_metrics(times, decoded, intended, window_s: float, n_classes: int = 3) -> dict:
    """Every per-episode decision figure, as the row / summary keys (Wolpaw kept beside the MI).

    `itr_bits_per_min` stays Wolpaw's figure (older rows and summaries hold it under that key);
    `itr_wolpaw_bits_per_min` names it explicitly and `itr_mi_bits_per_min` is the headline."""
    from brave_sim.metrics.episode import information_transfer_rate

    times = np.asarray(times, dtype=float)
    if times.size == 0:
        return dict(itr_bits_per_min=math.nan, itr_wolpaw_bits_per_min=math.nan, itr_decisions=0,
                    itr_accuracy=math.nan, itr_mi_bits_per_min=math.nan,
                    itr_mi_bits_per_decision=math.nan, itr_mi_bias_bits_per_decision=math.nan,
                    itr_minutes=0.0, itr_confusion=None, movement_recall=math.nan,
                    balanced_online_accuracy=math.nan, false_movements_per_min=math.nan,
                    false_movement_onsets=0, rest_minutes=0.0)
    wolpaw = information_transfer_rate(times, decoded, intended, window_s=window_s, n_classes=n_classes)
    mi = mutual_information_itr(times, decoded, intended, window_s)
    per_min, onsets, rest_min = false_movements_per_min(times, decoded, intended)
    return dict(itr_bits_per_min=wolpaw["bits_per_min"], itr_wolpaw_bits_per_min=wolpaw["bits_per_min"],
                itr_decisions=wolpaw["n_independent"], itr_accuracy=wolpaw["accuracy"],
                itr_mi_bits_per_min=mi["bits_per_min"], itr_mi_bits_per_decision=mi["bits_per_decision"],
                itr_mi_bias_bits_per_decision=mi["bias_bits_per_decision"], itr_minutes=mi["minutes"],
                itr_confusion=mi["confusion"], movement_recall=movement_recall(decoded, intended),
                balanced_online_accuracy=balanced_accuracy(decoded, intended),
                false_movements_per_min=per_min, false_movement_onsets=onsets, rest_minutes=rest_min)
