"""The goal-selection rule, chosen on the wearer's calibration session (never on an episode).

The loop's goal selection (brave_sim.control.goal_selection) sums clipped log(p_left/p_right)
over 15 Hz decisions and chooses a side when |sum| reaches a threshold. A lower threshold
decides sooner and more often wrongly, and fires more often while the wearer rests. This streams
a cue-based session the bundle was not trained on through it as the loop does
(brave_sim.decode.operating_point.stream_session) and, per threshold, runs the same sum:

- over the cues of each side (each from `dead_s` after its onset), chained: every crossing,
  the sum restarted after it, is one decision of that cue's side, taking dead_s plus its
  decisions' time;
- over the rest stretches (from REST_AFTER_CUE_S after a cue), chained: every crossing is a
  false selection, per minute of rest.

bits_per_min is the mutual information of (cue side, chosen side) over those decisions, per
minute of the time they took. The grid also tries two evidence weightings (the plain
log-ratio, or times 1 - p_idle) and leaks (the sum forgetting a share of itself per decision):
a decoder whose left-vs-right ratio leans one way at rest fires there however high a plain
sum's threshold, and both bound that. The bundle's manifest
keeps the whole trade-off (`selection.tradeoff`); the loop takes the row with the most
bits_per_min within the scenario's rest budget (`pick_rule`). The same session also gives the offline bit
rates the loop is held against: per window (independent 1.2 s windows) and per cue (the cue's
windows voted), for the bit budget (brave_sim.study.bit_budget).
"""
from __future__ import annotations

import math

import numpy as np

from brave_sim.decode.operating_point import REST_AFTER_CUE_S, Streamed
from brave_sim.metrics.decisions import mutual_information_bits

THRESHOLDS = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0)
#: evidence weightings tried: "none" (the log-ratio as it is) and "not_idle" (times 1 - p_idle,
#: so windows the decoder calls rest add little)
WEIGHTINGS = ("none", "not_idle")
#: leaks tried: the sum forgets this share of itself per decision (0: a plain sum, the SPRT)
LEAKS = (0.0, 0.02, 0.05, 0.1, 0.15)
SIDES = ("left", "right")
EPS = 1e-6


def evidence_step(p_left: float, p_right: float, clip: float, p_idle: float = 0.0,
                  weighting: str = "none") -> float:
    """One decision's log-ratio evidence for "left" (negative: "right"), clipped to ±clip;
    weighting "not_idle" scales it by 1 - p_idle (a window the decoder calls rest adds little)."""
    x = max(-clip, min(clip, math.log((p_left + EPS) / (p_right + EPS))))
    return x * (1.0 - p_idle) if weighting == "not_idle" else x


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges where `mask` is True."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return list(zip(edges[::2], edges[1::2]))


def _evidence(streamed: Streamed, clip: float, weighting: str = "none") -> np.ndarray:
    classes = list(streamed.classes)
    p = streamed.probabilities
    left, right = p[:, classes.index("left")], p[:, classes.index("right")]
    idle = p[:, classes.index("idle")] if "idle" in classes else np.zeros(len(p))
    return np.array([evidence_step(float(a), float(b), clip, float(i), weighting)
                     for a, b, i in zip(left, right, idle)])


def cue_runs(streamed: Streamed) -> list[tuple[int, int, str]]:
    """Each left/right cue as [start, stop) decision indices and its side."""
    out = []
    for side in SIDES:
        for a, b in _runs(streamed.cue == side):
            out.append((a, b, side))
    return sorted(out)


def _sequential(x: np.ndarray, threshold: float, leak: float = 0.0) -> list[tuple[int, int]]:
    """The sum's crossings over one chained stretch: (sign, decisions it took) each, the sum
    (leaky: e = (1 - leak) e + x) restarted after every crossing; an unfinished tail is left out."""
    out, e, n = [], 0.0, 0
    keep = 1.0 - leak
    for v in x:
        e = keep * e + v
        n += 1
        if abs(e) >= threshold:
            out.append((1 if e > 0 else -1, n))
            e, n = 0.0, 0
    return out


def selection_tradeoff(streamed: Streamed, decision_rate_hz: float = 15.0, clip: float = 2.0,
                       dead_s: float = 0.5, thresholds=THRESHOLDS, weightings=WEIGHTINGS,
                       leaks=LEAKS) -> list[dict]:
    """Per weighting, leak and threshold: accuracy, seconds a decision takes (dead_s + its
    decisions), bits/min, false selections per minute of rest (see the module docstring).

    As in the loop, where the replay or the wearer goes on imagining one side until the sum
    decides, the decisions of all cues of one side (each from `dead_s` after its onset) are
    chained in recorded order and the sum runs over the chain, restarting after each crossing;
    the rest stretches are chained likewise."""
    dt = 1.0 / decision_rate_hz
    cues = cue_runs(streamed)
    rest = (streamed.cue == "idle") & (streamed.since_end > REST_AFTER_CUE_S)
    rows = []
    for weighting in weightings:
        x = _evidence(streamed, clip, weighting)
        chains = {side: np.concatenate([x[a:b][streamed.since_onset[a:b] >= dead_s]
                                        for a, b, s in cues if s == side] or [np.zeros(0)])
                  for side in SIDES}
        rest_chain = np.concatenate([x[a:b] for a, b in _runs(rest)] or [np.zeros(0)])
        rest_min = rest_chain.size * dt / 60.0
        for leak in leaks:
            for th in thresholds:
                confusion = np.zeros((2, 2), int)
                seconds = []
                for row, side in enumerate(SIDES):
                    for sign, n in _sequential(chains[side], th, leak):
                        confusion[row, 0 if sign > 0 else 1] += 1
                        seconds.append(dead_s + n * dt)
                false = len(_sequential(rest_chain, th, leak))
                decided = int(confusion.sum())
                bits = mutual_information_bits(confusion) if decided else 0.0
                spent = float(np.sum(seconds))
                rows.append({"weighting": weighting, "leak": float(leak), "threshold": float(th),
                             "decisions": decided,
                             "accuracy": round(float(np.trace(confusion)) / decided, 4) if decided else None,
                             "median_s": round(float(np.median(seconds)), 3) if seconds else None,
                             "bits_per_decision": round(bits, 5),
                             "bits_per_min": round(bits * decided / (spent / 60.0), 4) if spent > 0 else 0.0,
                             "rest_false_per_min": round(false / rest_min, 4) if rest_min > 0 else None,
                             "n_cues": len(cues), "rest_min": round(float(rest_min), 3)})
    return rows


def pick_rule(rows: list[dict], rest_budget: float) -> dict:
    """The row the loop takes: the most bits/min among those within `rest_budget` false
    selections a minute at rest (ties: the slower to fire at rest, then the higher threshold);
    none within: the one with the fewest false selections at rest. `within_budget` says which.
    A row right less than half the time counts no bits: its information is the wrong way
    round, and the loop takes the side the sum says."""
    def usable_bits(r):
        return r["bits_per_min"] if (r.get("accuracy") or 0.0) >= 0.5 else 0.0

    within = [r for r in rows if r["rest_false_per_min"] is not None and r["rest_false_per_min"] <= rest_budget]
    if within:
        best = max(within, key=lambda r: (usable_bits(r), -r["rest_false_per_min"], r["threshold"]))
    else:
        best = min(rows, key=lambda r: (r["rest_false_per_min"] if r["rest_false_per_min"] is not None
                                        else float("inf"), -r["threshold"]))
    return dict(best, within_budget=bool(within))


def offline_bits(streamed: Streamed, window_s: float, decision_rate_hz: float = 15.0,
                 imagery_from_s: float = 0.5) -> dict:
    """The same session's offline bit rates: per window (non-overlapping windows inside the
    cues from `imagery_from_s`, each decided left vs right alone) and per cue (the mean
    log-ratio of all its windows from `imagery_from_s` deciding), each per minute of the
    imagery they used."""
    classes = list(streamed.classes)
    p = streamed.probabilities
    lr = np.log(p[:, classes.index("left")] + 1e-6) - np.log(p[:, classes.index("right")] + 1e-6)
    step = max(1, int(round(window_s * decision_rate_hz)))
    win = np.zeros((2, 2), int)
    cue = np.zeros((2, 2), int)
    win_s = cue_s = 0.0
    for a, b, side in cue_runs(streamed):
        idx = a + np.flatnonzero(streamed.since_onset[a:b] >= imagery_from_s)
        if idx.size == 0:
            continue
        row = SIDES.index(side)
        for i in idx[::step]:
            win[row, 0 if lr[i] > 0 else 1] += 1
            win_s += window_s
        cue[row, 0 if lr[idx].mean() > 0 else 1] += 1
        cue_s += (b - a) / decision_rate_hz
    def rate(m, seconds):
        n = int(m.sum())
        bits = mutual_information_bits(m) if n else 0.0
        return {"bits_per_decision": round(bits, 5), "decisions": n,
                "accuracy": round(float(np.trace(m)) / n, 4) if n else None,
                "bits_per_min": round(bits * n / (seconds / 60.0), 4) if seconds > 0 else 0.0}
    return {"per_window": rate(win, win_s), "per_cue": rate(cue, cue_s)}


def write_selection(bundle, streamed: Streamed, window_s: float, dead_s: float = 0.5,
                    imagery_from_s: float = 0.5, **about) -> dict:
    """Compute the trade-off and the offline bit rates of `streamed` (the session `about`
    describes) and keep them in the bundle's manifest as `selection`; returns that block."""
    import json
    from pathlib import Path

    from brave_sim.atomic import write_json_atomic

    rows = selection_tradeoff(streamed, dead_s=dead_s)
    offline = offline_bits(streamed, window_s, imagery_from_s=imagery_from_s)
    path = Path(bundle) / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["selection"] = block = dict(
        about, dead_s=dead_s, imagery_from_s=imagery_from_s, tradeoff=rows, offline=offline,
        rule=("the loop takes the most bits_per_min among the rows whose "
              "rest_false_per_min <= control.selection_rest_budget (none: the fewest false "
              "selections at rest); brave_sim.decode.selection.pick_rule"))
    write_json_atomic(path, manifest, indent=2)
    return block
